//! The CPU cluster build, as the talk describes it: "frustum shaped voxelization / rasterization
//! process, done on CPU, 1 job per depth slice". [`build_clusters`] is four stages, one file
//! each, every one a rayon parallel iterator or join:
//!
//! 1. [`prepare`]: each item's screen rectangle and depth bounds (its polytope clipped against
//!    the near plane and projected) and its planes in the build's clip space
//!    `(x_ndc, y_ndc, 1/depth)`, where every cell is an axis-aligned box.
//! 2. [`candidates`]: the visible items of each kind, cut to the packing limits by importance
//!    (screen coverage), in item order, and listed by depth slice.
//! 3. [`slices`]: one job per depth slice: each member tested against the cells of its
//!    rectangle with its N planes (OBB 6, projector 5), the talk's "N planes vs cell AABB",
//!    one run of kept cells per row ([`rows`]); the per-cell limits applied and the slice's
//!    rows and offset entries laid out.
//! 4. [`limits`]: the slices' lists end to end, within the item-list capacity (far slices lose
//!    entries first).
//!
//! The plane test is conservative: a cell is dropped only when it lies entirely on the outer side
//! of one item plane by more than [`SEPARATION_TOLERANCE_METRES`]. So nothing that truly overlaps
//! is missed, but a cell near an item's corner can be kept although no plane alone rejects it.
//! [`brute_force_clusters`] runs the same plane test on every (item, cell) pair, with no screen
//! rectangle or depth bounds: the slow baseline. It is the [`reference`] pipeline, whose
//! screen-rectangle mode the build is tested against, output for output.

use crate::camera::Camera;
use crate::grid::{GridConfig, GridGeometry};
use crate::pack::{self, UnpackedCell};
use crate::volume::ConvexVolume;
use rayon::prelude::*;
use std::time::{Duration, Instant};

mod candidates;
mod limits;
mod prepare;
mod reference;
mod rows;
mod slices;

/// The items of one view, each as a world-space convex volume. Decals must be given in artist
/// sort order: a cell's decals are listed (and so blended) in increasing index order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClusterItems {
    pub lights: Vec<ConvexVolume>,
    pub decals: Vec<ConvexVolume>,
    pub probes: Vec<ConvexVolume>,
}

/// A cell is rejected only when it is at least this far (view-space metres) outside one plane,
/// so float rounding can only add false positives, never misses.
pub const SEPARATION_TOLERANCE_METRES: f32 = 1e-3;

/// The three item kinds, in the order used by the per-kind arrays below.
const KIND_COUNT: usize = 3;
const KIND_LIGHT: usize = 0;
const KIND_DECAL: usize = 1;
const KIND_PROBE: usize = 2;
/// Packed-index limits per kind (from the 12/12/8-bit item fields).
const KIND_INDEX_LIMIT: [usize; KIND_COUNT] =
    [pack::MAX_LIGHTS, pack::MAX_DECALS, pack::MAX_PROBES];
/// Per-cell count limits per kind (from the 12/12/8-bit count fields).
const KIND_CELL_LIMIT: [usize; KIND_COUNT] = [
    pack::MAX_CELL_LIGHTS,
    pack::MAX_CELL_DECALS,
    pack::MAX_CELL_PROBES,
];

/// What happened to one kind of item.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KindStats {
    /// Items handed to the build.
    pub given: usize,
    /// Items with a NaN or infinite corner or plane: skipped.
    pub invalid: usize,
    /// Items culled before binning: wholly behind the near plane, off screen or past the far
    /// plane (always 0 for brute force, which bins every finite item).
    pub not_visible: usize,
    /// Visible items dropped because more than the packing limit were visible.
    pub dropped_over_limit: usize,
    /// Items in the packed list (what the GPU uploads).
    pub packed: usize,
    /// (item, cell) references written.
    pub cell_references: usize,
    /// (item, cell) references dropped by the per-cell limit or the item-list capacity.
    pub cell_references_dropped: usize,
}

/// Diagnostics of one build. Anything dropped is counted here; nothing is dropped silently.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClusterStats {
    pub lights: KindStats,
    pub decals: KindStats,
    pub probes: KindStats,
    /// Cells that had more items of one kind than the per-cell limit.
    pub cells_over_row_limit: usize,
    /// Cells cut short (or emptied) because the item list was full.
    pub cells_truncated_by_capacity: usize,
    /// Rows written to the item list.
    pub item_rows: usize,
    /// Largest row count of one cell.
    pub max_rows_in_cell: usize,
    /// (item, cell) plane tests run: the work measure the screen rectangle saves.
    pub cell_tests: u64,
}

impl ClusterStats {
    /// True when a limit or invalid input made the build leave something out.
    pub fn anything_dropped(&self) -> bool {
        self.kinds()
            .iter()
            .any(|kind| kind.invalid + kind.dropped_over_limit + kind.cell_references_dropped > 0)
    }

    pub fn kinds(&self) -> [KindStats; 3] {
        [self.lights, self.decals, self.probes]
    }
}

/// The packed clusters of one view, ready to upload.
#[derive(Clone, Debug, PartialEq)]
pub struct Clusters {
    pub geometry: GridGeometry,
    /// One 64-bit entry per cell (layout in [`crate::pack`]).
    pub offsets: Vec<u64>,
    /// 32-bit item rows (layout in [`crate::pack`]).
    pub items: Vec<u32>,
    /// Packed light index -> index into [`ClusterItems::lights`]; upload lights in this order.
    pub packed_lights: Vec<u32>,
    /// Packed decal index -> index into [`ClusterItems::decals`] (increasing: sort order is kept).
    pub packed_decals: Vec<u32>,
    /// Packed probe index -> index into [`ClusterItems::probes`].
    pub packed_probes: Vec<u32>,
    pub stats: ClusterStats,
}

/// One cell's items as indices into [`ClusterItems`] (not packed indices).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CellItems {
    pub lights: Vec<u32>,
    pub decals: Vec<u32>,
    pub probes: Vec<u32>,
}

impl Clusters {
    /// One cell's packed lists, read back from the buffers exactly as a shader would.
    pub fn unpack_cell(&self, cell_index: usize) -> UnpackedCell {
        pack::unpack_cell(&self.offsets, &self.items, cell_index).unwrap_or_default()
    }

    /// One cell's items as indices into the [`ClusterItems`] the build was given.
    pub fn cell_items(&self, cell_index: usize) -> CellItems {
        let cell = self.unpack_cell(cell_index);
        CellItems {
            lights: cell
                .lights
                .iter()
                .map(|index| self.packed_lights[usize::from(*index)])
                .collect(),
            decals: cell
                .decals
                .iter()
                .map(|index| self.packed_decals[usize::from(*index)])
                .collect(),
            probes: cell
                .probes
                .iter()
                .map(|index| self.packed_probes[usize::from(*index)])
                .collect(),
        }
    }
}

/// Builds rayon's global pool with the calling thread as one of its workers: call it once, first
/// thing in `main`, before anything uses rayon (after that it returns the pool's error and
/// changes nothing).
///
/// By default a build asked for by a thread outside the pool is handed to the pool while the
/// asking thread sleeps, and handed back at the end: three threads on this machine's two cores,
/// a wake-up at each end, and the scene's items read from the other core's cache. With the
/// asking thread in the pool the build starts on it at once and the pool's other thread joins
/// in. fgc calls it, as its frames ask for clusters from the main thread; the cluster bench and
/// `cluster_timing` do too (`FG_DEFAULT_POOL=1` measures the default pool).
pub fn make_calling_thread_a_pool_worker() -> Result<(), rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new()
        .use_current_thread()
        .build_global()
}

/// Builds the clusters of one view (screen rectangle, depth bounds, plane test).
pub fn build_clusters(camera: &Camera, items: &ClusterItems, grid: &GridConfig) -> Clusters {
    build_clusters_timed(camera, items, grid).0
}

/// [`build_clusters`], with how long each of its stages took (five clock reads per build, which
/// it always takes).
pub fn build_clusters_timed(
    camera: &Camera,
    items: &ClusterItems,
    grid: &GridConfig,
) -> (Clusters, StageTimes) {
    let start = Instant::now();
    let geometry = GridGeometry::new(camera, grid);
    let context = prepare::ViewContext::new(camera, &geometry);

    // 1. Every item's view and clip-space planes, lights then decals then probes.
    let (mut views, mut planes) = (Vec::new(), Vec::new());
    (items.lights.par_iter())
        .chain(&items.decals)
        .chain(&items.probes)
        // Runs of 64 items, one rayon task each (see `slices::build_slices`).
        .with_min_len(64)
        .with_max_len(64)
        .map(|volume| prepare::prepare_item(volume, &context))
        .unzip_into_vecs(&mut views, &mut planes);
    let prepared = Instant::now();

    // 2. Each kind's candidates (lights and decals are most of the items: side by side).
    let slice_count = geometry.dims[2] as usize;
    let [light_views, decal_views, probe_views] = split_by_kind(&views, items);
    let list = |views, kind| candidates::list_candidates(views, kind, slice_count);
    let ((lights, light_stats), ((decals, decal_stats), (probes, probe_stats))) = rayon::join(
        || list(light_views, KIND_LIGHT),
        || (list(decal_views, KIND_DECAL), list(probe_views, KIND_PROBE)),
    );
    let kinds = [lights, decals, probes];
    let candidates_listed = Instant::now();

    // 3. One job per depth slice.
    let tables = rows::CellTables::new(&geometry);
    let row_limit = grid.max_rows_per_cell() as usize;
    let slice_outputs = slices::build_slices(&slices::SliceInputs {
        geometry: &geometry,
        tables: &tables,
        planes: split_by_kind(&planes, items),
        kinds: &kinds,
        cell_limits: KIND_CELL_LIMIT.map(|limit| limit.min(row_limit)),
    });
    let slices_done = Instant::now();

    // 4. End to end, within the item-list capacity.
    let clusters = limits::concatenate(
        geometry,
        &slice_outputs,
        kinds,
        grid,
        [light_stats, decal_stats, probe_stats],
        ClusterStats::default(),
    );
    let times = StageTimes {
        prepare: prepared - start,
        candidates: candidates_listed - prepared,
        slices: slices_done - candidates_listed,
        concatenate: slices_done.elapsed(),
    };
    (clusters, times)
}

/// The lights', decals' and probes' parts of a list over all items.
fn split_by_kind<'a, T>(all: &'a [T], items: &ClusterItems) -> [&'a [T]; KIND_COUNT] {
    let (lights, rest) = all.split_at(items.lights.len());
    let (decals, probes) = rest.split_at(items.decals.len());
    [lights, decals, probes]
}

/// Wall time of each stage of one [`build_clusters`] (the module doc's stages).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// 1. Every item's screen rectangle, depth bounds and clip-space planes.
    pub prepare: Duration,
    /// 2. The visible items, cut to the packing limits and listed by depth slice.
    pub candidates: Duration,
    /// 3. The slice jobs.
    pub slices: Duration,
    /// 4. The slices' lists end to end.
    pub concatenate: Duration,
}

impl StageTimes {
    /// Each stage's name and time, in build order.
    pub fn named(&self) -> [(&'static str, Duration); 4] {
        [
            ("prepare", self.prepare),
            ("candidates", self.candidates),
            ("slices", self.slices),
            ("concatenate", self.concatenate),
        ]
    }
}

/// The slow baseline: every item against every cell with the same plane test, no screen-space
/// rectangle and no depth bounds. Produces the same packed structures.
pub fn brute_force_clusters(camera: &Camera, items: &ClusterItems, grid: &GridConfig) -> Clusters {
    reference::build(camera, items, grid, reference::CandidateCells::Everything)
}

/// Both pipelines' last step: the lists with their stats, which take the item rows' count and
/// each kind's share.
fn finish_clusters(
    geometry: GridGeometry,
    offsets: Vec<u64>,
    items: Vec<u32>,
    [packed_lights, packed_decals, packed_probes]: [Vec<u32>; KIND_COUNT],
    [lights, decals, probes]: [KindStats; KIND_COUNT],
    stats: ClusterStats,
) -> Clusters {
    Clusters {
        geometry,
        offsets,
        stats: ClusterStats {
            item_rows: items.len(),
            lights,
            decals,
            probes,
            ..stats
        },
        items,
        packed_lights,
        packed_decals,
        packed_probes,
    }
}

#[cfg(test)]
mod tests {
    use crate::accuracy::{random_camera, random_items};
    use crate::grid::GridConfig;
    use crate::rng::SplitMix64;

    /// The timed build returns the build's output, and its stages fit inside the call.
    #[test]
    fn stage_times_fit_inside_the_build() {
        let mut rng = SplitMix64::new(5);
        let items = random_items(&mut rng, 300, 300, 8);
        let camera = random_camera(&mut rng);
        let grid = GridConfig::default();
        let start = std::time::Instant::now();
        let (clusters, times) = crate::build_clusters_timed(&camera, &items, &grid);
        let elapsed = start.elapsed();
        assert_eq!(clusters, crate::build_clusters(&camera, &items, &grid));
        let stages = times.prepare + times.candidates + times.slices + times.concatenate;
        assert!(stages <= elapsed, "{times:?} in {elapsed:?}");
        assert!(times.slices > std::time::Duration::ZERO);
    }
}
