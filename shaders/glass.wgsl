// glass (kind `glass`): the rough glass panes, drawn onto the lit L-buffer in place (the talk:
// "Top mip is half res, 4 mips total ... Blend mips based on surface smoothness"). Depth-tested
// against pre-Z, each pane transmits what is behind it from the blur chain, roughness 0 its top
// mip (half resolution), roughness 1 its last, levels between blended by the trilinear fetch,
// offset a little along the pane's normal (refraction), times the pane's tint.
//
// The reference (blur "reference", entry points `*_reference`) writes a separate target: it
// copies `source` (the unblurred L-buffer) there, then blurs `source` directly under each pane
// with the Gaussian the chain stands for.

// The chain: mip 0 is half resolution, each next mip half of that and blurrier.
@group(0) @binding(1) var glass_chain: texture_2d<f32>;
// The L-buffer before the glass: read by the reference only.
@group(0) @binding(2) var source: texture_2d<f32>;

struct GlassSettings {
    // x: screen-space refraction offset per unit of the normal's view-space xy.
    refraction: vec4<f32>,
};

@group(1) @binding(0) var<uniform> settings: GlassSettings;

@vertex
fn vs_copy(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vertex);
}

@fragment
fn fs_copy_reference(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(source, vec2<u32>(frag.xy), 0);
}

struct PaneVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // rgb: tint; a: roughness.
    @location(2) tint_roughness: vec4<f32>,
};

struct PaneVaryings {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) tint_roughness: vec4<f32>,
};

@vertex
fn vs_pane(vertex: PaneVertex) -> PaneVaryings {
    return PaneVaryings(view.view_proj * vec4<f32>(vertex.position, 1.0), vertex.normal, vertex.tint_roughness);
}

// The chain's blur level a roughness picks: 0 its top mip, its mip count - 1 its last.
fn chain_level(roughness: f32) -> f32 {
    return clamp(roughness, 0.0, 1.0) * f32(textureNumLevels(glass_chain) - 1u);
}

// The screen uv a pane fragment transmits from: its own, offset along the normal (refraction).
fn pane_uv(frag: vec2<f32>, normal: vec3<f32>) -> vec2<f32> {
    let n_view = (view.world_to_view * vec4<f32>(normalize(normal), 0.0)).xy;
    let uv = frag * view.resolution.zw + n_view * vec2<f32>(1.0, -1.0) * settings.refraction.x;
    return clamp(uv, vec2<f32>(0.0), vec2<f32>(1.0));
}

@fragment
fn fs_pane(in: PaneVaryings) -> @location(0) vec4<f32> {
    let uv = rendered_uv(pane_uv(in.clip.xy, in.normal), vec2<f32>(textureDimensions(glass_chain)));
    let light = textureSampleLevel(glass_chain, linear_clamp, uv, chain_level(in.tint_roughness.a)).rgb;
    return vec4<f32>(light * in.tint_roughness.rgb, 1.0);
}

// The variance (per axis, L-buffer pixels^2) of the chain's mip `k` as glass fetches it: each
// downsample adds 1.75 of its source's texels^2 (the 13-tap filter's variance, its bilinear
// boxes included), and the bilinear fetch a tent one mip texel wide (h^2 / 6).
fn mip_variance(k: u32) -> f32 {
    let width = f32(textureDimensions(source).x);
    var variance = 0.0;
    var texel = 1.0;
    for (var m = 0u; m <= k; m++) {
        variance += 1.75 * texel * texel;
        texel = width / f32(textureDimensions(glass_chain, m).x);
    }
    return variance + texel * texel / 6.0;
}

// What the chain approximates at `level`: the L-buffer blurred by a Gaussian of the variance
// the trilinear blend of two mips has (their variances mixed), every texel within 4 sigma,
// edges clamped as the chain's sampler clamps them.
fn reference_blur(uv: vec2<f32>, level: f32) -> vec3<f32> {
    let low = u32(floor(level));
    let high = min(low + 1u, textureNumLevels(glass_chain) - 1u);
    let variance = mix(mip_variance(low), mip_variance(high), fract(level));
    let dims = vec2<i32>(textureDimensions(source));
    let centre = uv * vec2<f32>(dims);
    let radius = i32(ceil(4.0 * sqrt(variance)));
    let first = vec2<i32>(floor(centre)) - vec2<i32>(radius);
    var sum = vec3<f32>(0.0);
    var weights = 0.0;
    for (var y = 0; y <= 2 * radius; y++) {
        for (var x = 0; x <= 2 * radius; x++) {
            let p = first + vec2<i32>(x, y);
            let d = vec2<f32>(p) + 0.5 - centre;
            let w = exp(-dot(d, d) / (2.0 * variance));
            sum += textureLoad(source, clamp(p, vec2<i32>(0), dims - vec2<i32>(1)), 0).rgb * w;
            weights += w;
        }
    }
    return sum / weights;
}

@fragment
fn fs_pane_reference(in: PaneVaryings) -> @location(0) vec4<f32> {
    let light = reference_blur(pane_uv(in.clip.xy, in.normal), chain_level(in.tint_roughness.a));
    return vec4<f32>(light * in.tint_roughness.rgb, 1.0);
}
