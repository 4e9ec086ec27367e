// The shadow atlas's records and its one PCF lookup (the talk: "index into shadow frustum
// projection matrix; same PCF lookup code for all light types"). No bindings: the including pass
// binds the atlas, a comparison sampler and the records (written by the `shadow_atlas` pass,
// indexed by scene light) and passes them in. Needs cube_faces.wgsl (a point light's six faces
// are laid out like a probe's).

struct ShadowCaster {
    // A projector: world to its clip space (depth 0..1). A point light: its six faces' tile
    // origins in atlas uv, two a column (column c: face 2c in xy, face 2c + 1 in zw).
    view_proj: mat4x4<f32>,
    // The tile in atlas uv: xy origin (a point light's face 0), zw size (every face's);
    // zw = 0: the light casts no shadow.
    rect: vec4<f32>,
    // x: one atlas texel in uv; y: normal offset per metre from the light; z: depth bias;
    // w: 1 for a point light's cube, 0 for a projector.
    filtering: vec4<f32>,
    // A point light's cube: xyz its center, w unused.
    center: vec4<f32>,
    // The faces' near and far planes (metres).
    depth_range: vec4<f32>,
};

// Fraction of the light reaching `position` (1 lit, 0 shadowed): a `taps` x `taps` grid of
// bilinear comparisons `spacing` texels apart (the opaque pass's default 3 x 3, 1 apart: 16
// texels) clamped inside the tile, after a normal offset that grows with the distance to the
// light (a texel covers more of the world further away).
fn shadow_pcf(atlas: texture_depth_2d, compare: sampler_comparison, caster: ShadowCaster, position: vec3<f32>, normal: vec3<f32>, light_position: vec3<f32>, taps: u32, spacing: f32) -> f32 {
    let distance = length(light_position - position);
    let offset_position = position + normal * (caster.filtering.y * distance);
    var origin = caster.rect.xy;
    var tile_uv: vec2<f32>;
    var reference: f32;
    if (caster.filtering.w > 0.5) {
        let d = offset_position - caster.center.xyz;
        let face = cube_face_sample_coords(d);
        // The faces' tiles lie anywhere in the atlas (a variable-index read needs a variable).
        var faces = caster.view_proj;
        let index = u32(face.z);
        let pair = faces[index / 2u];
        origin = select(pair.xy, pair.zw, (index & 1u) == 1u);
        tile_uv = face.xy;
        // The faces' 90-degree projection: depth = far / (far - near) * (1 - near / z).
        let z = max(abs(d.x), max(abs(d.y), abs(d.z)));
        let near = caster.depth_range.x;
        let far = caster.depth_range.y;
        if (z >= far) {
            return 1.0;
        }
        reference = far / (far - near) * (1.0 - near / max(z, near));
    } else {
        let clip = caster.view_proj * vec4<f32>(offset_position, 1.0);
        if (clip.w <= 1e-6) {
            return 1.0;
        }
        let ndc = clip.xyz / clip.w;
        if (any(abs(ndc.xy) > vec2<f32>(1.0)) || ndc.z > 1.0) {
            return 1.0;
        }
        tile_uv = ndc.xy * vec2<f32>(0.5, -0.5) + vec2<f32>(0.5);
        reference = ndc.z;
    }
    reference -= caster.filtering.z;
    let texel = caster.filtering.x;
    let count = max(taps, 1u);
    // Half the kernel's extent in texels, and the bilinear footprint's half texel.
    let half = 0.5 * f32(count - 1u) * spacing;
    let lowest = origin + vec2<f32>((0.5 + half) * texel);
    let highest = origin + caster.rect.zw - vec2<f32>((0.5 + half) * texel);
    let uv = clamp(origin + tile_uv * caster.rect.zw, lowest, highest);
    var lit = 0.0;
    for (var j = 0u; j < count; j++) {
        for (var i = 0u; i < count; i++) {
            let shift = vec2<f32>(f32(i), f32(j)) * spacing - vec2<f32>(half);
            let tap = clamp(uv + shift * texel, lowest, highest);
            lit += textureSampleCompareLevel(atlas, compare, tap, reference);
        }
    }
    return lit / f32(count * count);
}
