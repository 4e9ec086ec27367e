// The unified lighting module: one light list layout and one shading function for every lit pass.

struct Light {
    position_radius: vec4<f32>,
    colour: vec4<f32>,
};

struct LightList {
    count: u32,
    lights: array<Light>,
};

// GGX specular (Trowbridge-Reitz NDF, Smith-Schlick visibility, Schlick Fresnel) plus Lambert
// diffuse, times n.l: the one BRDF of every lit pass (shaders/clustered_lighting.wgsl, forward.wgsl).
fn fresnel_schlick(f0: vec3<f32>, cos_theta: f32) -> vec3<f32> {
    return f0 + (vec3<f32>(1.0) - f0) * pow(1.0 - clamp(cos_theta, 0.0, 1.0), 5.0);
}

fn ggx_lambert(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, albedo: vec3<f32>, f0: vec3<f32>, roughness: f32) -> vec3<f32> {
    let n_dot_l = dot(n, l);
    if (n_dot_l <= 0.0) {
        return vec3<f32>(0.0);
    }
    let h = normalize(l + v);
    let n_dot_v = max(dot(n, v), 1e-4);
    let n_dot_h = max(dot(n, h), 0.0);
    let a = max(roughness * roughness, 2e-3);
    let a2 = a * a;
    let d_denominator = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    let d = a2 / (3.14159265 * d_denominator * d_denominator);
    let k = a * 0.5;
    let visibility = 0.25 / ((n_dot_l * (1.0 - k) + k) * (n_dot_v * (1.0 - k) + k));
    let f = fresnel_schlick(f0, dot(l, h));
    let diffuse = albedo * (vec3<f32>(1.0) - f) / 3.14159265;
    return (diffuse + d * visibility * f) * n_dot_l;
}

// A point light of a `LightList` on a surface: the shared BRDF times the light's colour and a
// smooth window that reaches zero at its radius. The colour is what a white Lambert surface
// facing the light at its centre reflects (hence the factor pi against the BRDF's 1/pi).
fn shade_point_light(light: Light, position: vec3<f32>, n: vec3<f32>, v: vec3<f32>, albedo: vec3<f32>, f0: vec3<f32>, roughness: f32) -> vec3<f32> {
    let to_light = light.position_radius.xyz - position;
    let distance2 = max(dot(to_light, to_light), 1e-4);
    let l = to_light * inverseSqrt(distance2);
    let radius = light.position_radius.w;
    let window = max(1.0 - distance2 / (radius * radius), 0.0);
    return ggx_lambert(n, v, l, albedo, f0, roughness) * 3.14159265 * light.colour.rgb * window * window;
}
