// particle_lighting (kind `particle_light_atlas`): the talk's decoupled particle lighting. Every
// smoke particle of the frame owns a tile of the atlas (rgba16float), 8 to 32 texels a side from
// its screen size (particle_tiles.rs); each texel is lit at its point of the particle's own
// billboard by particle_light (particle_lighting.wgsl: the same light walk and shadow lookup as
// every surface, and as the per-pixel reference).

const CLUSTER_BINDING: u32 = 1u;
@group(0) @binding(4) var shadow_atlas: texture_depth_2d;
@group(0) @binding(5) var<storage, read> shadow_casters: array<ShadowCaster>;
@group(0) @binding(6) var particle_atlas: texture_storage_2d<rgba16float, write>;

struct AtlasSettings {
    // rgb: light from everything but the clustered lights (no probes here); w unused.
    ambient: vec4<f32>,
    // x: particles a frame; y: 1 when shadows are sampled; z: frames in the particle ring; w:
    // 8x8 blocks a side of the largest tile.
    counts: vec4<u32>,
};

@group(1) @binding(0) var<uniform> settings: AtlasSettings;

fn particle_shadows() -> bool {
    return settings.counts.y != 0u;
}

// Workgroup x: one 8x8 block of the largest tile (settings.counts.w blocks a side); y + z *
// 65535: the particle (a dispatch dimension holds at most 65535 groups).
@compute @workgroup_size(8, 8, 1)
fn main(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>) {
    let index = group.z * 65535u + group.y;
    if (index >= settings.counts.x) {
        return;
    }
    let p = particle_of(index, settings.counts.z, settings.counts.x);
    let tile = p.tile.z;
    let blocks = settings.counts.w;
    let id = vec2<u32>(group.x % blocks, group.x / blocks) * 8u + local.xy;
    if (id.x >= tile || id.y >= tile) {
        return;
    }
    let uv = (vec2<f32>(id) + vec2<f32>(0.5)) / f32(tile);
    let world = tile_to_world(p, uv);
    var radiance = vec3<f32>(0.0);
    if (read_on_screen(p, world)) {
        radiance = particle_light(world, settings.ambient.rgb);
    }
    textureStore(particle_atlas, p.tile.xy + id, vec4<f32>(radiance, 1.0));
}

// Whether a fragment on screen can read the texel lit at `world`: its point is on screen or
// within 3 texels of it (the bicubic taps reach 1.5). The others are never read, and lighting
// them would walk every light (particle_light off screen): a billboard larger than the screen
// would cost more than the screen.
fn read_on_screen(p: Particle, world: vec3<f32>) -> bool {
    let clip = view.view_proj * vec4<f32>(world, 1.0);
    if (clip.w <= 0.0) {
        return false;
    }
    let texel_metres = 2.0 * p.centre.w / (f32(p.tile.z) - 2.0 * TILE_BORDER);
    let next = view.view_proj * vec4<f32>(world + camera_right() * texel_metres, 1.0);
    let frag = vec2<f32>(clip.x, -clip.y) / clip.w * 0.5 * view.resolution.xy;
    // The billboard is parallel to the image plane: a texel spans the same pixels all over it.
    let margin = 3.0 * abs(next.x / next.w - clip.x / clip.w) * 0.5 * view.resolution.x;
    return all(abs(frag) <= view.resolution.xy * 0.5 + vec2<f32>(margin));
}
