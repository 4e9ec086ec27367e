//! GPU tests of the post passes' references (small images, lavapipe): TAA's `accumulate` mode,
//! bloom's `reference` mode and glass's `blur: "reference"`. Each reference is checked on its
//! own (it converges, or it is the analytic Gaussian of a lone bright texel) and against the
//! production approximation it stands for (the same width; the error it measures). The camera is
//! static (tests/frames/doom_post.ron with the scene's `seconds_per_frame: 0.0`); single bright
//! texels come from a `spots` kind registered here.

#[macro_use]
mod common;

use common::assert_clean;
use fg_graph::desc::Usage;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::passes::post::bloom::level_sigmas;
use fg_passes::{Executor, Gpu, Kind, Pass, Registry, SetupContext, SetupError};

const FRAME: &str = include_str!("frames/doom_post.ron");
const SCENE_FILE: &str = "scene/scenes/doom_room.ron";

/// `spots`: `fill` (black by default), with up to four texels of value `value` (in every channel).
const SPOTS: &str = r#"
@group(0) @binding(0) var dst: texture_storage_2d<rgba16float, write>;

struct Spots {
    at: array<vec4<f32>, 4>, // xy: the texel; z: 1 when used
    value: vec4<f32>,
};
@group(1) @binding(0) var<uniform> spots: Spots;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    var c = spots.value.y;
    for (var k = 0; k < 4; k++) {
        let s = spots.at[k];
        if (s.z > 0.5 && u32(s.x) == id.x && u32(s.y) == id.y) {
            c = spots.value.x;
        }
    }
    textureStore(dst, id.xy, vec4<f32>(c, c, c, 1.0));
}
"#;

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SpotParams {
    at: Vec<(u32, u32)>,
    value: f32,
    /// Every other texel's value.
    #[serde(default)]
    fill: f32,
}

fn create_spots(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: SpotParams = ctx.params()?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let mut settings = [0.0f32; 20];
    for (k, (x, y)) in params.at.iter().take(4).enumerate() {
        settings[4 * k..4 * k + 3].copy_from_slice(&[*x as f32, *y as f32, 1.0]);
    }
    settings[16] = params.value;
    settings[17] = params.fill;
    let bytes: Vec<u8> = settings.iter().flat_map(|v| v.to_le_bytes()).collect();
    fg_passes::passes::storage_target_compute(ctx, &bytes)
}

fn registry() -> Registry {
    let mut registry = Registry::builtin();
    registry.register(Kind {
        name: "spots",
        shader: vec![SPOTS],
        create: create_spots,
        internal_usages: &[],
        decl: None,
    });
    registry
}

fn executor(gpu: &Gpu, source: &str) -> Executor {
    let compiled = fg_graph::compile_source("references.ron", source, &Default::default())
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &registry(),
        &Default::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn hdr(gpu: &Gpu, executor: &Executor, name: &str) -> HdrImage {
    read_hdr(gpu, executor, name).unwrap_or_else(|e| panic!("{e}"))
}

/// doom_post.ron at `resolution`, the camera and particles held at time 0, a small decal atlas
/// and small probe cubes (on lavapipe their first frame took 12 s at full size, 0.6 s so), the
/// textures in `imported` made Imported, then `edits` (from, to), each of which must match.
fn frame(resolution: (u32, u32), imported: &[&str], edits: &[(&str, &str)]) -> String {
    let mut text = FRAME
        .replace(
            r#"size: Absolute(512, 512), mips: 6, layers: 2"#,
            r#"size: Absolute(64, 64), mips: 1, layers: 2"#,
        )
        .replace(
            r#"size: Absolute(32, 32), mips: 5, layers: 48"#,
            r#"size: Absolute(8, 8), mips: 1, layers: 48"#,
        )
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", resolution.0, resolution.1),
        )
        .replace(
            &format!(r#"inputs: (scene: "{SCENE_FILE}")"#),
            &format!(r#"inputs: (scene: "{SCENE_FILE}", seconds_per_frame: 0.0)"#),
        )
        .replace("seconds_per_frame: 0.033333)", "seconds_per_frame: 0.0)");
    text = common::imported(text, imported);
    for (from, to) in edits {
        assert!(text.contains(from), "the frame has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    text
}

/// `source` without the pass named `name`.
fn remove_pass(source: &str, name: &str) -> String {
    let at = source.find(&format!("name: \"{name}\",")).unwrap();
    let start = source[..at].rfind("        Pass(").unwrap();
    let end = at + source[at..].find("\n        ),\n").unwrap() + "\n        ),\n".len();
    format!("{}{}", &source[..start], &source[end..])
}

/// Mean over pixels and colour channels of |a - b|, relative to the mean of `b`.
fn relative_l1(a: &HdrImage, b: &HdrImage) -> f64 {
    let (mut difference, mut total) = (0.0, 0.0);
    for (x, y) in a.texels.iter().zip(&b.texels) {
        for c in 0..3 {
            difference += f64::from((x[c] - y[c]).abs());
            total += f64::from(y[c].abs());
        }
    }
    difference / total.max(1e-12)
}

// ---------------------------------------------------------------------------------------- TAA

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

// -------------------------------------------------------------------------------------- bloom

/// Four lone texels at different phases of the pyramid's 16-pixel blocks (four levels), far
/// enough apart that their windows (+-`WINDOW` pixels, past the pyramid's reach) do not overlap.
const BLOOM_SPOTS: [(u32, u32); 4] = [(105, 106), (314, 109), (110, 330), (331, 333)];
const BLOOM_SIZE: u32 = 448;
const WINDOW: i64 = 100;
/// The pyramid depth the impulse tests measure (its widest level, 19.5 pixels, fits the window).
const BLOOM_LEVELS: u32 = 4;

/// The spots, the pyramid at 1 ..= `BLOOM_LEVELS` levels (`bloom_<levels>`) and the reference of
/// `BLOOM_LEVELS` levels at full size (`bloom_full`) and at the pyramid's half size
/// (`bloom_half`).
fn bloom_frame() -> String {
    let at: Vec<String> = BLOOM_SPOTS
        .iter()
        .map(|(x, y)| format!("({x}, {y})"))
        .collect();
    let pass = |name: &str, target: &str, params: &str| {
        format!(
            r#"        Pass(
            name: "{name}",
            kind: "bloom",
            reads: [(resource: "spots", usage: Sampled)],
            writes: [(resource: "{target}", usage: StorageWrite)],
            params: ({params}),
        ),
"#
        )
    };
    let mut resources = String::new();
    let mut passes = String::new();
    let mut outputs = vec!["\"bloom_full\"".to_string(), "\"bloom_half\"".to_string()];
    for levels in 1..=BLOOM_LEVELS {
        resources += &format!(
            "        Texture(name: \"bloom_{levels}\", format: \"rgba16float\", size: Relative(0.5), lifetime: Imported),\n"
        );
        passes += &pass(
            &format!("bloom_{levels}"),
            &format!("bloom_{levels}"),
            &format!("levels: {levels}"),
        );
        outputs.push(format!("\"bloom_{levels}\""));
    }
    let reference = format!(r#"mode: "reference", levels: {BLOOM_LEVELS}"#);
    passes += &pass("bloom_reference", "bloom_full", &reference);
    passes += &pass("bloom_reference_half", "bloom_half", &reference);
    format!(
        r#"Frame(
    name: "bloom_reference",
    resolution: ({BLOOM_SIZE}, {BLOOM_SIZE}),
    outputs: [{}],
    resources: [
        Texture(name: "spots", format: "rgba16float"),
        Texture(name: "bloom_full", format: "rgba16float", lifetime: Imported),
        Texture(name: "bloom_half", format: "rgba16float", size: Relative(0.5), lifetime: Imported),
{resources}    ],
    passes: [
        Pass(
            name: "spots",
            kind: "spots",
            writes: [(resource: "spots", usage: StorageWrite)],
            params: (at: [{}], value: 1000.0),
        ),
{passes}    ],
)"#,
        outputs.join(", "),
        at.join(", ")
    )
}

/// tonemap_upsample's bilinear fetch of `image` (clamped to its edge) at the pixel centres of a
/// `width` x `height` target, luminance only.
fn upsample(image: &HdrImage, width: u32, height: u32) -> Vec<f32> {
    let (w, h) = (image.width as i64, image.height as i64);
    let at = |x: i64, y: i64| {
        let t = &image.texels[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize];
        luminance(t)
    };
    let mut out = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let u = (x as f32 + 0.5) / width as f32 * w as f32 - 0.5;
            let v = (y as f32 + 0.5) / height as f32 * h as f32 - 0.5;
            let (x0, y0) = (u.floor(), v.floor());
            let (fx, fy) = (u - x0, v - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
            let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
            out.push(top * (1.0 - fy) + bottom * fy);
        }
    }
    out
}

fn luminance(t: &[f32; 4]) -> f32 {
    0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]
}

/// Per-axis second moments (x, y) of `values` (row-major, `width` wide) about the centre of
/// texel `spot`, over the window of +-`window` pixels, and the mean offset of the spread from it.
fn moments(values: &[f32], width: u32, spot: (u32, u32), window: i64) -> (f64, f64, f64, f64) {
    let (mut total, mut mx, mut my, mut xx, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for dy in -window..=window {
        for dx in -window..=window {
            let (x, y) = (spot.0 as i64 + dx, spot.1 as i64 + dy);
            let v = f64::from(values[(y * width as i64 + x) as usize]);
            total += v;
            mx += v * dx as f64;
            my += v * dy as f64;
            xx += v * (dx * dx) as f64;
            yy += v * (dy * dy) as f64;
        }
    }
    (xx / total, yy / total, mx / total, my / total)
}

/// The variance per axis of `values` around the spots, averaged over the spots' phases.
fn spot_variance(values: &[f32]) -> f64 {
    let m: Vec<_> = BLOOM_SPOTS
        .iter()
        .map(|&spot| moments(values, BLOOM_SIZE, spot, WINDOW))
        .collect();
    m.iter().map(|(x, y, _, _)| x + y).sum::<f64>() / (2.0 * m.len() as f64)
}

/// The reference's analytic value `d` = (dx, dy) source pixels from a lone texel of bright
/// pass 999: the mean over the levels of each level's Gaussian, normalised over its 4-sigma
/// window (`offset`: where the evaluation centre sits within its pixel, 0.5 at a pixel centre).
fn analytic(sigmas: &[f32], d: (f64, f64), offset: f64) -> f64 {
    let mut sum = 0.0;
    for &sigma in sigmas {
        let sigma = f64::from(sigma);
        let radius = (4.0 * sigma).ceil();
        if d.0.abs() > radius || d.1.abs() > radius {
            continue;
        }
        let gauss = |x: f64| (-x * x / (2.0 * sigma * sigma)).exp();
        let norm: f64 = (-(radius as i64)..=radius as i64)
            .map(|x| gauss(x as f64 + 0.5 - offset))
            .sum();
        sum += gauss(d.0) * gauss(d.1) / (norm * norm);
    }
    999.0 * sum / sigmas.len() as f64
}

/// The pyramid's levels stand for Gaussians of the widths `level_sigmas` integrates (1.58,
/// 4.53, 9.62 and 19.5 pixels for the first four), and the reference is the mean of those
/// Gaussians: against the analytic mixture texel by texel, at full and at half size; the
/// pyramid, upsampled as tonemap_upsample upsamples it, spreads a lone texel as wide as its
/// reference, level by level (level k's variance from the pyramids of k and k + 1 levels:
/// (k + 1) var(k + 1 levels) - k var(k levels)), averaged over the spots' phases.
fn bloom_pyramid_levels_spread_as_the_widths_they_stand_for_and_the_reference_is_their_gaussians(
    gpu: &Gpu,
) {
    let sigmas = level_sigmas(BLOOM_LEVELS);
    let expected = [1.581, 4.528, 9.618, 19.506];
    for (s, e) in sigmas.iter().zip(expected) {
        assert!((f64::from(*s) - e).abs() < 1e-3, "{sigmas:?}");
    }
    let mut executor = executor(gpu, &bloom_frame());
    executor.run_repetition(1);
    let full = hdr(gpu, &executor, "bloom_full");
    let reference: Vec<f32> = full.texels.iter().map(luminance).collect();
    let peak = analytic(&sigmas, (0.0, 0.0), 0.5);
    let mut worst = 0.0f64;
    for &(sx, sy) in &BLOOM_SPOTS {
        for dy in -WINDOW..=WINDOW {
            for dx in -WINDOW..=WINDOW {
                let expected = analytic(&sigmas, (dx as f64, dy as f64), 0.5);
                let i = ((sy as i64 + dy) * BLOOM_SIZE as i64 + sx as i64 + dx) as usize;
                worst = worst.max((f64::from(reference[i]) - expected).abs() / peak);
            }
        }
    }
    // At half size the texel centres are source pixel corners.
    let half = hdr(gpu, &executor, "bloom_half");
    let mut worst_half = 0.0f64;
    for (i, texel) in half.texels.iter().enumerate() {
        let centre = (
            f64::from(i as u32 % half.width * 2 + 1),
            f64::from(i as u32 / half.width * 2 + 1),
        );
        let expected: f64 = BLOOM_SPOTS
            .iter()
            .map(|&(sx, sy)| {
                let d = (
                    f64::from(sx) + 0.5 - centre.0,
                    f64::from(sy) + 0.5 - centre.1,
                );
                analytic(&sigmas, d, 0.0)
            })
            .sum();
        worst_half = worst_half.max((f64::from(luminance(texel)) - expected).abs() / peak);
    }
    let mixture: f64 =
        sigmas.iter().map(|s| f64::from(*s).powi(2)).sum::<f64>() / sigmas.len() as f64;
    let reference_variance = spot_variance(&reference);
    let mut pyramid_variances = Vec::new();
    for levels in 1..=BLOOM_LEVELS {
        let image = hdr(gpu, &executor, &format!("bloom_{levels}"));
        pyramid_variances.push(spot_variance(&upsample(&image, BLOOM_SIZE, BLOOM_SIZE)));
    }
    let level_widths: Vec<f64> = (0..BLOOM_LEVELS as usize)
        .map(|k| {
            let below = if k == 0 {
                0.0
            } else {
                k as f64 * pyramid_variances[k - 1]
            };
            ((k + 1) as f64 * pyramid_variances[k] - below).sqrt()
        })
        .collect();
    let pyramid_sigma = pyramid_variances[BLOOM_LEVELS as usize - 1].sqrt();
    // The pyramid against the reference on the same image (luminance).
    let upsampled = upsample(
        &hdr(gpu, &executor, &format!("bloom_{BLOOM_LEVELS}")),
        BLOOM_SIZE,
        BLOOM_SIZE,
    );
    let (mut difference, mut mass) = (0.0, 0.0);
    for (a, b) in upsampled.iter().zip(&reference) {
        difference += f64::from((a - b).abs());
        mass += f64::from(*b);
    }
    eprintln!(
        "bloom: reference vs analytic, largest difference {worst:.2e} of the peak (half size \
         {worst_half:.2e}); mixture sigma expected {:.3}, reference {:.3}, pyramid {pyramid_sigma:.3}; \
         level sigmas expected {sigmas:.3?}, measured {level_widths:.3?}; pyramid vs reference \
         relative L1 {:.3}",
        mixture.sqrt(),
        reference_variance.sqrt(),
        difference / mass
    );
    assert!(worst < 2e-3, "the reference is not the Gaussians: {worst}");
    assert!(
        worst_half < 2e-3,
        "the half-size reference is not the Gaussians: {worst_half}"
    );
    assert!(
        (reference_variance.sqrt() / mixture.sqrt() - 1.0).abs() < 0.01,
        "reference sigma {} vs {}",
        reference_variance.sqrt(),
        mixture.sqrt()
    );
    assert!(
        (pyramid_sigma / mixture.sqrt() - 1.0).abs() < 0.03,
        "pyramid sigma {pyramid_sigma} vs {}",
        mixture.sqrt()
    );
    for (k, (&measured, &sigma)) in level_widths.iter().zip(&sigmas).enumerate() {
        assert!(
            (measured / f64::from(sigma) - 1.0).abs() < 0.05,
            "level {k}: sigma {measured} vs {sigma}"
        );
    }
    assert_clean(gpu);
}

/// The room at 320x180 (doom_post.ron, first frame) through the pyramid and through its
/// reference (the target at full size, `mode: "reference"`): mean FLIP of the display images
/// under 0.02 and under a third of what bloom itself changes (the pyramid against no bloom).
fn bloom_pyramid_is_within_flip_of_its_reference_on_the_room(gpu: &Gpu) {
    let resolution = (320, 180);
    let display = |edits: &[(&str, &str)]| {
        let mut executor = executor(gpu, &frame(resolution, &[], edits));
        executor.run_repetition(1);
        executor.read_output("backbuffer").unwrap()
    };
    let bloom_target = r#"Texture(name: "bloom", format: "rgba16float", size: Relative(0.5))"#;
    let bloom_kind = r#"kind: "bloom","#;
    let pyramid = display(&[]);
    let reference = display(&[
        (
            bloom_target,
            r#"Texture(name: "bloom", format: "rgba16float")"#,
        ),
        (bloom_kind, r#"kind: "bloom", params: (mode: "reference"),"#),
    ]);
    let none = display(&[("bloom_strength: 0.5", "bloom_strength: 0.0")]);
    let error = pyramid.flip_mean(&reference).unwrap();
    let effect = none.flip_mean(&reference).unwrap();
    eprintln!(
        "bloom on the room at 320x180: pyramid vs reference mean FLIP {error:.4}; no bloom vs \
         reference {effect:.4}"
    );
    assert!(
        error < 0.02 && error < effect / 3.0,
        "the pyramid is {error} from its reference (bounds 0.02 and a third of bloom's own {effect})"
    );
    assert_clean(gpu);
}

/// A black source blooms nothing, exactly; a source at 60000 (near half float's largest) gives
/// finite bloom no brighter than it, in both modes, at the default six levels and at eight.
fn bloom_is_finite_on_black_and_very_bright_frames(gpu: &Gpu) {
    for fill in [0.0f32, 60000.0] {
        for levels in [6, 8] {
            let source = format!(
                r#"Frame(
    name: "bloom_extremes",
    resolution: (320, 180),
    outputs: ["pyramid", "reference"],
    resources: [
        Texture(name: "flat", format: "rgba16float"),
        Texture(name: "pyramid", format: "rgba16float", size: Relative(0.5), lifetime: Imported),
        Texture(name: "reference", format: "rgba16float", lifetime: Imported),
    ],
    passes: [
        Pass(
            name: "flat",
            kind: "spots",
            writes: [(resource: "flat", usage: StorageWrite)],
            params: (at: [], value: 0.0, fill: {fill:?}),
        ),
        Pass(
            name: "pyramid",
            kind: "bloom",
            reads: [(resource: "flat", usage: Sampled)],
            writes: [(resource: "pyramid", usage: StorageWrite)],
            params: (levels: {levels}),
        ),
        Pass(
            name: "reference",
            kind: "bloom",
            reads: [(resource: "flat", usage: Sampled)],
            writes: [(resource: "reference", usage: StorageWrite)],
            params: (levels: {levels}, mode: "reference"),
        ),
    ],
)"#
            );
            let mut executor = executor(gpu, &source);
            executor.run_repetition(1);
            for name in ["pyramid", "reference"] {
                let image = hdr(gpu, &executor, name);
                let bright = fill - 1.0;
                let (lowest, highest) = image
                    .texels
                    .iter()
                    .flat_map(|t| &t[..3])
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                        (lo.min(v), hi.max(v))
                    });
                let finite = image.texels.iter().all(|t| t.iter().all(|v| v.is_finite()));
                eprintln!(
                    "bloom {name}, {levels} levels, source {fill}: values in [{lowest}, {highest}]"
                );
                assert!(finite, "{name} at {levels} levels on {fill}: not finite");
                if fill == 0.0 {
                    assert_eq!((lowest, highest), (0.0, 0.0), "{name}: bloom from black");
                } else {
                    // Black outside the frame darkens the edges; nothing exceeds the bright pass.
                    assert!(
                        lowest > 0.0 && highest <= bright * 1.001,
                        "{name} at {levels} levels: values in [{lowest}, {highest}] for a bright pass of {bright}"
                    );
                }
            }
        }
    }
    assert_clean(gpu);
}

// -------------------------------------------------------------------------------------- glass

const GLASS_RESOLUTION: (u32, u32) = (256, 128);

/// A scene with one untinted pane a metre in front of the camera, covering the whole view.
fn pane_scene(roughness: f32) -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(root.join(SCENE_FILE)).unwrap();
    let start = text.find("    glass: [").unwrap();
    let end = start + text[start..].find("\n    ],").unwrap() + "\n    ],".len();
    let pane = format!(
        "(center: (0.1, 1.68, -3.0), half_size: (2.5, 1.5), yaw_degrees: 0.0, roughness: {roughness}, tint: (1.0, 1.0, 1.0))"
    );
    text.replace_range(start..end, &format!("    glass: [{pane}],"));
    let path = std::env::temp_dir().join(format!(
        "fgc_references_pane_{roughness}_{}.ron",
        std::process::id()
    ));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// doom_post.ron at `resolution` with the pane scene, refraction off, glass drawing onto hdr in
/// place, a second glass pass in reference mode writing `scene_reference`, and the unblurred
/// hdr before either copied into `lit_out`; `spots` replaces the lit room in hdr.
fn glass_frame(resolution: (u32, u32), roughness: f32, spots: Option<&[(u32, u32)]>) -> String {
    let glass_pass = r#"        Pass(
            name: "glass",
            kind: "glass","#;
    let reference_pass = r#"        Pass(
            name: "lit_copy",
            kind: "present",
            reads: [(resource: "hdr", usage: CopySrc)],
            writes: [(resource: "lit_out", usage: CopyDst)],
            side_effect: true,
        ),
        Pass(
            name: "glass_reference",
            kind: "glass",
            reads: [
                (resource: "view", usage: Uniform),
                (resource: "glass_chain", usage: Sampled),
                (resource: "hdr", usage: Sampled),
                (resource: "depth", usage: DepthRead),
            ],
            writes: [(resource: "scene_reference", usage: ColorAttachment)],
            params: (refraction: 0.0, blur: "reference"),
            side_effect: true,
        ),
"#;
    let mut text = frame(
        resolution,
        &["hdr"],
        &[
            (
                r#"        Texture(name: "glass_chain", "#,
                r#"        Texture(name: "scene_reference", format: "rgba16float", lifetime: Imported),
        Texture(name: "lit_out", format: "rgba16float", lifetime: Imported),
        Texture(name: "glass_chain", "#,
            ),
            (glass_pass, &format!("{reference_pass}{glass_pass}")),
        ],
    );
    // The chain pass's params (it has none in the file), after the reference's.
    let at = text.find("name: \"glass\",").unwrap();
    let writes = r#"writes: [(resource: "hdr", usage: ColorAttachment)],"#;
    let params = at + text[at..].find(writes).unwrap() + writes.len();
    text.insert_str(params, "\n            params: (refraction: 0.0),");
    if let Some(spots) = spots {
        text = remove_pass(&remove_pass(&text, "opaque"), "particles");
        let at: Vec<String> = spots.iter().map(|(x, y)| format!("({x}, {y})")).collect();
        let spot_pass = format!(
            r#"        Pass(
            name: "spots",
            kind: "spots",
            writes: [(resource: "hdr", usage: StorageWrite)],
            params: (at: [{}], value: 100.0),
        ),
"#,
            at.join(", ")
        );
        let blur = text
            .find("        Pass(\n            name: \"glass_blur0\"")
            .unwrap();
        text.insert_str(blur, &spot_pass);
    }
    text.replace(SCENE_FILE, &pane_scene(roughness))
}

/// The variance (per axis, hdr pixels^2) the chain's mip `k` gives: each downsample's 1.75
/// source texels^2 plus the bilinear fetch's tent of mip k (2^(k+1) wide).
fn mip_variance(k: u32) -> f64 {
    let downsamples: f64 = (0..=k).map(|m| 1.75 * 4f64.powi(m as i32)).sum();
    downsamples + 4f64.powi(k as i32 + 1) / 6.0
}

const GLASS_SPOTS: [(u32, u32); 3] = [(48, 60), (129, 63), (210, 66)];

/// On lone texels behind a pane, the reference is the analytic Gaussian of the width the
/// roughness picks (a level, or between two the mixed variance), and the chain spreads them
/// as wide, averaged over three phases.
fn glass_reference_blurs_with_the_width_the_roughness_picks(gpu: &Gpu) {
    let window = 30;
    let (w, _) = GLASS_RESOLUTION;
    // Roughness 0 to 1 spans the chain's 4 mips: 0 the top, 1/3 the next, 0.5 and 0.625
    // between the next two (within the window the spots leave each other).
    for roughness in [0.0f32, 1.0 / 3.0, 0.5, 0.625] {
        let level = f64::from(roughness) * 3.0;
        let (low, t) = (level.floor(), level.fract());
        let variance = mip_variance(low as u32) * (1.0 - t) + mip_variance(low as u32 + 1) * t;
        let source = glass_frame(GLASS_RESOLUTION, roughness, Some(&GLASS_SPOTS));
        let mut executor = executor(gpu, &source);
        executor.run_repetition(1);
        let reference: Vec<f32> = hdr(gpu, &executor, "scene_reference")
            .texels
            .iter()
            .map(luminance)
            .collect();
        let chain: Vec<f32> = hdr(gpu, &executor, "hdr")
            .texels
            .iter()
            .map(luminance)
            .collect();
        let radius = (4.0 * variance.sqrt()).ceil() as i64;
        let gauss = |d2: f64| (-d2 / (2.0 * variance)).exp();
        let norm: f64 = (-radius..=radius)
            .flat_map(|y| (-radius..=radius).map(move |x| gauss((x * x + y * y) as f64)))
            .sum();
        let peak = 100.0 / norm;
        let mut worst = 0.0f64;
        let (mut reference_variance, mut chain_variance) = (0.0, 0.0);
        for &(sx, sy) in &GLASS_SPOTS {
            for dy in -window..=window {
                for dx in -window..=window {
                    let i = ((sy as i64 + dy) * w as i64 + sx as i64 + dx) as usize;
                    let expected = peak * gauss((dx * dx + dy * dy) as f64);
                    worst = worst.max((f64::from(reference[i]) - expected).abs() / peak);
                }
            }
            let (x, y, _, _) = moments(&reference, w, (sx, sy), window);
            reference_variance += (x + y) / 6.0;
            let (x, y, _, _) = moments(&chain, w, (sx, sy), window);
            chain_variance += (x + y) / 6.0;
        }
        eprintln!(
            "glass roughness {roughness}: sigma expected {:.3}, reference {:.3}, chain {:.3}; \
             reference vs analytic, largest difference {worst:.2e} of the peak",
            variance.sqrt(),
            reference_variance.sqrt(),
            chain_variance.sqrt()
        );
        assert!(
            worst < 3e-3,
            "roughness {roughness}: the reference is not the Gaussian: {worst}"
        );
        assert!(
            (reference_variance / variance).sqrt() - 1.0 < 0.01
                && 1.0 - (reference_variance / variance).sqrt() < 0.01,
            "roughness {roughness}: reference sigma {} vs {}",
            reference_variance.sqrt(),
            variance.sqrt()
        );
        assert!(
            ((chain_variance / variance).sqrt() - 1.0).abs() < 0.05,
            "roughness {roughness}: chain sigma {} vs {}",
            chain_variance.sqrt(),
            variance.sqrt()
        );
    }
    assert_clean(gpu);
}

/// On the lit room behind a pane covering the view, the chain's error against the reference
/// (relative mean abs difference) is under 0.06 and under 0.15 of what the blur itself changes, and the pane really is in front of everything (every pixel
/// of the reference differs from hdr at a rough setting).
fn glass_chain_error_against_the_reference_is_bounded_on_the_room(gpu: &Gpu) {
    let resolution = (192, 96);
    // The top mip and the third (roughness 0 and 2/3 of the chain's 4 mips).
    for roughness in [0.0f32, 2.0 / 3.0] {
        let mut executor = executor(gpu, &glass_frame(resolution, roughness, None));
        executor.run_repetition(1);
        let (lit, chain, reference) = (
            hdr(gpu, &executor, "lit_out"),
            hdr(gpu, &executor, "hdr"),
            hdr(gpu, &executor, "scene_reference"),
        );
        let error = relative_l1(&chain, &reference);
        let blur = relative_l1(&reference, &lit);
        let covered = reference
            .texels
            .iter()
            .zip(&lit.texels)
            .filter(|(a, b)| a[..3] != b[..3])
            .count();
        eprintln!(
            "glass on the room, roughness {roughness}: chain vs reference relative L1 {error:.4} \
             (reference vs unblurred hdr {blur:.4}); {covered} of {} pixels changed",
            lit.texels.len()
        );
        assert!(
            covered * 10 > lit.texels.len() * 9,
            "the pane covers only {covered} pixels"
        );
        assert!(
            error < 0.06 && error < 0.15 * blur,
            "roughness {roughness}: the chain is {error} from the reference (bounds 0.06 and 0.15 \
             of the blur's own change, {blur})"
        );
    }
    assert_clean(gpu);
}

/// Bad mode names, and references too wide to run, are setup errors naming the pass.
fn unknown_reference_modes_are_refused(gpu: &Gpu) {
    let refused = |source: &str| {
        let compiled = fg_graph::compile_source("references.ron", source, &Default::default())
            .unwrap_or_else(|e| panic!("{:?}", e.reports()));
        match Executor::new(
            gpu,
            &compiled.graph,
            &compiled.schedule,
            &registry(),
            &Default::default(),
        ) {
            Ok(_) => panic!("accepted"),
            Err(error) => error.to_string(),
        }
    };
    let taa = refused(&taa_frame(8, r#"mode: "average""#, false));
    assert!(
        taa.contains("'taa'") && taa.contains("mode 'average'"),
        "{taa}"
    );
    let bloom = refused(&bloom_frame().replace(r#"mode: "reference""#, r#"mode: "exact""#));
    assert!(bloom.contains("mode 'exact'"), "{bloom}");
    for levels in [0, 9] {
        let bloom = refused(&bloom_frame().replace("levels: 1)", &format!("levels: {levels})")));
        assert!(bloom.contains(&format!("levels {levels}")), "{bloom}");
    }
    // The pyramid's first level is half its source; a quarter-size target is refused.
    let quarter = bloom_frame().replace(
        r#"Texture(name: "bloom_1", format: "rgba16float", size: Relative(0.5)"#,
        r#"Texture(name: "bloom_1", format: "rgba16float", size: Relative(0.25)"#,
    );
    let quarter = refused(&quarter);
    assert!(quarter.contains("half its source"), "{quarter}");
    let glass = refused(
        &glass_frame(GLASS_RESOLUTION, 0.5, None)
            .replace(r#"blur: "reference""#, r#"blur: "gaussian""#),
    );
    assert!(glass.contains("blur 'gaussian'"), "{glass}");
    // The chain draws in place from the chain alone; the reference needs the unblurred source.
    let in_place_with_source = refused(
        &glass_frame(GLASS_RESOLUTION, 0.5, None)
            .replace(r#"blur: "reference""#, r#"blur: "chain""#),
    );
    assert!(
        in_place_with_source.contains("reads one sampled texture, the blur chain"),
        "{in_place_with_source}"
    );
    let reference_without_source = refused(
        &glass_frame(GLASS_RESOLUTION, 0.5, None).replacen(
            "                (resource: \"hdr\", usage: Sampled),\n                (resource: \"depth\", usage: DepthRead),",
            "                (resource: \"depth\", usage: DepthRead),",
            1,
        ),
    );
    assert!(
        reference_without_source.contains(
            "blur: \"reference\" reads `source` (sampled), which this pass does not declare"
        ),
        "{reference_without_source}"
    );
    // References whose kernels would stall the GPU are refused, naming the radius.
    let blur = |level: u32| {
        format!(
            r#"        Pass(
            name: "glass_blur{level}",
            kind: "downsample",
            reads: [(resource: "glass_chain", usage: Sampled, mips: ({}, 1))],
            writes: [(resource: "glass_chain", usage: ColorAttachment, mips: ({level}, 1))],
        ),
"#,
            level - 1
        )
    };
    let deep = glass_frame(GLASS_RESOLUTION, 0.5, None)
        .replace(
            r#"size: Relative(0.5), mips: 4"#,
            r#"size: Relative(0.5), mips: 6"#,
        )
        .replacen(
            "        Pass(\n            name: \"glass_reference\"",
            &format!(
                "{}{}        Pass(\n            name: \"glass_reference\"",
                blur(4),
                blur(5)
            ),
            1,
        );
    let deep = refused(&deep);
    assert!(deep.contains("needs a kernel of radius"), "{deep}");
    let jitter = refused(&taa_frame(8, "", false).replace("jitter_period: 8", "jitter_period: 0"));
    assert!(jitter.contains("jitter_period 0"), "{jitter}");
}

gpu_tests!(
    taa_accumulate_converges_and_without_jitter_is_the_plain_frame,
    taa_filter_error_against_the_accumulated_reference_falls_as_history_builds,
    bloom_pyramid_levels_spread_as_the_widths_they_stand_for_and_the_reference_is_their_gaussians,
    bloom_pyramid_is_within_flip_of_its_reference_on_the_room,
    bloom_is_finite_on_black_and_very_bright_frames,
    glass_reference_blurs_with_the_width_the_roughness_picks,
    glass_chain_error_against_the_reference_is_bounded_on_the_room,
    unknown_reference_modes_are_refused,
);
