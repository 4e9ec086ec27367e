// prez (kind `depth_velocity`): depth of the room and screen-space velocity (uv units, current minus
// previous frame) from the view's current and previous view-projection, each at the vertex's
// position in its frame (camera and object motion together).

struct PrezVaryings {
    @builtin(position) clip: vec4<f32>,
    @location(0) current: vec4<f32>,
    @location(1) previous: vec4<f32>,
};

@vertex
fn vs_main(vertex: RoomVertex, @location(4) previous_offset: vec3<f32>) -> PrezVaryings {
    let clip = view.view_proj * vec4<f32>(vertex.position + vertex.offset, 1.0);
    let previous = view.prev_view_proj * vec4<f32>(vertex.position + previous_offset, 1.0);
    return PrezVaryings(clip, clip, previous);
}

@fragment
fn fs_main(in: PrezVaryings) -> @location(0) vec4<f32> {
    let current = in.current.xy / in.current.w;
    let previous = in.previous.xy / in.previous.w;
    return vec4<f32>((current - previous) * vec2<f32>(0.5, -0.5), 0.0, 1.0);
}
