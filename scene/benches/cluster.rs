//! Cluster build cost: the fast build (screen rectangle + depth bounds + plane test, one rayon
//! job per slice) beside brute force (every item against every cell), for 256, 1024 and 4096
//! items of the procedural DOOM level (half lights, half decals, 8 probes), default 16x8x24 grid.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use fg_scene::{
    Camera, ClusterItems, GridConfig, brute_force_clusters, build_clusters, build_scene,
};
use std::hint::black_box;

/// The procedural level with `item_count` items, seen from the start of its camera walk.
pub fn bench_scene(item_count: u32) -> (Camera, ClusterItems) {
    let desc = fg_scene::bench_scene_desc(item_count);
    let scene = build_scene(&desc).expect("the bench scene is valid");
    (
        scene
            .camera_at(1.0, 16.0 / 9.0)
            .expect("the camera path is valid"),
        scene.cluster_items(),
    )
}

fn cluster_build(criterion: &mut Criterion) {
    // The pool fgc runs with: the thread that asks for a build works on it. FG_DEFAULT_POOL=1
    // measures rayon's default pool instead, where that thread sleeps while two pool threads
    // work.
    if std::env::var("FG_DEFAULT_POOL").is_err() {
        fg_scene::make_calling_thread_a_pool_worker().expect("nothing used rayon yet");
    }
    let grid = GridConfig::default();
    let mut group = criterion.benchmark_group("cluster");
    for item_count in [256u32, 1024, 4096] {
        let (camera, items) = bench_scene(item_count);
        let stats = build_clusters(&camera, &items, &grid).stats;
        eprintln!(
            "{item_count} items: packed lights {} decals {} probes {}, rows {}, max rows/cell {}, cell tests {} (brute force {})",
            stats.lights.packed,
            stats.decals.packed,
            stats.probes.packed,
            stats.item_rows,
            stats.max_rows_in_cell,
            stats.cell_tests,
            brute_force_clusters(&camera, &items, &grid)
                .stats
                .cell_tests
        );
        group.bench_with_input(
            BenchmarkId::new("build", item_count),
            &item_count,
            |bencher, _| {
                bencher.iter(|| build_clusters(black_box(&camera), black_box(&items), &grid))
            },
        );
        group.bench_with_input(
            BenchmarkId::new("brute_force", item_count),
            &item_count,
            |bencher, _| {
                bencher.iter(|| brute_force_clusters(black_box(&camera), black_box(&items), &grid))
            },
        );
    }
    group.finish();
}

criterion_group!(benches, cluster_build);
criterion_main!(benches);
