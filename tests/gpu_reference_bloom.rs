//! GPU tests of bloom's reference (small images, lavapipe): the pyramid's levels spread as the
//! Gaussians they stand for, and `mode: "reference"` is those Gaussians (single bright texels
//! from the `spots` kind); the pyramid is within a FLIP bound of it on the room; it stays finite.

#[macro_use]
mod common;
mod post_references;

use common::{assert_clean, luminance};
use fg_passes::Gpu;
use fg_passes::passes::clustered::readback::HdrImage;
use fg_passes::passes::post::bloom::level_sigmas;
use post_references::{executor, frame, hdr, moments, refused};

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

/// A misspelt mode, levels outside 1..=8 and a quarter-size first level are setup errors.
fn bloom_bad_modes_levels_and_sizes_are_refused(gpu: &Gpu) {
    let bloom = refused(
        gpu,
        &bloom_frame().replace(r#"mode: "reference""#, r#"mode: "exact""#),
    );
    assert!(bloom.contains("mode 'exact'"), "{bloom}");
    for levels in [0, 9] {
        let bloom = refused(
            gpu,
            &bloom_frame().replace("levels: 1)", &format!("levels: {levels})")),
        );
        assert!(bloom.contains(&format!("levels {levels}")), "{bloom}");
    }
    // The pyramid's first level is half its source; a quarter-size target is refused.
    let quarter = bloom_frame().replace(
        r#"Texture(name: "bloom_1", format: "rgba16float", size: Relative(0.5)"#,
        r#"Texture(name: "bloom_1", format: "rgba16float", size: Relative(0.25)"#,
    );
    let quarter = refused(gpu, &quarter);
    assert!(quarter.contains("half its source"), "{quarter}");
}

gpu_tests!(
    bloom_pyramid_levels_spread_as_the_widths_they_stand_for_and_the_reference_is_their_gaussians,
    bloom_pyramid_is_within_flip_of_its_reference_on_the_room,
    bloom_is_finite_on_black_and_very_bright_frames,
    bloom_bad_modes_levels_and_sizes_are_refused,
);
