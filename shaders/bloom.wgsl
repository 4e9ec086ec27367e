// bloom (kind `bloom`, async compute): bright pass and blur at quarter resolution in one dispatch.
// Each workgroup puts the bright pass of its 8x8 quarter-resolution texels and an apron of RADIUS
// into workgroup memory (each texel the average of 4 bilinear taps over its 4x4 full-resolution
// block, each tap soft-thresholded), then blurs them with a normalised Gaussian.
// Mode reference: each target texel is the Gaussian of `reference_sigma` source pixels (the
// chain's width, bloom.rs) over every source pixel's own bright pass, centred on the texel's
// centre, out to 4 sigma (separably, below); outside the source is black and the weights are
// normalised over the whole kernel, as the chain's are.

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

fn reference_weight(d: f32) -> f32 {
    let sigma = settings.threshold.z;
    return exp(-d * d / (2.0 * sigma * sigma));
}

// The weight of the kernel's window (2 radius + 1 taps) around `centre` along one axis.
fn window_weight(centre: f32, radius: i32) -> f32 {
    var total = 0.0;
    for (var x = i32(floor(centre)) - radius; x <= i32(floor(centre)) + radius; x++) {
        total += reference_weight(f32(x) + 0.5 - centre);
    }
    return total;
}

// Mode reference, separably (the Gaussian is a product of two 1D ones, so this is the same sum
// as every tap of the square window, in 2 (2 r + 1) reads a texel instead of (2 r + 1)^2): the
// workgroup's 8 x 8 target texels need, for every source row their windows cover, the
// horizontal sums at their 8 column centres. Those are made 32 rows at a time in `bright`,
// and each invocation adds the rows of its own window with their vertical weights.
fn reference(q: vec2<i32>, local: vec2<i32>, tile: vec2<i32>, size: vec2<i32>) -> vec3<f32> {
    let dims = vec2<i32>(textureDimensions(source));
    let radius = i32(ceil(4.0 * settings.threshold.z));
    let scale = vec2<f32>(dims) / vec2<f32>(size);
    let centre = (vec2<f32>(q) + 0.5) * scale;
    let rows_from = i32(floor((f32(tile.y) + 0.5) * scale.y)) - radius;
    let rows_to = i32(floor((f32(tile.y + 7) + 0.5) * scale.y)) + radius;
    let mine_from = i32(floor(centre.y)) - radius;
    let mine_to = i32(floor(centre.y)) + radius;
    // A count of chunks that depends on uniform values only, so every invocation meets every
    // barrier: enough for any tile's rows.
    let chunks = (i32(ceil(7.0 * scale.y)) + 2 * radius + 2 + 31) / 32;
    var sum = vec3<f32>(0.0);
    for (var c = 0; c < chunks; c++) {
        let chunk = rows_from + 32 * c;
        for (var k = local.y * 8 + local.x; k < 256; k += 64) {
            let row = chunk + k / 8;
            let column = (f32(tile.x + k % 8) + 0.5) * scale.x;
            var h = vec3<f32>(0.0);
            if (row >= 0 && row < dims.y && row <= rows_to) {
                let first = i32(floor(column)) - radius;
                for (var x = max(first, 0); x <= min(first + 2 * radius, dims.x - 1); x++) {
                    let texel = bright_pass(textureLoad(source, vec2<i32>(x, row), 0).rgb);
                    h += texel * reference_weight(f32(x) + 0.5 - column);
                }
            }
            bright[k] = h;
        }
        workgroupBarrier();
        for (var row = max(chunk, mine_from); row <= min(chunk + 31, mine_to); row++) {
            sum += bright[(row - chunk) * 8 + local.x] * reference_weight(f32(row) + 0.5 - centre.y);
        }
        workgroupBarrier();
    }
    // Normalised over the whole window, outside the source included (black there), as the
    // chain's Gaussian is.
    return sum / (window_weight(centre.x, radius) * window_weight(centre.y, radius));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>,
        @builtin(workgroup_id) group: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(bloom));
    let full = vec2<f32>(textureDimensions(source));
    if (settings.threshold.w > 0.5) {
        let glow = reference(vec2<i32>(id.xy), vec2<i32>(local.xy), vec2<i32>(group.xy) * 8, size);
        if (all(vec2<i32>(id.xy) < size)) {
            textureStore(bloom, id.xy, vec4<f32>(glow, 1.0));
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
