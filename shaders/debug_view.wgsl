// debug_normals (kind `debug_view`): the G-buffer's world normals as colour, n * 0.5 + 0.5
// (where nothing was drawn the cleared target decodes to +z).

@group(0) @binding(0) var normals: texture_2d<f32>;

@fragment
fn fs_main(in: FullscreenVaryings) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(normals));
    let texel = vec2<i32>(min(in.uv * size, size - vec2<f32>(1.0)));
    let encoded = textureLoad(normals, texel, 0).xy;
    return vec4<f32>(octahedral_decode(encoded) * 0.5 + vec3<f32>(0.5), 1.0);
}
