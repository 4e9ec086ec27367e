//! Lights evaluated per pixel over lights truly reaching it, on the CPU
//! ([`fg_scene::measure_light_ratio`]: the opaque pass's `mode: "count"` by ray casting), for the
//! DOOM room at 64, 256 and 1024 lights over its camera walk, with the CPU build time of each
//! grid; sweeps grid settings in seconds (docs/RESULTS.md's cluster grid table).
//!
//! `cargo run --release -p fg-scene --example light_ratio -- [WxH] [near_extended far_extended]`
//! FG_TIMES=0,2,4 (seconds on the camera walk; default 0,2,...,12), FG_SLICES=1 (per-slice rows),
//! FG_GRIDS="16,8,24;32,16,48" (cells across, down and in depth; default the frame's 16,8,24),
//! FG_LIGHTS=256 (default 64,256,1024).

use std::time::Instant;

use fg_scene::{
    GridConfig, LightRatio, build_clusters, build_scene, load_scene_desc, measure_light_ratio,
};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let resolution = args
        .first()
        .and_then(|a| {
            let (w, h) = a.split_once('x')?;
            Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?))
        })
        .unwrap_or((320, 180));
    let defaults = GridConfig::default();
    let list = |name: &str, separator: char| -> Option<Vec<String>> {
        let value = std::env::var(name).ok()?;
        Some(value.split(separator).map(str::to_string).collect())
    };
    let numbers =
        |text: &str| -> Vec<u32> { text.split(',').filter_map(|t| t.parse().ok()).collect() };
    let grids: Vec<[u32; 3]> = list("FG_GRIDS", ';')
        .map(|grids| {
            grids
                .iter()
                .map(|g| {
                    <[u32; 3]>::try_from(numbers(g))
                        .unwrap_or_else(|_| panic!("FG_GRIDS: '{g}' is not three numbers"))
                })
                .collect()
        })
        .unwrap_or_else(|| vec![defaults.dims()]);
    let light_counts = std::env::var("FG_LIGHTS")
        .map(|v| numbers(&v))
        .unwrap_or_else(|_| vec![64, 256, 1024]);
    let near_extended = args.get(1).and_then(|a| a.parse().ok());
    let far_extended = args.get(2).and_then(|a| a.parse().ok());
    let times: Vec<f32> = std::env::var("FG_TIMES")
        .ok()
        .map(|v| v.split(',').filter_map(|t| t.parse().ok()).collect())
        .unwrap_or_else(|| (0..=6).map(|k| k as f32 * 2.0).collect());
    println!(
        "{}x{}, near_extended {}, far_extended {}, times {times:?}",
        resolution.0,
        resolution.1,
        near_extended.unwrap_or(defaults.near_extended()),
        far_extended.unwrap_or(defaults.far_extended()),
    );
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/doom_room.ron");
    for dims in grids {
        let grid = GridConfig::new(
            dims,
            near_extended.unwrap_or(defaults.near_extended()),
            far_extended.unwrap_or(defaults.far_extended()),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        println!("grid {dims:?} ({} cells)", grid.cell_count());
        for &lights in &light_counts {
            let mut desc = load_scene_desc(&path).unwrap_or_else(|e| panic!("{e}"));
            if let Some(procedural) = desc.procedural.as_mut() {
                procedural.lights = lights;
            }
            let scene = build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
            let items = scene.cluster_items();
            let mut sums = LightRatio::default();
            for &time in &times {
                if let Some(view) = measure_light_ratio(&scene, &items, time, resolution, &grid) {
                    sums.add(&view);
                }
            }
            let shape =
                |(evaluated, reaching): (u64, u64)| evaluated as f64 / reaching.max(1) as f64;
            let aspect = resolution.0 as f32 / resolution.1 as f32;
            let build_us = times
                .iter()
                .filter_map(|&t| scene.camera_at(t, aspect).ok())
                .map(|camera| fastest_build_us(&camera, &items, &grid))
                .sum::<f64>()
                / times.len().max(1) as f64;
            println!(
                "  {lights:>5} lights: ratio {:.3} ({:.2} evaluated, {:.2} reaching per pixel), misses {}; point lights {:.3}, projectors {:.3}; build {build_us:.0} us",
                sums.ratio(),
                sums.evaluated as f64 / sums.pixels.max(1) as f64,
                sums.reaching as f64 / sums.pixels.max(1) as f64,
                sums.misses,
                shape(sums.point),
                shape(sums.projector),
            );
            if std::env::var("FG_SLICES").is_ok() {
                let waste = (sums.evaluated - sums.reaching).max(1) as f64;
                for (slice, (pixels, evaluated, reaching)) in sums.per_slice.iter().enumerate() {
                    if *pixels > 0 {
                        println!(
                            "      slice {slice:>2}: {pixels:>7} px, ratio {:>6.2}, share of the waste {:>5.1}%",
                            *evaluated as f64 / (*reaching).max(1) as f64,
                            100.0 * (*evaluated - *reaching) as f64 / waste
                        );
                    }
                }
            }
        }
    }
}

/// The fastest of a few cluster builds of one view, in microseconds (the criterion bench,
/// scene/benches/cluster.rs, is the careful measurement; this is the table's column).
fn fastest_build_us(
    camera: &fg_scene::Camera,
    items: &fg_scene::ClusterItems,
    grid: &GridConfig,
) -> f64 {
    (0..5)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(build_clusters(camera, items, grid));
            start.elapsed().as_secs_f64() * 1e6
        })
        .fold(f64::INFINITY, f64::min)
}
