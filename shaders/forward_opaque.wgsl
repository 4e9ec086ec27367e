// opaque (kind `forward_opaque`): the room lit through the clusters (or, with mode brute_force,
// through every item) by shade_surface, depth-tested against prez. Outputs the HDR L-buffer,
// octahedral world normals (rg16float) and specular colour + smoothness (rgba8unorm). Lights with
// a shadow tile are attenuated by the PCF lookup of shaders/shadows.wgsl into the atlas, or (the
// reference, `shadows: "ray_traced"`) by one ray to the light against the scene's boxes.

// The probes' cube maps: layer 6 * probe + face, faces as cube_face_sample_coords reads them.
@group(0) @binding(7) var probe_cubes: texture_2d_array<f32>;
@group(0) @binding(8) var shadow_atlas: texture_depth_2d;
// One record per scene light (rect.z = 0: no shadow), written by the `shadow_atlas` pass.
@group(0) @binding(9) var<storage, read> shadow_casters: array<ShadowCaster>;

struct OpaqueSettings {
    // MODE_CLUSTERED, MODE_BRUTE_FORCE or MODE_COUNT.
    mode: u32,
    use_probes: u32,
    // ITERATION_PER_LANE or ITERATION_SCALARISED.
    iteration: u32,
    // The single-cell fast path (0 or 1).
    fast_path: u32,
    ambient: vec4<f32>,
    // SHADOWS_PCF, SHADOWS_NONE, SHADOWS_RAY_TRACED or SHADOWS_RAY_TRACED_ALL.
    shadows: u32,
    // Leave the probes' reflections to the deferred composite (0: add them here).
    deferred_reflections: u32,
    // The PCF kernel: taps per side, and their spacing in atlas texels.
    pcf_taps: u32,
    pcf_spacing: f32,
    // How many boxes `boxes` holds.
    box_count: u32,
    pad: u32,
    pad2: vec2<u32>,
};

// The `shadows` choice's index (forward_opaque.rs declares them in this order).
const SHADOWS_PCF: u32 = 0u;
const SHADOWS_NONE: u32 = 1u;
// The references: one ray to the light against every box (exact hard shadows), for the lights
// holding a shadow tile (PCF's own reference) or for every light (the atlas's choice of lights too).
const SHADOWS_RAY_TRACED: u32 = 2u;
const SHADOWS_RAY_TRACED_ALL: u32 = 3u;

@group(1) @binding(0) var<uniform> settings: OpaqueSettings;
@group(1) @binding(1) var decal_sampler: sampler;
@group(1) @binding(2) var shadow_sampler: sampler_comparison;
// The scene's boxes (moving objects at time 0, as the mesh), for the ray-traced shadows.
@group(1) @binding(3) var<storage, read> boxes: array<RayBox>;

// Whether the segment from the surface (lifted off it) to the light enters no box.
fn light_visible(position: vec3<f32>, normal: vec3<f32>, light_position: vec3<f32>) -> bool {
    let origin = position + normal * RAY_ORIGIN_OFFSET;
    let inverse = ray_inverse(light_position - origin);
    for (var i = 0u; i < settings.box_count; i++) {
        if (ray_enters_box(origin, inverse, 1.0, boxes[i])) {
            return false;
        }
    }
    return true;
}

fn shadow_visibility(light: ClusterLight, surface: Surface) -> f32 {
    if (settings.shadows == SHADOWS_NONE) {
        return 1.0;
    }
    if (settings.shadows == SHADOWS_RAY_TRACED_ALL) {
        return select(0.0, 1.0, light_visible(surface.position, surface.normal, light.position.xyz));
    }
    let caster = shadow_casters[u32(light.axis_z.w)];
    // A uniform branch per light: most lights have no tile. The reference shadows the same lights.
    if (caster.rect.z <= 0.0) {
        return 1.0;
    }
    if (settings.shadows == SHADOWS_RAY_TRACED) {
        return select(0.0, 1.0, light_visible(surface.position, surface.normal, light.position.xyz));
    }
    return shadow_pcf(shadow_atlas, shadow_sampler, caster, surface.position, surface.normal, light.position.xyz, settings.pcf_taps, settings.pcf_spacing);
}

fn probe_sample(layer_base: u32, direction: vec3<f32>, lod: f32) -> vec3<f32> {
    let c = cube_face_sample_coords(direction);
    return textureSampleLevel(probe_cubes, decal_sampler, c.xy, layer_base + u32(c.z), lod).rgb;
}

struct OpaqueVaryings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) material: u32,
};

struct OpaqueTargets {
    @location(0) lbuffer: vec4<f32>,
    @location(1) normals: vec4<f32>,
    @location(2) specular: vec4<f32>,
};

@vertex
fn vs_main(vertex: RoomVertex) -> OpaqueVaryings {
    let world = vertex.position + vertex.offset;
    let clip = view.view_proj * vec4<f32>(world, 1.0);
    return OpaqueVaryings(clip, world, vertex.normal, vertex.material);
}

fn octahedral(n: vec3<f32>) -> vec2<f32> {
    let p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    if (n.z >= 0.0) {
        return p;
    }
    return (vec2<f32>(1.0) - abs(p.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
}

@fragment
fn fs_main(in: OpaqueVaryings) -> OpaqueTargets {
    let surface = room_material(in.world, normalize(in.normal), in.material);
    let shaded = shade_surface(surface, in.clip.xy, view.camera_position.xyz, settings.mode,
        settings.iteration, settings.fast_path != 0u, settings.use_probes != 0u, settings.ambient.rgb);
    var radiance = shaded.radiance;
    if (settings.deferred_reflections == 0u) {
        radiance += shaded.reflection;
    }
    return OpaqueTargets(
        vec4<f32>(radiance, 1.0),
        vec4<f32>(octahedral(shaded.normal), 0.0, 0.0),
        vec4<f32>(shaded.f0, shaded.smoothness),
    );
}
