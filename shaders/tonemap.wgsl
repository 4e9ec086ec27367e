// tonemap: HDR in, display-referred 8-bit out (tonemap_operator.wgsl: exposure, Reinhard or ACES, gamma).

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var ldr: texture_storage_2d<rgba8unorm, write>;

struct Settings {
    exposure: f32,
    curve: u32, // CURVE_REINHARD or CURVE_ACES
    pad: vec2<u32>,
};

@group(1) @binding(0) var<uniform> settings: Settings;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(ldr);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let mapped = tonemap_display(textureLoad(hdr, id.xy, 0).rgb, settings.exposure, settings.curve);
    textureStore(ldr, id.xy, vec4<f32>(mapped, 1.0));
}
