// tonemap (kind `tonemap_upsample`, async compute): the anti-aliased image plus bloom (bilinear
// from half resolution, bloom's pyramid level 0), through the same display transform as `tonemap`
// (tonemap_operator.wgsl), into the 8-bit ldr target. The source is TAA's full-size history at
// every dynamic-resolution scale (TAA upsamples the rendered rectangle), so it is read 1:1.

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var bloom: texture_2d<f32>;
@group(0) @binding(2) var ldr: texture_storage_2d<rgba8unorm, write>;

struct TonemapSettings {
    exposure: f32,
    curve: u32, // CURVE_REINHARD or CURVE_ACES
    bloom_strength: f32,
    pad: f32,
};

@group(1) @binding(0) var<uniform> settings: TonemapSettings;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(ldr);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / vec2<f32>(size);
    let glow = textureSampleLevel(bloom, linear_clamp, uv, 0.0).rgb;
    let radiance = textureLoad(source, id.xy, 0).rgb + glow * settings.bloom_strength;
    textureStore(ldr, id.xy, vec4<f32>(tonemap_display(radiance, settings.exposure, settings.curve), 1.0));
}
