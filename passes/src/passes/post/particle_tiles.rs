//! The particle lighting atlas's per-particle tiles, as the talk has them: every smoke particle
//! the frame draws gets its own tile, 8, 16 or 32 texels a side (up to `max_tile`) from its
//! billboard's width on screen this frame, lit at points of its own billboard.
//!
//! Both `particle_light_atlas` (which lights the tiles) and `particles` (which reads them) call
//! [`frame_particles`] with the same scene, camera, resolution and time, so they agree on every
//! tile without sharing a buffer: the layout is a pure function of the frame. Particles come from
//! [`fg_scene::Emitter::particle`], the one definition of where a particle is.
//!
//! Allocation: sizes are powers of two and the atlas is cut into blocks of `max_tile`; tiles are
//! placed largest first along a Z-order curve of 8x8 cells inside each block, blocks row by
//! row, so every tile lands aligned and nothing overlaps. When the atlas cannot hold every tile,
//! the tiles of the particles smallest on screen are lowered first (largest size first), and
//! only when every tile is at 8 are the smallest particles dropped (not drawn); the atlas pass
//! reports both ([`take_stats`]).

use std::cell::RefCell;

use bytemuck::{Pod, Zeroable};
use fg_scene::{Camera, EmitterKind, MAX_PARTICLES_PER_EMITTER, Scene};

/// The smallest tile (texels a side).
pub const MIN_TILE: u32 = 8;
/// What `max_tile` may be.
pub const MAX_TILES: [u32; 4] = [8, 16, 32, 64];
/// `max_tile` by default: the talk's largest.
pub const DEFAULT_MAX_TILE: u32 = 32;
/// Texels a tile lights beyond its billboard's edge on each side: the bicubic read's taps reach
/// 1.5 texels out, so the billboard spans the tile's inner `size - 2 * BORDER` texels.
pub const BORDER: u32 = 2;

/// `Particle.tile.w` (shaders/particle_common.wgsl).
const KIND_SMOKE: u32 = 0;
const KIND_EMBERS: u32 = 1;

/// The WGSL `Particle` (shaders/particle_common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParticle {
    /// xyz: billboard centre; w: half its width.
    pub centre: [f32; 4],
    /// rgb: smoke albedo or ember radiance; w: opacity of smoke, brightness of embers.
    pub colour: [f32; 4],
    /// xy: first texel of the tile; z: its size (0: no tile); w: KIND_SMOKE or KIND_EMBERS.
    pub tile: [u32; 4],
}

/// What one frame's allocation did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleAtlasStats {
    /// The frame index (`PassInputs::frame`).
    pub frame: u64,
    /// Every particle in draw order (emitter, then index): its tile size (0: embers, smoke
    /// behind the camera, dropped smoke) and its billboard's width on screen (pixels).
    pub tiles: Vec<(u32, f32)>,
    /// Smoke tiles made smaller than their screen size asks, for room.
    pub lowered: usize,
    /// Smoke particles left out (not drawn) because the atlas was full even at `MIN_TILE`.
    pub dropped: usize,
}

thread_local! {
    /// The stats of the `particle_light_atlas` passes recorded on this thread (the executor
    /// records on its caller's thread, so each test sees its own).
    static STATS: RefCell<Vec<ParticleAtlasStats>> = const { RefCell::new(Vec::new()) };
}

/// Takes the stats recorded on this thread so far.
pub fn take_stats() -> Vec<ParticleAtlasStats> {
    STATS.with(|stats| std::mem::take(&mut *stats.borrow_mut()))
}

pub(super) fn record_stats(stats: ParticleAtlasStats) {
    STATS.with(|all| all.borrow_mut().push(stats));
}

/// The tile a billboard `width` pixels wide asks for: about a texel per pixel, the smallest
/// power of two from `MIN_TILE` up to `max_tile` at least that wide.
pub fn tile_for(width: f32, max_tile: u32) -> u32 {
    let mut tile = MIN_TILE;
    while tile < max_tile && (tile as f32) < width {
        tile *= 2;
    }
    tile
}

/// How many particles the scene draws (the length of [`frame_particles`]'s list).
pub fn particle_count(scene: &Scene) -> usize {
    scene
        .emitters
        .iter()
        .map(|e| e.count.min(MAX_PARTICLES_PER_EMITTER) as usize)
        .sum()
}

/// Every particle of `scene` at `seconds` as `camera` sees it on a `resolution` target, in draw
/// order, each smoke particle with its tile of an `atlas`-sized atlas cut in blocks of
/// `max_tile` (one of [`MAX_TILES`]; the atlas is at least one block, checked at setup), no tile
/// smaller than `min_tile` unless the atlas is full (`(n, n)`: every particle `n`, fixed).
pub fn frame_particles(
    scene: &Scene,
    camera: &Camera,
    resolution: (u32, u32),
    seconds: f32,
    atlas: (u32, u32),
    (min_tile, max_tile): (u32, u32),
) -> (Vec<GpuParticle>, ParticleAtlasStats) {
    let view = camera.view_matrix();
    // Pixels per metre at depth 1: ndc_y = scale_y * y / depth spans `height` pixels over 2.
    let pixels = camera.scale_y() * 0.5 * resolution.1 as f32;
    let mut particles = Vec::with_capacity(particle_count(scene));
    let mut widths = Vec::with_capacity(particles.capacity());
    for (index, emitter) in scene.emitters.iter().enumerate() {
        let smoke = emitter.kind == EmitterKind::Smoke;
        for i in 0..emitter.count.min(MAX_PARTICLES_PER_EMITTER) {
            let p = emitter.particle(index as u32, i, seconds);
            let depth = -(view * p.centre.extend(1.0)).z;
            // The billboard faces the camera: all of it is at the centre's depth.
            let visible = depth > camera.near();
            let width = if visible {
                2.0 * p.size * pixels / depth
            } else {
                0.0
            };
            let tile = if smoke && visible {
                tile_for(width, max_tile).max(min_tile)
            } else {
                0
            };
            let kind = if smoke { KIND_SMOKE } else { KIND_EMBERS };
            particles.push(GpuParticle {
                centre: p.centre.extend(p.size).to_array(),
                colour: emitter.colour.extend(p.strength).to_array(),
                tile: [0, 0, tile, kind],
            });
            widths.push(width);
        }
    }
    let (lowered, dropped) = fit(&mut particles, &widths, atlas, max_tile);
    place(&mut particles, atlas, max_tile);
    let tiles = particles.iter().map(|p| p.tile[2]).zip(widths).collect();
    let stats = ParticleAtlasStats {
        frame: 0,
        tiles,
        lowered,
        dropped,
    };
    (particles, stats)
}

/// 8x8 cells a tile of `size` covers.
fn cells(size: u32) -> u64 {
    u64::from(size / MIN_TILE).pow(2)
}

/// Lowers, then drops, the tiles of the particles smallest on screen until they fit the atlas;
/// returns (lowered, dropped).
fn fit(
    particles: &mut [GpuParticle],
    widths: &[f32],
    atlas: (u32, u32),
    max_tile: u32,
) -> (usize, usize) {
    let blocks = u64::from(atlas.0 / max_tile) * u64::from(atlas.1 / max_tile);
    let capacity = blocks * cells(max_tile);
    let mut need: u64 = particles.iter().map(|p| cells(p.tile[2])).sum();
    if need <= capacity {
        return (0, 0);
    }
    let mut order: Vec<usize> = (0..particles.len())
        .filter(|&k| particles[k].tile[2] > 0)
        .collect();
    order.sort_by(|&a, &b| widths[a].total_cmp(&widths[b]).then(a.cmp(&b)));
    let mut lowered = vec![false; particles.len()];
    let mut size = max_tile;
    while need > capacity && size > MIN_TILE {
        for &k in &order {
            if need <= capacity {
                break;
            }
            if particles[k].tile[2] == size {
                particles[k].tile[2] = size / 2;
                need -= cells(size) - cells(size / 2);
                lowered[k] = true;
            }
        }
        size /= 2;
    }
    let mut dropped = 0;
    for &k in &order {
        if need <= capacity {
            break;
        }
        need -= cells(particles[k].tile[2]);
        particles[k].tile[2] = 0;
        lowered[k] = false;
        dropped += 1;
    }
    (lowered.iter().filter(|&&l| l).count(), dropped)
}

/// Places every tile (largest first, then in draw order) along the blocks' Z-order curves. The
/// tiles must fit the atlas: [`fit`] has lowered or dropped what does not.
fn place(particles: &mut [GpuParticle], atlas: (u32, u32), max_tile: u32) {
    let mut order: Vec<usize> = (0..particles.len())
        .filter(|&k| particles[k].tile[2] > 0)
        .collect();
    order.sort_by_key(|&k| std::cmp::Reverse(particles[k].tile[2]));
    let per_block = cells(max_tile);
    let per_row = u64::from(atlas.0 / max_tile);
    let mut cursor = 0u64;
    for k in order {
        // Largest first keeps the cursor a multiple of this tile's cells: an aligned square.
        let (block, within) = (cursor / per_block, cursor % per_block);
        let (cx, cy) = (even_bits(within), even_bits(within >> 1));
        let x = (block % per_row) as u32 * max_tile + cx * MIN_TILE;
        let y = (block / per_row) as u32 * max_tile + cy * MIN_TILE;
        particles[k].tile[0] = x;
        particles[k].tile[1] = y;
        cursor += cells(particles[k].tile[2]);
    }
}

/// The even bits of a Z-order index, packed (its x; its y is the odd bits).
fn even_bits(z: u64) -> u32 {
    let mut out = 0;
    for bit in 0..16 {
        out |= ((z >> (2 * bit)) & 1) << bit;
    }
    out as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smoke(tiles: &[u32]) -> Vec<GpuParticle> {
        tiles
            .iter()
            .map(|&t| GpuParticle {
                tile: [0, 0, t, KIND_SMOKE],
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn tile_sizes_follow_the_screen_width_up_to_the_largest() {
        assert_eq!(tile_for(0.5, 32), 8);
        assert_eq!(tile_for(8.0, 32), 8);
        assert_eq!(tile_for(9.0, 32), 16);
        assert_eq!(tile_for(20.0, 32), 32);
        assert_eq!(tile_for(500.0, 32), 32);
        assert_eq!(tile_for(500.0, 16), 16);
        assert_eq!(tile_for(500.0, 8), 8);
    }

    #[test]
    fn placed_tiles_stay_inside_the_atlas_and_never_overlap() {
        // 53 cells of 8 x 8 in an atlas of 64 (four 32 x 32 blocks): they fit, as `fit` ensures.
        let mut particles = smoke(&[8, 32, 16, 8, 8, 32, 16, 16, 8, 0, 8, 16]);
        let atlas = (64, 64);
        place(&mut particles, atlas, 32);
        let mut used = vec![false; (atlas.0 * atlas.1) as usize];
        // A size of 0 is a particle with no tile.
        for p in particles.iter().filter(|p| p.tile[2] > 0) {
            let [x, y, size, _] = p.tile;
            assert_eq!((x % size, y % size), (0, 0), "{:?} unaligned", p.tile);
            for ty in y..y + size {
                for tx in x..x + size {
                    assert!(tx < atlas.0 && ty < atlas.1, "{:?} outside", p.tile);
                    let texel = &mut used[(ty * atlas.0 + tx) as usize];
                    assert!(!*texel, "{:?} overlaps", p.tile);
                    *texel = true;
                }
            }
        }
    }

    #[test]
    fn a_full_atlas_lowers_the_smallest_particles_first_then_drops() {
        // One 32x32 block: 16 cells. Five 32s ask for 80.
        let widths = [40.0, 50.0, 30.0, 60.0, 35.0];
        let mut particles = smoke(&[32; 5]);
        let (lowered, dropped) = fit(&mut particles, &widths, (32, 32), 32);
        let sizes: Vec<u32> = particles.iter().map(|p| p.tile[2]).collect();
        let need: u64 = sizes.iter().map(|&s| cells(s)).sum();
        assert!(need <= 16, "{sizes:?}");
        // The widest keeps the most; nothing is dropped while a tile can still be lowered.
        assert_eq!(dropped, 0, "{sizes:?}");
        assert!(lowered >= 4, "{sizes:?}");
        assert!(sizes[3] >= sizes[1] && sizes[1] >= sizes[2], "{sizes:?}");
        // Twenty 8s in 16 cells: four dropped, the four smallest on screen.
        let widths: Vec<f32> = (0..20).map(|k| k as f32).collect();
        let mut particles = smoke(&[8; 20]);
        let (_, dropped) = fit(&mut particles, &widths, (32, 32), 32);
        assert_eq!(dropped, 4);
        assert!(particles[..4].iter().all(|p| p.tile[2] == 0));
        assert!(particles[4..].iter().all(|p| p.tile[2] == 8));
    }
}
