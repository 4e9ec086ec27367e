//! The data each kernel writes and the checksum each read folds, on the CPU. The WGSL kernels
//! (`kernels.rs`) compute the same functions with the same u32 arithmetic, so a read's checksum
//! can be predicted from the last writer of every sub-resource it reads.
//!
//! - A write by submission (pass, frame) with seed `seed(pass, frame)` gives texel (x, y) of
//!   sub-resource (mip, layer) the level `k = mix(seed ^ key) & 15` where
//!   `key = texel_key(mip, layer, x, y)`, stored as `k / 15` (float, unorm and depth formats)
//!   or `k` (uint formats) in every channel. 16 levels survive every modelled format exactly
//!   (8-bit unorm stores `17 k`), so a read recovers `k` by rounding `15 v`.
//! - A texture read folds `(k + 1) * (key | 1)` over its texels, wrapping: a texel that holds
//!   another writer's level, another position's level or garbage changes the sum.
//! - A buffer write gives word i the value `mix(seed) ^ i` (distinct per word); a read folds
//!   `mix(value ^ mix(i))`.

/// lowbias32 (Chris Wellons): a cheap u32 hash with good avalanche, written the same in WGSL.
pub const fn mix(x: u32) -> u32 {
    let mut h = x;
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    h
}

/// The seed of a write by `pass` in `frame`: FNV-1a of the name, mixed with the frame.
pub fn seed(pass: &str, frame: u32) -> u32 {
    let fnv = pass.bytes().fold(0x811c_9dc5u32, |h, b| {
        (h ^ b as u32).wrapping_mul(0x0100_0193)
    });
    mix(fnv ^ mix(frame.wrapping_add(1)))
}

/// Where a texel is: mip, layer, x, y hashed together.
pub const fn texel_key(mip: u32, layer: u32, x: u32, y: u32) -> u32 {
    mix(mix(mix(mip.wrapping_mul(4096).wrapping_add(layer)) ^ x).wrapping_add(y))
}

/// The level (0..16) a write with `seed` leaves at a texel.
pub const fn level(seed: u32, key: u32) -> u32 {
    mix(seed ^ key) & 15
}

/// One texel's term of a read's checksum, given the level it read.
pub const fn texel_term(level: u32, key: u32) -> u32 {
    (level + 1).wrapping_mul(key | 1)
}

/// The checksum a read of a whole `width` x `height` sub-resource (mip, layer) gives after a
/// write with `seed`.
pub fn texture_checksum(seed: u32, mip: u32, layer: u32, width: u32, height: u32) -> u32 {
    let mut sum = 0u32;
    for y in 0..height {
        for x in 0..width {
            let key = texel_key(mip, layer, x, y);
            sum = sum.wrapping_add(texel_term(level(seed, key), key));
        }
    }
    sum
}

/// Word `index` of a buffer written with `seed`.
pub const fn buffer_word(seed: u32, index: u32) -> u32 {
    mix(seed) ^ index
}

/// One word's term of a buffer read's checksum.
pub const fn word_term(value: u32, index: u32) -> u32 {
    mix(value ^ mix(index))
}

/// The checksum a read of `words` words gives after a write with `seed`.
pub fn buffer_checksum(seed: u32, words: u32) -> u32 {
    (0..words).fold(0u32, |sum, i| {
        sum.wrapping_add(word_term(buffer_word(seed, i), i))
    })
}

/// The checksum of buffer words read back to the CPU (a copy source).
pub fn fold_words(words: impl Iterator<Item = u32>) -> u32 {
    words
        .enumerate()
        .fold(0u32, |sum, (i, v)| sum.wrapping_add(word_term(v, i as u32)))
}

/// How a texture format stores a level: what the CPU writes for a copy and reads back from one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Codec {
    /// 8-bit unorm channels; `red` is the byte offset of the red channel (2 for bgra8).
    Unorm8 {
        red: usize,
    },
    Unorm16,
    Float16,
    Float32,
    Uint8,
    Uint16,
    Uint32,
}

impl Codec {
    /// Bytes of one channel.
    pub fn channel_bytes(self) -> usize {
        match self {
            Codec::Unorm8 { .. } | Codec::Uint8 => 1,
            Codec::Unorm16 | Codec::Float16 | Codec::Uint16 => 2,
            Codec::Float32 | Codec::Uint32 => 4,
        }
    }

    /// One channel holding `level`.
    pub fn encode(self, level: u32, out: &mut [u8]) {
        let unit = level as f32 / 15.0;
        match self {
            Codec::Unorm8 { .. } => out[0] = (level * 17) as u8,
            Codec::Uint8 => out[0] = level as u8,
            Codec::Unorm16 => out.copy_from_slice(&((level * 4369) as u16).to_le_bytes()),
            Codec::Uint16 => out.copy_from_slice(&(level as u16).to_le_bytes()),
            Codec::Float16 => out.copy_from_slice(&half::f16::from_f32(unit).to_le_bytes()),
            Codec::Float32 => out.copy_from_slice(&unit.to_le_bytes()),
            Codec::Uint32 => out.copy_from_slice(&level.to_le_bytes()),
        }
    }

    /// The level held by a texel's bytes (its red channel), as the kernels round it.
    pub fn decode(self, texel: &[u8]) -> u32 {
        let unit = |v: f32| (v * 15.0).round().clamp(0.0, 15.0) as u32;
        match self {
            Codec::Unorm8 { red } => unit(texel[red] as f32 / 255.0),
            Codec::Uint8 => texel[0] as u32,
            Codec::Unorm16 => unit(u16::from_le_bytes([texel[0], texel[1]]) as f32 / 65535.0),
            Codec::Uint16 => u16::from_le_bytes([texel[0], texel[1]]) as u32,
            Codec::Float16 => unit(half::f16::from_le_bytes([texel[0], texel[1]]).to_f32()),
            Codec::Float32 => unit(f32::from_le_bytes([texel[0], texel[1], texel[2], texel[3]])),
            Codec::Uint32 => u32::from_le_bytes([texel[0], texel[1], texel[2], texel[3]]),
        }
    }
}

/// The bytes of a tightly packed sub-resource written with `seed` (every channel the level).
pub fn encode_texels(
    codec: Codec,
    texel_bytes: usize,
    seed: u32,
    (mip, layer): (u32, u32),
    (width, height): (u32, u32),
) -> Vec<u8> {
    let channel = codec.channel_bytes();
    let mut out = vec![0u8; texel_bytes * (width * height) as usize];
    for y in 0..height {
        for x in 0..width {
            let k = level(seed, texel_key(mip, layer, x, y));
            let at = (y * width + x) as usize * texel_bytes;
            for c in out[at..at + texel_bytes].chunks_exact_mut(channel) {
                codec.encode(k, c);
            }
        }
    }
    out
}

/// The checksum of a tightly packed sub-resource read back to the CPU.
pub fn fold_texels(
    codec: Codec,
    texel_bytes: usize,
    bytes: &[u8],
    (mip, layer): (u32, u32),
    width: u32,
) -> u32 {
    bytes
        .chunks_exact(texel_bytes)
        .enumerate()
        .fold(0u32, |sum, (i, texel)| {
            let (x, y) = (i as u32 % width, i as u32 / width);
            sum.wrapping_add(texel_term(codec.decode(texel), texel_key(mip, layer, x, y)))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CODECS: [Codec; 8] = [
        Codec::Unorm8 { red: 0 },
        Codec::Unorm8 { red: 2 },
        Codec::Unorm16,
        Codec::Float16,
        Codec::Float32,
        Codec::Uint8,
        Codec::Uint16,
        Codec::Uint32,
    ];

    #[test]
    fn every_level_survives_every_codec() {
        for codec in CODECS {
            for k in 0..16 {
                let mut texel = vec![0u8; 4 * codec.channel_bytes()];
                for c in texel.chunks_exact_mut(codec.channel_bytes()) {
                    codec.encode(k, c);
                }
                assert_eq!(codec.decode(&texel), k, "{codec:?}");
            }
        }
    }

    #[test]
    fn a_copy_of_the_pattern_folds_to_the_predicted_checksum() {
        let seed = seed("gbuffer", 1);
        for codec in CODECS {
            let bytes = encode_texels(codec, 4 * codec.channel_bytes(), seed, (1, 2), (13, 7));
            assert_eq!(
                fold_texels(codec, 4 * codec.channel_bytes(), &bytes, (1, 2), 13),
                texture_checksum(seed, 1, 2, 13, 7),
                "{codec:?}"
            );
        }
        let words = (0..100).map(|i| buffer_word(seed, i));
        assert_eq!(fold_words(words), buffer_checksum(seed, 100));
    }

    #[test]
    fn checksums_tell_writers_frames_and_positions_apart() {
        let a = texture_checksum(seed("a", 0), 0, 0, 32, 32);
        assert_ne!(a, texture_checksum(seed("a", 1), 0, 0, 32, 32));
        assert_ne!(a, texture_checksum(seed("b", 0), 0, 0, 32, 32));
        assert_ne!(a, texture_checksum(seed("a", 0), 1, 0, 32, 32));
        // The same levels at other positions (a transposed copy) do not fold the same.
        let s = seed("a", 0);
        let mut bytes = encode_texels(Codec::Uint8, 1, s, (0, 0), (8, 8));
        bytes.swap(1, 8);
        if bytes[1] != bytes[8] {
            assert_ne!(
                fold_texels(Codec::Uint8, 1, &bytes, (0, 0), 8),
                texture_checksum(s, 0, 0, 8, 8)
            );
        }
        assert_ne!(
            buffer_checksum(seed("a", 0), 64),
            buffer_checksum(seed("a", 1), 64)
        );
    }

    #[test]
    fn buffer_words_are_distinct_so_no_two_words_hide_each_other() {
        let s = seed("upload", 2);
        let mut words: Vec<u32> = (0..4096).map(|i| buffer_word(s, i)).collect();
        words.sort_unstable();
        words.dedup();
        assert_eq!(words.len(), 4096);
    }
}
