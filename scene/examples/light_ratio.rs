//! Lights evaluated per pixel over lights truly reaching it, on the CPU
//! ([`fg_scene::measure_light_ratio`]: the opaque pass's `mode: "count"` by ray casting), for the
//! DOOM room at 64, 256 and 1024 lights over its camera walk; sweeps grid settings in seconds.
//!
//! `cargo run --release -p fg-scene --example light_ratio -- [WxH] [near_extended far_extended]`
//! FG_TIMES=0,2,4 (seconds on the camera walk; default 0,2,...,12), FG_SLICES=1 (per-slice rows),
//! FG_GRID=32,16,48 (the grid's cells across, down and in depth; default 16,8,24).

use fg_scene::{GridConfig, LightRatio, build_scene, load_scene_desc, measure_light_ratio};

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
    let dims = std::env::var("FG_GRID")
        .ok()
        .and_then(|v| {
            let d: Vec<u32> = v.split(',').filter_map(|t| t.parse().ok()).collect();
            <[u32; 3]>::try_from(d).ok()
        })
        .unwrap_or(defaults.dims());
    let near_extended = args.get(1).and_then(|a| a.parse().ok());
    let far_extended = args.get(2).and_then(|a| a.parse().ok());
    let grid = GridConfig::new(
        dims,
        near_extended.unwrap_or(defaults.near_extended()),
        far_extended.unwrap_or(defaults.far_extended()),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let times: Vec<f32> = std::env::var("FG_TIMES")
        .ok()
        .map(|v| v.split(',').filter_map(|t| t.parse().ok()).collect())
        .unwrap_or_else(|| (0..=6).map(|k| k as f32 * 2.0).collect());
    println!(
        "{}x{}, grid {:?}, near_extended {}, far_extended {}, times {times:?}",
        resolution.0,
        resolution.1,
        grid.dims(),
        grid.near_extended(),
        grid.far_extended()
    );
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/doom_room.ron");
    for lights in [64u32, 256, 1024] {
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
        let shape = |(evaluated, reaching): (u64, u64)| evaluated as f64 / reaching.max(1) as f64;
        println!(
            "{lights:>5} lights: ratio {:.3} ({:.2} evaluated, {:.2} reaching per pixel), misses {}; point lights {:.3}, projectors {:.3}",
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
                        "    slice {slice:>2}: {pixels:>7} px, ratio {:>6.2}, share of the waste {:>5.1}%",
                        *evaluated as f64 / (*reaching).max(1) as f64,
                        100.0 * (*evaluated - *reaching) as f64 / waste
                    );
                }
            }
        }
    }
}
