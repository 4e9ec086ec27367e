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
};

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
