//! GPU tests of the end of the DOOM frame (tests/frames/doom_post.ron, small images, static
//! camera): particles, the glass blur chain and glass, TAA, bloom, tonemap with bloom and the UI
//! compose. Each test runs a variant of the frame with the textures it inspects made Imported
//! (so they can be read back) and asserts what its name says. wgpu and the Vulkan validation
//! layer must report nothing. Without an adapter they fail, saying how to get one, unless
//! FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use common::{assert_clean, luminance};
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::passes::post::ui_compose::hud_elements;
use fg_passes::{ExecOptions, Executor, Gpu, RgbaImage};
use glam::Mat4;

const FRAME: &str = include_str!("frames/doom_post.ron");
const SCENE_FILE: &str = "scene/scenes/doom_room.ron";
const RESOLUTION: (u32, u32) = (160, 90);

/// A variant of doom_post.ron: the camera held at the start of its path, particles frozen,
/// `imported` textures made Imported, then `edits` (from, to) applied; each must match.
fn frame(imported: &[&str], edits: &[(&str, &str)]) -> String {
    let mut text = FRAME
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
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

fn run(gpu: &Gpu, source: &str, frames: u32) -> Executor {
    common::run(gpu, "doom_post.ron", source, frames)
}

/// The scene file with its `emitters` / `glass` lists replaced, written to a temporary file.
fn scene_variant(tag: &str, emitters: Option<&str>, glass: Option<&str>) -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(root.join(SCENE_FILE)).unwrap();
    for (field, list) in [("emitters", emitters), ("glass", glass)] {
        if let Some(list) = list {
            let start = text.find(&format!("    {field}: [")).unwrap();
            let end = start + text[start..].find("\n    ],").unwrap() + "\n    ],".len();
            text.replace_range(start..end, &format!("    {field}: [{list}],"));
        }
    }
    let path = std::env::temp_dir().join(format!("fgc_doom_post_{tag}_{}.ron", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// The frame's camera (static, the start of the path) and the built scene.
fn camera_and_scene(scene_file: &str) -> (Mat4, fg_scene::Scene) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = if std::path::Path::new(scene_file).is_absolute() {
        std::path::PathBuf::from(scene_file)
    } else {
        root.join(scene_file)
    };
    let scene = fg_scene::build_scene(&fg_scene::load_scene_desc(&path).unwrap()).unwrap();
    let camera = scene
        .camera_at(0.0, RESOLUTION.0 as f32 / RESOLUTION.1 as f32)
        .unwrap();
    (camera.projection_matrix() * camera.view_matrix(), scene)
}

fn inside(rects: &[[i64; 4]], x: u32, y: u32) -> bool {
    let (x, y) = (x as i64, y as i64);
    rects
        .iter()
        .any(|r| x >= r[0] && y >= r[1] && x < r[2] && y < r[3])
}

fn hdr(gpu: &Gpu, executor: &Executor, name: &str) -> HdrImage {
    read_hdr(gpu, executor, name).unwrap_or_else(|e| panic!("{e}"))
}

fn post_frame_renders_a_lit_room_with_the_hud_and_no_validation_error(gpu: &Gpu) {
    let source = FRAME.replace("resolution: (320, 180)", "resolution: (160, 90)");
    let executor = run(gpu, &source, 3);
    let image = executor.read_output("backbuffer").unwrap();
    let lit = image
        .pixels
        .chunks_exact(4)
        .filter(|p| p[0].max(p[1]).max(p[2]) > 60)
        .count();
    assert!(lit > image.pixels.len() / 4 / 5, "only {lit} pixels lit");
    assert_clean(gpu);
}

/// With the particles pass and without it (particle_atlas then has no reader and its pass is
/// culled): hdr may differ only inside the on-screen footprints of the emitters' bounds, must
/// differ inside them (embers brighten), and a scene with no emitters changes nothing.
fn particles_change_hdr_only_inside_emitter_footprints_and_nothing_without_emitters(gpu: &Gpu) {
    // Without it, particle_atlas has no reader and particle_lighting is culled too.
    let without_particles = remove_pass(&frame(&["hdr"], &[]), "particles");
    let reference = hdr(gpu, &run(gpu, &without_particles, 1), "hdr");
    let with_particles = hdr(gpu, &run(gpu, &frame(&["hdr"], &[]), 1), "hdr");

    let (view_proj, scene) = camera_and_scene(SCENE_FILE);
    let footprints: Vec<[i64; 4]> = scene
        .emitters
        .iter()
        .filter_map(|e| {
            let (centre, radius) = e.bounds();
            common::footprint(
                view_proj,
                &common::cube_corners(centre, radius),
                RESOLUTION,
                1.0,
            )
        })
        .collect();
    assert!(!footprints.is_empty(), "no emitter in front of the camera");
    let (mut outside_changed, mut inside_changed, mut brighter) = (0, 0, 0);
    for (i, (a, b)) in with_particles
        .texels
        .iter()
        .zip(&reference.texels)
        .enumerate()
    {
        let (x, y) = (i as u32 % RESOLUTION.0, i as u32 / RESOLUTION.0);
        if a == b {
            continue;
        }
        if inside(&footprints, x, y) {
            inside_changed += 1;
            if luminance(a) > luminance(b) + 0.05 {
                brighter += 1;
            }
        } else {
            outside_changed += 1;
        }
    }
    eprintln!(
        "particles: {inside_changed} pixels changed inside {} footprints ({brighter} brighter), {outside_changed} outside",
        footprints.len()
    );
    assert_eq!(
        outside_changed, 0,
        "particles changed pixels outside every emitter"
    );
    assert!(
        inside_changed > 20,
        "particles changed only {inside_changed} pixels"
    );
    assert!(brighter > 0, "no particle added light");

    let empty = scene_variant("no_emitters", Some(""), None);
    let no_emitters = frame(&["hdr"], &[]).replace(SCENE_FILE, &empty);
    let reference_empty = remove_pass(&no_emitters, "particles");
    let a = hdr(gpu, &run(gpu, &no_emitters, 1), "hdr");
    let b = hdr(gpu, &run(gpu, &reference_empty, 1), "hdr");
    let changed = a
        .texels
        .iter()
        .zip(&b.texels)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(
        changed, 0,
        "particles of a scene without emitters changed {changed} pixels"
    );
    assert_clean(gpu);
}

/// `source` without the pass named `name` (its whole `Pass( ... ),` entry).
fn remove_pass(source: &str, name: &str) -> String {
    let marker = format!("name: \"{name}\",");
    let at = source
        .find(&marker)
        .unwrap_or_else(|| panic!("no pass {name}"));
    let start = source[..at].rfind("        Pass(").unwrap();
    let end = at + source[at..].find("\n        ),\n").unwrap() + "\n        ),\n".len();
    format!("{}{}", &source[..start], &source[end..])
}

/// Mean over `rect`'s interior of the 3x3 local variance of luminance.
fn local_variance(image: &HdrImage, rect: [i64; 4]) -> f64 {
    let (w, h) = (image.width as i64, image.height as i64);
    let (mut total, mut n) = (0.0, 0);
    for y in rect[1].max(1) + 1..rect[3].min(h - 1) - 1 {
        for x in rect[0].max(1) + 1..rect[2].min(w - 1) - 1 {
            let values: Vec<f64> = (-1..=1)
                .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                .map(|(dx, dy)| {
                    f64::from(luminance(&image.texels[((y + dy) * w + x + dx) as usize]))
                })
                .collect();
            let mean = values.iter().sum::<f64>() / 9.0;
            total += values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 9.0;
            n += 1;
        }
    }
    total / f64::from(n.max(1))
}

/// Glass drawn onto hdr in place changes it only inside the projected panes (against the same
/// frame with no panes), and a rough pane's interior has less local variance (is blurrier) than
/// the same pane clear.
fn glass_changes_only_pane_footprints_and_blurs_more_when_rougher(gpu: &Gpu) {
    let without = scene_variant("no_panes", None, Some(""));
    let hdr_image = hdr(
        gpu,
        &run(gpu, &frame(&["hdr"], &[]).replace(SCENE_FILE, &without), 1),
        "hdr",
    );
    // One large pane in the middle of the view, untinted, so blur is all that changes it.
    let pane = |roughness: f32| {
        format!(
            "(center: (0.6, 1.6, -7.0), half_size: (1.2, 0.9), yaw_degrees: 0.0, roughness: {roughness}, tint: (1.0, 1.0, 1.0))"
        )
    };
    let mut variances = Vec::new();
    for (tag, roughness) in [("clear", 0.05f32), ("rough", 0.95)] {
        let file = scene_variant(tag, None, Some(&pane(roughness)));
        let source = frame(&["hdr"], &[]).replace(SCENE_FILE, &file);
        let scene_image = hdr(gpu, &run(gpu, &source, 1), "hdr");
        let (view_proj, scene) = camera_and_scene(&file);
        let rect = common::footprint(view_proj, &scene.glass_panes[0].corners(), RESOLUTION, 1.0)
            .expect("the pane is in front of the camera");
        let mut outside_changed = 0;
        let mut inside_changed = 0;
        for (i, (a, b)) in scene_image.texels.iter().zip(&hdr_image.texels).enumerate() {
            let (x, y) = (i as u32 % RESOLUTION.0, i as u32 / RESOLUTION.0);
            let changed = (0..3).any(|c| a[c] != b[c]);
            match (changed, inside(&[rect], x, y)) {
                (true, true) => inside_changed += 1,
                (true, false) => outside_changed += 1,
                _ => {}
            }
        }
        assert_eq!(
            outside_changed, 0,
            "{tag}: glass changed pixels outside the pane"
        );
        assert!(
            inside_changed > 100,
            "{tag}: glass changed only {inside_changed} pixels"
        );
        // Blur is measured inside the pane, away from its edges (which are sharp at any roughness).
        let interior =
            common::footprint(view_proj, &scene.glass_panes[0].corners(), RESOLUTION, -3.0)
                .unwrap();
        let variance = local_variance(&scene_image, interior);
        eprintln!(
            "glass {tag} (roughness {roughness}): {inside_changed} pixels changed, local variance \
             inside {variance:.5} (hdr behind: {:.5})",
            local_variance(&hdr_image, interior)
        );
        variances.push(variance);
    }
    assert!(
        variances[1] < 0.5 * variances[0],
        "rough glass is not blurrier: variance {} vs clear {}",
        variances[1],
        variances[0]
    );
    assert_clean(gpu);
}

fn mean_abs_difference(a: &RgbaImage, b: &RgbaImage) -> f64 {
    let total: u64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    total as f64 / a.pixels.len() as f64
}

/// On a static camera with jitter, the TAA output's frame-to-frame change shrinks as history
/// accumulates (and ends far below that of the jittered input alone), and in flat regions it
/// matches the image without TAA (blend 1: the current frame only).
fn taa_converges_on_a_static_camera_and_matches_the_unfiltered_image_in_flat_regions(gpu: &Gpu) {
    let frames = 8;
    let changes = |source: &str| {
        let compiled = fg_graph::compile_source("doom_post.ron", source, &Default::default())
            .unwrap_or_else(|e| panic!("{:?}", e.reports()));
        let mut executor = Executor::new(
            gpu,
            &compiled.graph,
            &compiled.schedule,
            &fg_passes::Registry::builtin(),
            &ExecOptions::default(),
        )
        .unwrap();
        let mut images = Vec::new();
        for _ in 0..frames {
            executor.run_repetition(1);
            images.push(executor.read_output("ldr").unwrap());
        }
        let changes: Vec<f64> = images
            .windows(2)
            .map(|pair| mean_abs_difference(&pair[0], &pair[1]))
            .collect();
        (changes, images, executor)
    };
    let (taa_changes, taa_images, taa) = changes(&frame(&["ldr", "hdr"], &[]));
    let unfiltered = frame(
        &["ldr"],
        &[(r#"kind: "taa","#, r#"kind: "taa", params: (blend: 1.0),"#)],
    );
    let (raw_changes, raw_images, _) = changes(&unfiltered);
    eprintln!("frame-to-frame change with TAA: {taa_changes:.3?}; without: {raw_changes:.3?}");
    let early = taa_changes[0];
    // The last three changes, averaged: the residual wobble of clipped jitter at edges.
    let late = taa_changes[taa_changes.len() - 3..].iter().sum::<f64>() / 3.0;
    assert!(
        early > 0.0,
        "jitter changed nothing (is the camera jittered?)"
    );
    assert!(late < 0.7 * early, "TAA does not converge: {taa_changes:?}");
    let raw_mean = raw_changes.iter().sum::<f64>() / raw_changes.len() as f64;
    assert!(
        late < 0.25 * raw_mean,
        "TAA is about as unstable as no TAA: {late} vs {raw_mean}"
    );

    // Flat regions: where the composed scene's 3x3 neighbourhood is nearly constant.
    let scene = hdr(gpu, &taa, "hdr");
    let (w, h) = (RESOLUTION.0 as usize, RESOLUTION.1 as usize);
    let (a, b) = (&taa_images[frames - 1], &raw_images[frames - 1]);
    let (mut flat, mut mismatched) = (0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let centre = luminance(&scene.texels[y * w + x]);
            let spread = (-1..=1i64)
                .flat_map(|dy| (-1..=1i64).map(move |dx| (dx, dy)))
                .map(|(dx, dy)| {
                    let t = &scene.texels[(y as i64 + dy) as usize * w + (x as i64 + dx) as usize];
                    (luminance(t) - centre).abs()
                })
                .fold(0.0, f32::max);
            if spread > 0.03 * centre.max(0.01) {
                continue;
            }
            flat += 1;
            let k = 4 * (y * w + x);
            if (0..3).any(|c| a.pixels[k + c].abs_diff(b.pixels[k + c]) > 2) {
                mismatched += 1;
            }
        }
    }
    eprintln!("TAA vs unfiltered: {mismatched} of {flat} flat pixels differ by more than 2/255");
    assert!(flat > 200, "only {flat} flat pixels");
    assert!(
        mismatched * 20 <= flat,
        "{mismatched} of {flat} flat pixels differ"
    );
    assert_clean(gpu);
}

/// The bloom target is lit around the image's brightest pixels and reaches texels whose own
/// block holds nothing above the threshold.
fn bloom_spreads_light_from_bright_sources(gpu: &Gpu) {
    let executor = run(gpu, &frame(&["hdr", "bloom"], &[]), 1);
    let (scene, bloom) = (hdr(gpu, &executor, "hdr"), hdr(gpu, &executor, "bloom"));
    let (bw, bh) = (bloom.width as usize, bloom.height as usize);
    let scale = scene.width as usize / bw;
    let threshold = 1.0;
    let block_bright = |bx: usize, by: usize| {
        (0..scale * scale).any(|k| {
            let (x, y) = (bx * scale + k % scale, by * scale + k / scale);
            x < scene.width as usize
                && y < scene.height as usize
                && luminance(&scene.texels[y * scene.width as usize + x]) > threshold
        })
    };
    let (mut sources, mut spread) = (0, 0);
    for by in 0..bh {
        for bx in 0..bw {
            let glow = luminance(&bloom.texels[by * bw + bx]);
            if block_bright(bx, by) {
                sources += 1;
            } else if glow > 1e-3 {
                spread += 1;
            }
        }
    }
    eprintln!(
        "bloom: {sources} bright source texels, {spread} lit texels around them with no source"
    );
    assert!(sources > 0, "no pixel above the bloom threshold");
    assert!(
        spread > sources,
        "bloom did not spread: {spread} lit texels for {sources} sources"
    );
    assert_clean(gpu);
}

/// Where bloom is zero, tonemap_upsample writes what the `tonemap` kind writes for the same
/// image with the same operator and exposure. Bloom is one level here: the default pyramid's
/// widest glows reach every pixel of the small frame.
fn tonemap_upsample_equals_tonemap_where_bloom_is_zero(gpu: &Gpu) {
    let reference_pass = r#"        Pass(
            name: "reference_tonemap",
            kind: "tonemap",
            queue: AsyncCompute,
            reads: [(resource: "taa_history", usage: Sampled)],
            writes: [(resource: "ldr_reference", usage: StorageWrite)],
            params: (exposure: 1.0, operator: Aces),
            side_effect: true,
        ),
        Pass(
            name: "ui","#;
    let source = frame(
        &["ldr", "bloom"],
        &[
            (
                r#"kind: "bloom","#,
                r#"kind: "bloom", params: (levels: 1),"#,
            ),
            (
                r#"        Texture(name: "backbuffer""#,
                r#"        Texture(name: "ldr_reference", format: "rgba8unorm", lifetime: Imported),
        Texture(name: "backbuffer""#,
            ),
            (
                r#"        Pass(
            name: "ui","#,
                reference_pass,
            ),
        ],
    );
    let executor = run(gpu, &source, 2);
    let (ldr, reference) = (
        executor.read_output("ldr").unwrap(),
        executor.read_output("ldr_reference").unwrap(),
    );
    let bloom = hdr(gpu, &executor, "bloom");
    let (w, bw) = (RESOLUTION.0 as usize, bloom.width as usize);
    let scale = w / bw;
    let (mut compared, mut differing, mut bloomed_differ) = (0, 0, 0);
    for (i, (a, b)) in ldr
        .pixels
        .chunks_exact(4)
        .zip(reference.pixels.chunks_exact(4))
        .enumerate()
    {
        let (x, y) = (i % w, i / w);
        // Bilinear taps reach the neighbouring bloom texels: all of them must be zero.
        let (bx, by) = (x / scale, y / scale);
        let zero = (by.saturating_sub(1)..(by + 2).min(bloom.height as usize)).all(|yy| {
            (bx.saturating_sub(1)..(bx + 2).min(bw))
                .all(|xx| bloom.texels[yy * bw + xx][..3] == [0.0; 3])
        });
        if zero {
            compared += 1;
            if a != b {
                differing += 1;
            }
        } else if a != b {
            bloomed_differ += 1;
        }
    }
    eprintln!(
        "tonemap: {compared} pixels without bloom compared, {differing} differ; {bloomed_differ} with bloom differ"
    );
    assert!(compared > w * 10, "only {compared} pixels without bloom");
    assert_eq!(
        differing, 0,
        "{differing} pixels without bloom differ from `tonemap`"
    );
    assert!(bloomed_differ > 0, "bloom changed no pixel");
    assert_clean(gpu);
}

/// The backbuffer equals ldr outside the HUD's rectangles and differs inside them.
fn ui_writes_only_its_hud_regions(gpu: &Gpu) {
    let executor = run(gpu, &frame(&["ldr"], &[]), 1);
    let (ldr, backbuffer) = (
        executor.read_output("ldr").unwrap(),
        executor.read_output("backbuffer").unwrap(),
    );
    let (w, h) = RESOLUTION;
    let rects: Vec<[i64; 4]> = hud_elements(w, h, 0.8, 0.45)
        .iter()
        .map(|e| {
            [
                e.min.0 as i64,
                e.min.1 as i64,
                e.max.0 as i64,
                e.max.1 as i64,
            ]
        })
        .collect();
    let (mut outside_changed, mut inside_changed, mut inside_total) = (0, 0, 0);
    for (i, (a, b)) in backbuffer
        .pixels
        .chunks_exact(4)
        .zip(ldr.pixels.chunks_exact(4))
        .enumerate()
    {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let changed = a[..3] != b[..3];
        if inside(&rects, x, y) {
            inside_total += 1;
            inside_changed += usize::from(changed);
        } else {
            outside_changed += usize::from(changed);
        }
    }
    eprintln!(
        "ui: {inside_changed} of {inside_total} HUD pixels changed, {outside_changed} outside"
    );
    assert_eq!(outside_changed, 0, "the UI changed pixels outside the HUD");
    assert!(
        inside_changed * 10 >= inside_total * 9,
        "the HUD drew only {inside_changed} of {inside_total} pixels"
    );
    assert_clean(gpu);
}

/// Bad parameters are errors that name the pass and point into the frame file, never panics:
/// a value out of its range, and a value of the wrong type.
fn bad_params_are_errors_at_their_pass(gpu: &Gpu) {
    let setup_error = |source: &str| {
        let compiled = fg_graph::compile_source("doom_post.ron", source, &Default::default())
            .unwrap_or_else(|e| panic!("{:?}", e.reports()));
        match Executor::new(
            gpu,
            &compiled.graph,
            &compiled.schedule,
            &fg_passes::Registry::builtin(),
            &ExecOptions::default(),
        ) {
            Ok(_) => panic!("the frame was accepted"),
            Err(fg_passes::ExecError::Setup(error)) => error,
            Err(other) => panic!("not a setup error: {other}"),
        }
    };
    let scaled = frame(&[], &[("bloom_strength: 0.5", "bloom_strength: 500.0")]);
    let error = setup_error(&scaled);
    let message = error.to_string();
    assert!(
        message.contains("'tonemap'") && message.contains("bloom_strength must be a number"),
        "{message}"
    );
    // The span is the param's name in the pass's params.
    assert_eq!(&scaled[error.span()], "bloom_strength");

    let mistyped = frame(
        &[],
        &[(
            r#"kind: "taa","#,
            r#"kind: "taa", params: (blend: "high"),"#,
        )],
    );
    let error = setup_error(&mistyped);
    let line = |offset: usize| mistyped[..offset].lines().count();
    let expected = mistyped.find(r#"blend: "high""#).unwrap();
    assert!(
        matches!(error, fg_passes::SetupError::Params { .. }),
        "{error}"
    );
    assert_eq!(line(error.span().start), line(expected), "{error}");

    // A grid whose cell count overflows 32 bits is the grid's error, not an overflow.
    let huge_grid = frame(&[], &[("grid: (16, 8, 24)", "grid: (65536, 65537, 1)")]);
    let message = setup_error(&huge_grid).to_string();
    assert!(
        message.contains("grid:") && message.contains("cells"),
        "{message}"
    );
    // Shadow tiles below 16 texels are refused before any staging is sized for them.
    let tiny_tiles = frame(&[], &[("cached: true", "cached: true, tile: 1")]);
    let message = setup_error(&tiny_tiles).to_string();
    assert!(message.contains("tile 1: expected 16..=65536"), "{message}");
    // A kind that takes no params refuses them at their line instead of ignoring them.
    let stray = frame(
        &[],
        &[(
            r#"kind: "downsample","#,
            r#"kind: "downsample", params: (radius: 2),"#,
        )],
    );
    let error = setup_error(&stray);
    assert!(
        matches!(error, fg_passes::SetupError::Params { .. }),
        "{error}"
    );
    assert_eq!(
        line_of(&stray, error.span().start),
        line_of(&stray, stray.find("radius: 2").unwrap())
    );
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset].lines().count()
}

/// Particle lighting goes through the same shadow lookup as the room: with shadows the atlas is
/// nowhere brighter than without them, and the cards of emitters standing in a shadowed light's
/// shadow are darker.
fn particle_lighting_is_shadowed_like_the_room(gpu: &Gpu) {
    let shadowed = frame(&["particle_atlas"], &[]);
    let start = shadowed.find(r#"kind: "particle_light_atlas","#).unwrap();
    // The atlas pass takes no params in the file: give it `shadows: false` after its writes.
    let writes = r#"writes: [(resource: "particle_atlas", usage: StorageWrite)],"#;
    let at = start + shadowed[start..].find(writes).unwrap() + writes.len();
    let mut unshadowed = shadowed.clone();
    unshadowed.insert_str(at, "\n            params: (shadows: false),");
    let atlas = |source: &str| hdr(gpu, &run(gpu, source, 2), "particle_atlas");
    let (with, without) = (atlas(&shadowed), atlas(&unshadowed));
    let (mut brighter, mut darker, mut lit) = (0, 0, 0);
    for (a, b) in with.texels.iter().zip(&without.texels) {
        let (a, b) = (luminance(a), luminance(b));
        if b > 1e-4 {
            lit += 1;
        }
        if a > b * 1.001 + 1e-5 {
            brighter += 1;
        }
        if a < b * 0.95 {
            darker += 1;
        }
    }
    eprintln!("{lit} lit atlas texels: {darker} darker with shadows, {brighter} brighter");
    assert!(lit > 1000, "only {lit} atlas texels lit");
    assert_eq!(brighter, 0, "shadows brightened {brighter} atlas texels");
    assert!(darker > 0, "no atlas texel is in a shadow");
    assert_clean(gpu);
}

gpu_tests!(
    post_frame_renders_a_lit_room_with_the_hud_and_no_validation_error,
    particles_change_hdr_only_inside_emitter_footprints_and_nothing_without_emitters,
    glass_changes_only_pane_footprints_and_blurs_more_when_rougher,
    taa_converges_on_a_static_camera_and_matches_the_unfiltered_image_in_flat_regions,
    bloom_spreads_light_from_bright_sources,
    tonemap_upsample_equals_tonemap_where_bloom_is_zero,
    ui_writes_only_its_hud_regions,
    bad_params_are_errors_at_their_pass,
    particle_lighting_is_shadowed_like_the_room,
);
