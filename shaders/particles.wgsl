// particles (kind `particles`): camera-facing billboards of every emitter, blended into the HDR
// L-buffer (premultiplied: smoke covers what is behind it, embers only add), depth-tested against
// pre-Z without writing. Each particle is a pure function of its emitter, its index and the
// clock's seconds: no simulation state. Smoke reads its light from its emitter's tile of the
// particle atlas through a bicubic kernel, as the talk does (fs_main). The reference,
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
    // The per-pixel reference's: rgb ambient (as particle_light_atlas's); counts.x 1 when
    // shadows are sampled.
    ambient: vec4<f32>,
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
    @location(3) @interpolate(flat) emitter: u32,
    // The billboard's world point (the per-pixel reference lights it).
    @location(4) world: vec3<f32>,
};

fn hash(x: u32) -> u32 {
    var h = x * 747796405u + 2891336453u;
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    return (h >> 22u) ^ h;
}

fn random(emitter: u32, particle: u32, salt: u32) -> f32 {
    return f32(hash(emitter * 7919u + particle * 131u + salt) & 0xffffffu) / 16777216.0;
}

const CORNERS = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, @builtin(instance_index) instance: u32) -> ParticleVaryings {
    let index = instance / MAX_PARTICLES;
    let particle = instance % MAX_PARTICLES;
    let e = emitters[index];
    let lifetime = e.motion.y;
    // Staggered births: each particle is at its own phase of the same cycle.
    let age = fract(clock.seconds / lifetime + random(index, particle, 0u));
    let angle = random(index, particle, 1u) * 6.2831853;
    let radius = sqrt(random(index, particle, 2u)) * e.origin.w;
    let sway = sin(clock.seconds * 0.9 + random(index, particle, 3u) * 6.2831853) * 0.15 * age;
    let birth = e.origin.xyz + vec3<f32>(cos(angle) * radius + sway, 0.0, sin(angle) * radius);
    let centre = birth + vec3<f32>(0.0, e.motion.x * age, 0.0);
    let smoke = u32(e.motion.z) == EMITTER_SMOKE;
    // Smoke grows to twice its size (fg_scene::Emitter::bounds counts on it); embers shrink.
    let size = e.colour.w * select(1.0 - 0.5 * age, 1.0 + age, smoke);
    let fade = sin(3.14159265 * age);
    let strength = select(1.0 - age, 0.55 * fade, smoke);
    let corner = CORNERS[vertex];
    let world = centre + (camera_right() * corner.x + camera_up() * corner.y) * size;
    // Stay 2 texels inside the tile so the bicubic taps never read a neighbour's tile.
    let tile = f32(e.tile.z);
    let uv = clamp(world_to_tile(e, world), vec2<f32>(2.0 / tile), vec2<f32>(1.0 - 2.0 / tile));
    let atlas_uv = (vec2<f32>(e.tile.xy) + uv * tile) / settings.atlas.xy;
    var out: ParticleVaryings;
    out.clip = view.view_proj * vec4<f32>(world, 1.0);
    out.corner = corner;
    out.atlas_uv = atlas_uv;
    out.strength = strength;
    out.emitter = index;
    out.world = world;
    return out;
}

// The atlas read with a cubic B-spline in 4 bilinear taps (the talk: "loads lighting result with
// a bicubic kernel"), so the low-resolution tile shows no bilinear diamonds when magnified.
// The taps reach 1.5 texels out: the uv is kept 2 texels inside the tile.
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
    let e = emitters[in.emitter];
    let falloff = clamp(1.0 - dot(in.corner, in.corner), 0.0, 1.0);
    let shape = falloff * falloff;
    if (u32(e.motion.z) == EMITTER_SMOKE) {
        let alpha = in.strength * shape;
        return vec4<f32>(light * e.colour.rgb * alpha, alpha);
    }
    return vec4<f32>(e.colour.rgb * in.strength * shape, 0.0);
}

fn is_smoke(in: ParticleVaryings) -> bool {
    return u32(emitters[in.emitter].motion.z) == EMITTER_SMOKE;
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
