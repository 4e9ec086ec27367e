// The shadow atlas's records and its one PCF lookup (the talk: "index into shadow frustum
// projection matrix; same PCF lookup code for all light types"). No bindings: the including pass
// binds the atlas, a comparison sampler and the records (written by the `shadow_atlas` pass,
// indexed by scene light) and passes them in.

struct ShadowCaster {
    // World to the light's clip space (depth 0..1).
    view_proj: mat4x4<f32>,
    // The tile in atlas uv: xy origin, zw size; zw = 0: the light casts no shadow.
    rect: vec4<f32>,
    // x: one atlas texel in uv; y: normal offset per metre from the light; z: depth bias.
    filtering: vec4<f32>,
};

// Fraction of the light reaching `position` (1 lit, 0 shadowed): a 3 x 3 grid of bilinear
// comparisons (16 texels) clamped inside the tile, after a normal offset that grows with the
// distance to the light (a texel covers more of the world further away).
fn shadow_pcf(atlas: texture_depth_2d, compare: sampler_comparison, caster: ShadowCaster, position: vec3<f32>, normal: vec3<f32>, light_position: vec3<f32>) -> f32 {
    let distance = length(light_position - position);
    let offset_position = position + normal * (caster.filtering.y * distance);
    let clip = caster.view_proj * vec4<f32>(offset_position, 1.0);
    if (clip.w <= 1e-6) {
        return 1.0;
    }
    let ndc = clip.xyz / clip.w;
    if (any(abs(ndc.xy) > vec2<f32>(1.0)) || ndc.z > 1.0) {
        return 1.0;
    }
    let texel = caster.filtering.x;
    let tile_uv = ndc.xy * vec2<f32>(0.5, -0.5) + vec2<f32>(0.5);
    let lowest = caster.rect.xy + vec2<f32>(1.5 * texel);
    let highest = caster.rect.xy + caster.rect.zw - vec2<f32>(1.5 * texel);
    let uv = clamp(caster.rect.xy + tile_uv * caster.rect.zw, lowest, highest);
    let reference = ndc.z - caster.filtering.z;
    var lit = 0.0;
    for (var j = -1; j <= 1; j++) {
        for (var i = -1; i <= 1; i++) {
            let tap = clamp(uv + vec2<f32>(f32(i), f32(j)) * texel, lowest, highest);
            lit += textureSampleCompareLevel(atlas, compare, tap, reference);
        }
    }
    return lit / 9.0;
}
