// Ray casts against the scene's axis-aligned boxes (the references of `ssao`, `ssr` and of the
// opaque pass's shadows). No bindings of its own: the including pass binds the boxes (an
// `array<RayBox>` in a storage buffer, room::Room::box_buffer) and hands them in one at a time.
// passes/src/passes/clustered/raycast.rs is the same logic on the CPU (the tests' mirror).

struct RayBox {
    // xyz: the corners; w unused.
    min: vec4<f32>,
    max: vec4<f32>,
};

// 1 / direction, a zero component nudged so that the slabs never compute 0 * inf (NaN).
fn ray_inverse(direction: vec3<f32>) -> vec3<f32> {
    let tiny = select(vec3<f32>(1e-12), vec3<f32>(-1e-12), direction < vec3<f32>(0.0));
    return 1.0 / select(direction, tiny, abs(direction) < vec3<f32>(1e-12));
}

// Whether the ray origin + t * direction enters the box at some 0 <= t < t_max (slab test).
// A box the origin is inside does not count: only an entry in front blocks, so a point that
// depth precision put a hair inside its own surface does not see itself.
fn ray_enters_box(origin: vec3<f32>, inverse: vec3<f32>, t_max: f32, b: RayBox) -> bool {
    return slabs_entered((b.min.xyz - origin) * inverse, (b.max.xyz - origin) * inverse, t_max);
}

// The slab test from the distances to the box's two corner planes on each axis.
fn slabs_entered(t0: vec3<f32>, t1: vec3<f32>, t_max: f32) -> bool {
    let near = max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z));
    let far = min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z));
    return near <= far && near >= 0.0 && near < t_max;
}

// Where the ray origin + t * direction enters the box: its t when 0 <= t < t_max (the slabs of
// ray_enters_box), else -1. The nearest hit is the least of these over the boxes (SSR's reference).
fn ray_box_entry(origin: vec3<f32>, inverse: vec3<f32>, t_max: f32, b: RayBox) -> f32 {
    let t0 = (b.min.xyz - origin) * inverse;
    let t1 = (b.max.xyz - origin) * inverse;
    let near = max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z));
    let far = min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z));
    return select(-1.0, near, near <= far && near >= 0.0 && near < t_max);
}

// The outward normal of the face of the box nearest to `point` (a point on its surface: the
// face it lies on; on an edge the first of the axes, x then y then z).
fn box_face_normal(b: RayBox, point: vec3<f32>) -> vec3<f32> {
    let low = abs(point - b.min.xyz);
    let high = abs(b.max.xyz - point);
    let d = min(low, high);
    let side = select(vec3<f32>(1.0), vec3<f32>(-1.0), low < high);
    if (d.x <= d.y && d.x <= d.z) {
        return vec3<f32>(side.x, 0.0, 0.0);
    }
    if (d.y <= d.z) {
        return vec3<f32>(0.0, side.y, 0.0);
    }
    return vec3<f32>(0.0, 0.0, side.z);
}

// Whether the box comes within `radius` of `center` (the per-pixel cull of the AO reference).
fn box_near_sphere(b: RayBox, center: vec3<f32>, radius: f32) -> bool {
    let closest = clamp(center, b.min.xyz, b.max.xyz);
    let d = closest - center;
    return dot(d, d) <= radius * radius;
}

// Ray k of `count` over the cosine-weighted hemisphere around `normal`: a Fibonacci spiral
// (low-discrepancy, the same for every pixel: a fixed seed), uniform on the projected disk.
fn cosine_direction(k: u32, count: u32, normal: vec3<f32>) -> vec3<f32> {
    let helper = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), abs(normal.x) > 0.5);
    let tangent = normalize(cross(helper, normal));
    let bitangent = cross(normal, tangent);
    let t = (f32(k) + 0.5) / f32(count);
    let angle = 6.2831853 * fract(f32(k) * 0.618034);
    let sin_theta = sqrt(t);
    return tangent * (cos(angle) * sin_theta) + bitangent * (sin(angle) * sin_theta) + normal * sqrt(max(1.0 - t, 0.0));
}

// How far the origin of a reference ray is lifted off its surface along the normal (metres):
// the reconstructed point is a few millimetres off the true surface at 20 m.
const RAY_ORIGIN_OFFSET: f32 = 0.01;
