// particle_lighting (kind `particle_light_atlas`): the talk's decoupled particle lighting. Every
// emitter owns a tile of the atlas (rgba16float); each tile texel is lit at its world point by
// the same light walk as every surface (direct_light, cluster_lights.wgsl), through the cell the
// point projects to, or through every light when it is off screen (no cell holds it). Serialised
// iteration is off, as in the talk ("disabled for particle lighting atlas generation").
// Shadows: the opaque pass's PCF lookup into the shadow atlas (shadow_visibility below).

@group(0) @binding(4) var shadow_atlas: texture_depth_2d;
@group(0) @binding(5) var<storage, read> shadow_casters: array<ShadowCaster>;
@group(1) @binding(4) var shadow_compare: sampler_comparison;

// The same PCF lookup as the opaque surfaces: a card point behind a pillar is in its shadow.
fn shadow_visibility(light: ClusterLight, surface: Surface) -> f32 {
    if (settings.counts.y == 0u) {
        return 1.0;
    }
    let caster = shadow_casters[u32(light.axis_z.w)];
    if (caster.rect.z <= 0.0) {
        return 1.0;
    }
    return shadow_pcf(shadow_atlas, shadow_compare, caster, surface.position, surface.normal, light.position.xyz, 3u, 1.0);
}

@group(0) @binding(6) var particle_atlas: texture_storage_2d<rgba16float, write>;

struct AtlasSettings {
    // rgb: light from everything but the clustered lights (no probes here); w unused.
    ambient: vec4<f32>,
    // x: emitters; y: 1 when shadows are sampled.
    counts: vec4<u32>,
};

@group(1) @binding(0) var<uniform> settings: AtlasSettings;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.z >= settings.counts.x) {
        return;
    }
    let e = emitters[id.z];
    let tile = e.tile.z;
    if (id.x >= tile || id.y >= tile) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / f32(tile);
    let p = tile_to_world(e, uv);
    let eye = view.camera_position.xyz;
    let v = normalize(eye - p);
    // A particle is a camera-facing card: its normal looks at the eye.
    var s: Surface;
    s.position = p;
    s.normal = v;
    s.albedo = vec3<f32>(1.0);
    s.f0 = vec3<f32>(0.02);
    s.roughness = 1.0;
    s.emissive = vec3<f32>(0.0);
    let clip = view.view_proj * vec4<f32>(p, 1.0);
    let ndc = clip.xyz / max(clip.w, 1e-6);
    let on_screen = clip.w > 0.0 && all(abs(ndc.xy) <= vec2<f32>(1.0)) && ndc.z <= 1.0;
    var radiance = vec3<f32>(0.0);
    if (on_screen) {
        let frag = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * view.resolution.xy;
        let entry = cluster_offsets[cell_of(frag, p)];
        radiance = direct_light(s, v, entry.x, entry.y & 0xfffu, true, false);
    } else {
        radiance = direct_light(s, v, 0u, view.counts.x, false, false);
    }
    radiance += settings.ambient.rgb;
    textureStore(particle_atlas, e.tile.xy + id.xy, vec4<f32>(radiance, 1.0));
}
