// A 2x2 box filter from one mip to the next of one layer (pass-internal helper of probe_capture).
// The source is every layer of the mip above, the layer picked by the draw's instance: GL cannot
// sample a view of one layer of an array texture.

@group(0) @binding(0) var source: texture_2d_array<f32>;

struct Fullscreen {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) layer: u32,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32, @builtin(instance_index) layer: u32) -> Fullscreen {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return Fullscreen(vec4<f32>(uv * 2.0 - vec2<f32>(1.0), 0.0, 1.0), layer);
}

@fragment
fn fs_main(in: Fullscreen) -> @location(0) vec4<f32> {
    let base = vec2<i32>(floor(in.position.xy)) * 2;
    let l = in.layer;
    let a = textureLoad(source, base, l, 0) + textureLoad(source, base + vec2<i32>(1, 0), l, 0);
    let b = textureLoad(source, base + vec2<i32>(0, 1), l, 0) + textureLoad(source, base + vec2<i32>(1, 1), l, 0);
    return (a + b) * 0.25;
}
