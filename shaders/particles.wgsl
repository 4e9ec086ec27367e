// particles (kind `particles`): camera-facing billboards of every emitter, blended into the HDR
// L-buffer (premultiplied: smoke covers what is behind it, embers only add), depth-tested against
// pre-Z without writing. Each particle is a pure function of its emitter, its index and the
// scene time (fg_scene::Emitter::particle, evaluated per frame by particle_tiles.rs): no
// simulation state. Smoke reads its light from its own tile of the particle atlas through a
// bicubic kernel, as the talk does (fs_main). The reference,
// fs_per_pixel_reference, lights every smoke fragment at its own world point by particle_light
// (particle_lighting.wgsl), the function the atlas texels are lit by; it binds the cluster
// lists, lights and shadow atlas after the atlas, which only a frame selecting it declares
// (shader.rs, REFERENCE_SUFFIX).

@group(0) @binding(1) var particle_atlas: texture_2d<f32>;
const CLUSTER_BINDING: u32 = 2u;
@group(0) @binding(5) var shadow_atlas: texture_depth_2d;
@group(0) @binding(6) var<storage, read> shadow_casters: array<ShadowCaster>;

struct ParticleSettings {
    // xy: atlas size in texels.
    atlas: vec4<f32>,
    // The per-pixel reference's: rgb ambient (as particle_light_atlas's).
    ambient: vec4<f32>,
    // x: 1 when the reference samples shadows; y: particles a frame; z: frames in the particle
    // ring; w: 1 for the per-pixel reference (it draws smoke the full atlas dropped).
    counts: vec4<u32>,
};

fn particle_shadows() -> bool {
    return settings.counts.x != 0u;
}

@group(1) @binding(0) var<uniform> settings: ParticleSettings;

struct ParticleVaryings {
    @builtin(position) clip: vec4<f32>,
    // Position on the billboard, -1..1.
    @location(0) corner: vec2<f32>,
    @location(1) atlas_uv: vec2<f32>,
    // Opacity of smoke, brightness of embers.
    @location(2) strength: f32,
    @location(3) @interpolate(flat) particle: u32,
    // The billboard's world point (the per-pixel reference lights it).
    @location(4) world: vec3<f32>,
};

const CORNERS = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

// Instance i draws particle i of the frame (particle_tiles.rs: emitter by emitter).
@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, @builtin(instance_index) instance: u32) -> ParticleVaryings {
    let p = particle_of(instance, settings.counts.z, settings.counts.y);
    let corner = CORNERS[vertex];
    let world = p.centre.xyz + (camera_right() * corner.x + camera_up() * corner.y) * p.centre.w;
    var out: ParticleVaryings;
    out.clip = view.view_proj * vec4<f32>(world, 1.0);
    // Smoke without a tile (behind the camera, or dropped from a full atlas) is not drawn: all
    // six vertices at one point outside the clip volume.
    let dropped = p.tile.w == EMITTER_SMOKE && p.tile.z == 0u && settings.counts.w == 0u;
    if (dropped) {
        out.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    }
    out.corner = corner;
    out.atlas_uv = (vec2<f32>(p.tile.xy) + corner_to_tile(p, corner) * f32(p.tile.z)) / settings.atlas.xy;
    out.strength = p.colour.w;
    out.particle = instance;
    out.world = world;
    return out;
}

// The atlas read with a cubic B-spline in 4 bilinear taps (the talk: "loads lighting result with
// a bicubic kernel"), so the low-resolution tile shows no bilinear diamonds when magnified.
// The taps reach 1.5 texels out: the billboard stays TILE_BORDER texels inside its tile.
fn sample_bicubic(uv: vec2<f32>) -> vec3<f32> {
    let size = settings.atlas.xy;
    let position = uv * size - 0.5;
    let base = floor(position);
    let f = position - base;
    let f2 = f * f;
    let f3 = f2 * f;
    let w0 = (1.0 - 3.0 * f + 3.0 * f2 - f3) / 6.0;
    let w1 = (4.0 - 6.0 * f2 + 3.0 * f3) / 6.0;
    let w2 = (1.0 + 3.0 * f + 3.0 * f2 - 3.0 * f3) / 6.0;
    let w3 = f3 / 6.0;
    let g0 = w0 + w1;
    let g1 = w2 + w3;
    // Texel centres are at integer + 0.5.
    let h0 = (base - 1.0 + w1 / g0 + 0.5) / size;
    let h1 = (base + 1.0 + w3 / g1 + 0.5) / size;
    let a = textureSampleLevel(particle_atlas, linear_clamp, vec2<f32>(h0.x, h0.y), 0.0).rgb;
    let b = textureSampleLevel(particle_atlas, linear_clamp, vec2<f32>(h1.x, h0.y), 0.0).rgb;
    let c = textureSampleLevel(particle_atlas, linear_clamp, vec2<f32>(h0.x, h1.y), 0.0).rgb;
    let d = textureSampleLevel(particle_atlas, linear_clamp, vec2<f32>(h1.x, h1.y), 0.0).rgb;
    return g0.y * (g0.x * a + g1.x * b) + g1.y * (g0.x * c + g1.x * d);
}

// Smoke lit by `light` covers what is behind it; embers only add.
fn particle_colour(in: ParticleVaryings, light: vec3<f32>) -> vec4<f32> {
    let p = particle_of(in.particle, settings.counts.z, settings.counts.y);
    let falloff = clamp(1.0 - dot(in.corner, in.corner), 0.0, 1.0);
    let shape = falloff * falloff;
    if (p.tile.w == EMITTER_SMOKE) {
        let alpha = in.strength * shape;
        return vec4<f32>(light * p.colour.rgb * alpha, alpha);
    }
    return vec4<f32>(p.colour.rgb * in.strength * shape, 0.0);
}

fn is_smoke(in: ParticleVaryings) -> bool {
    return particle_of(in.particle, settings.counts.z, settings.counts.y).tile.w == EMITTER_SMOKE;
}

@fragment
fn fs_main(in: ParticleVaryings) -> @location(0) vec4<f32> {
    var light = vec3<f32>(0.0);
    if (is_smoke(in)) {
        light = sample_bicubic(in.atlas_uv);
    }
    return particle_colour(in, light);
}

@fragment
fn fs_per_pixel_reference(in: ParticleVaryings) -> @location(0) vec4<f32> {
    var light = vec3<f32>(0.0);
    if (is_smoke(in)) {
        light = particle_light(in.world, settings.ambient.rgb);
    }
    return particle_colour(in, light);
}
