// ssr (kind `ssr`): half-resolution screen-space reflections. From each smooth pixel the mirror
// ray marches through the depth buffer in `steps` growing world-space steps up to `max_distance`;
// where it first passes behind the depth buffer by less than `thickness`, a binary search refines
// the hit, which is reprojected with last frame's camera into last frame's anti-aliased image
// (taa_history, the talk's source for SSR). Alpha is the confidence: smoothness, distance, the
// screen edge and rays turned back to the camera fade it; 0 where nothing was hit, on the sky,
// and on the first frame (the history holds no image yet).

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
    pad_a: f32,
    pad_b: f32,
    pad_c: f32,
};

@group(1) @binding(0) var<uniform> settings: SsrSettings;
@group(1) @binding(1) var history_sampler: sampler;

fn scene_view_depth(uv: vec2<f32>, size: vec2<f32>) -> f32 {
    let texel = vec2<i32>(clamp(uv * size, vec2<f32>(0.0), size - vec2<f32>(1.0)));
    let d = textureLoad(depth, texel, 0).x;
    let position = world_from_depth(view.inv_view_proj, uv, d);
    return -(view.world_to_view * vec4<f32>(position, 1.0)).z;
}

fn ray_view_depth(position: vec3<f32>) -> f32 {
    return -(view.world_to_view * vec4<f32>(position, 1.0)).z;
}

@fragment
fn fs_main(in: FullscreenVaryings) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(depth));
    let texel = vec2<i32>(min(in.uv * size, size - vec2<f32>(1.0)));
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
    let count = max(settings.steps, 1u);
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
    let hit_position = start + direction * high;
    let now = project_to_uv(view.view_proj, hit_position).xy;
    let previous = project_to_uv(view.prev_view_proj, hit_position).xy;
    if (any(previous < vec2<f32>(0.0)) || any(previous > vec2<f32>(1.0))) {
        return vec4<f32>(0.0);
    }
    let colour = textureSampleLevel(history, history_sampler, previous, 0.0).rgb;
    let edge = clamp(min(min(now.x, 1.0 - now.x), min(now.y, 1.0 - now.y)) * 10.0, 0.0, 1.0);
    let distance_fade = 1.0 - high / settings.max_distance;
    let smooth_fade = clamp((smoothness - settings.min_smoothness) / max(1.0 - settings.min_smoothness, 1e-4) * 2.0, 0.0, 1.0);
    return vec4<f32>(colour, edge * distance_fade * smooth_fade * away);
}
