//! Prints the cluster build time for the bench scenes (a quick check without criterion):
//! `cargo run --release -p fg-scene --example cluster_timing`. The fastest of 200 runs is the
//! figure; `FG_TIMES=1` also prints min, median, mean, p90 and max, `FG_GAP_US=N` sleeps N us
//! before each run (as a frame's build does: the pool's threads are asleep by then),
//! `FG_DEFAULT_POOL=1` keeps rayon's default pool, `FG_STAGES=1` also prints each stage's time
//! (fastest, median and p90 of 200 builds), and `FG_PROFILE` (below) runs one build only.

use fg_scene::{
    GridConfig, StageTimes, brute_force_clusters, build_clusters, build_clusters_timed, build_scene,
};
use std::time::Instant;

fn main() {
    // As fgc does (FG_DEFAULT_POOL=1 keeps rayon's default pool, for comparison).
    if std::env::var("FG_DEFAULT_POOL").is_err() {
        fg_scene::make_calling_thread_a_pool_worker().expect("nothing used rayon yet");
    }
    let grid = GridConfig::default();
    for item_count in [256u32, 1024, 4096] {
        let desc = fg_scene::bench_scene_desc(item_count);
        let scene = build_scene(&desc).expect("valid scene");
        let camera = scene.camera_at(1.0, 16.0 / 9.0).expect("valid camera");
        let items = scene.cluster_items();
        // The fastest of many runs: the machine is shared, and the minimum is the cost of the
        // work itself rather than of whoever else is running.
        let gap = std::env::var("FG_GAP_US")
            .ok()
            .and_then(|us| us.parse().ok())
            .map(std::time::Duration::from_micros);
        let time = |run: &dyn Fn()| {
            let mut times = runs(gap, || {
                let start = Instant::now();
                run();
                start.elapsed().as_secs_f64() * 1e6
            });
            times.sort_by(f64::total_cmp);
            if std::env::var("FG_TIMES").is_ok() {
                let mean = times.iter().sum::<f64>() / times.len() as f64;
                eprintln!(
                    "  min {:.1} median {:.1} mean {mean:.1} p90 {:.1} max {:.1}",
                    times[0], times[100], times[180], times[199]
                );
            }
            times[0]
        };
        // FG_PROFILE=fast:N[:RUNS] or brute:N[:RUNS]: only that build of the N-item scene, RUNS
        // times (20 unless given), for profilers (callgrind counts instructions, which the
        // shared machine does not disturb; two run counts under `perf stat` give page faults
        // per build).
        if let Ok(profile) = std::env::var("FG_PROFILE") {
            let mut fields = profile.split(':');
            let which = fields.next().unwrap_or("fast");
            let count = fields.next().unwrap_or("4096");
            let runs: usize = fields
                .next()
                .and_then(|runs| runs.parse().ok())
                .unwrap_or(20);
            if count.parse() == Ok(item_count) {
                for _ in 0..runs {
                    match which {
                        "brute" => drop(brute_force_clusters(&camera, &items, &grid)),
                        _ => drop(build_clusters(&camera, &items, &grid)),
                    }
                }
            }
            continue;
        }
        if std::env::var("FG_STAGES").is_ok() {
            print_stages(&runs(gap, || {
                build_clusters_timed(&camera, &items, &grid).1
            }));
        }
        let fast = time(&|| drop(build_clusters(&camera, &items, &grid)));
        let brute = time(&|| drop(brute_force_clusters(&camera, &items, &grid)));
        println!(
            "{item_count:5} items: build {fast:8.1} us, brute force {brute:9.1} us (fastest of 200), ratio {:.1}",
            brute / fast
        );
    }
}

/// `run`'s results over 200 runs, each after sleeping `gap` when one is given.
fn runs<T>(gap: Option<std::time::Duration>, mut run: impl FnMut() -> T) -> Vec<T> {
    (0..200)
        .map(|_| {
            if let Some(gap) = gap {
                std::thread::sleep(gap);
            }
            run()
        })
        .collect()
}

/// Fastest, median and p90 of each stage over the builds (each stage sorted on its own).
fn print_stages(builds: &[StageTimes]) {
    for stage in 0..4 {
        let mut us: Vec<f64> = (builds.iter())
            .map(|times| times.named()[stage].1.as_secs_f64() * 1e6)
            .collect();
        us.sort_by(f64::total_cmp);
        let at = |quantile: f64| us[((us.len() - 1) as f64 * quantile) as usize];
        eprintln!(
            "  stage {:11} min {:7.1} median {:7.1} p90 {:7.1} us",
            builds[0].named()[stage].0,
            at(0.0),
            at(0.5),
            at(0.9)
        );
    }
}
