// glass (kind `glass`): composes `scene` from the lit L-buffer and the rough glass panes. A
// full-screen draw copies hdr (so every pixel of `scene` is written), then the panes, depth-tested
// against pre-Z, transmit what is behind them from the blur chain: roughness 0 reads hdr itself,
// roughness 1 the chain's last mip, levels between blended (the talk: "blend mips based on surface
// smoothness"), offset a little along the pane's normal (refraction), times the pane's tint.

@group(0) @binding(1) var hdr: texture_2d<f32>;
// The chain: mip 0 is half resolution, each next mip half of that and blurrier.
@group(0) @binding(2) var glass_chain: texture_2d<f32>;

struct GlassSettings {
    // x: screen-space refraction offset per unit of the normal's view-space xy; y: 1 the
    // reference blur, 0 the chain.
    refraction: vec4<f32>,
};

@group(1) @binding(0) var<uniform> settings: GlassSettings;

@vertex
fn vs_copy(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vertex);
}

@fragment
fn fs_copy(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(hdr, vec2<u32>(frag.xy), 0);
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

// The variance (per axis, hdr pixels^2) of the blur level `k` stands for: 0 for hdr; for mip
// k - 1 each downsample adds 1.75 of its source's texels^2 (the 13-tap filter's variance, its
// bilinear boxes included), and glass's bilinear fetch a tent one mip texel wide (h^2 / 6).
fn level_variance(k: u32) -> f32 {
    if (k == 0u) {
        return 0.0;
    }
    let width = f32(textureDimensions(hdr).x);
    var variance = 0.0;
    var source = 1.0;
    for (var m = 0u; m < k; m++) {
        variance += 1.75 * source * source;
        source = width / f32(textureDimensions(glass_chain, m).x);
    }
    return variance + source * source / 6.0;
}

// The reference (blur "reference"): hdr itself blurred by a Gaussian of the variance the chain's
// blend of two levels has (the blend's variances mixed), every texel within 4 sigma, edges
// clamped as the chain's sampler clamps them.
fn reference_blur(uv: vec2<f32>, level: f32) -> vec3<f32> {
    let low = u32(floor(level));
    let high = min(low + 1u, textureNumLevels(glass_chain));
    let variance = mix(level_variance(low), level_variance(high), fract(level));
    let dims = vec2<i32>(textureDimensions(hdr));
    let centre = uv * vec2<f32>(dims);
    if (variance < 1e-4) {
        return textureSampleLevel(hdr, linear_clamp, uv, 0.0).rgb;
    }
    let radius = i32(ceil(4.0 * sqrt(variance)));
    let first = vec2<i32>(floor(centre)) - vec2<i32>(radius);
    var sum = vec3<f32>(0.0);
    var weights = 0.0;
    for (var y = 0; y <= 2 * radius; y++) {
        for (var x = 0; x <= 2 * radius; x++) {
            let p = first + vec2<i32>(x, y);
            let d = vec2<f32>(p) + 0.5 - centre;
            let w = exp(-dot(d, d) / (2.0 * variance));
            sum += textureLoad(hdr, clamp(p, vec2<i32>(0), dims - vec2<i32>(1)), 0).rgb * w;
            weights += w;
        }
    }
    return sum / weights;
}

// Transmitted light at `uv` through glass of `roughness`: level 0 is hdr, level k the chain's mip k - 1.
fn transmitted(uv: vec2<f32>, roughness: f32) -> vec3<f32> {
    let mips = f32(textureNumLevels(glass_chain));
    let level = clamp(roughness, 0.0, 1.0) * mips;
    if (settings.refraction.y > 0.5) {
        return reference_blur(uv, level);
    }
    let sharp = textureSampleLevel(hdr, linear_clamp, uv, 0.0).rgb;
    let blurred_low = textureSampleLevel(glass_chain, linear_clamp, uv, max(floor(level) - 1.0, 0.0)).rgb;
    let blurred_high = textureSampleLevel(glass_chain, linear_clamp, uv, min(floor(level), mips - 1.0)).rgb;
    let low = select(blurred_low, sharp, level < 1.0);
    return mix(low, blurred_high, fract(level));
}

@fragment
fn fs_pane(in: PaneVaryings) -> @location(0) vec4<f32> {
    let n_view = (view.world_to_view * vec4<f32>(normalize(in.normal), 0.0)).xy;
    let uv = in.clip.xy * view.resolution.zw + n_view * vec2<f32>(1.0, -1.0) * settings.refraction.x;
    let light = transmitted(clamp(uv, vec2<f32>(0.0), vec2<f32>(1.0)), in.tint_roughness.a);
    return vec4<f32>(light * in.tint_roughness.rgb, 1.0);
}
