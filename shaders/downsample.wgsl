// downsample (the rough-glass blur chain, glass_blur0..3): one level from the level above, with
// the 13-tap filter (a 4x4 box-tent as four overlapping bilinear boxes around a centre box), so
// each level is both half the size and a wider blur: the chain approximates a growing Gaussian
// lobe, which glass picks by roughness.

@group(0) @binding(0) var source: texture_2d<f32>;

struct DownsampleSettings {
    // xy: 1 / the target level's size.
    target_texel: vec4<f32>,
};

@group(1) @binding(0) var<uniform> settings: DownsampleSettings;

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vertex);
}

// `uv` is texture uv (the target's viewport is the frame's rendered rectangle, so the source's).
fn tap(uv: vec2<f32>) -> vec3<f32> {
    let limit = rendered_limit(vec2<f32>(textureDimensions(source)));
    return textureSampleLevel(source, linear_clamp, min(uv, limit), 0.0).rgb;
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let uv = frag.xy * settings.target_texel.xy;
    let t = 1.0 / vec2<f32>(textureDimensions(source));
    let a = tap(uv + t * vec2<f32>(-2.0, -2.0));
    let b = tap(uv + t * vec2<f32>(0.0, -2.0));
    let c = tap(uv + t * vec2<f32>(2.0, -2.0));
    let d = tap(uv + t * vec2<f32>(-2.0, 0.0));
    let e = tap(uv);
    let f = tap(uv + t * vec2<f32>(2.0, 0.0));
    let g = tap(uv + t * vec2<f32>(-2.0, 2.0));
    let h = tap(uv + t * vec2<f32>(0.0, 2.0));
    let i = tap(uv + t * vec2<f32>(2.0, 2.0));
    let j = tap(uv + t * vec2<f32>(-1.0, -1.0));
    let k = tap(uv + t * vec2<f32>(1.0, -1.0));
    let l = tap(uv + t * vec2<f32>(-1.0, 1.0));
    let m = tap(uv + t * vec2<f32>(1.0, 1.0));
    let sum = e * 0.125 + (a + c + g + i) * 0.03125 + (b + d + f + h) * 0.0625 + (j + k + l + m) * 0.125;
    return vec4<f32>(sum, 1.0);
}
