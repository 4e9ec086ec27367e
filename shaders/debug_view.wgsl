// debug_view (kind `debug_view`): one texture as colour. `show` 0: the G-buffer's octahedral
// world normals as n * 0.5 + 0.5 (where nothing was drawn the cleared target decodes to +z);
// 1: the first channel as grey (a term such as SSAO's), sampled at this target's resolution.

@group(0) @binding(0) var source: texture_2d<f32>;

struct DebugSettings {
    show: u32,
    pad: u32,
    pad2: vec2<u32>,
};

@group(1) @binding(0) var<uniform> settings: DebugSettings;

@fragment
fn fs_main(in: FullscreenVaryings) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(source));
    let texel = texel_at(in.uv, size);
    let value = textureLoad(source, texel, 0);
    if (settings.show == 1u) {
        return vec4<f32>(vec3<f32>(value.x), 1.0);
    }
    return vec4<f32>(octahedral_decode(value.xy) * 0.5 + vec3<f32>(0.5), 1.0);
}
