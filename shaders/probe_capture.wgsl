// probe_capture: renders the room into every probe's six cube faces with the same shade_surface
// as the opaque pass, every light and decal tested (no clusters: they belong to the main camera)
// and a flat ambient where the probes would be (a probe does not see other probes).

struct CaptureFace {
    view_proj: mat4x4<f32>,
    // xyz: the probe's capture position.
    position: vec4<f32>,
    ambient: vec4<f32>,
};

@group(1) @binding(0) var<uniform> capture: CaptureFace;
@group(1) @binding(1) var decal_sampler: sampler;

fn probe_sample(layer_base: u32, direction: vec3<f32>, lod: f32) -> vec3<f32> {
    return capture.ambient.rgb;
}

// Probes are captured unshadowed (once, before any atlas tile exists).
fn shadow_visibility(light: ClusterLight, surface: Surface) -> f32 {
    return 1.0;
}

struct CaptureVaryings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) material: u32,
};

@vertex
fn vs_main(vertex: RoomVertex) -> CaptureVaryings {
    let world = vertex.position + vertex.offset;
    let clip = capture.view_proj * vec4<f32>(world, 1.0);
    return CaptureVaryings(clip, world, vertex.normal, vertex.material);
}

@fragment
fn fs_main(in: CaptureVaryings) -> @location(0) vec4<f32> {
    let surface = room_material(in.world, normalize(in.normal), in.material);
    let shaded = shade_surface(surface, in.clip.xy, capture.position.xyz, MODE_BRUTE_FORCE, ITERATION_PER_LANE, false, false, capture.ambient.rgb);
    return vec4<f32>(shaded.radiance + shaded.reflection, 1.0);
}
