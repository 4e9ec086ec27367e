//! fg-scene: the GPU-free half of clustered lighting. A scene description (RON), a procedural
//! DOOM-like level, and the CPU cluster build of the talk: a 16 x 8 x 24 froxel grid, log depth
//! slices, items (lights, decals, probes) rasterised within their screen rectangle and depth
//! bounds, refined with their planes (OBB 6, projector 5) against each cell, one rayon job per
//! depth slice, packed into the talk's 64-bit offset list and 32-bit item list.
//!
//! Data flow: RON -> [`SceneDesc`] ([`desc`]) -> [`Scene`] ([`procedural::build_scene`]) ->
//! [`ClusterItems`] ([`Scene::cluster_items`]) + [`Camera`] -> [`build_clusters`] ->
//! [`Clusters`] (`offsets`, `items`, packed-index maps, [`ClusterStats`]).
//!
//! Code map: `desc` the format; `limits` the range of every count and number (docs/SCENE.md);
//! `error` scene errors with the file's line and snippet; `effects` particle emitters and glass panes; `procedural` the level; `scene` runtime types; `camera` camera and
//! path; `volume` OBB / projector polytopes and the exact reference test; `grid` slices and cell
//! geometry; `cluster` the build (one stage a file in `cluster/`) and brute force; `pack` bit layouts; `accuracy` misses and false
//! positives against the reference; `light_ratio` lights evaluated per light reaching a pixel; `rng` the seeded generator.
//!
//! # Packing (see [`pack`])
//!
//! Offset list, one `u64` per cell, `cell = x + 16 * (y + 8 * slice)` with y from the top:
//! bits 0..32 offset into the item list, 32..44 light count, 44..56 decal count, 56..64 probe
//! count. Item list, one `u32` per row: bits 0..12 light index, 12..24 decal index, 24..32 probe
//! index; a cell has `max(counts)` rows, row k holds its k-th light, decal and probe (fields past a
//! count are 0), and every per-cell list is sorted by index.
//!
//! # Limits (each checked; what is left out is counted in [`ClusterStats`], never corrupted)
//!
//! - 4096 lights, 4096 decals, 256 probes per view (12/12/8-bit indices): past them the least
//!   important visible items (smallest screen coverage) are dropped (`dropped_over_limit`).
//! - Per cell at most `max_rows_per_cell` (default 256, the talk's sizing) of each kind, and never
//!   more than the count fields hold (4095/4095/255): the least important are dropped
//!   (`cell_references_dropped`, `cells_over_row_limit`).
//! - Item list capacity (default `256 x 16 x 4 x 24` rows = 1.5 MiB): past it cells are cut,
//!   far slices first (`cells_truncated_by_capacity`).
//! - NaN/infinite volumes are skipped (`invalid`); RON with NaN/inf is a parse error at its line.
pub mod accuracy;
pub mod camera;
pub mod cluster;
pub mod desc;
pub mod effects;
pub mod error;
pub mod grid;
pub mod light_ratio;
pub mod limits;
pub mod pack;
pub mod procedural;
pub mod rng;
pub mod scene;
pub mod volume;

pub use accuracy::{
    ClusterAccuracy, KindAccuracy, exact_item_cells, measure_cluster_accuracy,
    random_scene_accuracy,
};
pub use camera::{Camera, CameraError, CameraKeyframe, CameraPath};
pub use cluster::{
    CellItems, ClusterItems, ClusterStats, Clusters, KindStats, StageTimes, brute_force_clusters,
    build_clusters, build_clusters_timed, make_calling_thread_a_pool_worker,
};
pub use desc::{
    SceneDesc, SceneError, load_scene, load_scene_desc, parse_scene_desc, read_scene_source,
};
pub use effects::{Emitter, EmitterKind, GlassPane, MAX_PARTICLES_PER_EMITTER, Particle};
pub use grid::{GridConfig, GridError, GridGeometry};
pub use light_ratio::{LightRatio, measure_light_ratio};
pub use procedural::{bench_scene_desc, build_scene};
pub use scene::{Decal, Lens, Light, LightShape, MovingObject, Probe, Scene, SceneBox};
pub use volume::{
    ConvexVolume, FrustumPiece, Obb, Projector, Volume, convex_volume_overlaps_frustum_piece,
};
