// Shared by the post and effects kinds (particle_light_atlas, particles, downsample, glass, taa,
// bloom, tonemap_upsample, ui_compose): their own @group(1) has one layout (passes/src/passes/post/mod.rs):
// binding 0 the pass's settings (declared by each shader), 1 the frame clock, 2 a linear clamp
// sampler, 3 the pass's storage data (declared by the shaders that have some), 4 the shadow
// lookup's comparison sampler (declared by particle_light_atlas, the one kind that has it).

struct FrameClock {
    // Frames since the run started.
    frame: u32,
    // 0 on the first frame, when no pass has written a History copy yet.
    history_valid: u32,
    // Seconds of animation time (particles): frame times the pass's step.
    seconds: f32,
    pad: u32,
    // Dynamic resolution: per axis the share of each full-size target the passes before TAA
    // render, from its top-left corner (1, 1 at full resolution; PassInputs::render_scale).
    render_scale: vec2<f32>,
    pad2: vec2<u32>,
};

// The texture uv of screen uv `uv` (0..1 over the rendered image) in a full-extent target of
// `size` texels, kept where bilinear taps read only texels the scaled frame wrote: the texels
// past its rectangle hold an older frame's or another resource's bytes. Identity at full resolution.
fn rendered_uv(uv: vec2<f32>, size: vec2<f32>) -> vec2<f32> {
    return min(uv * clock.render_scale, rendered_limit(size));
}

// The largest texture uv whose bilinear taps stay inside the rendered rectangle of a target of
// `size` texels (2, no limit, at full resolution, where clamp-to-edge already does it).
fn rendered_limit(size: vec2<f32>) -> vec2<f32> {
    let k = clock.render_scale;
    return select(vec2<f32>(2.0), (floor(size * k) - 1.0) / size, k < vec2<f32>(1.0));
}

@group(1) @binding(1) var<uniform> clock: FrameClock;
@group(1) @binding(2) var linear_clamp: sampler;

// A triangle covering the screen: vertices 0, 1, 2 at (-1,-1), (3,-1), (-1,3).
fn fullscreen_position(vertex: u32) -> vec4<f32> {
    let x = f32((vertex << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(vertex & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

fn luminance(c: vec3<f32>) -> f32 {
    return dot(c, vec3<f32>(0.2126, 0.7152, 0.0722));
}
