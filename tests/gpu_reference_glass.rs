//! GPU tests of the rough glass's reference (small images, lavapipe): `blur: "reference"` blurs
//! with the width the roughness picks (single bright texels from the `spots` kind), and the
//! production chain's error against it is bounded on the room.

#[macro_use]
mod common;
mod post_references;

use common::{assert_clean, luminance};
use fg_passes::Gpu;
use post_references::{
    SCENE_FILE, executor, frame, hdr, moments, refused, relative_l1, remove_pass,
};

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

/// A misspelt blur, the wrong reads for a blur, and a reference kernel too wide to run are
/// setup errors naming the pass.
fn glass_bad_blurs_missing_reads_and_too_wide_kernels_are_refused(gpu: &Gpu) {
    let glass = refused(
        gpu,
        &glass_frame(GLASS_RESOLUTION, 0.5, None)
            .replace(r#"blur: "reference""#, r#"blur: "gaussian""#),
    );
    assert!(glass.contains("blur 'gaussian'"), "{glass}");
    // The chain draws in place from the chain alone; the reference needs the unblurred source.
    let in_place_with_source = refused(
        gpu,
        &glass_frame(GLASS_RESOLUTION, 0.5, None)
            .replace(r#"blur: "reference""#, r#"blur: "chain""#),
    );
    assert!(
        in_place_with_source.contains("reads one sampled texture, the blur chain"),
        "{in_place_with_source}"
    );
    let reference_without_source = refused(
        gpu,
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
    let deep = refused(gpu, &deep);
    assert!(deep.contains("needs a kernel of radius"), "{deep}");
}

gpu_tests!(
    glass_reference_blurs_with_the_width_the_roughness_picks,
    glass_chain_error_against_the_reference_is_bounded_on_the_room,
    glass_bad_blurs_missing_reads_and_too_wide_kernels_are_refused,
);
