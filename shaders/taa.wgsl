// taa (kind `taa`, async compute): temporal anti-aliasing into the History pair `taa_history`.
// Last frame's copy is reprojected with the velocity of the nearest surface in the 3x3
// neighbourhood (so edges move with the foreground), clipped to the current neighbourhood's
// colour box in YCoCg (mean +- gamma sigma, inside min..max: the variance clip), and blended
// with the current frame. No valid history (the first frame, or a reprojection off screen):
// the current frame alone.
// Mode accumulate (the reference): the running mean of every frame since the run started, the
// history at the same pixel weighted n / (n + 1) on frame n (the clock's frame, from 0).

@group(0) @binding(0) var scene: texture_2d<f32>;
// Current minus previous screen position, uv units (prez).
@group(0) @binding(1) var velocity: texture_2d<f32>;
// Depth bound as an unfilterable float texture: GL cannot textureLoad a depth texture.
@group(0) @binding(2) var depth: texture_2d<f32>;
@group(0) @binding(3) var history: texture_2d<f32>;
@group(0) @binding(4) var resolved: texture_storage_2d<rgba16float, write>;

struct TaaSettings {
    // x: weight of the current frame; y: gamma of the variance clip; z: 1 accumulate, 0 filter.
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

// History fetched with a Catmull-Rom kernel in 5 bilinear taps (the corners of the 4x4 kernel
// dropped): bilinear history softens the image a little more every frame under motion.
fn sample_history(uv: vec2<f32>, size: vec2<f32>) -> vec3<f32> {
    let position = uv * size;
    let centre = floor(position - 0.5) + 0.5;
    let f = position - centre;
    let w0 = f * (-0.5 + f * (1.0 - 0.5 * f));
    let w1 = 1.0 + f * f * (-2.5 + 1.5 * f);
    let w2 = f * (0.5 + f * (2.0 - 1.5 * f));
    let w3 = f * f * (-0.5 + 0.5 * f);
    let w12 = w1 + w2;
    let texel = 1.0 / size;
    let p0 = (centre - 1.0) * texel;
    let p3 = (centre + 2.0) * texel;
    let p12 = (centre + w2 / w12) * texel;
    var sum = textureSampleLevel(history, linear_clamp, vec2<f32>(p12.x, p0.y), 0.0).rgb * (w12.x * w0.y);
    sum += textureSampleLevel(history, linear_clamp, vec2<f32>(p0.x, p12.y), 0.0).rgb * (w0.x * w12.y);
    sum += textureSampleLevel(history, linear_clamp, p12, 0.0).rgb * (w12.x * w12.y);
    sum += textureSampleLevel(history, linear_clamp, vec2<f32>(p3.x, p12.y), 0.0).rgb * (w3.x * w12.y);
    sum += textureSampleLevel(history, linear_clamp, vec2<f32>(p12.x, p3.y), 0.0).rgb * (w12.x * w3.y);
    let weight = w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    return max(sum / weight, vec3<f32>(0.0));
}

// `x` rounded to the nearest f16. The storage write's own conversion may truncate (lavapipe's
// does), which biases a running mean down by about half an f16 step per frame (0.5% after 32).
fn nearest_f16(x: f32) -> f32 {
    let bits = pack2x16float(vec2<f32>(x, 0.0)) & 0xffffu;
    let a = unpack2x16float(bits).x;
    // The next f16 away from zero: the other candidate when `a` was truncated.
    let b = unpack2x16float(bits + 1u).x;
    return select(a, b, abs(b - x) < abs(a - x));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(resolved);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    // Dynamic resolution: scene, velocity and depth hold the frame in their top-left `rect`
    // (render_scale of them); history and output are the full output. TAA is the upsample: the
    // current frame is read at this output pixel's screen uv, its neighbourhood around the
    // rendered pixel there, and the history stays full size, so frames of different scales
    // accumulate into one image. At full resolution `centre` is the pixel and nothing is resampled.
    let k = clock.render_scale;
    let upsampling = any(k < vec2<f32>(1.0));
    let rect = vec2<i32>(round(vec2<f32>(size) * k));
    let last = rect - vec2<i32>(1);
    let uv = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / vec2<f32>(size);
    var pixel = vec2<i32>(id.xy);
    var current = vec3<f32>(0.0);
    if (upsampling) {
        pixel = min(vec2<i32>(uv * vec2<f32>(rect)), last);
        let limit = (vec2<f32>(last)) / vec2<f32>(size);
        current = textureSampleLevel(scene, linear_clamp, min(uv * k, limit), 0.0).rgb;
    } else {
        current = textureLoad(scene, pixel, 0).rgb;
    }
    if (settings.blend.z > 0.5) {
        var mean = current;
        if (clock.history_valid != 0u) {
            let n = f32(clock.frame);
            mean = mix(textureLoad(history, vec2<i32>(id.xy), 0).rgb, current, 1.0 / (n + 1.0));
        }
        let rounded = vec3<f32>(nearest_f16(mean.r), nearest_f16(mean.g), nearest_f16(mean.b));
        textureStore(resolved, id.xy, vec4<f32>(rounded, 1.0));
        return;
    }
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
            let d = textureLoad(depth, p, 0).x;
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
    let previous_uv = uv - textureLoad(velocity, nearest, 0).xy;
    let inside = all(previous_uv >= vec2<f32>(0.0)) && all(previous_uv <= vec2<f32>(1.0));
    var result = current;
    if (clock.history_valid != 0u && inside) {
        let reprojected = to_ycocg(sample_history(previous_uv, vec2<f32>(size)));
        let clipped = from_ycocg(clip_to_box(reprojected, box_low, box_high));
        result = mix(clipped, current, settings.blend.x);
    }
    textureStore(resolved, id.xy, vec4<f32>(result, 1.0));
}
