// bloom (kind `bloom`, async compute): a bright-pass pyramid (passes/src/passes/post/bloom.rs).
// Levels are the kind's own textures, each half the size of the one above (level 0 is the
// target's size, half the source's): `down_first` bright-passes the source texel by texel and
// takes level 0 with the 13-tap filter, `down` takes each next level the same way, and `up` /
// `up_final` walk back, each level the running mean of its own downsample and a 3x3 tent of the
// level below, so level 0 is the mean of every level (a constant input stays that constant, and
// nothing overflows half floats). Outside a level is black, as it is in the reference.
// Level k's texel i covers texels 2i and 2i + 1 of level k - 1: the geometry bloom.rs's
// `level_sigmas` integrates.
// Mode reference (`rows_reference`, `columns_reference`): what the pyramid approximates, the mean
// over its levels of the Gaussian of that level's width over every source pixel's own bright
// pass, evaluated at the target's texel centres, separably (rows into the kind's array texture,
// one layer per level, then columns).

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var bloom: texture_storage_2d<rgba16float, write>;

struct BloomSettings {
    // x: luminance threshold; y: levels.
    threshold: vec4<f32>,
    // The reference's sigma of level k in source pixels: sigma[k / 4][k % 4].
    sigma: array<vec4<f32>, 2>,
};

@group(1) @binding(0) var<uniform> settings: BloomSettings;

// The pyramid's group: what one dispatch reads and writes.
struct Step {
    // x: how many levels the lower input already averages (0: the tent is not added).
    below: vec4<f32>,
};
// down: the level above; up: the mean of the levels below.
@group(2) @binding(0) var lower: texture_2d<f32>;
// up: this level's downsample.
@group(2) @binding(1) var same: texture_2d<f32>;
@group(2) @binding(2) var level_out: texture_storage_2d<rgba16float, write>;
@group(2) @binding(3) var<uniform> step: Step;
// The reference's rows, one layer per level.
@group(2) @binding(4) var rows_out: texture_storage_2d_array<rgba32float, write>;
@group(2) @binding(5) var rows_in: texture_2d_array<f32>;

const MAX_LEVELS: i32 = 8;

fn bright_pass(c: vec3<f32>) -> vec3<f32> {
    let l = luminance(c);
    return c * (max(l - settings.threshold.x, 0.0) / max(l, 1e-4));
}

fn bright_texel(p: vec2<i32>) -> vec3<f32> {
    if (any(p < vec2<i32>(0)) || any(p >= vec2<i32>(textureDimensions(source)))) {
        return vec3<f32>(0.0);
    }
    return bright_pass(textureLoad(source, p, 0).rgb);
}

// The share of a bilinear tap at `p` (texel-edge coordinates of a `dims` level) that falls
// inside the level: with clamp-to-edge sampling, this makes the outside black.
fn inside(p: vec2<f32>, dims: vec2<f32>) -> f32 {
    let share = saturate(p + 0.5) * saturate(dims - p + 0.5);
    return share.x * share.y;
}

fn lower_tap(p: vec2<f32>) -> vec3<f32> {
    let dims = vec2<f32>(textureDimensions(lower));
    return textureSampleLevel(lower, linear_clamp, p / dims, 0.0).rgb * inside(p, dims);
}

// The 13-tap filter (as shaders/downsample.wgsl): a 4x4 box-tent as four overlapping boxes
// around a centre box, its taps at texel corners `c` + offset.
fn thirteen(a: vec3<f32>, b: vec3<f32>, c: vec3<f32>, d: vec3<f32>, e: vec3<f32>, f: vec3<f32>,
            g: vec3<f32>, h: vec3<f32>, i: vec3<f32>, j: vec3<f32>, k: vec3<f32>, l: vec3<f32>,
            m: vec3<f32>) -> vec3<f32> {
    return e * 0.125 + (a + c + g + i) * 0.03125 + (b + d + f + h) * 0.0625 + (j + k + l + m) * 0.125;
}

// Level 0 from the source: texel i's centre is source corner 2 i + 1. The 13 taps at corners
// average the 4 texels around each, so the filter is a 6x6 footprint of texels read once each:
// the centre box's weight (1/32 on the middle 4x4) plus the four corner boxes' (1/128 on each
// 4x4 corner), `box` and `corners` per axis.
@compute @workgroup_size(8, 8)
fn down_first(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(level_out);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let c = vec2<i32>(id.xy) * 2 + vec2<i32>(1);
    var sum = vec3<f32>(0.0);
    for (var dy = -3; dy <= 2; dy++) {
        for (var dx = -3; dx <= 2; dx++) {
            let d = vec2<i32>(dx, dy);
            let box = vec2<f32>(select(vec2<f32>(0.0), vec2<f32>(1.0), d >= vec2<i32>(-2) & d <= vec2<i32>(1)));
            let corners = vec2<f32>(select(vec2<f32>(0.0), vec2<f32>(1.0), d <= vec2<i32>(0)))
                + vec2<f32>(select(vec2<f32>(0.0), vec2<f32>(1.0), d >= vec2<i32>(-1)));
            let w = box.x * box.y / 32.0 + corners.x * corners.y / 128.0;
            sum += bright_texel(c + d) * w;
        }
    }
    textureStore(level_out, id.xy, vec4<f32>(sum, 1.0));
}

// Level k from level k - 1 (`lower`), by bilinear taps at its texel corners.
@compute @workgroup_size(8, 8)
fn down(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(level_out);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let c = vec2<f32>(id.xy) * 2.0 + vec2<f32>(1.0);
    let sum = thirteen(
        lower_tap(c + vec2<f32>(-2.0, -2.0)), lower_tap(c + vec2<f32>(0.0, -2.0)),
        lower_tap(c + vec2<f32>(2.0, -2.0)), lower_tap(c + vec2<f32>(-2.0, 0.0)), lower_tap(c),
        lower_tap(c + vec2<f32>(2.0, 0.0)), lower_tap(c + vec2<f32>(-2.0, 2.0)),
        lower_tap(c + vec2<f32>(0.0, 2.0)), lower_tap(c + vec2<f32>(2.0, 2.0)),
        lower_tap(c + vec2<f32>(-1.0, -1.0)), lower_tap(c + vec2<f32>(1.0, -1.0)),
        lower_tap(c + vec2<f32>(-1.0, 1.0)), lower_tap(c + vec2<f32>(1.0, 1.0)));
    textureStore(level_out, id.xy, vec4<f32>(sum, 1.0));
}

// This level's downsample and the 3x3 tent (1 2 1, one lower texel apart) of the levels below,
// weighted by how many levels each stands for.
fn up_value(id: vec2<u32>) -> vec3<f32> {
    let own = textureLoad(same, id, 0).rgb;
    let below = step.below.x;
    if (below < 0.5) {
        return own;
    }
    let p = (vec2<f32>(id) + 0.5) * 0.5;
    var tent = vec3<f32>(0.0);
    for (var y = -1; y <= 1; y++) {
        for (var x = -1; x <= 1; x++) {
            let w = f32((2 - abs(x)) * (2 - abs(y))) / 16.0;
            tent += lower_tap(p + vec2<f32>(f32(x), f32(y))) * w;
        }
    }
    return (own + below * tent) / (below + 1.0);
}

@compute @workgroup_size(8, 8)
fn up(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(level_out);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    textureStore(level_out, id.xy, vec4<f32>(up_value(id.xy), 1.0));
}

// Level 0, into the target.
@compute @workgroup_size(8, 8)
fn up_final(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(bloom);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    textureStore(bloom, id.xy, vec4<f32>(up_value(id.xy), 1.0));
}

// ------------------------------------------------------------------------------------ reference

fn level_sigma(k: i32) -> f32 {
    return settings.sigma[k / 4][k % 4];
}

fn gauss(d: f32, sigma: f32) -> f32 {
    return exp(-d * d / (2.0 * sigma * sigma));
}

// The Gaussian's taps are source pixels out to 4 sigma from the one holding `centre`.
fn radius_of(sigma: f32) -> i32 {
    return i32(ceil(4.0 * sigma));
}

// The weight of the whole window around `centre` along one axis, outside the source included
// (black there), so a level's kernel is normalised as the pyramid's filters are.
fn window_weight(centre: f32, sigma: f32) -> f32 {
    let radius = radius_of(sigma);
    var total = 0.0;
    for (var x = i32(floor(centre)) - radius; x <= i32(floor(centre)) + radius; x++) {
        total += gauss(f32(x) + 0.5 - centre, sigma);
    }
    return total;
}

// Row sums: at target column x's centre, over source row y, for level z.
@compute @workgroup_size(8, 8)
fn rows_reference(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(rows_out);
    let k = i32(id.z);
    if (id.x >= size.x || id.y >= size.y || k >= i32(settings.threshold.y)) {
        return;
    }
    let dims = vec2<i32>(textureDimensions(source));
    let centre = (f32(id.x) + 0.5) * f32(dims.x) / f32(size.x);
    let sigma = level_sigma(k);
    let first = i32(floor(centre)) - radius_of(sigma);
    var sum = vec3<f32>(0.0);
    for (var x = max(first, 0); x <= min(first + 2 * radius_of(sigma), dims.x - 1); x++) {
        sum += bright_texel(vec2<i32>(x, i32(id.y))) * gauss(f32(x) + 0.5 - centre, sigma);
    }
    textureStore(rows_out, id.xy, k, vec4<f32>(sum / window_weight(centre, sigma), 1.0));
}

// Column sums of the rows, level by level, averaged over the levels.
@compute @workgroup_size(8, 8)
fn columns_reference(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(bloom);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let rows = i32(textureDimensions(rows_in).y);
    let centre = (f32(id.y) + 0.5) * f32(rows) / f32(size.y);
    let levels = i32(settings.threshold.y);
    var glow = vec3<f32>(0.0);
    for (var k = 0; k < min(levels, MAX_LEVELS); k++) {
        let sigma = level_sigma(k);
        let first = i32(floor(centre)) - radius_of(sigma);
        var sum = vec3<f32>(0.0);
        for (var y = max(first, 0); y <= min(first + 2 * radius_of(sigma), rows - 1); y++) {
            sum += textureLoad(rows_in, vec2<i32>(i32(id.x), y), k, 0).rgb
                * gauss(f32(y) + 0.5 - centre, sigma);
        }
        glow += sum / window_weight(centre, sigma);
    }
    textureStore(bloom, id.xy, vec4<f32>(glow / f32(levels), 1.0));
}
