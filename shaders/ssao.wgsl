// ssao (kind `ssao`): half-resolution hemisphere ambient occlusion from depth and normals. Each
// pixel tests `samples` points of a cosine-weighted hemisphere of `radius` metres around its
// normal (a spiral turned per pixel by interleaved gradient noise), projects each into the depth
// buffer and counts it occluded when the surface seen there lies in front of it, weighted down
// when that surface is far outside the radius (a range check, so silhouettes do not darken the
// background). Writes 1 (open) .. 0 (occluded) into r8unorm; the composite blurs on its 2x upsample.
// `mode` 1 is the reference this approximates (a uniform branch of the same shader): from the same
// world point, `reference_rays` cosine-weighted rays against the scene's boxes (box_raycast.wgsl),
// each `radius` metres long; AO is the fraction that escape (no strength, no range check).

// Depth bound as an unfilterable float texture: GL cannot textureLoad a depth texture.
@group(0) @binding(1) var depth: texture_2d<f32>;
@group(0) @binding(2) var normals: texture_2d<f32>;

struct SsaoSettings {
    radius: f32,
    strength: f32,
    samples: u32,
    // Depth difference (metres) below which a sample counts as unoccluded (self-occlusion).
    bias: f32,
    // 0: screen space; 1: the ray-cast reference.
    mode: u32,
    reference_rays: u32,
    // How many boxes `boxes` holds.
    box_count: u32,
    pad: u32,
};

@group(1) @binding(0) var<uniform> settings: SsaoSettings;
// The scene's boxes (moving objects at time 0, as every room pass draws them).
@group(1) @binding(2) var<storage, read> boxes: array<RayBox>;

// The most boxes a pixel's radius sphere keeps in its local list; beyond it every box is tested.
const LOCAL_BOXES: u32 = 24u;

// The reference: the fraction of cosine-weighted rays leaving the radius without entering a box,
// against the boxes near the point only: a local list culled by the radius sphere, held relative
// to the ray origin (each ray's slab test is then two multiplies and the min/max).
fn reference_ao(position: vec3<f32>, normal: vec3<f32>) -> f32 {
    let radius = settings.radius;
    let origin = position + normal * RAY_ORIGIN_OFFSET;
    var low: array<vec3<f32>, LOCAL_BOXES>;
    var high: array<vec3<f32>, LOCAL_BOXES>;
    var near = 0u;
    for (var i = 0u; i < settings.box_count; i++) {
        if (box_near_sphere(boxes[i], origin, radius)) {
            if (near < LOCAL_BOXES) {
                low[near] = boxes[i].min.xyz - origin;
                high[near] = boxes[i].max.xyz - origin;
            }
            near++;
        }
    }
    let overflow = near > LOCAL_BOXES;
    let tested = select(near, settings.box_count, overflow);
    let count = max(settings.reference_rays, 1u);
    var open = 0u;
    for (var k = 0u; k < count; k++) {
        let inverse = ray_inverse(cosine_direction(k, count, normal));
        var hit = false;
        for (var j = 0u; j < tested && !hit; j++) {
            if (overflow) {
                hit = ray_enters_box(origin, inverse, radius, boxes[j]);
            } else {
                hit = slabs_entered(low[j] * inverse, high[j] * inverse, radius);
            }
        }
        open += select(1u, 0u, hit);
    }
    return f32(open) / f32(count);
}

fn view_depth(position: vec3<f32>) -> f32 {
    return -(view.world_to_view * vec4<f32>(position, 1.0)).z;
}

@fragment
fn fs_main(in: FullscreenVaryings) -> @location(0) vec4<f32> {
    // The rendered rectangle of depth (all of it at full resolution).
    let size = rendered_size(vec2<f32>(textureDimensions(depth)));
    let texel = texel_at(in.uv, size);
    let d = textureLoad(depth, texel, 0).x;
    if (d >= 1.0) {
        return vec4<f32>(1.0);
    }
    let uv = (vec2<f32>(texel) + vec2<f32>(0.5)) / size;
    let position = world_from_depth(view.inv_view_proj, uv, d);
    let normal = octahedral_decode(textureLoad(normals, texel, 0).xy);
    if (settings.mode == 1u) {
        let ao = reference_ao(position, normal);
        return vec4<f32>(ao, ao, ao, 1.0);
    }
    // A tangent frame around the normal.
    let helper = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), abs(normal.x) > 0.5);
    let tangent = normalize(cross(helper, normal));
    let bitangent = cross(normal, tangent);
    let noise = fract(52.9829189 * fract(dot(in.clip.xy, vec2<f32>(0.06711056, 0.00583715))));
    var occlusion = 0.0;
    let count = max(settings.samples, 1u);
    for (var k = 0u; k < count; k++) {
        let t = (f32(k) + 0.5) / f32(count);
        let angle = 6.2831853 * (f32(k) * 0.618034 + noise);
        // Cosine-weighted direction, and a length growing with k so near samples dominate.
        let sin_theta = sqrt(t);
        let direction = tangent * (cos(angle) * sin_theta) + bitangent * (sin(angle) * sin_theta) + normal * sqrt(1.0 - t);
        let scale = mix(0.15, 1.0, t * t);
        let sample_position = position + direction * (settings.radius * scale);
        let projected = project_to_uv(view.view_proj, sample_position);
        if (projected.w <= 0.0 || any(projected.xy < vec2<f32>(0.0)) || any(projected.xy > vec2<f32>(1.0))) {
            continue;
        }
        let sample_texel = vec2<i32>(min(projected.xy * size, size - vec2<f32>(1.0)));
        let scene_depth = textureLoad(depth, sample_texel, 0).x;
        let scene = world_from_depth(view.inv_view_proj, projected.xy, scene_depth);
        let in_front = view_depth(sample_position) - view_depth(scene);
        let range = clamp(settings.radius / max(abs(view_depth(position) - view_depth(scene)), 1e-4), 0.0, 1.0);
        occlusion += select(0.0, range, in_front > settings.bias);
    }
    let ao = clamp(1.0 - settings.strength * occlusion / f32(count), 0.0, 1.0);
    return vec4<f32>(ao, ao, ao, 1.0);
}
