// taa (kind `taa`, async compute): temporal anti-aliasing into the History pair `taa_history`.
// Last frame's copy is reprojected with the velocity of the nearest surface in the 3x3
// neighbourhood (so edges move with the foreground), clipped to the current neighbourhood's
// colour box in YCoCg (mean +- gamma sigma, inside min..max: the variance clip), and blended
// with the current frame. No valid history (the first frame, or a reprojection off screen):
// the current frame alone.

@group(0) @binding(0) var scene: texture_2d<f32>;
// Current minus previous screen position, uv units (prez).
@group(0) @binding(1) var velocity: texture_2d<f32>;
@group(0) @binding(2) var depth: texture_depth_2d;
@group(0) @binding(3) var history: texture_2d<f32>;
@group(0) @binding(4) var resolved: texture_storage_2d<rgba16float, write>;

struct TaaSettings {
    // x: weight of the current frame; y: gamma of the variance clip.
    blend: vec4<f32>,
};

@group(1) @binding(0) var<uniform> settings: TaaSettings;

fn to_ycocg(c: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(
        0.25 * c.r + 0.5 * c.g + 0.25 * c.b,
        0.5 * c.r - 0.5 * c.b,
        -0.25 * c.r + 0.5 * c.g - 0.25 * c.b,
    );
}

fn from_ycocg(c: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(c.x + c.y - c.z, c.x + c.z, c.x - c.y - c.z);
}

// Moves `history` toward the box centre until it is inside the box (clip, not clamp: keeps hue).
fn clip_to_box(history: vec3<f32>, low: vec3<f32>, high: vec3<f32>) -> vec3<f32> {
    let centre = 0.5 * (high + low);
    let extent = max(0.5 * (high - low), vec3<f32>(1e-5));
    let offset = history - centre;
    let units = abs(offset / extent);
    let largest = max(units.x, max(units.y, units.z));
    if (largest > 1.0) {
        return centre + offset / largest;
    }
    return history;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(resolved);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let pixel = vec2<i32>(id.xy);
    let last = vec2<i32>(size) - vec2<i32>(1);
    let current = textureLoad(scene, pixel, 0).rgb;
    var mean = vec3<f32>(0.0);
    var square = vec3<f32>(0.0);
    var low = vec3<f32>(1e30);
    var high = vec3<f32>(-1e30);
    var nearest_depth = 2.0;
    var nearest = pixel;
    for (var y = -1; y <= 1; y++) {
        for (var x = -1; x <= 1; x++) {
            let p = clamp(pixel + vec2<i32>(x, y), vec2<i32>(0), last);
            let c = to_ycocg(textureLoad(scene, p, 0).rgb);
            mean += c;
            square += c * c;
            low = min(low, c);
            high = max(high, c);
            let d = textureLoad(depth, p, 0);
            if (d < nearest_depth) {
                nearest_depth = d;
                nearest = p;
            }
        }
    }
    mean /= 9.0;
    let sigma = sqrt(max(square / 9.0 - mean * mean, vec3<f32>(0.0)));
    let gamma = settings.blend.y;
    let box_low = max(low, mean - gamma * sigma);
    let box_high = min(high, mean + gamma * sigma);
    let uv = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / vec2<f32>(size);
    let previous_uv = uv - textureLoad(velocity, nearest, 0).xy;
    let inside = all(previous_uv >= vec2<f32>(0.0)) && all(previous_uv <= vec2<f32>(1.0));
    var result = current;
    if (clock.history_valid != 0u && inside) {
        let reprojected = to_ycocg(textureSampleLevel(history, linear_clamp, previous_uv, 0.0).rgb);
        let clipped = from_ycocg(clip_to_box(reprojected, box_low, box_high));
        result = mix(clipped, current, settings.blend.x);
    }
    textureStore(resolved, id.xy, vec4<f32>(result, 1.0));
}
