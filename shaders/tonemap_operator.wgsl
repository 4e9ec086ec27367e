// The display transform shared by `tonemap` and `tonemap_upsample`: exposure, Reinhard or the ACES
// fit, then an sRGB-like 1/2.2 gamma. Negative radiance is clamped to 0.

const CURVE_REINHARD: u32 = 0u;
const CURVE_ACES: u32 = 1u;

fn aces(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn tonemap_display(radiance: vec3<f32>, exposure: f32, curve: u32) -> vec3<f32> {
    let c = max(radiance * exposure, vec3<f32>(0.0));
    var mapped = c / (c + vec3<f32>(1.0));
    if (curve == CURVE_ACES) {
        mapped = aces(c);
    }
    return pow(mapped, vec3<f32>(1.0 / 2.2));
}
