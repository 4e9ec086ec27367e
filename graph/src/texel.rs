//! Texture formats the format accepts, by their wgpu names, with what the compiler needs to know of them.

/// What the compiler knows of a texture format: its canonical wgpu name, bytes per texel, and aspect.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TexelFormat {
    /// wgpu's (WebGPU's) name, e.g. `rgba16float`.
    pub name: &'static str,
    pub bytes_per_texel: u32,
    pub depth: bool,
}

const fn color(name: &'static str, bytes_per_texel: u32) -> TexelFormat {
    TexelFormat {
        name,
        bytes_per_texel,
        depth: false,
    }
}

const fn depth(name: &'static str, bytes_per_texel: u32) -> TexelFormat {
    TexelFormat {
        name,
        bytes_per_texel,
        depth: true,
    }
}

/// Every format a frame may name, sorted by (name length, name): [`BY_LENGTH`] finds a
/// length's formats in one step. D32 counts 4 bytes, depth24plus 4,
/// depth24plus-stencil8 4 (as drivers store it packed).
pub const FORMATS: &[TexelFormat] = &[
    color("r8uint", 1),
    color("r16uint", 2),
    color("r32uint", 4),
    color("r8unorm", 1),
    color("r16float", 2),
    color("r32float", 4),
    color("rg32uint", 8),
    color("rg8unorm", 2),
    color("rg16float", 4),
    color("rg32float", 8),
    color("bgra8unorm", 4),
    color("rgba32uint", 16),
    color("rgba8unorm", 4),
    depth("depth24plus", 4),
    color("rgba16float", 8),
    color("rgba32float", 16),
    depth("depth16unorm", 2),
    depth("depth32float", 4),
    color("rgb10a2unorm", 4),
    color("rg11b10ufloat", 4),
    color("bgra8unorm-srgb", 4),
    color("rgba8unorm-srgb", 4),
    depth("depth24plus-stencil8", 4),
];

/// The longest name in [`FORMATS`] (a longer one fails the build in [`by_length`]).
const LONGEST_NAME: usize = 20;

/// Per name length, the range of [`FORMATS`] with names that long: the exact lookup then
/// compares the name with at most three others.
const BY_LENGTH: [(u8, u8); LONGEST_NAME + 1] = by_length();

const fn by_length() -> [(u8, u8); LONGEST_NAME + 1] {
    let mut table = [(0, 0); LONGEST_NAME + 1];
    let mut i = 0;
    while i < FORMATS.len() {
        let len = FORMATS[i].name.len();
        // FORMATS is sorted by length, so a length's first entry opens its range.
        if table[len].1 == 0 {
            table[len].0 = i as u8;
        }
        table[len].1 = i as u8 + 1;
        i += 1;
    }
    table
}

/// Looks a format up by name; case, `-` and `_` are ignored, so `Rgba16Float`, `rgba16float` and
/// `Rgba8UnormSrgb` all work.
pub fn lookup(name: &str) -> Option<&'static TexelFormat> {
    // The usual spelling is exact: only the formats of the name's length can match, and the
    // first byte rules most of those out without a string compare.
    let exact = BY_LENGTH.get(name.len()).and_then(|&(start, end)| {
        FORMATS[start as usize..end as usize]
            .iter()
            .find(|f| f.name.as_bytes()[0] == name.as_bytes()[0] && f.name == name)
    });
    exact.or_else(|| FORMATS.iter().find(|f| same_name(f.name, name)))
}

/// Equal ignoring ASCII case, `-` and `_`; no allocation (this runs for every texture).
fn same_name(a: &str, b: &str) -> bool {
    significant(a).eq(significant(b))
}

fn significant(s: &str) -> impl Iterator<Item = u8> + '_ {
    s.bytes()
        .filter(|c| *c != b'-' && *c != b'_')
        .map(|c| c.to_ascii_lowercase())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_sorted_by_length_then_name_for_binary_search() {
        let key = |f: &TexelFormat| (f.name.len(), f.name);
        assert!(FORMATS.windows(2).all(|w| key(&w[0]) < key(&w[1])));
    }

    #[test]
    fn every_format_is_found_by_its_own_name() {
        for f in FORMATS {
            assert_eq!(lookup(f.name), Some(f));
        }
        assert!(lookup("").is_none());
        assert!(lookup("depth24plus-stencil8-and-more").is_none());
    }

    #[test]
    fn names_match_in_either_spelling() {
        assert_eq!(lookup("Rgba16Float").unwrap().name, "rgba16float");
        assert_eq!(lookup("rgba8unorm-srgb").unwrap().name, "rgba8unorm-srgb");
        assert_eq!(lookup("Rgba8UnormSrgb").unwrap().name, "rgba8unorm-srgb");
        assert!(lookup("Depth32Float").unwrap().depth);
        assert!(lookup("rgba9000").is_none());
    }
}
