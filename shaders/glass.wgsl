// glass (kind `glass`): composes `scene` from the lit L-buffer and the rough glass panes. A
// full-screen draw copies hdr (so every pixel of `scene` is written), then the panes, depth-tested
// against pre-Z, transmit what is behind them from the blur chain: roughness 0 reads hdr itself,
// roughness 1 the chain's last mip, levels between blended (the talk: "blend mips based on surface
// smoothness"), offset a little along the pane's normal (refraction), times the pane's tint.

@group(0) @binding(1) var hdr: texture_2d<f32>;
// The chain: mip 0 is half resolution, each next mip half of that and blurrier.
@group(0) @binding(2) var glass_chain: texture_2d<f32>;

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

// Transmitted light at `uv` through glass of `roughness`: level 0 is hdr, level k the chain's mip k - 1.
fn transmitted(uv: vec2<f32>, roughness: f32) -> vec3<f32> {
    let mips = f32(textureNumLevels(glass_chain));
    let level = clamp(roughness, 0.0, 1.0) * mips;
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
