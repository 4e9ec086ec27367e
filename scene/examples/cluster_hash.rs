//! Output identity check for the cluster build: hashes every output of `build_clusters` over many
//! scenes and grids. `cargo run --release -p fg-scene --example cluster_hash`.

use fg_scene::accuracy::{random_camera, random_items};
use fg_scene::rng::SplitMix64;
use fg_scene::{Camera, ClusterItems, GridConfig, build_clusters, build_scene};
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};

fn hash_build(
    hasher: &mut DefaultHasher,
    camera: &Camera,
    items: &ClusterItems,
    grid: &GridConfig,
) {
    let clusters = build_clusters(camera, items, grid);
    clusters.offsets.hash(hasher);
    clusters.items.hash(hasher);
    clusters.packed_lights.hash(hasher);
    clusters.packed_decals.hash(hasher);
    clusters.packed_probes.hash(hasher);
    format!("{:?}", clusters.stats).hash(hasher);
}

fn main() {
    let grids = [
        GridConfig::default(),
        GridConfig::new([7, 5, 11], 2.0, 200.0).unwrap(),
        GridConfig::new([32, 18, 32], 2.0, 200.0)
            .unwrap()
            .with_max_rows_per_cell(20),
        GridConfig::default().with_item_list_capacity(2000),
    ];
    let mut total = DefaultHasher::new();
    for item_count in [256u32, 1024, 4096] {
        let desc = fg_scene::bench_scene_desc(item_count);
        let scene = build_scene(&desc).unwrap();
        let items = scene.cluster_items();
        let mut h = DefaultHasher::new();
        for time in [0.0, 1.0, 3.5, 7.0, 12.0] {
            let Ok(camera) = scene.camera_at(time, 16.0 / 9.0) else {
                continue;
            };
            for grid in &grids {
                hash_build(&mut h, &camera, &items, grid);
            }
        }
        println!("bench {item_count}: {:016x}", h.finish());
        h.finish().hash(&mut total);
    }
    let mut rng = SplitMix64::new(7);
    let mut h = DefaultHasher::new();
    for round in 0..300 {
        let lights = rng.below(2001) as usize;
        let decals = rng.below(2001) as usize;
        let probes = rng.below(300) as usize;
        let mut items = random_items(&mut rng, lights, decals, probes);
        if round % 5 == 0 {
            for list in [&mut items.lights, &mut items.decals, &mut items.probes] {
                if !list.is_empty() {
                    let at = rng.below(list.len() as u32) as usize;
                    list[at].corners[0].x = f32::NAN;
                }
            }
        }
        let camera = random_camera(&mut rng);
        hash_build(&mut h, &camera, &items, &grids[round % grids.len()]);
    }
    println!("random: {:016x}", h.finish());
    h.finish().hash(&mut total);
    println!("total: {:016x}", total.finish());
}
