//! Exactness of the cluster build against the exact separating-axis reference, over many random
//! scenes and cameras: zero misses, and the false-positive rate per item type.

use fg_scene::accuracy::{random_camera, random_items, random_scene_accuracy};
use fg_scene::rng::SplitMix64;
use fg_scene::*;

/// Checks every random scene for zero misses, and the fast build for being a subset of brute
/// force, and sums the accuracy (the same scenes as `random_scene_accuracy`).
fn checked_random_scene_accuracy(seed: u64, scenes: usize, grid: &GridConfig) -> ClusterAccuracy {
    let mut rng = SplitMix64::new(seed);
    let mut total = ClusterAccuracy::default();
    for scene in 0..scenes {
        let camera = random_camera(&mut rng);
        let items = random_items(&mut rng, 48, 24, 4);
        let clusters = build_clusters(&camera, &items, grid);
        assert!(
            !clusters.stats.anything_dropped(),
            "scene {scene}: {:?}",
            clusters.stats
        );
        let accuracy = measure_cluster_accuracy(&camera, &items, &clusters);
        assert_eq!(accuracy.misses(), 0, "scene {scene}: {accuracy:?}");
        if scene % 4 == 0 {
            let brute = brute_force_clusters(&camera, &items, grid);
            let brute_accuracy = measure_cluster_accuracy(&camera, &items, &brute);
            assert_eq!(brute_accuracy.misses(), 0, "brute force scene {scene}");
            for cell in 0..clusters.geometry.cell_count() {
                let (fast, slow) = (clusters.cell_items(cell), brute.cell_items(cell));
                assert!(
                    fast.lights.iter().all(|light| slow.lights.contains(light)),
                    "scene {scene} cell {cell}"
                );
                assert!(
                    fast.decals.iter().all(|decal| slow.decals.contains(decal)),
                    "scene {scene} cell {cell}"
                );
            }
        }
        total = total.add(&accuracy);
    }
    total
}

#[test]
fn no_misses_over_random_scenes_default_grid() {
    let accuracy = checked_random_scene_accuracy(0xd00d, 24, &GridConfig::default());
    assert_eq!(
        accuracy,
        random_scene_accuracy(0xd00d, 24, &GridConfig::default())
    );
    for (name, kind) in [
        ("lights", accuracy.lights),
        ("decals", accuracy.decals),
        ("probes", accuracy.probes),
    ] {
        println!(
            "{name}: listed {} exact {} false positives {} rate {:.3}",
            kind.listed,
            kind.exact,
            kind.false_positives,
            kind.false_positive_rate()
        );
        assert!(kind.exact > 0, "{name}: the random scenes must touch cells");
    }
}

#[test]
fn no_misses_over_random_scenes_odd_grid() {
    let grid = GridConfig::new([7, 5, 9], 1.0, 60.0).unwrap();
    let accuracy = checked_random_scene_accuracy(0xbeef, 24, &grid);
    assert_eq!(accuracy.misses(), 0);
}

/// A grid moved by a sub-cell NDC offset (TAA's jitter, as cluster_upload builds it): the build
/// lists what overlaps the moved cells, screen edges included.
#[test]
fn no_misses_over_random_scenes_with_an_ndc_offset_grid() {
    let grid = GridConfig::new([12, 7, 10], 2.0, 100.0)
        .unwrap()
        .with_ndc_offset([0.05, -0.07]);
    let accuracy = checked_random_scene_accuracy(0x7a5, 16, &grid);
    assert_eq!(accuracy.misses(), 0);
    assert!(accuracy.lights.exact > 0);
}

#[test]
fn no_misses_in_the_doom_room_along_its_camera_path() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/doom_room.ron");
    let scene = build_scene(&load_scene_desc(&path).unwrap()).unwrap();
    let items = scene.cluster_items();
    let mut total = ClusterAccuracy::default();
    for time in [0.0, 5.0, 11.0] {
        let camera = scene.camera_at(time, 16.0 / 9.0).unwrap();
        let clusters = build_clusters(&camera, &items, &GridConfig::default());
        assert!(!clusters.stats.anything_dropped(), "{:?}", clusters.stats);
        total = total.add(&measure_cluster_accuracy(&camera, &items, &clusters));
    }
    assert_eq!(total.misses(), 0, "{total:?}");
    for (name, kind) in [
        ("lights", total.lights),
        ("decals", total.decals),
        ("probes", total.probes),
    ] {
        println!(
            "doom_room {name}: listed {} exact {} false positive rate {:.3}",
            kind.listed,
            kind.exact,
            kind.false_positive_rate()
        );
    }
}
