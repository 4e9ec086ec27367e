// Shared by particle_light_atlas and particles: the emitters (passes/src/passes/post/particles.rs
// writes them from the scene) and the mapping between an emitter's atlas tile and the world.
// A tile is a camera-facing square through the emitter's bounding sphere: texel (u, v) of the
// tile is lit at the point of that square, and a particle fragment reads the texel its world
// position falls on. Needs doom_view.wgsl and post_common.wgsl before it.

const EMITTER_SMOKE: u32 = 0u;
const EMITTER_EMBERS: u32 = 1u;
// Instance `emitter * MAX_PARTICLES + i` draws particle i (fg_scene::MAX_PARTICLES_PER_EMITTER).
const MAX_PARTICLES: u32 = 256u;

struct Emitter {
    // xyz: birth disc centre; w: disc radius.
    origin: vec4<f32>,
    // rgb: smoke albedo or ember radiance; w: billboard half size.
    colour: vec4<f32>,
    // x: rise (m), y: lifetime (s), z: EMITTER_SMOKE or EMITTER_EMBERS, w: particle count.
    motion: vec4<f32>,
    // xyz: centre of the bounding sphere; w: its radius (the tile's half extent).
    bounds: vec4<f32>,
    // xy: the tile's first texel in the atlas; z: tile size in texels.
    tile: vec4<u32>,
};

@group(1) @binding(3) var<storage, read> emitters: array<Emitter>;

// The camera's right and up in world space (rows of the view rotation).
fn camera_right() -> vec3<f32> {
    return vec3<f32>(view.world_to_view[0].x, view.world_to_view[1].x, view.world_to_view[2].x);
}

fn camera_up() -> vec3<f32> {
    return vec3<f32>(view.world_to_view[0].y, view.world_to_view[1].y, view.world_to_view[2].y);
}

// Tile uv (0..1, v down) to the world point it lights.
fn tile_to_world(e: Emitter, uv: vec2<f32>) -> vec3<f32> {
    let offset = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0) * e.bounds.w;
    return e.bounds.xyz + camera_right() * offset.x + camera_up() * offset.y;
}

// A world point to its tile uv (0..1 where inside the square).
fn world_to_tile(e: Emitter, p: vec3<f32>) -> vec2<f32> {
    let local = p - e.bounds.xyz;
    let offset = vec2<f32>(dot(local, camera_right()), dot(local, camera_up())) / e.bounds.w;
    return vec2<f32>(offset.x * 0.5 + 0.5, 0.5 - offset.y * 0.5);
}
