// The deferred passes' shared pieces: a fullscreen triangle, the G-buffer's octahedral normals,
// world positions from depth. No bindings.

struct FullscreenVaryings {
    @builtin(position) clip: vec4<f32>,
    // 0..1 across the target, y down (texture coordinates).
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_fullscreen(@builtin(vertex_index) index: u32) -> FullscreenVaryings {
    let corner = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return FullscreenVaryings(vec4<f32>(corner * vec2<f32>(2.0, -2.0) + vec2<f32>(-1.0, 1.0), 0.0, 1.0), corner);
}

// The texel of a texture whose addressed part is `size` texels under the fragment at uv `uv`.
// A half-resolution pixel's centre falls exactly on the corner of four full-resolution texels,
// where `floor(uv * size)` picks one by the interpolator's last bit (Mesa's GL llvmpipe lands a
// hair below the corner; lavapipe on it, or below in dynamic resolution's fractional viewport):
// rounded to 1/256 texel first, the pick is explicit, the texel right of and below the corner.
// Elsewhere (a full-resolution pixel's centre is mid texel) it is `floor(uv * size)`.
fn texel_at(uv: vec2<f32>, size: vec2<f32>) -> vec2<i32> {
    let position = round(uv * size * 256.0) / 256.0;
    return vec2<i32>(min(position, size - vec2<f32>(1.0)));
}

// The inverse of forward_opaque.wgsl's `octahedral`.
fn octahedral_decode(e: vec2<f32>) -> vec3<f32> {
    var n = vec3<f32>(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) {
        n = vec3<f32>((vec2<f32>(1.0) - abs(n.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), n.xy >= vec2<f32>(0.0)), n.z);
    }
    return normalize(n);
}

// The world position at texture coordinate `uv` (y down) and depth `depth` (0..1).
fn world_from_depth(inv_view_proj: mat4x4<f32>, uv: vec2<f32>, depth: f32) -> vec3<f32> {
    let ndc = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, depth, 1.0);
    let world = inv_view_proj * ndc;
    return world.xyz / world.w;
}

// Texture coordinate and depth of a world position seen through `view_proj` (w <= 0: behind).
fn project_to_uv(view_proj: mat4x4<f32>, position: vec3<f32>) -> vec4<f32> {
    let clip = view_proj * vec4<f32>(position, 1.0);
    let ndc = clip.xyz / max(clip.w, 1e-6);
    return vec4<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5, ndc.z, clip.w);
}
