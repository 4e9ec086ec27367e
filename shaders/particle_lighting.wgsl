// Shared by particle_light_atlas (each atlas texel) and particles' per-pixel reference (each
// smoke fragment): the light at a world point of a camera-facing particle card, by the same light
// walk as every surface (direct_light, cluster_lights.wgsl), through the cell the point projects
// to, or through every light when it is off screen (no cell holds it). Serialised iteration is
// off, as in the talk ("disabled for particle lighting atlas generation"). Shadows: the opaque
// pass's PCF lookup. Needs cluster_lights.wgsl and shadows.wgsl; the including pass binds
// `shadow_atlas` (texture_depth_2d) and `shadow_casters` in group 0 and defines
// `particle_shadows() -> bool` (whether the shadow atlas is sampled).

@group(1) @binding(4) var shadow_compare: sampler_comparison;

// The same PCF lookup as the opaque surfaces: a card point behind a pillar is in its shadow.
fn shadow_visibility(light: ClusterLight, surface: Surface) -> f32 {
    if (!particle_shadows()) {
        return 1.0;
    }
    let caster = shadow_casters[u32(light.axis_z.w)];
    if (caster.rect.z <= 0.0) {
        return 1.0;
    }
    return shadow_pcf(shadow_atlas, shadow_compare, caster, surface.position, surface.normal, light.position.xyz, 3u, 1.0);
}

// The light a card point `p` facing the eye receives, plus `ambient`.
fn particle_light(p: vec3<f32>, ambient: vec3<f32>) -> vec3<f32> {
    let eye = view.camera_position.xyz;
    let v = normalize(eye - p);
    // A particle is a camera-facing card: its normal looks at the eye.
    var s: Surface;
    s.position = p;
    s.normal = v;
    s.albedo = vec3<f32>(1.0);
    s.f0 = vec3<f32>(0.02);
    s.roughness = 1.0;
    s.emissive = vec3<f32>(0.0);
    let clip = view.view_proj * vec4<f32>(p, 1.0);
    let ndc = clip.xyz / max(clip.w, 1e-6);
    let on_screen = clip.w > 0.0 && all(abs(ndc.xy) <= vec2<f32>(1.0)) && ndc.z <= 1.0;
    var radiance = vec3<f32>(0.0);
    if (on_screen) {
        let frag = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * view.resolution.xy;
        let entry = cluster_offsets[cell_of(frag, p)];
        radiance = direct_light(s, v, entry.x, entry.y & 0xfffu, true, false);
    } else {
        radiance = direct_light(s, v, 0u, view.counts.x, false, false);
    }
    return radiance + ambient;
}
