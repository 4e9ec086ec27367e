// Shared by particle_light_atlas and particles: this frame's particles (passes/src/passes/post/
// particle_tiles.rs derives them from the scene, with their atlas tiles) and the mapping between
// a particle's tile and its billboard. Texel (u, v) of a tile is lit at the point of the
// particle's own camera-facing billboard it stands for; the billboard spans the tile's inner
// `size - 2 * TILE_BORDER` texels, the border lit at points just beyond its edge so the bicubic
// read never leaves the tile. Needs doom_view.wgsl and post_common.wgsl before it.

const EMITTER_SMOKE: u32 = 0u;
const EMITTER_EMBERS: u32 = 1u;
// particle_tiles::BORDER.
const TILE_BORDER: f32 = 2.0;

struct Particle {
    // xyz: billboard centre; w: half its width.
    centre: vec4<f32>,
    // rgb: smoke albedo or ember radiance; w: opacity of smoke, brightness of embers.
    colour: vec4<f32>,
    // xy: the tile's first texel in the atlas; z: its size (0: no tile); w: EMITTER_SMOKE or
    // EMITTER_EMBERS.
    tile: vec4<u32>,
};

// A ring of frames (the executor records a repetition's frames before it submits): frame f's
// particles start at (f % slots) * count.
@group(1) @binding(3) var<storage, read> particles: array<Particle>;

fn particle_of(index: u32, slots: u32, count: u32) -> Particle {
    return particles[(clock.frame % slots) * count + index];
}

// The camera's right and up in world space (rows of the view rotation).
fn camera_right() -> vec3<f32> {
    return vec3<f32>(view.world_to_view[0].x, view.world_to_view[1].x, view.world_to_view[2].x);
}

fn camera_up() -> vec3<f32> {
    return vec3<f32>(view.world_to_view[0].y, view.world_to_view[1].y, view.world_to_view[2].y);
}

// A billboard corner (-1..1, y up) to its uv in the tile (0..1, v down).
fn corner_to_tile(p: Particle, corner: vec2<f32>) -> vec2<f32> {
    let size = f32(p.tile.z);
    let inner = (size - 2.0 * TILE_BORDER) / size;
    return vec2<f32>(corner.x * 0.5 + 0.5, 0.5 - corner.y * 0.5) * inner + vec2<f32>(TILE_BORDER / size);
}

// Tile uv to the world point of the billboard (or just beyond its edge) it lights.
fn tile_to_world(p: Particle, uv: vec2<f32>) -> vec3<f32> {
    let size = f32(p.tile.z);
    let inner = (size - 2.0 * TILE_BORDER) / size;
    let local = (uv - vec2<f32>(TILE_BORDER / size)) / inner;
    let corner = vec2<f32>(local.x * 2.0 - 1.0, 1.0 - local.y * 2.0);
    return p.centre.xyz + (camera_right() * corner.x + camera_up() * corner.y) * p.centre.w;
}
