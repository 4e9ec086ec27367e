// ssr (kind `ssr`): half-resolution screen-space reflections. From each smooth pixel the mirror
// ray marches through the depth buffer in `steps` growing world-space steps up to `max_distance`;
// where it first passes behind the depth buffer by less than `thickness`, a binary search refines
// the hit, which is reprojected with last frame's camera into last frame's anti-aliased image
// (taa_history, the talk's source for SSR). Alpha is the confidence: smoothness, distance, the
// screen edge and rays turned back to the camera fade it; 0 where nothing was hit, on the sky,
// and on the first frame (the history holds no image yet).
// `mode` 1 is the reference of the march (a uniform branch of the same shader): the same mirror
// ray's exact nearest hit against the scene's boxes (box_raycast.wgsl) within `max_distance`,
// kept only where it is on screen and the depth buffer sees it (else no hit, as the march's
// misses: the composite's probes take over), then fetched and faded as the march's hit is.
// Shading hits off screen or behind occluders is not part of it.

// Depth bound as an unfilterable float texture: GL cannot textureLoad a depth texture.
@group(0) @binding(1) var depth: texture_2d<f32>;
@group(0) @binding(2) var normals: texture_2d<f32>;
@group(0) @binding(3) var specular: texture_2d<f32>;
@group(0) @binding(4) var history: texture_2d<f32>;

struct SsrSettings {
    max_distance: f32,
    thickness: f32,
    steps: u32,
    // 0 on the first frame: the history is not an image yet.
    history_valid: u32,
    // Below this smoothness the probes alone reflect (confidence 0).
    min_smoothness: f32,
    // 0: the screen-space march; 1: the ray-cast reference.
    mode: u32,
    // How many boxes `boxes` holds.
    box_count: u32,
    // The reference's visibility test: how far (metres) the depth buffer's surface at the hit's
    // texel may lie off the plane of the face hit.
    reference_tolerance: f32,
};

@group(1) @binding(0) var<uniform> settings: SsrSettings;
@group(1) @binding(1) var history_sampler: sampler;
// The scene's boxes (moving objects at time 0, as every room pass draws them).
@group(1) @binding(2) var<storage, read> boxes: array<RayBox>;

fn scene_view_depth(uv: vec2<f32>, size: vec2<f32>) -> f32 {
    let texel = vec2<i32>(clamp(uv * size, vec2<f32>(0.0), size - vec2<f32>(1.0)));
    let d = textureLoad(depth, texel, 0).x;
    let position = world_from_depth(view.inv_view_proj, uv, d);
    return -(view.world_to_view * vec4<f32>(position, 1.0)).z;
}

fn ray_view_depth(position: vec3<f32>) -> f32 {
    return -(view.world_to_view * vec4<f32>(position, 1.0)).z;
}

// The reference's hit: (point, t) of the nearest box entry along the ray within max_distance,
// where the depth buffer sees that point; t = -1 otherwise. "Sees": the hit is inside the
// viewport and the depth buffer's surface at its texel (the point through the texel's centre)
// lies on the plane of the face hit, within reference_tolerance. A surface in front of the hit
// is off that plane; the same plane is met once per camera ray, so a point on it is the hit's
// own surface, at most half a texel away (a plain depth comparison would need a tolerance as
// large as a grazing floor's depth step across one texel).
fn reference_hit(start: vec3<f32>, direction: vec3<f32>, size: vec2<f32>) -> vec4<f32> {
    let none = vec4<f32>(0.0, 0.0, 0.0, -1.0);
    let inverse = ray_inverse(direction);
    var nearest = settings.max_distance;
    var hit_box = settings.box_count;
    for (var i = 0u; i < settings.box_count; i++) {
        let t = ray_box_entry(start, inverse, nearest, boxes[i]);
        if (t >= 0.0) {
            nearest = t;
            hit_box = i;
        }
    }
    if (hit_box == settings.box_count) {
        return none;
    }
    let hit = start + direction * nearest;
    let projected = project_to_uv(view.view_proj, hit);
    if (projected.w <= 0.0 || any(projected.xy < vec2<f32>(0.0)) || any(projected.xy > vec2<f32>(1.0))) {
        return none;
    }
    let texel = vec2<i32>(clamp(projected.xy * size, vec2<f32>(0.0), size - vec2<f32>(1.0)));
    let d = textureLoad(depth, texel, 0).x;
    if (d >= 1.0) {
        return none;
    }
    let seen = world_from_depth(view.inv_view_proj, (vec2<f32>(texel) + vec2<f32>(0.5)) / size, d);
    if (abs(dot(seen - hit, box_face_normal(boxes[hit_box], hit))) > settings.reference_tolerance) {
        return none;
    }
    return vec4<f32>(hit, nearest);
}

@fragment
fn fs_main(in: FullscreenVaryings) -> @location(0) vec4<f32> {
    // The rendered rectangle of depth (all of it at full resolution).
    let size = rendered_size(vec2<f32>(textureDimensions(depth)));
    let texel = texel_at(in.uv, size);
    let d = textureLoad(depth, texel, 0).x;
    let smoothness = textureLoad(specular, texel, 0).a;
    if (d >= 1.0 || smoothness < settings.min_smoothness || settings.history_valid == 0u) {
        return vec4<f32>(0.0);
    }
    let uv = (vec2<f32>(texel) + vec2<f32>(0.5)) / size;
    let position = world_from_depth(view.inv_view_proj, uv, d);
    let normal = octahedral_decode(textureLoad(normals, texel, 0).xy);
    let incoming = normalize(position - view.camera_position.xyz);
    let direction = reflect(incoming, normal);
    // Rays back toward the camera leave through surfaces the depth buffer cannot see.
    let away = clamp(dot(direction, -incoming) * -2.0 + 1.5, 0.0, 1.0);
    if (away <= 0.0) {
        return vec4<f32>(0.0);
    }
    let start = position + normal * 0.02;
    var hit_position: vec3<f32>;
    var hit_distance: f32;
    if (settings.mode == 1u) {
        let exact = reference_hit(start, direction, size);
        if (exact.w < 0.0) {
            return vec4<f32>(0.0);
        }
        hit_position = exact.xyz;
        hit_distance = exact.w;
    } else {
        let count = max(settings.steps, 1u);
        let origin_texel = uv * size;
        var before = 0.0;
        var travelled = 0.0;
        var hit = false;
        for (var k = 1u; k <= count; k++) {
            // Quadratic spacing: fine steps near the surface, where contact reflections are.
            let f = f32(k) / f32(count);
            travelled = settings.max_distance * f * f;
            let p = start + direction * travelled;
            let projected = project_to_uv(view.view_proj, p);
            if (projected.w <= 0.0 || any(projected.xy < vec2<f32>(0.0)) || any(projected.xy > vec2<f32>(1.0))) {
                break;
            }
            // Within a texel and a half of where it started, the depth buffer holds the ray's
            // own surface at its texels' centres, in front of the ray on a grazing floor: no hit
            // there counts (fgc sweep found 32 steps worse than 8 by hitting the surface itself).
            if (length(projected.xy * size - origin_texel) < 1.5) {
                before = travelled;
                continue;
            }
            let behind = ray_view_depth(p) - scene_view_depth(projected.xy, size);
            if (behind > 0.0) {
                if (behind < settings.thickness + travelled * 0.05) {
                    hit = true;
                }
                break;
            }
            before = travelled;
        }
        if (!hit) {
            return vec4<f32>(0.0);
        }
        // Binary search between the last point in front and the first behind.
        var low = before;
        var high = travelled;
        for (var k = 0u; k < 5u; k++) {
            let middle = 0.5 * (low + high);
            let p = start + direction * middle;
            let projected = project_to_uv(view.view_proj, p);
            if (ray_view_depth(p) - scene_view_depth(projected.xy, size) > 0.0) {
                high = middle;
            } else {
                low = middle;
            }
        }
        hit_position = start + direction * high;
        hit_distance = high;
    }
    let now = project_to_uv(view.view_proj, hit_position).xy;
    let previous = project_to_uv(view.prev_view_proj, hit_position).xy;
    if (any(previous < vec2<f32>(0.0)) || any(previous > vec2<f32>(1.0))) {
        return vec4<f32>(0.0);
    }
    let colour = textureSampleLevel(history, history_sampler, previous, 0.0).rgb;
    let edge = clamp(min(min(now.x, 1.0 - now.x), min(now.y, 1.0 - now.y)) * 10.0, 0.0, 1.0);
    let distance_fade = 1.0 - hit_distance / settings.max_distance;
    let smooth_fade = clamp((smoothness - settings.min_smoothness) / max(1.0 - settings.min_smoothness, 1e-4) * 2.0, 0.0, 1.0);
    return vec4<f32>(colour, edge * distance_fade * smooth_fade * away);
}
