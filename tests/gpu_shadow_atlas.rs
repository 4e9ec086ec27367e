//! GPU tests of the shadow atlas's variable tile sizes and time slicing on
//! tests/frames/doom_lit.ron (160x90, the camera walking and the boxes moving): with tiles of
//! three or more sizes the cached atlas equals re-rendering every tile, bit for bit, with
//! nothing moving and with objects moving; a full atlas lowers, then drops the least important
//! lights, says so, and still equals the re-rendered one; a budget of tile updates holds every
//! frame, no update waits longer than the budget allows, and the lag it costs against full
//! updates (stale tiles, frames behind, the L-buffer's difference) is measured. Without an
//! adapter they fail, saying how to get one, unless FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use std::collections::BTreeSet;

use common::assert_clean;
use fg_passes::Gpu;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::passes::clustered::shadow_atlas::{ShadowFrameStats, take_stats, tiles_of};
use fg_scene::Scene;

const LIT: &str = include_str!("frames/doom_lit.ron");
/// The frame's inputs as doom_lit.ron opens them.
const SCENE: &str = r#"inputs: (scene: "scene/scenes/doom_room.ron""#;
const RESOLUTION: (u32, u32) = (160, 90);
/// The atlas as doom_lit.ron declares it.
const ATLAS: &str = "size: Absolute(2048, 2048)";
/// Sizes by distance: 256 within 4 m, 128 to 8 m, 64 to 16 m, 32 beyond.
const SIZES: &str = "cached: true, min_tile: 32, lod_distance: 4.0";

/// doom_lit.ron at [`RESOLUTION`] without the composite's effects, the scene advancing
/// `seconds_per_frame` a frame, the shadow pass's `cached: true` replaced by `shadow_params`,
/// `hdr` Imported, then each `(from, to)`.
fn frame(seconds_per_frame: f32, shadow_params: &str, edits: &[(&str, &str)]) -> String {
    let scene = format!(
        r#"inputs: (scene: "scene/scenes/doom_room.ron", seconds_per_frame: {seconds_per_frame}"#
    );
    let mut all = vec![
        (
            "resolution: (320, 180)",
            format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
        ),
        (SCENE, scene),
        (
            "params: (fog: true)",
            "params: (fog: false, reflections: false)".into(),
        ),
        ("cached: true", shadow_params.into()),
    ];
    all.extend(edits.iter().map(|&(a, b)| (a, b.to_string())));
    let mut text = LIT.to_string();
    for (from, to) in all {
        assert!(text.contains(from), "doom_lit.ron has no `{from}`");
        text = text.replace(from, &to);
    }
    common::imported(text, &["hdr"])
}

fn scene() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scene/scenes/doom_room.ron");
    fg_scene::build_scene(&fg_scene::load_scene_desc(&path).unwrap()).unwrap()
}

/// Runs `frames` frames: the last L-buffer and every frame's stats.
fn lbuffer(gpu: &Gpu, source: &str, frames: u32) -> (HdrImage, Vec<ShadowFrameStats>) {
    take_stats();
    let executor = common::run(gpu, "doom_lit.ron", source, frames);
    (read_hdr(gpu, &executor, "hdr").unwrap(), take_stats())
}

/// Every caster's tiles lie inside the `(width, height)` atlas and no two share a texel.
fn assert_disjoint(stats: &ShadowFrameStats, (width, height): (u32, u32)) {
    let tiles: Vec<(u32, u32, u32)> = stats
        .cells
        .iter()
        .zip(&stats.sizes)
        .flat_map(|(cells, &s)| cells.iter().map(move |&(x, y)| (x, y, s)))
        .collect();
    for (i, &(ax, ay, a)) in tiles.iter().enumerate() {
        assert!(
            ax + a <= width && ay + a <= height,
            "frame {}: tile outside",
            stats.frame
        );
        for &(bx, by, b) in &tiles[i + 1..] {
            let apart = ax + a <= bx || bx + b <= ax || ay + a <= by || by + b <= ay;
            assert!(apart, "frame {}: tiles overlap", stats.frame);
        }
    }
}

/// Tiles of the casters whose (light, size) was not held the frame before: they took new cells.
fn placed_tiles(scene: &Scene, before: &ShadowFrameStats, now: &ShadowFrameStats) -> usize {
    let held: BTreeSet<(usize, u32)> = before
        .casters
        .iter()
        .copied()
        .zip(before.sizes.iter().copied())
        .collect();
    now.casters
        .iter()
        .zip(&now.sizes)
        .filter(|&(&l, &s)| !held.contains(&(l, s)))
        .map(|(&l, _)| tiles_of(&scene.lights[l].shape))
        .sum()
}

/// Sizes from distance over six frames of the walk (0.5 s a frame, the boxes moving): every
/// frame holds tiles of three or more sizes, packed without overlap; the cache renders the
/// tiles of lights that took cells (new or resized) as static tiles, composites the rest, and
/// the L-buffer equals an atlas re-rendered every frame bit for bit. With the camera and the
/// world still, nothing renders after the first frame and the L-buffer is again exact.
fn tiles_of_three_sizes_cached_equal_rerendering_every_tile_moving_or_still(gpu: &Gpu) {
    let scene = scene();
    let frames = 6;
    let (cached, stats) = lbuffer(gpu, &frame(0.5, SIZES, &[]), frames);
    let uncached_params = SIZES.replace("cached: true", "cached: false");
    let (rerendered, reference_stats) = lbuffer(gpu, &frame(0.5, &uncached_params, &[]), frames);
    let all_tiles: usize = stats[0]
        .casters
        .iter()
        .map(|&l| tiles_of(&scene.lights[l].shape))
        .sum();
    for (i, s) in stats.iter().enumerate() {
        let mut by_size = std::collections::BTreeMap::new();
        for &size in &s.sizes {
            *by_size.entry(size).or_insert(0) += 1;
        }
        eprintln!(
            "frame {}: lights per tile size {by_size:?}; {} tiles rendered ({} static, {} \
             composited for motion)",
            s.frame, s.rendered_tiles, s.static_tiles, s.moved_tiles
        );
        assert!(by_size.len() >= 3, "frame {}: sizes {by_size:?}", s.frame);
        assert_disjoint(s, (2048, 2048));
        assert!(
            s.lowered.is_empty() && s.dropped.is_empty(),
            "the atlas has room"
        );
        assert!(s.waiting.is_empty() && s.stale.is_empty(), "no budget set");
        assert_eq!(s.casters, reference_stats[i].casters);
        assert_eq!(s.sizes, reference_stats[i].sizes);
        if i > 0 {
            assert_eq!(
                s.static_tiles,
                placed_tiles(&scene, &stats[i - 1], s),
                "frame {}",
                s.frame
            );
            assert_eq!(s.rendered_tiles, s.static_tiles + s.moved_tiles);
        }
    }
    assert!(
        stats[1..].iter().any(|s| s.static_tiles > 0)
            && stats[1..].iter().any(|s| s.moved_tiles > 0),
        "no light resized or came, or nothing moved in a tile: the test shows little"
    );
    assert!(
        reference_stats
            .iter()
            .all(|s| s.rendered_tiles == all_tiles)
    );
    assert!(
        cached.texels == rerendered.texels,
        "cached tiles of several sizes shade differently from re-rendered ones"
    );

    let (still, still_stats) = lbuffer(gpu, &frame(0.0, SIZES, &[]), 3);
    let (still_reference, _) = lbuffer(gpu, &frame(0.0, &uncached_params, &[]), 3);
    let rendered: Vec<usize> = still_stats.iter().map(|s| s.rendered_tiles).collect();
    assert_eq!(rendered[1..], [0, 0], "{rendered:?}");
    assert!(
        still.texels == still_reference.texels,
        "still: cached != re-rendered"
    );
    assert_clean(gpu);
}

/// A 512 x 256 atlas (two 256 roots) with `min_tile` 64 holds 32 tiles; the frame wants 8
/// cubes and 16 projectors (64 tiles): every light is lowered to 64 (those asking 128 or 256
/// among them) before any is dropped, and the dropped are the least important; the warnings
/// say so; the tiles never overlap and the L-buffer equals the re-rendered atlas's.
fn a_full_atlas_lowers_then_drops_the_least_important_and_stays_exact(gpu: &Gpu) {
    let params = "cached: true, min_tile: 64, lod_distance: 4.0, point_lights: Some(8), projectors: Some(16)";
    let small = [(ATLAS, "size: Absolute(512, 256)")];
    take_stats();
    let executor = common::run(gpu, "doom_lit.ron", &frame(0.5, params, &small), 3);
    let cached = read_hdr(gpu, &executor, "hdr").unwrap();
    let stats = take_stats();
    let warnings = executor.pass_warnings();
    let mut lowered = 0;
    let uncached = params.replace("cached: true", "cached: false");
    let (rerendered, _) = lbuffer(gpu, &frame(0.5, &uncached, &small), 3);
    for s in &stats {
        let held: usize = s.cells.iter().map(Vec::len).sum();
        eprintln!(
            "frame {}: {} lights wanted, {} hold {held} tiles (sizes {:?}), lowered {:?}, \
             dropped {:?}",
            s.frame,
            s.wanted.len(),
            s.casters.len(),
            s.sizes,
            s.lowered,
            s.dropped
        );
        assert_disjoint(s, (512, 256));
        assert!(
            s.sizes.iter().all(|&size| size == 64),
            "lowered to 64 first"
        );
        assert!(!s.dropped.is_empty());
        // The dropped are the least important: the tail of the ranking.
        let tail = &s.wanted[s.wanted.len() - s.dropped.len()..];
        assert_eq!(
            s.dropped.iter().collect::<BTreeSet<_>>(),
            tail.iter().collect::<BTreeSet<_>>(),
            "frame {}",
            s.frame
        );
        assert!(held <= 32);
        lowered += s.lowered.len();
    }
    assert!(
        lowered > 0,
        "no light asked more than 64: the test shows little"
    );
    eprintln!("warnings: {warnings:?}");
    assert!(
        warnings
            .iter()
            .any(|(pass, m)| pass == "shadows" && m.contains("atlas was full")),
        "{warnings:?}"
    );
    assert!(
        cached.texels == rerendered.texels,
        "a full atlas: cached != re-rendered"
    );
    assert_clean(gpu);
}

/// Mean |luminance difference| over mean luminance.
fn relative_difference(a: &HdrImage, b: &HdrImage) -> f64 {
    let lum = |t: &[f32; 4]| f64::from(0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]);
    let (mut difference, mut total) = (0.0, 0.0);
    for (x, y) in a.texels.iter().zip(&b.texels) {
        difference += (lum(x) - lum(y)).abs();
        total += lum(y);
    }
    difference / total.max(1e-9)
}

/// Budgets of 8, 16 and 32 tile updates a frame with `far_refresh`, against every due update
/// every frame: 16 frames at 0.1 s with the boxes moving and the camera walking, all cached,
/// in lockstep. No frame renders more than its budget; no update waits more than
/// ceil(tiles / budget) frames (the longest waiting go first); the full run never shows a
/// stale tile. The lag is measured per budget: waiting and stale tiles, how far behind the
/// stale ones are, and the L-buffer's difference from the full run's.
fn time_slicing_keeps_the_budget_bounds_the_wait_and_its_lag_is_measured(gpu: &Gpu) {
    const SECONDS: f32 = 0.1;
    const BUDGETS: [u32; 3] = [8, 16, 32];
    let frames = 16;
    let mut params = vec![SIZES.to_string()];
    params.extend(BUDGETS.map(|b| format!("{SIZES}, max_updates: Some({b}), far_refresh: true")));
    let mut executors: Vec<_> = params
        .iter()
        .map(|params| {
            common::executor(
                gpu,
                "doom_lit.ron",
                &frame(SECONDS, params, &[]),
                &Default::default(),
                &Default::default(),
            )
        })
        .collect();
    take_stats();
    // Per run (full first), every frame's stats, and each sliced run's L-buffer difference.
    let mut stats: Vec<Vec<ShadowFrameStats>> = vec![Vec::new(); executors.len()];
    let mut differences: Vec<Vec<f64>> = vec![Vec::new(); BUDGETS.len()];
    for _ in 0..frames {
        let mut images = Vec::new();
        for (k, executor) in executors.iter_mut().enumerate() {
            executor.run_repetition(1);
            stats[k].extend(take_stats());
            images.push(read_hdr(gpu, executor, "hdr").unwrap());
        }
        for (k, d) in differences.iter_mut().enumerate() {
            d.push(relative_difference(&images[k + 1], &images[0]));
        }
    }
    let full = &stats[0];
    assert_eq!(full.len(), frames);
    assert!(
        full.iter()
            .all(|s| s.stale.is_empty() && s.waiting.is_empty())
    );
    for (k, &budget) in BUDGETS.iter().enumerate() {
        let sliced = &stats[k + 1];
        // The most tiles the sliced atlas held: none of them waits longer than the frames the
        // budget takes to go through all of them.
        let tiles = sliced
            .iter()
            .map(|s| s.cells.iter().map(Vec::len).sum::<usize>())
            .max()
            .unwrap_or(0);
        let bound = tiles.div_ceil(budget as usize) as u64;
        let (mut longest_wait, mut stale_tiles, mut behind, mut waits, mut unshadowed) =
            (0u64, 0usize, 0.0f32, 0usize, 0usize);
        for (f, s) in sliced.iter().enumerate() {
            let wait = s.waiting.iter().map(|w| w.2).max().unwrap_or(0);
            if budget == BUDGETS[0] {
                let worst = s.stale.iter().map(|t| t.2).fold(0.0f32, f32::max) / SECONDS;
                eprintln!(
                    "budget {budget}, frame {}: full run {} updates; sliced {} updates, {} \
                     waiting (longest {wait} frames), {} lights unshadowed, {} stale tiles (up \
                     to {worst:.0} frames behind); L-buffer |sliced - full| {:.5} relative",
                    s.frame,
                    full[f].rendered_tiles,
                    s.rendered_tiles,
                    s.waiting.len(),
                    s.unshadowed.len(),
                    s.stale.len(),
                    differences[k][f]
                );
            }
            assert!(s.rendered_tiles <= budget as usize, "frame {}", s.frame);
            longest_wait = longest_wait.max(wait);
            waits += s.waiting.len();
            unshadowed += s.unshadowed.len();
            stale_tiles += s.stale.len();
            behind += s.stale.iter().map(|t| t.2 / SECONDS).sum::<f32>();
        }
        let mean_behind = behind / stale_tiles.max(1) as f32;
        let d = &differences[k];
        let mean_difference = d.iter().sum::<f64>() / d.len() as f64;
        let updates: usize = sliced.iter().map(|s| s.rendered_tiles).sum();
        let full_updates: usize = full.iter().map(|s| s.rendered_tiles).sum();
        eprintln!(
            "time slicing, budget {budget} ({tiles} tiles, {frames} frames): {updates} updates \
             against {full_updates} full; longest wait {longest_wait} frames (bound {bound}), \
             {waits} waiting tile-frames, {unshadowed} unshadowed light-frames, {stale_tiles} \
             stale tile-frames {mean_behind:.2} frames behind on average; L-buffer |sliced - \
             full| mean {mean_difference:.5}, worst frame {:.5}, last {:.5}",
            d.iter().copied().fold(0.0, f64::max),
            d[frames - 1]
        );
        assert!(
            longest_wait <= bound,
            "budget {budget}: a tile waited {longest_wait} frames (bound {bound})"
        );
        if budget == BUDGETS[0] {
            assert!(
                waits > 0 && stale_tiles > 0 && mean_difference > 0.0,
                "the budget never bound: the test shows nothing"
            );
        }
    }
    assert_clean(gpu);
}

/// frames/doom.ron at 320x180 asks for sizes by distance: over its first three frames the
/// atlas holds tiles of three or more sizes, nothing is lowered or dropped, nothing waits.
fn doom_ron_holds_tiles_of_three_sizes(gpu: &Gpu) {
    let source = include_str!("../frames/doom.ron")
        .replace("resolution: (1920, 1080)", "resolution: (320, 180)");
    take_stats();
    common::run(gpu, "frames/doom.ron", &source, 3);
    let stats = take_stats();
    assert_eq!(stats.len(), 3);
    for s in &stats {
        let mut by_size = std::collections::BTreeMap::new();
        for &size in &s.sizes {
            *by_size.entry(size).or_insert(0) += 1;
        }
        eprintln!(
            "doom.ron frame {}: {} lights, lights per tile size {by_size:?}, {} tiles rendered",
            s.frame,
            s.casters.len(),
            s.rendered_tiles
        );
        assert!(by_size.len() >= 3, "frame {}: {by_size:?}", s.frame);
        assert!(s.lowered.is_empty() && s.dropped.is_empty() && s.waiting.is_empty());
        assert_disjoint(s, (2048, 2048));
    }
    assert_clean(gpu);
}

gpu_tests!(
    doom_ron_holds_tiles_of_three_sizes,
    tiles_of_three_sizes_cached_equal_rerendering_every_tile_moving_or_still,
    a_full_atlas_lowers_then_drops_the_least_important_and_stays_exact,
    time_slicing_keeps_the_budget_bounds_the_wait_and_its_lag_is_measured,
);
