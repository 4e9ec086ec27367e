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

/// Every format a frame may name, sorted by (name length, name): [`lookup`]'s binary search
/// then mostly compares lengths, not strings. D32 counts 4 bytes, depth24plus 4,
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

/// Looks a format up by name; case, `-` and `_` are ignored, so `Rgba16Float`, `rgba16float` and
/// `Rgba8UnormSrgb` all work.
pub fn lookup(name: &str) -> Option<TexelFormat> {
    // The usual spelling is exact: a binary search in FORMATS' (length, name) order.
    let exact = FORMATS
        .binary_search_by(|f| f.name.len().cmp(&name.len()).then_with(|| f.name.cmp(name)))
        .ok()
        .map(|i| FORMATS[i]);
    exact.or_else(|| FORMATS.iter().copied().find(|f| same_name(f.name, name)))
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
    fn names_match_in_either_spelling() {
        assert_eq!(lookup("Rgba16Float").unwrap().name, "rgba16float");
        assert_eq!(lookup("rgba8unorm-srgb").unwrap().name, "rgba8unorm-srgb");
        assert_eq!(lookup("Rgba8UnormSrgb").unwrap().name, "rgba8unorm-srgb");
        assert!(lookup("Depth32Float").unwrap().depth);
        assert!(lookup("rgba9000").is_none());
    }
}
