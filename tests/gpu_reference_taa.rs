//! GPU tests of TAA's reference (small images, lavapipe): its `accumulate` mode converges and is
//! the plain frame without jitter, and the production filter's error against it falls as history
//! builds. The camera is static (tests/frames/doom_post.ron with `seconds_per_frame: 0.0`).

#[macro_use]
mod common;
mod post_references;

use common::assert_clean;
use fg_passes::Executor;
use fg_passes::Gpu;
use fg_passes::passes::clustered::readback::HdrImage;
use post_references::{executor, frame, hdr, refused, relative_l1};

const TAA_RESOLUTION: (u32, u32) = (160, 90);

/// TAA's output copied out of its History pair into `taa_out` (History copies cannot be read back).
const TAA_COPY: &str = r#"        Pass(
            name: "taa_copy",
            kind: "present",
            queue: AsyncCompute,
            reads: [(resource: "taa_history", usage: CopySrc)],
            writes: [(resource: "taa_out", usage: CopyDst)],
            side_effect: true,
        ),
        Pass(
            name: "bloom","#;

/// A second TAA, in accumulate mode, on its own History pair, copied into `reference_out`.
const TAA_REFERENCE: &str = r#"        Pass(
            name: "taa_reference",
            kind: "taa",
            queue: AsyncCompute,
            reads: [
                (resource: "hdr", usage: Sampled),
                (resource: "velocity", usage: Sampled),
                (resource: "depth", usage: Sampled),
                (resource: "reference_history", usage: Sampled, previous: true),
            ],
            writes: [(resource: "reference_history", usage: StorageWrite)],
            params: (mode: "accumulate"),
        ),
        Pass(
            name: "reference_copy",
            kind: "present",
            queue: AsyncCompute,
            reads: [(resource: "reference_history", usage: CopySrc)],
            writes: [(resource: "reference_out", usage: CopyDst)],
            side_effect: true,
        ),
        Pass(
            name: "bloom","#;

/// The TAA frame with jitter over `period` Halton positions (0: jitter off), `taa_params`, and
/// TAA's output in `taa_out`; with `reference`, the accumulated reference too, in
/// `reference_out`.
fn taa_frame(period: u32, taa_params: &str, reference: bool) -> String {
    let jitter = if period == 0 {
        "jitter: false".to_string()
    } else {
        format!("jitter: true, jitter_period: {period}")
    };
    let text = frame(
        TAA_RESOLUTION,
        &["hdr"],
        &[
            ("jitter: true", &jitter),
            (
                r#"kind: "taa","#,
                &format!(r#"kind: "taa", params: ({taa_params}),"#),
            ),
            (
                r#"        Texture(name: "bloom", "#,
                r#"        Texture(name: "taa_out", format: "rgba16float", lifetime: Imported),
        Texture(name: "bloom", "#,
            ),
            (
                r#"        Pass(
            name: "bloom","#,
                TAA_COPY,
            ),
        ],
    );
    if !reference {
        return text;
    }
    text.replacen(
        r#"        Texture(name: "bloom", "#,
        r#"        Texture(name: "reference_history", format: "rgba16float", lifetime: History),
        Texture(name: "reference_out", format: "rgba16float", lifetime: Imported),
        Texture(name: "bloom", "#,
        1,
    )
    .replacen(
        r#"        Pass(
            name: "bloom","#,
        TAA_REFERENCE,
        1,
    )
}

/// Runs frames one at a time, reading `output` after each frame count in `at`.
fn outputs(executor: &mut Executor, gpu: &Gpu, output: &str, at: &[u64]) -> Vec<HdrImage> {
    let mut images = Vec::new();
    for &frames in at {
        while executor.frames() < frames {
            executor.run_repetition(1);
        }
        images.push(hdr(gpu, executor, output));
    }
    images
}

/// `accumulate` is the running mean. Without jitter (every frame the same image) it is the
/// plain frame exactly. With jitter it is the mean of the frames it saw (each read back as it
/// was rendered, averaged on the CPU: within 2e-3, f16 rounding); doubling the frames averaged changes it less
/// and less (8 -> 16 -> 32 Halton samples); and whole repetitions of the schedule (two frames
/// in flight: 3 unrolled frames, the History pair swapped every other one) count frames as one
/// frame at a time does.
fn taa_accumulate_converges_and_without_jitter_is_the_plain_frame(gpu: &Gpu) {
    // Without jitter, in whole repetitions: the mean of eight equal frames is the frame.
    let mut plain = executor(gpu, &taa_frame(0, r#"mode: "accumulate""#, false));
    common::advance(&mut plain, 8);
    let (still, scene) = (hdr(gpu, &plain, "taa_out"), hdr(gpu, &plain, "hdr"));
    let differing = still
        .texels
        .iter()
        .zip(&scene.texels)
        .filter(|(a, b)| a[..3] != b[..3])
        .count();
    let worst = still
        .texels
        .iter()
        .zip(&scene.texels)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs() / b[c].abs().max(1e-3)))
        .fold(0.0f32, f32::max);
    eprintln!(
        "accumulate, jitter off, 8 frames: {differing} of {} pixels differ from the frame, \
         largest relative difference {worst:.2e}",
        scene.texels.len()
    );
    assert_eq!(
        differing, 0,
        "the mean of equal frames is not the frame (largest relative difference {worst})"
    );

    // With jitter, one frame at a time, each frame's input read back.
    let source = taa_frame(32, r#"mode: "accumulate""#, false);
    let mut jittered = executor(gpu, &source);
    let mut sum = vec![[0.0f64; 3]; scene.texels.len()];
    let mut means = Vec::new();
    let mut cpu_mean = None;
    for frame in 1..=32u64 {
        jittered.run_repetition(1);
        for (total, texel) in sum.iter_mut().zip(&hdr(gpu, &jittered, "hdr").texels) {
            for c in 0..3 {
                total[c] += f64::from(texel[c]);
            }
        }
        if [1, 8, 16, 32].contains(&frame) {
            means.push(hdr(gpu, &jittered, "taa_out"));
        }
        if frame == 32 {
            cpu_mean = Some(HdrImage {
                width: scene.width,
                height: scene.height,
                texels: sum
                    .iter()
                    .map(|t| {
                        [
                            (t[0] / 32.0) as f32,
                            (t[1] / 32.0) as f32,
                            (t[2] / 32.0) as f32,
                            1.0,
                        ]
                    })
                    .collect(),
            });
        }
    }
    let cpu_mean = cpu_mean.unwrap();
    let against_cpu = relative_l1(&means[3], &cpu_mean);

    let first_to_8 = relative_l1(&means[1], &means[0]);
    let step_8_16 = relative_l1(&means[2], &means[1]);
    let step_16_32 = relative_l1(&means[3], &means[2]);
    eprintln!(
        "accumulate, jitter on (relative mean abs difference): 32 frames vs their CPU mean \
         {against_cpu:.2e}; 1 vs 8 frames {first_to_8:.5}, 8 vs 16 {step_8_16:.5}, 16 vs 32 \
         {step_16_32:.5}"
    );
    assert!(
        against_cpu < 2e-3,
        "the accumulated image is not the mean of the frames: {against_cpu}"
    );
    assert!(
        first_to_8 > 1e-3,
        "jitter changed nothing (is the camera jittered?)"
    );
    assert!(
        step_16_32 < 0.02,
        "16 and 32 frames differ by {step_16_32} (bound 0.02)"
    );
    assert!(
        step_16_32 < 0.75 * step_8_16,
        "doubling the samples does not shrink the change: {step_8_16} then {step_16_32}"
    );

    // Whole repetitions (3 + 3 + 2 frames) give the 8-frame mean one frame at a time gave.
    let mut whole = executor(gpu, &source);
    common::advance(&mut whole, 8);
    let repetitions = relative_l1(&hdr(gpu, &whole, "taa_out"), &means[1]);
    eprintln!("accumulate, 8 frames in whole repetitions vs one at a time: {repetitions:.2e}");
    assert!(
        repetitions < 1e-5,
        "whole repetitions count frames differently: {repetitions}"
    );
    assert_clean(gpu);
}

/// The production TAA (`filter`, its default params) against the 32-frame accumulated reference,
/// both in one frame on the same jitter (32 positions): its error falls as its history fills,
/// and settles well below the first frames'.
fn taa_filter_error_against_the_accumulated_reference_falls_as_history_builds(gpu: &Gpu) {
    let at = [1, 2, 4, 8, 16];
    let mut executor = executor(gpu, &taa_frame(32, "", true));
    let filtered = outputs(&mut executor, gpu, "taa_out", &at);
    let reference = outputs(&mut executor, gpu, "reference_out", &[32]);
    let errors: Vec<f64> = filtered
        .iter()
        .map(|image| relative_l1(image, &reference[0]))
        .collect();
    eprintln!("TAA filter vs the 32-sample reference after {at:?} frames: {errors:.5?}");
    assert!(
        errors[4] < 0.8 * errors[0],
        "TAA's error does not fall: {errors:?}"
    );
    assert!(
        errors[3].max(errors[4]) < errors[0].min(errors[1]),
        "TAA's settled error is not below its first frames': {errors:?}"
    );
    assert_clean(gpu);
}

/// A misspelt mode and a jitter period of 0 are setup errors naming the pass.
fn taa_bad_modes_and_jitter_periods_are_refused(gpu: &Gpu) {
    let taa = refused(gpu, &taa_frame(8, r#"mode: "average""#, false));
    assert!(
        taa.contains("'taa'") && taa.contains("mode 'average'"),
        "{taa}"
    );
    let jitter = refused(
        gpu,
        &taa_frame(8, "", false).replace("jitter_period: 8", "jitter_period: 0"),
    );
    assert!(jitter.contains("jitter_period 0"), "{jitter}");
}

gpu_tests!(
    taa_accumulate_converges_and_without_jitter_is_the_plain_frame,
    taa_filter_error_against_the_accumulated_reference_falls_as_history_builds,
    taa_bad_modes_and_jitter_periods_are_refused,
);
