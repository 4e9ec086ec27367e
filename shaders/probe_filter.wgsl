// The probes' roughness mips (pass-internal helper of probe_capture), one draw per target layer
// of one mip, the layer picked by the draw's instance (GL cannot sample a view of one layer of
// an array texture, so the source is every layer). Needs cube_faces.wgsl before it.
// - mode 0, box (production): a 2x2 box filter of the mip above.
// - mode 1, ggx (the reference): Karis' split-sum prefilter of mip 0 with N = V = R, the GGX lobe
//   of the mip's roughness importance-sampled at `samples` Hammersley points, each weighted by
//   N.L. One code path: the mode is a uniform.

@group(0) @binding(0) var source: texture_2d_array<f32>;
@group(0) @binding(1) var<uniform> settings: FilterSettings;
@group(0) @binding(2) var source_sampler: sampler;

struct FilterSettings {
    // 0 box, 1 ggx.
    mode: u32,
    samples: u32,
    // GGX roughness of the target mip (alpha = roughness^2, as ggx_lambert in lighting.wgsl).
    roughness: f32,
    // Target mip size in texels.
    size: f32,
};

struct Fullscreen {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) layer: u32,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32, @builtin(instance_index) layer: u32) -> Fullscreen {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return Fullscreen(vec4<f32>(uv * 2.0 - vec2<f32>(1.0), 0.0, 1.0), layer);
}

fn box_filter(position: vec2<f32>, l: u32) -> vec4<f32> {
    let base = vec2<i32>(floor(position)) * 2;
    let a = textureLoad(source, base, l, 0) + textureLoad(source, base + vec2<i32>(1, 0), l, 0);
    let b = textureLoad(source, base + vec2<i32>(0, 1), l, 0) + textureLoad(source, base + vec2<i32>(1, 1), l, 0);
    return (a + b) * 0.25;
}

// The fixed low-discrepancy sequence: point i of n.
fn hammersley(i: u32, n: u32) -> vec2<f32> {
    return vec2<f32>(f32(i) / f32(n), f32(reverseBits(i)) * 2.3283064365386963e-10);
}

// A half vector of the GGX lobe of `alpha` around n, for the uniform point xi.
fn importance_sample_ggx(xi: vec2<f32>, alpha: f32, n: vec3<f32>) -> vec3<f32> {
    let phi = 6.2831853 * xi.x;
    let cos_theta = sqrt((1.0 - xi.y) / (1.0 + (alpha * alpha - 1.0) * xi.y));
    let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
    let h = vec3<f32>(sin_theta * cos(phi), sin_theta * sin(phi), cos_theta);
    let up = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    let tx = normalize(cross(up, n));
    let ty = cross(n, tx);
    return tx * h.x + ty * h.y + n * h.z;
}

fn ggx_prefilter(position: vec2<f32>, l: u32) -> vec4<f32> {
    let probe_base = l - l % 6u;
    let uv = position / settings.size;
    let n = cube_face_direction(l % 6u, uv);
    let alpha = max(settings.roughness * settings.roughness, 2e-3);
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var i = 0u; i < settings.samples; i++) {
        let h = importance_sample_ggx(hammersley(i, settings.samples), alpha, n);
        let dir = 2.0 * dot(n, h) * h - n;
        let n_dot_l = dot(n, dir);
        if (n_dot_l > 0.0) {
            let coords = cube_face_sample_coords(dir);
            sum += textureSampleLevel(source, source_sampler, coords.xy, probe_base + u32(coords.z), 0.0).rgb * n_dot_l;
            weight += n_dot_l;
        }
    }
    return vec4<f32>(sum / max(weight, 1e-6), 1.0);
}

@fragment
fn fs_main(in: Fullscreen) -> @location(0) vec4<f32> {
    if (settings.mode == 1u) {
        return ggx_prefilter(in.position.xy, in.layer);
    }
    return box_filter(in.position.xy, in.layer);
}
