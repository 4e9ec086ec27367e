//! GPU tests of the per-pixel particle lighting, the reference the sweep measures the lighting
//! atlas against (`particles` `lighting: "per_pixel"`, frame tests/frames/particles_reference.ron;
//! small images, lavapipe): it agrees with the atlas in the particles' footprints and nowhere
//! else differs, within a FLIP bound; finer atlas tiles are closer to it. The atlas's
//! per-particle tiles follow the particles' screen size, and a full atlas lowers tiles, then
//! drops particles, and says so.

#[macro_use]
mod common;

use common::assert_clean;
use fg_passes::Gpu;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::passes::post::particle_tiles::{
    ParticleAtlasStats, frame_particles, take_stats, tile_for,
};

const PARTICLES_REFERENCE: &str = include_str!("frames/particles_reference.ron");
const DOOM_POST: &str = include_str!("frames/doom_post.ron");
const SCENE_FILE: &str = "scene/scenes/doom_room.ron";
const RESOLUTION: (u32, u32) = (160, 90);

/// particles_reference.ron at 160x90, camera and particles frozen, hdr Imported, without the
/// probe capture (the probe cubes Imported instead: both modes see the same black cubes), with
/// `lighting` and the atlas pass's `max_tile`.
fn particle_frame(source: &str, lighting: &str, max_tile: u32) -> String {
    let mut text = source
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
        )
        .replace(
            &format!(r#"inputs: (scene: "{SCENE_FILE}")"#),
            &format!(r#"inputs: (scene: "{SCENE_FILE}", seconds_per_frame: 0.0)"#),
        )
        .replace("seconds_per_frame: 0.033333", "seconds_per_frame: 0.0")
        .replace(
            r#"lighting: "per_pixel""#,
            &format!("lighting: {lighting:?}"),
        )
        .replace(
            r#"Texture(name: "hdr", format: "rgba16float")"#,
            r#"Texture(name: "hdr", format: "rgba16float", lifetime: Imported)"#,
        )
        .replace(
            "mips: 5, layers: 48, lifetime: Persistent",
            "mips: 5, layers: 48, lifetime: Imported",
        );
    let atlas = r#"writes: [(resource: "particle_atlas", usage: StorageWrite)],"#;
    assert!(text.contains(atlas), "the atlas pass changed");
    text = text.replace(
        atlas,
        &format!("{atlas}\n            params: (max_tile: {max_tile}),"),
    );
    remove_pass(&text, "probe_capture")
}

/// `source` without the pass named `name` (its whole `Pass( ... ),` entry).
fn remove_pass(source: &str, name: &str) -> String {
    let at = source
        .find(&format!("name: \"{name}\","))
        .unwrap_or_else(|| panic!("no pass {name}"));
    let start = source[..at].rfind("        Pass(").unwrap();
    let end = at + source[at..].find("\n        ),\n").unwrap() + "\n        ),\n".len();
    format!("{}{}", &source[..start], &source[end..])
}

/// One frame of `source`: hdr, and the GPU ms of the submissions named `timed` (None without
/// timestamps) over `frames` more frames (the first frame captures and bakes).
fn particle_run(
    gpu: &Gpu,
    source: &str,
    timed: &[&str],
    frames: u32,
) -> (HdrImage, Vec<Option<f64>>) {
    let mut executor = common::executor(
        gpu,
        "particles_reference.ron",
        source,
        &Default::default(),
        &Default::default(),
    );
    executor.run_repetition(1);
    let image = read_hdr(gpu, &executor, "hdr").unwrap_or_else(|e| panic!("{e}"));
    let mut times = vec![None; timed.len()];
    for _ in 0..frames {
        let repetition = executor.run_repetition(1);
        for (k, name) in timed.iter().enumerate() {
            let ms: f64 = executor
                .schedule
                .submissions
                .iter()
                .enumerate()
                .filter(|(_, s)| s.frame == 0 && executor.graph.pass(s.pass).name == *name)
                .filter_map(|(i, _)| repetition.gpu_ms[i])
                .sum();
            if repetition.gpu_ms.iter().any(Option::is_some) {
                times[k] = Some(times[k].unwrap_or(0.0) + ms / f64::from(frames));
            }
        }
    }
    (image, times)
}

/// Pixel rectangles (min inclusive, max exclusive) of the emitters' bounding cubes on screen,
/// grown by a pixel: where particles may draw.
fn emitter_footprints() -> Vec<[i64; 4]> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene =
        fg_scene::build_scene(&fg_scene::load_scene_desc(&root.join(SCENE_FILE)).unwrap()).unwrap();
    let camera = scene
        .camera_at(0.0, RESOLUTION.0 as f32 / RESOLUTION.1 as f32)
        .unwrap();
    let view_proj = camera.projection_matrix() * camera.view_matrix();
    scene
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
        .collect()
}

fn luminance(t: &[f32; 4]) -> f64 {
    f64::from(common::luminance(t))
}

/// Over the pixels where either image differs from `behind` (the frame without particles): the
/// mean absolute luminance difference of `a` and `b` over the mean luminance `b` adds to
/// `behind`, and how many pixels that is.
fn particle_error(a: &HdrImage, b: &HdrImage, behind: &HdrImage) -> (f64, usize) {
    let (mut difference, mut added, mut n) = (0.0, 0.0, 0);
    for ((x, y), z) in a.texels.iter().zip(&b.texels).zip(&behind.texels) {
        if x == z && y == z {
            continue;
        }
        difference += (luminance(x) - luminance(y)).abs();
        added += (luminance(y) - luminance(z)).abs();
        n += 1;
    }
    (difference / added.max(1e-9), n)
}

/// `image` Reinhard-tonemapped and gamma-encoded (as `save_png`, unscaled): what FLIP compares.
fn ldr(image: &HdrImage) -> fg_passes::RgbaImage {
    let mut pixels = Vec::with_capacity(image.texels.len() * 4);
    for t in &image.texels {
        for c in &t[..3] {
            pixels.push(((c / (1.0 + c)).powf(1.0 / 2.2) * 255.0).round() as u8);
        }
        pixels.push(255);
    }
    fg_passes::RgbaImage {
        width: image.width,
        height: image.height,
        pixels,
    }
}

/// FLIP of `a` against `b` (their `ldr` images): the mean over the image, and the mean over the
/// pixels where either differs from `behind` (the frame without particles).
fn particle_flip(a: &HdrImage, b: &HdrImage, behind: &HdrImage) -> (f64, f64) {
    let map = ldr(a).flip_map(&ldr(b)).unwrap();
    let whole = map.iter().map(|&e| f64::from(e)).sum::<f64>() / map.len() as f64;
    let drawn: Vec<f64> = map
        .iter()
        .zip(a.texels.iter().zip(&b.texels).zip(&behind.texels))
        .filter(|(_, ((x, y), z))| x != z || y != z)
        .map(|(&e, _)| f64::from(e))
        .collect();
    (whole, drawn.iter().sum::<f64>() / drawn.len().max(1) as f64)
}

/// particles_reference.ron with `lighting: "atlas"` renders hdr as doom_post.ron does (the extra
/// declared reads change nothing); `"per_pixel"` differs from it only inside the emitters'
/// footprints, and there by at most 25% of the light the particles add (mean absolute luminance
/// difference over the particle pixels), and FLIP of the atlas image against the per-pixel one
/// is under 0.001 over the image and 0.01 over the particle pixels; the per-pixel GPU cost of the
/// particles pass is printed beside the atlas pass and the atlas-lit particles.
fn per_pixel_particle_lighting_agrees_with_the_atlas_in_particle_footprints_and_nowhere_else(
    gpu: &Gpu,
) {
    let timed = ["particle_lighting", "particles"];
    let (atlas, atlas_ms) = particle_run(
        gpu,
        &particle_frame(PARTICLES_REFERENCE, "atlas", 32),
        &timed,
        3,
    );
    let (production, _) = particle_run(gpu, &particle_frame(DOOM_POST, "atlas", 32), &[], 0);
    let (per_pixel, per_pixel_ms) = particle_run(
        gpu,
        &particle_frame(PARTICLES_REFERENCE, "per_pixel", 32),
        &timed,
        3,
    );
    let none = remove_pass(
        &particle_frame(PARTICLES_REFERENCE, "atlas", 32),
        "particles",
    );
    let (behind, _) = particle_run(gpu, &none, &[], 0);
    assert!(
        atlas.texels == production.texels,
        "the reference frame with lighting \"atlas\" differs from doom_post.ron"
    );
    eprintln!(
        "GPU ms per frame (lavapipe): atlas mode [particle_lighting, particles] {atlas_ms:.3?}; per_pixel mode {per_pixel_ms:.3?}"
    );
    let footprints = emitter_footprints();
    assert!(!footprints.is_empty(), "no emitter in front of the camera");
    let mut outside = 0;
    let mut inside = 0;
    for (i, (a, b)) in atlas.texels.iter().zip(&per_pixel.texels).enumerate() {
        if a == b {
            continue;
        }
        let (x, y) = (
            (i as u32 % RESOLUTION.0) as i64,
            (i as u32 / RESOLUTION.0) as i64,
        );
        if footprints
            .iter()
            .any(|r| x >= r[0] && y >= r[1] && x < r[2] && y < r[3])
        {
            inside += 1;
        } else {
            outside += 1;
        }
    }
    let (error, pixels) = particle_error(&atlas, &per_pixel, &behind);
    let (flip, flip_drawn) = particle_flip(&atlas, &per_pixel, &behind);
    eprintln!(
        "atlas (32) vs per-pixel: {inside} pixels differ inside {} footprints, {outside} outside; over {pixels} particle pixels the mean |luminance difference| is {error:.4} of the particles' light; FLIP {flip:.5} over the image, {flip_drawn:.5} over the particle pixels",
        footprints.len()
    );
    if let Ok(dir) = std::env::var("FGC_REFERENCE_IMAGES") {
        let dir = std::path::Path::new(&dir);
        common::save_hdr_png(&atlas, &dir.join("particles_atlas.png"), 1.0);
        common::save_hdr_png(&per_pixel, &dir.join("particles_per_pixel.png"), 1.0);
        let difference = HdrImage {
            width: atlas.width,
            height: atlas.height,
            texels: atlas
                .texels
                .iter()
                .zip(&per_pixel.texels)
                .map(|(a, b)| {
                    [
                        (a[0] - b[0]).abs(),
                        (a[1] - b[1]).abs(),
                        (a[2] - b[2]).abs(),
                        1.0,
                    ]
                })
                .collect(),
        };
        common::save_hdr_png(&difference, &dir.join("particles_difference_x8.png"), 8.0);
    }
    assert_eq!(
        outside, 0,
        "per-pixel lighting changed pixels outside every emitter"
    );
    assert!(
        inside > 20,
        "per-pixel lighting changed only {inside} pixels"
    );
    assert!(
        error < 0.25,
        "the atlas is {error:.3} away from the per-pixel reference"
    );
    assert!(
        flip < 0.001 && flip_drawn < 0.01,
        "FLIP of the atlas against the per-pixel reference: {flip:.5} over the image, {flip_drawn:.5} over the particles"
    );
    assert_clean(gpu);
}

/// The atlas's error against the per-pixel reference at `max_tile` 8, 16, 32 and 64 (each
/// particle's tile follows its screen size up to it): printed, and each finer cap no worse than
/// 1.05x the coarser one, 64 better than 8.
fn finer_atlas_tiles_are_closer_to_the_per_pixel_reference(gpu: &Gpu) {
    let (reference, _) = particle_run(
        gpu,
        &particle_frame(PARTICLES_REFERENCE, "per_pixel", 32),
        &[],
        0,
    );
    let none = remove_pass(
        &particle_frame(PARTICLES_REFERENCE, "atlas", 32),
        "particles",
    );
    let (behind, _) = particle_run(gpu, &none, &[], 0);
    let errors: Vec<(u32, f64)> = [8, 16, 32, 64]
        .into_iter()
        .map(|tile| {
            let (atlas, _) = particle_run(
                gpu,
                &particle_frame(PARTICLES_REFERENCE, "atlas", tile),
                &[],
                0,
            );
            (tile, particle_error(&atlas, &reference, &behind).0)
        })
        .collect();
    eprintln!("atlas error against per-pixel by tile size: {errors:.4?}");
    for pair in errors.windows(2) {
        assert!(
            pair[1].1 <= pair[0].1 * 1.05,
            "tile {} ({:.4}) is further from the reference than tile {} ({:.4})",
            pair[1].0,
            pair[1].1,
            pair[0].0,
            pair[0].1
        );
    }
    assert!(
        errors[3].1 < errors[0].1,
        "max_tile 64 is no better than max_tile 8: {errors:?}"
    );
    assert_clean(gpu);
}

/// sweeps/scenes/particles_close.ron: a plume a metre and a half in front of the first camera
/// (emitter 1) and one ninety metres away (emitter 4).
const CLOSE_SCENE: &str = "sweeps/scenes/particles_close.ron";

/// The particle atlas stats of the last frame of `source` (run for two repetitions).
fn atlas_stats(gpu: &Gpu, source: &str) -> ParticleAtlasStats {
    take_stats();
    let (_, _) = particle_run(gpu, source, &[], 1);
    let stats = take_stats();
    assert!(
        stats.len() >= 2,
        "one stats record a frame: {}",
        stats.len()
    );
    stats.into_iter().last().unwrap()
}

/// Each smoke particle's tile follows its billboard's width on screen: the near plume's
/// particles (over 32 pixels wide at 160x90) get 32, the far plume's (a pixel or two) get 8,
/// every tile is `tile_for` its width, embers get none, and the atlas holds them all.
fn atlas_tile_sizes_follow_particle_screen_size_near_and_far(gpu: &Gpu) {
    let source = particle_frame(PARTICLES_REFERENCE, "atlas", 32).replace(SCENE_FILE, CLOSE_SCENE);
    let stats = atlas_stats(gpu, &source);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = fg_scene::build_scene(&fg_scene::load_scene_desc(&root.join(CLOSE_SCENE)).unwrap())
        .unwrap();
    let mut first = 0;
    let mut by_emitter = Vec::new();
    for emitter in &scene.emitters {
        let count = emitter.count as usize;
        by_emitter.push((emitter.kind, &stats.tiles[first..first + count]));
        first += count;
    }
    assert_eq!(first, stats.tiles.len(), "a stats entry per particle");
    for (kind, tiles) in &by_emitter {
        for &(tile, width) in *tiles {
            let expected = if *kind == fg_scene::EmitterKind::Smoke {
                tile_for(width, 32)
            } else {
                0
            };
            assert_eq!(tile, expected, "{kind:?} particle {width:.1} px wide");
        }
    }
    let (near, far) = (by_emitter[1].1, by_emitter[4].1);
    let widths = |tiles: &[(u32, f32)]| {
        let w: Vec<f32> = tiles.iter().map(|t| t.1).collect();
        (
            w.iter().copied().fold(f32::MAX, f32::min),
            w.iter().copied().fold(0.0, f32::max),
        )
    };
    eprintln!(
        "near plume: widths {:.1?} px, far plume: {:.1?} px; tiles by size: {:?}",
        widths(near),
        widths(far),
        [32, 16, 8, 0].map(|s| stats.tiles.iter().filter(|t| t.0 == s).count())
    );
    assert!(near.iter().all(|t| t.0 == 32), "near tiles: {near:?}");
    assert!(far.iter().all(|t| t.0 == 8), "far tiles: {far:?}");
    assert_eq!((stats.lowered, stats.dropped), (0, 0));
    assert_clean(gpu);
}

/// `fixed_tile` gives every smoke particle that tile whatever its width on screen (64: larger
/// than `max_tile`, which it replaces; 8: the far plume's size for the near plume too), embers
/// none, and the 1024 x 1024 atlas holds them all.
fn a_fixed_tile_gives_every_smoke_particle_that_tile(gpu: &Gpu) {
    let adaptive =
        particle_frame(PARTICLES_REFERENCE, "atlas", 32).replace(SCENE_FILE, CLOSE_SCENE);
    for fixed in [64, 8] {
        let source = adaptive.replace(
            "params: (max_tile: 32),",
            &format!("params: (max_tile: 32, fixed_tile: {fixed}),"),
        );
        assert_ne!(source, adaptive, "the atlas pass's params changed");
        let stats = atlas_stats(gpu, &source);
        let sizes: std::collections::BTreeSet<u32> = stats.tiles.iter().map(|t| t.0).collect();
        let smoke = stats.tiles.iter().filter(|t| t.0 > 0).count();
        eprintln!("fixed_tile {fixed}: {smoke} smoke tiles, sizes {sizes:?}");
        assert_eq!(sizes.into_iter().collect::<Vec<_>>(), [0, fixed]);
        assert!(smoke > 100, "{smoke} smoke tiles");
        assert_eq!((stats.lowered, stats.dropped), (0, 0));
    }
    assert_clean(gpu);
}

/// The rule's work at sweeps/full.ron's cameras (frames 10 and 150 of doom_room's walk at
/// 320x180, 30 frames a second): texels lit a frame, by coverage up to 32 against every particle
/// at one fixed size. The rule never lights more than fixed 32, and fewer wherever a particle is
/// under 17 pixels wide; the counts are printed for docs/RESULTS.md (lavapipe's timings of the
/// atlas pass are too noisy under load to show it).
fn the_rule_lights_no_more_texels_than_fixed_tiles_at_the_sweep_cameras(_: &Gpu) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene =
        fg_scene::build_scene(&fg_scene::load_scene_desc(&root.join(SCENE_FILE)).unwrap()).unwrap();
    let resolution = (320, 180);
    let texels = |camera: u64, tiles: (u32, u32)| -> u64 {
        let seconds = camera as f32 / 30.0;
        let view = scene.camera_at(seconds, 320.0 / 180.0).unwrap();
        let (particles, stats) =
            frame_particles(&scene, &view, resolution, seconds, (1024, 1024), tiles);
        assert_eq!(
            (stats.lowered, stats.dropped),
            (0, 0),
            "{tiles:?} at {camera}"
        );
        particles.iter().map(|p| u64::from(p.tile[2]).pow(2)).sum()
    };
    for camera in [10, 150] {
        let rule = texels(camera, (8, 32));
        let fixed = [8, 16, 32, 64].map(|n| texels(camera, (n, n)));
        eprintln!("camera {camera}: texels lit by the rule {rule}, fixed 8/16/32/64 {fixed:?}");
        assert!(
            rule <= fixed[2],
            "the rule lit {rule} texels, fixed 32 {}",
            fixed[2]
        );
        assert!(
            rule >= fixed[0],
            "the rule lit {rule} texels, fixed 8 {}",
            fixed[0]
        );
    }
}

/// An atlas too small for every tile (64x64: four 32x32 tiles' room for 216 smoke particles)
/// lowers tiles, then drops particles, says so in the stats, keeps every tile inside the atlas
/// without overlap, and renders without a validation error.
fn a_full_particle_atlas_lowers_tiles_then_drops_and_reports_it(gpu: &Gpu) {
    let full =
        r#"Texture(name: "particle_atlas", format: "rgba16float", size: Absolute(1024, 1024))"#;
    let source = particle_frame(PARTICLES_REFERENCE, "atlas", 32).replace(SCENE_FILE, CLOSE_SCENE);
    assert!(source.contains(full), "the atlas declaration changed");
    let source = source.replace(full, &full.replace("1024, 1024", "64, 64"));
    let stats = atlas_stats(gpu, &source);
    let smoke = stats.tiles.iter().filter(|t| t.0 > 0).count();
    let cells: u32 = stats.tiles.iter().map(|t| (t.0 / 8) * (t.0 / 8)).sum();
    eprintln!(
        "64x64 atlas: {smoke} tiles ({cells} of 64 8x8 cells), {} lowered, {} dropped",
        stats.lowered, stats.dropped
    );
    assert!(stats.lowered > 0 && stats.dropped > 0, "{stats:?}");
    assert!(cells <= 64, "{cells} cells in a 64x64 atlas");
    assert_eq!(smoke, 64, "the atlas should be full of 8x8 tiles");
    assert_clean(gpu);
}

/// The frame file holds to doom_post.ron: the same frame but for its header, name and the
/// particles pass's extra reads and `lighting`.
fn particles_reference_frame_is_doom_post_with_the_reference_reads(_gpu: &Gpu) {
    let strip = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !l.starts_with("//"))
            .filter(|l| {
                !l.contains("name: \"doom_post\"") && !l.contains("name: \"particles_reference\"")
            })
            .map(|l| l.replace(r#", lighting: "per_pixel""#, ""))
            .collect()
    };
    let (reference, post) = (strip(PARTICLES_REFERENCE), strip(DOOM_POST));
    let extra: Vec<&String> = reference.iter().filter(|l| !post.contains(l)).collect();
    assert!(extra.is_empty(), "lines doom_post.ron lacks: {extra:?}");
    let added = reference.len() - post.len();
    assert_eq!(
        added, 5,
        "the reference frame adds {added} lines, not the 5 reads"
    );
}

/// Each bad reference param, or the per-pixel reference without its reads, is a setup error
/// naming its pass and what is wrong.
fn bad_reference_params_are_errors_at_their_pass(gpu: &Gpu) {
    let reference = particle_frame(PARTICLES_REFERENCE, "per_pixel", 32);
    let cases = [
        (reference.replace(r#"lighting: "per_pixel""#, r#"lighting: "bicubic""#), "'particles'", "lighting 'bicubic': expected \"atlas\" or \"per_pixel\""),
        (particle_frame(DOOM_POST, "atlas", 32).replace(
            "seconds_per_frame: 0.0),\n        ),\n        // The blur chain",
            "seconds_per_frame: 0.0, lighting: \"per_pixel\"),\n        ),\n        // The blur chain",
        ), "'particles'", "lighting: \"per_pixel\" reads `shadow_atlas` (sampled), `cluster_offsets` (storage_read)"),
        (particle_frame(PARTICLES_REFERENCE, "per_pixel", 4), "'particle_lighting'", "max_tile 4: expected 8, 16, 32 or 64"),
        (particle_frame(PARTICLES_REFERENCE, "per_pixel", 32).replace("params: (max_tile: 32),", "params: (max_tile: 32, fixed_tile: 12),"), "'particle_lighting'", "12: expected 8, 16, 32 or 64"),
        (particle_frame(PARTICLES_REFERENCE, "per_pixel", 32).replace("size: Absolute(1024, 1024)", "size: Absolute(16, 16)"), "'particle_lighting'", "the particle atlas (16x16) is smaller than one tile of max_tile 32"),
    ];
    for (source, pass, expected) in &cases {
        assert!(
            *source != reference,
            "the edit for {expected} did not apply"
        );
        let message = common::setup_error(gpu, source);
        assert!(
            message.contains(pass) && message.contains(expected),
            "expected {pass}: {expected}, got {message}"
        );
    }
}

gpu_tests!(
    per_pixel_particle_lighting_agrees_with_the_atlas_in_particle_footprints_and_nowhere_else,
    atlas_tile_sizes_follow_particle_screen_size_near_and_far,
    a_fixed_tile_gives_every_smoke_particle_that_tile,
    the_rule_lights_no_more_texels_than_fixed_tiles_at_the_sweep_cameras,
    a_full_particle_atlas_lowers_tiles_then_drops_and_reports_it,
    finer_atlas_tiles_are_closer_to_the_per_pixel_reference,
    particles_reference_frame_is_doom_post_with_the_reference_reads,
    bad_reference_params_are_errors_at_their_pass,
);
