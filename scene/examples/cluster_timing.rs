//! Prints the cluster build time for the bench scenes (a quick check without criterion):
//! `cargo run --release -p fg-scene --example cluster_timing`.

use fg_scene::{GridConfig, brute_force_clusters, build_clusters, build_scene};
use std::time::Instant;

fn main() {
    let grid = GridConfig::default();
    for item_count in [256u32, 1024, 4096] {
        let desc = fg_scene::bench_scene_desc(item_count);
        let scene = build_scene(&desc).expect("valid scene");
        let camera = scene.camera_at(1.0, 16.0 / 9.0).expect("valid camera");
        let items = scene.cluster_items();
        // The fastest of many runs: the machine is shared, and the minimum is the cost of the
        // work itself rather than of whoever else is running.
        let time = |run: &dyn Fn()| {
            (0..200)
                .map(|_| {
                    let start = Instant::now();
                    run();
                    start.elapsed().as_secs_f64() * 1e6
                })
                .fold(f64::INFINITY, f64::min)
        };
        // FG_PROFILE=fast:N or brute:N: only that build of the N-item scene, 20 times, for
        // profilers (callgrind counts instructions, which the shared machine does not disturb).
        if let Ok(profile) = std::env::var("FG_PROFILE") {
            let (which, count) = profile.split_once(':').unwrap_or((&profile, "4096"));
            if count.parse() == Ok(item_count) {
                for _ in 0..20 {
                    match which {
                        "brute" => drop(brute_force_clusters(&camera, &items, &grid)),
                        _ => drop(build_clusters(&camera, &items, &grid)),
                    }
                }
            }
            continue;
        }
        let fast = time(&|| drop(build_clusters(&camera, &items, &grid)));
        let brute = time(&|| drop(brute_force_clusters(&camera, &items, &grid)));
        println!(
            "{item_count:5} items: build {fast:8.1} us, brute force {brute:9.1} us (fastest of 200), ratio {:.1}",
            brute / fast
        );
    }
}
