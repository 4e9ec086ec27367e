//! GPU tests of dynamic resolution on frames/doom.ron (small images, lavapipe): at scale 1 the
//! frame is bit for bit the one an executor that never changed scale renders; at 0.5 it has
//! no NaN or Inf, stays within a FLIP bound of the native frame, and the passes before TAA take
//! less GPU time (measured and printed, not asserted: lavapipe shares the machine's cores);
//! switching the scale every frame for 16 frames then holding 1 converges back to the native
//! image; with transients clobbered a scaled frame is unchanged. Without an adapter they fail, saying how to get one, unless FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use common::assert_clean;
use fg_graph::schedule::InstanceCopy;
use fg_passes::passes::clustered::readback::read_hdr_instance;
use fg_passes::{ExecOptions, Executor, Gpu, RgbaImage, SceneClock};

const DOOM: &str = include_str!("../frames/doom.ron");
const RESOLUTION: (u32, u32) = (160, 90);

/// The passes before TAA (the ones that render the scaled rectangle), by graph name.
const SCENE_PASSES: &[&str] = &[
    "prez",
    "opaque",
    "ssao",
    "ssr",
    "composite",
    "particles",
    "glass_blur0",
    "glass_blur1",
    "glass_blur2",
    "glass_blur3",
    "glass",
];

/// Mean FLIP allowed between the frame at scale 0.5 (TAA upsampling half-size frames) and the
/// native one after the same 8 frames: the upsampled frame is softer. Measured 0.085 on
/// lavapipe (Mesa 22.3, 160x90).
const HALF_SCALE_FLIP: f32 = 0.12;

/// Mean FLIP allowed between the native frame and one that switched scale every frame for 16
/// frames and then held 1 for 24 (TAA's blend 0.2 leaves 0.8^24, 0.5%, of the history from
/// before). Measured 0.0021 on lavapipe (0.059 right after the switching frames).
const CONVERGED_FLIP: f32 = 0.005;

fn source() -> String {
    let source = DOOM.replace(
        "resolution: (1920, 1080)",
        &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
    );
    assert_ne!(source, DOOM, "doom.ron's resolution line moved");
    source
}

fn executor(gpu: &Gpu, exec: ExecOptions) -> Executor {
    common::executor(
        gpu,
        "frames/doom.ron",
        &source(),
        &Default::default(),
        &exec,
    )
}

/// Every texel of both copies of TAA's history finite (a NaN would spread from frame to frame).
fn assert_history_finite(gpu: &Gpu, executor: &Executor, when: &str) {
    for copy in 0..2 {
        let history =
            read_hdr_instance(gpu, executor, "taa_history", InstanceCopy::History(copy)).unwrap();
        let bad = history
            .texels
            .iter()
            .filter(|t| t.iter().any(|c| !c.is_finite()))
            .count();
        assert_eq!(
            bad, 0,
            "{when}: {bad} texels of taa_history[{copy}] not finite"
        );
        let lit = history
            .texels
            .iter()
            .filter(|t| t[0] + t[1] + t[2] > 0.01)
            .count();
        assert!(
            lit > history.texels.len() / 2,
            "{when}: taa_history[{copy}] is mostly black ({lit} lit texels): not the frame"
        );
    }
}

/// GPU ms of the passes in `names` in the repetition, summed (None without timestamps).
fn gpu_ms_of(
    executor: &Executor,
    repetition: &fg_passes::Repetition,
    names: &[&str],
) -> Option<f64> {
    let mut total = 0.0;
    for (s, submission) in executor.schedule.submissions.iter().enumerate() {
        let ran = submission.frame < repetition.frames;
        if ran && names.contains(&executor.graph.pass(submission.pass).name.as_str()) {
            total += repetition.gpu_ms.get(s).copied().flatten()?;
        }
    }
    Some(total)
}

/// Runs `frames` frames one repetition of one frame at a time, at `scale(frame)`; returns the
/// GPU ms of the scene passes and of TAA summed over every frame but the first.
fn run_frames(executor: &mut Executor, frames: u32, scale: impl Fn(u32) -> f32) -> (f64, f64) {
    let (mut scene, mut taa) = (0.0, 0.0);
    for frame in 0..frames {
        executor.set_scale(scale(frame));
        let repetition = executor.run_repetition(1);
        assert_eq!(repetition.frames, 1);
        if frame > 0 {
            scene += gpu_ms_of(executor, &repetition, SCENE_PASSES).unwrap_or(f64::NAN);
            taa += gpu_ms_of(executor, &repetition, &["taa"]).unwrap_or(f64::NAN);
        }
    }
    (scene, taa)
}

fn backbuffer(executor: &Executor) -> RgbaImage {
    executor.read_output("backbuffer").unwrap()
}

/// An executor that ran frames at 0.5 and 0.75, restarted at scale 1, renders the very pixels of
/// one that never left 1: nothing of the scaled frames (viewports, view uniform, TAA's
/// upsample) survives into a frame at full resolution, and full resolution takes the old path
/// bit for bit (the default frame's reference is unchanged).
fn scale_one_is_bit_identical_to_the_frame_without_it(gpu: &Gpu) {
    let mut plain = executor(gpu, ExecOptions::default());
    run_frames(&mut plain, 4, |_| 1.0);
    let mut scaled = executor(
        gpu,
        ExecOptions {
            scale: 0.5,
            ..Default::default()
        },
    );
    run_frames(&mut scaled, 3, |f| if f == 1 { 0.75 } else { 0.5 });
    scaled.restart(SceneClock::default());
    run_frames(&mut scaled, 4, |_| 1.0);
    let (a, b) = (backbuffer(&plain), backbuffer(&scaled));
    assert!(
        a == b,
        "scale 1 after scaled frames differs from the plain frame (mean FLIP {})",
        a.flip_mean(&b).unwrap()
    );
    assert_clean(gpu);
}

/// At 0.5 (80x45 of the 160x90 output) TAA upsamples: no NaN or Inf, the image within
/// [`HALF_SCALE_FLIP`] of native, and the scene passes' GPU time (printed) below native's.
fn half_scale_is_finite_close_to_native_and_cheaper(gpu: &Gpu) {
    let frames = 8;
    let mut native = executor(gpu, ExecOptions::default());
    let (native_scene, native_taa) = run_frames(&mut native, frames, |_| 1.0);
    let mut half = executor(gpu, ExecOptions::default());
    let (half_scene, half_taa) = run_frames(&mut half, frames, |_| 0.5);
    assert_eq!(half.render_scale(), [0.5, 0.5]);
    assert_history_finite(gpu, &half, "scale 0.5");
    let flip = backbuffer(&half).flip_mean(&backbuffer(&native)).unwrap();
    let steady = (frames - 1) as f64;
    eprintln!(
        "scale 0.5 at {}x{}: mean FLIP {flip:.4} against native; scene passes {:.3} ms/frame (native {:.3}), taa {:.3} ms/frame (native {:.3})",
        RESOLUTION.0,
        RESOLUTION.1,
        half_scene / steady,
        native_scene / steady,
        half_taa / steady,
        native_taa / steady
    );
    assert!(
        flip < HALF_SCALE_FLIP,
        "scale 0.5: mean FLIP {flip} against native (bound {HALF_SCALE_FLIP})"
    );
    assert_clean(gpu);
}

/// On a held camera, 16 frames each at another scale in [0.5, 1] then 24 at 1 end within
/// [`CONVERGED_FLIP`] of 40 native frames: TAA's full-size history takes every scale's samples
/// and lets go of them as a run at one scale does, and no frame leaves a NaN or Inf.
fn switching_scale_every_frame_converges_back_to_native(gpu: &Gpu) {
    let held = ExecOptions {
        scene_clock: SceneClock::Held { at: 0 },
        ..Default::default()
    };
    let (switching, settle) = (16, 24);
    let mut native = executor(gpu, held);
    run_frames(&mut native, switching + settle, |_| 1.0);
    let mut switched = executor(gpu, held);
    // 1, 0.5, 0.9, 0.6, 0.8, 0.7, ...: every frame another size, both ends included.
    let scale = |f: u32| {
        if f.is_multiple_of(2) {
            1.0 - 0.1 * (f / 2 % 6) as f32
        } else {
            0.5 + 0.1 * (f / 2 % 6) as f32
        }
    };
    run_frames(&mut switched, switching, scale);
    assert_history_finite(gpu, &switched, "after switching");
    let after_switching = backbuffer(&switched)
        .flip_mean(&backbuffer(&native))
        .unwrap();
    run_frames(&mut switched, settle, |_| 1.0);
    assert_history_finite(gpu, &switched, "after settling");
    let flip = backbuffer(&switched)
        .flip_mean(&backbuffer(&native))
        .unwrap();
    eprintln!(
        "switching scale for {switching} frames: mean FLIP {after_switching:.4} against native; after {settle} more at 1: {flip:.4}"
    );
    assert!(
        flip < CONVERGED_FLIP,
        "after {settle} frames at 1: mean FLIP {flip} against native (bound {CONVERGED_FLIP})"
    );
    assert_clean(gpu);
}

/// At 0.5 and 0.73 with every transient filled with NaN or magenta when acquired (`clobber`),
/// the frame is the very frame rendered without: no pass reads memory nothing wrote this frame.
/// (The part of a target past the rendered rectangle is defined where its pass clears the
/// whole attachment; the clamps of `rendered_uv` keep bilinear taps off it, which this test
/// does not see: a tap of a cleared texel is defined.)
fn scaled_frames_read_no_undefined_memory(gpu: &Gpu) {
    // 0.73: 117x66 of 160x90, so the half-size targets' rectangles end inside a texel.
    for scale in [0.5, 0.73] {
        let image = |clobber: bool| {
            let mut executor = executor(
                gpu,
                ExecOptions {
                    clobber,
                    scale,
                    ..Default::default()
                },
            );
            run_frames(&mut executor, 3, |_| scale);
            backbuffer(&executor)
        };
        let (plain, clobbered) = (image(false), image(true));
        assert!(
            plain == clobbered,
            "clobbered transients changed the frame at scale {scale}: a pass reads memory nothing wrote (mean FLIP {})",
            plain.flip_mean(&clobbered).unwrap()
        );
    }
    assert_clean(gpu);
}

gpu_tests!(
    scale_one_is_bit_identical_to_the_frame_without_it,
    scaled_frames_read_no_undefined_memory,
    half_scale_is_finite_close_to_native_and_cheaper,
    switching_scale_every_frame_converges_back_to_native,
);
