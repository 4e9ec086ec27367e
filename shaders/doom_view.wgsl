// The DOOM room's view: written every frame by `cluster_upload` into a graph uniform buffer that
// every room pass binds as @group(0) @binding(0) (passes/src/passes/clustered/gpu.rs has the Rust side).

struct View {
    view_proj: mat4x4<f32>,
    prev_view_proj: mat4x4<f32>,
    // World to view (right-handed, looking down -z).
    world_to_view: mat4x4<f32>,
    // xyz: camera position; w: time in seconds.
    camera_position: vec4<f32>,
    // width, height, 1/width, 1/height of the rendered image: the render target's, or under
    // dynamic resolution the rectangle of it the frame renders (frag.xy * zw is screen uv).
    resolution: vec4<f32>,
    // Cluster grid dimensions (x, y, slices) and 0.
    grid: vec4<u32>,
    // slice = clamp(floor(log2(depth) * x + y), 0, slices - 1).
    slice_log: vec4<f32>,
    // Uploaded lights, decals, probes (every item of the scene, the clustered ones first), 0.
    counts: vec4<u32>,
    // Clip to world (the deferred passes rebuild positions from depth).
    inv_view_proj: mat4x4<f32>,
    // xy: dynamic resolution's share of each full-size target the frame renders, from its
    // top-left corner (1, 1 at full resolution; PassInputs::render_scale).
    render_scale: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;

// The rendered rectangle of a target of `size` texels (all of it at full resolution): fullscreen
// passes address their inputs' texels as screen uv times this.
fn rendered_size(size: vec2<f32>) -> vec2<f32> {
    return size * view.render_scale.xy;
}

// The texture uv of screen uv `uv` in a full-extent target of `size` texels, kept where bilinear
// taps read only texels the scaled frame wrote (the rest hold older bytes). Identity at full
// resolution.
fn view_rendered_uv(uv: vec2<f32>, size: vec2<f32>) -> vec2<f32> {
    let k = view.render_scale.xy;
    let limit = select(vec2<f32>(2.0), (floor(size * k) - 1.0) / size, k < vec2<f32>(1.0));
    return min(uv * k, limit);
}

// The cluster cell of the surface point `position` seen at pixel `frag` (pixel coordinates):
// the grid's column and row of the pixel, and the log slice of the point's view depth. The
// build's grid is regular on the rasterised image (jitter included: cluster_upload moves it with
// the projection), so the pixel's column and row are the point's.
fn cell_of(frag: vec2<f32>, position: vec3<f32>) -> u32 {
    let dims = view.grid.xyz;
    let x = min(u32(frag.x * view.resolution.z * f32(dims.x)), dims.x - 1u);
    let y = min(u32(frag.y * view.resolution.w * f32(dims.y)), dims.y - 1u);
    let depth = max(-(view.world_to_view * vec4<f32>(position, 1.0)).z, 1e-6);
    let slice = u32(clamp(floor(log2(depth) * view.slice_log.x + view.slice_log.y), 0.0, f32(dims.z - 1u)));
    return x + dims.x * (y + dims.y * slice);
}

// A room vertex and its instance (room.rs's RoomVertex and RoomInstance): moving objects are
// translated by `offset` now. The instance's `previous` offset (where it stood the scene frame
// before) is `@location(4)`, declared by the one shader that reads it (pre-Z's velocity): a room
// pipeline binds the instance attributes its vertex stage declares (clustered/pipeline.rs).
struct RoomVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) material: u32,
    @location(3) offset: vec3<f32>,
};
