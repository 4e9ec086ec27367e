// The DOOM room's view: written every frame by `cluster_upload` into a graph uniform buffer that
// every room pass binds as @group(0) @binding(0) (passes/src/passes/clustered/gpu.rs has the Rust side).

struct View {
    view_proj: mat4x4<f32>,
    prev_view_proj: mat4x4<f32>,
    // World to view (right-handed, looking down -z).
    world_to_view: mat4x4<f32>,
    // xyz: camera position; w: time in seconds.
    camera_position: vec4<f32>,
    // width, height, 1/width, 1/height of the render target.
    resolution: vec4<f32>,
    // Cluster grid dimensions (x, y, slices) and 0.
    grid: vec4<u32>,
    // slice = clamp(floor(log2(depth) * x + y), 0, slices - 1).
    slice_log: vec4<f32>,
    // Uploaded lights, decals, probes (every item of the scene, the clustered ones first), 0.
    counts: vec4<u32>,
    // Clip to world (the deferred passes rebuild positions from depth).
    inv_view_proj: mat4x4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;

struct RoomVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) material: u32,
};
