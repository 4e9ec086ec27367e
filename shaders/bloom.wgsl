// bloom (kind `bloom`, async compute): bright pass and blur at quarter resolution in one dispatch.
// Each workgroup puts the bright pass of its 8x8 quarter-resolution texels and an apron of RADIUS
// into workgroup memory (each texel the average of 4 bilinear taps over its 4x4 full-resolution
// block, each tap soft-thresholded), then blurs them with a normalised Gaussian.
// Mode reference: each target texel is the Gaussian of `reference_sigma` source pixels (the
// chain's width, bloom.rs) over every source pixel's own bright pass, centred on the texel's
// centre, out to 4 sigma; outside the source is black and the weights are normalised over the
// whole kernel, as the chain's are.

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var bloom: texture_storage_2d<rgba16float, write>;

struct BloomSettings {
    // x: luminance threshold; y: Gaussian sigma in quarter-resolution texels; z: the reference's
    // sigma in source pixels; w: 1 reference, 0 chain.
    threshold: vec4<f32>,
};

@group(1) @binding(0) var<uniform> settings: BloomSettings;

const RADIUS: i32 = 4;
const TILE: i32 = 16; // 8 + 2 * RADIUS
var<workgroup> bright: array<vec3<f32>, 256>;

fn bright_pass(c: vec3<f32>) -> vec3<f32> {
    let l = luminance(c);
    return c * (max(l - settings.threshold.x, 0.0) / max(l, 1e-4));
}

// The full-resolution Gaussian at target texel `q` (mode reference).
fn reference(q: vec2<i32>, size: vec2<i32>) -> vec3<f32> {
    let dims = vec2<i32>(textureDimensions(source));
    let sigma = settings.threshold.z;
    let radius = i32(ceil(4.0 * sigma));
    let centre = (vec2<f32>(q) + 0.5) * vec2<f32>(dims) / vec2<f32>(size);
    let first = vec2<i32>(floor(centre)) - vec2<i32>(radius);
    var sum = vec3<f32>(0.0);
    var weights = 0.0;
    for (var y = 0; y <= 2 * radius; y++) {
        for (var x = 0; x <= 2 * radius; x++) {
            let p = first + vec2<i32>(x, y);
            let d = vec2<f32>(p) + 0.5 - centre;
            let w = exp(-dot(d, d) / (2.0 * sigma * sigma));
            weights += w;
            if (all(p >= vec2<i32>(0)) && all(p < dims)) {
                sum += bright_pass(textureLoad(source, p, 0).rgb) * w;
            }
        }
    }
    return sum / weights;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>,
        @builtin(workgroup_id) group: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(bloom));
    let full = vec2<f32>(textureDimensions(source));
    if (settings.threshold.w > 0.5) {
        if (all(vec2<i32>(id.xy) < size)) {
            textureStore(bloom, id.xy, vec4<f32>(reference(vec2<i32>(id.xy), size), 1.0));
        }
        return;
    }
    let origin = vec2<i32>(group.xy) * 8 - vec2<i32>(RADIUS);
    for (var k = i32(local.y * 8u + local.x); k < TILE * TILE; k += 64) {
        let q = origin + vec2<i32>(k % TILE, k / TILE);
        var sum = vec3<f32>(0.0);
        if (all(q >= vec2<i32>(0)) && all(q < size)) {
            // Taps at the corners shared by the 2x2 texel quads of the 4x4 block.
            let base = vec2<f32>(q) * full / vec2<f32>(size);
            let step = full / vec2<f32>(size) * 0.25;
            for (var t = 0; t < 4; t++) {
                let offset = vec2<f32>(f32(t % 2) * 2.0 + 1.0, f32(t / 2) * 2.0 + 1.0) * step;
                sum += bright_pass(textureSampleLevel(source, linear_clamp, (base + offset) / full, 0.0).rgb);
            }
        }
        bright[k] = sum * 0.25;
    }
    workgroupBarrier();
    if (i32(id.x) >= size.x || i32(id.y) >= size.y) {
        return;
    }
    let sigma = settings.threshold.y;
    var sum = vec3<f32>(0.0);
    var weights = 0.0;
    for (var y = -RADIUS; y <= RADIUS; y++) {
        for (var x = -RADIUS; x <= RADIUS; x++) {
            let w = exp(-f32(x * x + y * y) / (2.0 * sigma * sigma));
            let k = (i32(local.y) + RADIUS + y) * TILE + i32(local.x) + RADIUS + x;
            sum += bright[k] * w;
            weights += w;
        }
    }
    textureStore(bloom, id.xy, vec4<f32>(sum / weights, 1.0));
}
