//! GPU test of a History resource: a TAA-like pass that blends last frame's copy of a ping-pong
//! pair toward a target, so every frame's image differs from the last in a known way. It runs
//! the pair through whole repetitions, partial ones and one frame at a time (as `--watch` does),
//! with the schedule unrolled to an even and an odd number of frames.

#[macro_use]
mod common;

use common::assert_clean;
use fg_graph::desc::Usage;
use fg_passes::{Executor, Gpu, Kind, Pass, Registry, SetupContext, SetupError};

const FRAME: &str = include_str!("frames/history_gpu.ron");

/// `accumulate`: accum = mix(previous accum, target, alpha).
const ACCUMULATE: &str = r#"
@group(0) @binding(0) var previous: texture_2d<f32>;
@group(0) @binding(1) var accum: texture_storage_2d<rgba8unorm, write>;

struct Settings {
    goal: vec4<f32>,
    alpha: f32,
};
@group(1) @binding(0) var<uniform> settings: Settings;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(accum);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let last = textureLoad(previous, id.xy, 0);
    textureStore(accum, id.xy, vec4<f32>(mix(last.rgb, settings.goal.rgb, settings.alpha), 1.0));
}
"#;

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Params {
    target: (f32, f32, f32),
    alpha: f32,
}

fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let (r, g, b) = params.target;
    // The WGSL `Settings`: vec4 target, f32 alpha, padded to 32 bytes.
    let settings: Vec<u8> = [r, g, b, 1.0, params.alpha, 0.0, 0.0, 0.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    fg_passes::passes::storage_target_compute(ctx, &settings)
}

fn registry() -> Registry {
    let mut registry = Registry::builtin();
    registry.register(Kind {
        name: "accumulate",
        shader: vec![ACCUMULATE],
        create,
        internal_usages: &[],
        decl: None,
    });
    registry
}

/// What the backbuffer's red and green hold after `frames` frames (8-bit), before rounding.
fn expected(frames: u64) -> [f64; 2] {
    let kept = 0.75f64.powi(frames as i32);
    [255.0 * (1.0 - kept), 127.5 * (1.0 - kept)]
}

/// Runs `steps` (frames per `run_repetition` call), reading the backbuffer after each, and
/// checks every pixel against the blend after that many frames.
fn drive(gpu: &Gpu, frames_in_flight: u32, steps: &[u32]) {
    let source = FRAME.replace(
        "frames_in_flight: 1",
        &format!("frames_in_flight: {frames_in_flight}"),
    );
    let compiled =
        fg_graph::compile_source("tests/frames/history_gpu.ron", &source, &Default::default())
            .expect("history frame compiles");
    let mut executor = Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &registry(),
        &Default::default(),
    )
    .expect("history frame sets up");
    let mut last_red = 0u8;
    for &step in steps {
        let ran = executor.run_repetition(step).frames;
        assert!(ran >= 1);
        let frames = executor.frames();
        let image = executor.read_output("backbuffer").unwrap();
        assert_eq!((image.width, image.height), (64, 64));
        let [red, green] = expected(frames);
        let first = &image.pixels[..4];
        let context = format!(
            "frames_in_flight {frames_in_flight} (schedule of {} frames), steps {steps:?}, after {frames} frames: pixel {first:?}, expected red {red:.1} green {green:.1}",
            compiled.schedule.frames
        );
        // 8-bit storage rounds each frame; the blend shrinks earlier errors by 3/4 a frame.
        assert!((first[0] as f64 - red).abs() <= 2.5, "{context}");
        assert!((first[1] as f64 - green).abs() <= 2.5, "{context}");
        assert_eq!((first[2], first[3]), (0, 255), "{context}");
        assert!(
            first[0] > last_red,
            "the image did not change from frame to frame: {context}"
        );
        last_red = first[0];
        assert!(
            image.pixels.chunks_exact(4).all(|p| p == first),
            "pixels differ within a frame: {context}"
        );
    }
}

fn history_pair_ping_pongs_frame_to_frame(gpu: &Gpu) {
    // frames_in_flight 1: the schedule unrolls 2 frames; 2: 3 frames (odd, so whole repetitions
    // alternate which copy is which). Steps mix whole, partial and single-frame repetitions.
    for frames_in_flight in [1, 2] {
        drive(gpu, frames_in_flight, &[1, 1, 1, 1, 1]);
        drive(gpu, frames_in_flight, &[3, 2, 1, 3]);
    }
    assert_clean(gpu);
}

gpu_tests!(history_pair_ping_pongs_frame_to_frame,);
