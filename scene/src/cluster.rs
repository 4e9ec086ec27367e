//! The CPU cluster build, as the talk describes it: "frustum shaped voxelization / rasterization
//! process, done on CPU, 1 job per depth slice".
//!
//! Stages of [`build_clusters`] (its pipeline is `cluster/fast.rs`; every stage's jobs go to all
//! of rayon's pool threads, one of which leads the build, so the stages hand over without waking
//! the caller in between):
//! 1. Prepare each item (in parallel): clip its polytope against the camera near plane, project the
//!    clipped corners to get its screen-space min/max rectangle and depth bounds (the talk's
//!    "rasterization bounded by screen space min/max and depth bounds"), and move its planes into
//!    the build's clip space `(x_ndc, y_ndc, 1/depth)`, where every cell is an AABB.
//! 2. Items out of view are left out; past the packing limits (4096 lights, 4096 decals, 256
//!    probes) the least important are dropped ("limited to 4k per view frustum"). Importance is
//!    screen coverage: the area of the item's clamped screen rectangle (nearer and bigger items
//!    shade more pixels); ties keep the lower index. Packed order is item order.
//!    The candidate pass also lists each kind's packed items by depth slice.
//! 3. One rayon job per depth slice: every item whose depth bounds reach the slice is tested
//!    against each cell of its rectangle with its N planes (OBB 6, projector 5) - the talk's
//!    "N planes vs cell AABB", the same code for every volume type, four planes per `Vec4`
//!    (or, where the CPU has AVX-512F, a row's 16 cells per vector, one plane at a time).
//!    Within a row the kept cells are contiguous, so each row yields one run of cells. Items
//!    arrive in packed order, so the runs give sorted per-cell lists. The job counts each
//!    cell's entries from the runs, cuts each cell to the per-cell limit (least important
//!    first), lays out the slice's rows and offset entries, then writes each packed index
//!    straight into its field of its cells' rows. Its working lists are thread-local scratch,
//!    so the hot loop neither allocates nor leaves cache.
//! 4. Concatenation into the offset list and item list (adding each slice's first row to its
//!    entries), truncated to the item-list capacity (far slices lose entries first).
//!
//! Every per-build list that does not leave the build is kept between builds (thread-local):
//! allocating the 0.5 MiB of planes afresh each call cost more in page faults and unmaps than
//! the binning itself.
//!
//! The plane test is conservative: a cell is dropped only when it lies entirely on the outer side
//! of one item plane by more than [`SEPARATION_TOLERANCE_METRES`]. So nothing that truly overlaps
//! is missed, but a cell near an item's corner can be kept although no plane alone rejects it.
//! [`brute_force_clusters`] runs the same plane test on every (item, cell) pair, with no screen
//! rectangle or depth bounds: the slow baseline. It keeps the original generic pipeline in this
//! file (`build`), whose screen-rectangle mode is the reference the fast pipeline is tested
//! against, output for output.

use crate::camera::Camera;
use crate::grid::{GridConfig, GridGeometry, SliceLookup};
use crate::pack::{self, UnpackedCell};
use crate::volume::ConvexVolume;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

mod fast;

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

/// Builds the clusters of one view (the fast path: screen rectangle, depth bounds, plane test).
pub fn build_clusters(camera: &Camera, items: &ClusterItems, grid: &GridConfig) -> Clusters {
    fast::build(camera, items, grid, fast::RowTest::fastest()).0
}

/// [`build_clusters`], with how long each of its stages took (five clock reads per build, which
/// it always takes).
pub fn build_clusters_timed(
    camera: &Camera,
    items: &ClusterItems,
    grid: &GridConfig,
) -> (Clusters, StageTimes) {
    fast::build(camera, items, grid, fast::RowTest::fastest())
}

/// Wall time of each stage of one [`build_clusters`] (the module doc's stages).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// 1. Every item's screen rectangle, depth bounds and clip-space planes.
    pub prepare: std::time::Duration,
    /// 2. The visible items, cut to the packing limits and listed by depth slice.
    pub candidates: std::time::Duration,
    /// 3. The slice jobs.
    pub slices: std::time::Duration,
    /// 4. The slices' lists end to end.
    pub concatenate: std::time::Duration,
}

impl StageTimes {
    /// Each stage's name and time, in build order.
    pub fn named(&self) -> [(&'static str, std::time::Duration); 4] {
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
    build(camera, items, grid, CandidateCells::Everything)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum CandidateCells {
    ScreenRectangle,
    Everything,
}

/// Inclusive cell ranges an item may touch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct CellRange {
    x: (u32, u32),
    y: (u32, u32),
    slice: (u32, u32),
}

/// Up to 8 planes in clip space, structure-of-arrays so one `Vec4` op tests four planes. Unused
/// lanes hold `0·p - 1`, which every cell satisfies. Aligned to a cache line, so one item's
/// planes are two lines, not three (10% fewer L1 misses in the fast build).
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct ClipPlanes {
    x: [Vec4; 2],
    y: [Vec4; 2],
    inverse_depth: [Vec4; 2],
    constant: [Vec4; 2],
}

impl ClipPlanes {
    /// The planes of an item that is never tested (every lane `0·p - 1`).
    const NEVER_TESTED: ClipPlanes = ClipPlanes {
        x: [Vec4::ZERO; 2],
        y: [Vec4::ZERO; 2],
        inverse_depth: [Vec4::ZERO; 2],
        constant: [Vec4::NEG_ONE; 2],
    };
}

#[derive(Clone, Copy, Debug)]
struct PreparedItem {
    planes: ClipPlanes,
    /// `None` when no part of the item is in front of the near plane and on screen.
    range: Option<CellRange>,
    importance: f32,
}

/// Per-camera constants for preparation, set up once per build so the per-item code reads them
/// as whole vectors instead of splatting them again for every item.
struct ViewContext<'a> {
    geometry: &'a GridGeometry,
    near: f32,
    far: f32,
    /// `view[row][column]`: the world-to-view matrix's element `row` (x, y, z) of `column`
    /// (x, y, z axis, translation) in every lane.
    view: [[Vec4; 4]; 3],
    /// `1 / scale_x`, `1 / scale_y` in every lane.
    inverse_scale: [Vec4; 2],
    /// `(dim_x, dim_x, dim_y, dim_y)` and the same less one, as floats: the cell bounds' scale
    /// and clamp.
    cell_dims: [Vec4; 2],
    /// `dim_x` and `dim_y` at most 2^22, so cell bounds convert to integers by the float trick.
    small_grid: bool,
    slices: SliceLookup<'a>,
}

impl<'a> ViewContext<'a> {
    fn new(camera: &Camera, geometry: &'a GridGeometry) -> ViewContext<'a> {
        let world_to_view = camera.view_matrix();
        let column = |index: usize| world_to_view.col(index);
        let [dim_x, dim_y, _] = geometry.dims.map(|dim| dim as f32);
        let dims = Vec4::new(dim_x, dim_x, dim_y, dim_y);
        ViewContext {
            geometry,
            near: camera.near(),
            far: camera.far(),
            view: [0, 1, 2].map(|row| [0, 1, 2, 3].map(|index| Vec4::splat(column(index)[row]))),
            inverse_scale: [
                Vec4::splat(1.0 / geometry.scale_x),
                Vec4::splat(1.0 / geometry.scale_y),
            ],
            cell_dims: [dims, dims - 1.0],
            small_grid: geometry.dims[0] <= 1 << 22 && geometry.dims[1] <= 1 << 22,
            slices: SliceLookup::new(geometry),
        }
    }
}

/// A view-space plane `n·p + d` (unit `n`) in clip space `(x_ndc, y_ndc, s = 1/depth)`: with
/// `x = x_ndc·depth/scale_x`, `y = y_ndc·depth/scale_y`, `z = -depth`, the plane's value divided by
/// `depth` is `(n.x/scale_x)·x_ndc + (n.y/scale_y)·y_ndc + d·s - n.z`. Dividing by depth > 0
/// keeps the sign, so inside/outside is unchanged for everything in front of the camera.
///
/// Four planes per `Vec4` lane set: each lane runs the scalar formula's operations in the same
/// order (`R n` as `x_axis·n.x + y_axis·n.y + z_axis·n.z`, then the dot product with `t`), so
/// the result is bit for bit the per-plane one. Written through `out`, which lets the fast
/// build's loop write them straight into the item's slot (a returned value went through a
/// stack copy).
#[inline(always)]
fn clip_planes(volume: &ConvexVolume, context: &ViewContext, out: &mut ClipPlanes) {
    let view = &context.view;
    let planes = &volume.planes;
    // Columns nx, ny, nz, w of planes 0..4 and 4..6 (then two zero planes).
    let columns = |group: [Vec4; 4]| {
        let columns = glam::Mat4::from_cols(group[0], group[1], group[2], group[3]).transpose();
        [
            columns.x_axis,
            columns.y_axis,
            columns.z_axis,
            columns.w_axis,
        ]
    };
    let low = columns([planes[0], planes[1], planes[2], planes[3]]);
    let high = columns([planes[4], planes[5], Vec4::ZERO, Vec4::ZERO]);
    // One view axis at a time for both halves, so only that axis's splats are live (all twelve
    // at once spill).
    let along = |axis: usize, [n_x, n_y, n_z, _]: [Vec4; 4]| {
        view[axis][0] * n_x + view[axis][1] * n_y + view[axis][2] * n_z
    };
    let normal_x = [along(0, low), along(0, high)];
    let normal_y = [along(1, low), along(1, high)];
    let normal_z = [along(2, low), along(2, high)];
    let offset = |half: usize, w: Vec4| {
        w - (normal_x[half] * view[0][3]
            + normal_y[half] * view[1][3]
            + normal_z[half] * view[2][3])
    };
    // Lanes past the volume's planes hold 0·p - 1: always some of the second half's (at most
    // six planes), rarely any of the first's.
    let plane_count = f32::from(volume.plane_count.min(6));
    let used = |first: f32| (Vec4::new(0.0, 1.0, 2.0, 3.0) + first).cmplt(Vec4::splat(plane_count));
    let high_used = used(4.0);
    let keep = |lanes, fill| Vec4::select(high_used, lanes, fill);
    *out = ClipPlanes {
        x: [
            normal_x[0] * context.inverse_scale[0],
            keep(normal_x[1] * context.inverse_scale[0], Vec4::ZERO),
        ],
        y: [
            normal_y[0] * context.inverse_scale[1],
            keep(normal_y[1] * context.inverse_scale[1], Vec4::ZERO),
        ],
        inverse_depth: [offset(0, low[3]), keep(offset(1, high[3]), Vec4::ZERO)],
        constant: [-normal_z[0], keep(-normal_z[1], Vec4::NEG_ONE)],
    };
    if plane_count < 4.0 {
        let low_used = used(0.0);
        out.x[0] = Vec4::select(low_used, out.x[0], Vec4::ZERO);
        out.y[0] = Vec4::select(low_used, out.y[0], Vec4::ZERO);
        out.inverse_depth[0] = Vec4::select(low_used, out.inverse_depth[0], Vec4::ZERO);
        out.constant[0] = Vec4::select(low_used, out.constant[0], Vec4::NEG_ONE);
    }
}

/// What preparation finds of an item's place on screen.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ScreenRange {
    /// A NaN or infinite corner or plane (exactly when [`ConvexVolume::is_finite`] is false).
    Invalid,
    /// Wholly behind the near plane, off screen or past the far plane.
    NotVisible,
    /// The cells its screen rectangle and depth bounds cover, and the rectangle's share of the
    /// screen.
    Visible(CellRange, f32),
}

/// The planes half of [`ConvexVolume::is_finite`]: `x·0` is zero for every finite `x` and NaN
/// otherwise. Boxes (six planes) take a path without a branch per plane.
#[inline]
fn planes_are_finite(volume: &ConvexVolume) -> bool {
    let zero_times = |sum: Vec4, plane: &Vec4| sum + *plane * 0.0;
    let sum = match <&[Vec4; 6]>::try_from(volume.planes()) {
        Ok(six) => six.iter().fold(Vec4::ZERO, zero_times),
        Err(_) => volume.planes().iter().fold(Vec4::ZERO, zero_times),
    };
    sum.cmpeq(Vec4::ZERO).all()
}

/// The corners in structure-of-arrays form, two groups of four: `[x, y, z]` of corner `4g + i`
/// in lane `i` of group `g`. Lanes past the last corner repeat it (a repeated corner changes no
/// bound, no near-plane test and no finiteness check). `None` for a volume without corners.
#[inline]
fn corner_lanes(volume: &ConvexVolume) -> Option<[[Vec4; 3]; 2]> {
    let group = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        [
            Vec4::new(a.x, b.x, c.x, d.x),
            Vec4::new(a.y, b.y, c.y, d.y),
            Vec4::new(a.z, b.z, c.z, d.z),
        ]
    };
    Some(match volume.corners() {
        // Boxes, and projectors (apex and four far corners: the last repeats in the second
        // group), without the general case's index clamps.
        [a, b, c, d, e, f, g, h] => [group(*a, *b, *c, *d), group(*e, *f, *g, *h)],
        [a, b, c, d, e] => [group(*a, *b, *c, *d), group(*e, *e, *e, *e)],
        corners => {
            let last = corners.len().checked_sub(1)?;
            let corner = |index: usize| corners[index.min(last)];
            [
                group(corner(0), corner(1), corner(2), corner(3)),
                group(corner(4), corner(5), corner(6), corner(7)),
            ]
        }
    })
}

/// Four corners in view space (lanes as in [`corner_lanes`]).
///
/// Each lane runs `transform_point3`'s operations in its order (`w + (z·c.z + (y·c.y + x·c.x))`),
/// so it is bit for bit the per-corner transform.
#[inline]
fn view_corners([x, y, z]: [Vec4; 3], view: &[[Vec4; 4]; 3]) -> [Vec4; 3] {
    let row = |m: &[Vec4; 4]| m[3] + (m[2] * z + (m[1] * y + m[0] * x));
    [row(&view[0]), row(&view[1]), row(&view[2])]
}

/// `(min, max)` over the four lanes of `x`, `y` and `depth` at once: `(min x, min y, min depth, _)`
/// and the same for the maxima. The values are finite, so a min or max in any order is exact.
#[inline]
fn reduce_lanes(
    (low_x, low_y, low_depth): (Vec4, Vec4, Vec4),
    (high_x, high_y, high_depth): (Vec4, Vec4, Vec4),
) -> (Vec4, Vec4) {
    // Transposed, column `i` holds lane `i` of each: three lane-wise ops finish the reduction.
    let low = glam::Mat4::from_cols(low_x, low_y, low_depth, low_depth).transpose();
    let high = glam::Mat4::from_cols(high_x, high_y, high_depth, high_depth).transpose();
    (
        (low.x_axis.min(low.y_axis)).min(low.z_axis.min(low.w_axis)),
        (high.x_axis.max(high.y_axis)).max(high.z_axis.max(high.w_axis)),
    )
}

/// The corner lanes of an item with corners on both sides of the near plane (lanes as in
/// [`corner_lanes`]).
struct NearPlaneLanes {
    /// View-space `[x, y, z]` per group.
    view: [[Vec4; 3]; 2],
    /// `[x_ndc, y_ndc, depth]` per group (meaningless in lanes behind the near plane).
    projected: [[Vec4; 3]; 2],
    in_front: [glam::BVec4A; 2],
    /// Bit `i`: corner `i` is in front (`depth >= near`; depths are finite, so a clear bit is
    /// `depth < near`).
    in_front_bits: u32,
}

/// The `(x_ndc, y_ndc, depth)` bounds of the part of the polytope in front of the near plane:
/// its corners there, and where an edge crosses the near plane, the corner the clipped polytope
/// gains. Out of line: few items cross, and the common path keeps its registers.
#[cold]
#[inline(never)]
fn bounds_across_near_plane(
    lanes: &NearPlaneLanes,
    volume: &ConvexVolume,
    context: &ViewContext,
) -> (Vec4, Vec4) {
    let geometry = context.geometry;
    // Lanes behind the near plane stay out of the bounds (as infinities)...
    let [front0, front1] = lanes.in_front;
    let [[x0, y0, depth0], [x1, y1, depth1]] = lanes.projected;
    let (inf, neg_inf) = (Vec4::INFINITY, Vec4::NEG_INFINITY);
    let low = |front, lanes| Vec4::select(front, lanes, inf);
    let high = |front, lanes| Vec4::select(front, lanes, neg_inf);
    let (mut low, mut high) = reduce_lanes(
        (
            low(front0, x0).min(low(front1, x1)),
            low(front0, y0).min(low(front1, y1)),
            low(front0, depth0).min(low(front1, depth1)),
        ),
        (
            high(front0, x0).max(high(front1, x1)),
            high(front0, y0).max(high(front1, y1)),
            high(front0, depth0).max(high(front1, depth1)),
        ),
    );
    // ...and the crossings are projected as the per-corner code did.
    let scale = Vec4::new(geometry.scale_x, geometry.scale_y, 1.0, 1.0);
    // An edge of a volume whose edges name corners past its count met a zero corner (depth 0,
    // behind) in the per-corner code: the same here, not the repeated last corner.
    let corner_count = volume.corners().len();
    let view_corner = |index: usize| {
        if index >= corner_count {
            return Vec3::ZERO;
        }
        let [x, y, z] = lanes.view[index / 4];
        let lane = index % 4;
        Vec3::new(x[lane], y[lane], z[lane])
    };
    let in_front_bits = lanes.in_front_bits & ((1 << corner_count) - 1);
    for [from, to] in volume.edges {
        // The per-corner code's `(start_depth < near) != (end_depth < near)`, from the bits.
        if (in_front_bits >> from ^ in_front_bits >> to) & 1 != 0 {
            let (start, end) = (view_corner(*from as usize), view_corner(*to as usize));
            let (start_depth, end_depth) = (-start.z, -end.z);
            let blend = (context.near - start_depth) / (end_depth - start_depth);
            let mut crossing = start.lerp(end, blend);
            crossing.z = -context.near;
            // The per-corner projection, with the depth lane set to `near`.
            let projected = Vec4::select(
                glam::BVec4A::new(false, false, true, false),
                Vec4::splat(context.near),
                scale * crossing.extend(1.0) * (1.0 / context.near),
            );
            low = low.min(projected);
            high = high.max(projected);
        }
    }
    (low, high)
}

/// `lanes.as_uvec4()` for lanes in `0..2^23`, without its four scalar conversions and
/// saturation checks: adding 2^23 rounds a lane to a whole number held in the float's low
/// mantissa bits, and one less where that rounded up is the truncation.
#[inline]
fn truncate_below_2_pow_23(lanes: Vec4) -> glam::UVec4 {
    const WHOLE: f32 = 8_388_608.0; // 2^23
    let rounded = lanes + WHOLE;
    let rounded_up = (rounded - WHOLE).cmpgt(lanes);
    let truncated = rounded - Vec4::select(rounded_up, Vec4::ONE, Vec4::ZERO);
    let lane = |lane: f32| lane.to_bits() - WHOLE.to_bits();
    glam::UVec4::new(
        lane(truncated.x),
        lane(truncated.y),
        lane(truncated.z),
        lane(truncated.w),
    )
}

/// Clips the polytope to the near plane and returns the cells its screen rectangle and depth
/// bounds cover, with the rectangle's share of the screen; or that nothing is in view, or that
/// the volume is not finite (checked here, on the corners as they are loaded).
///
/// The corners go through in two groups of four, structure-of-arrays (one divide for four
/// depths, lane-wise bounds, one reduction at the end). Every lane runs the per-corner
/// projection's operations in its order (`(scale · p) · (1 / depth)`), so the bounds are bit for
/// bit the per-corner ones.
#[inline(always)]
fn screen_range(volume: &ConvexVolume, context: &ViewContext) -> ScreenRange {
    if !planes_are_finite(volume) {
        return ScreenRange::Invalid;
    }
    let Some([first, second]) = corner_lanes(volume) else {
        return ScreenRange::NotVisible; // no corners
    };
    // The corners half of `ConvexVolume::is_finite`, on the lanes already loaded.
    let zero_times = (first[0] * 0.0 + first[1] * 0.0 + first[2] * 0.0)
        + (second[0] * 0.0 + second[1] * 0.0 + second[2] * 0.0);
    if !zero_times.cmpeq(Vec4::ZERO).all() {
        return ScreenRange::Invalid;
    }
    let geometry = context.geometry;
    let [x0, y0, z0] = view_corners(first, &context.view);
    let [x1, y1, z1] = view_corners(second, &context.view);
    let (depth0, depth1) = (-z0, -z1);
    let near = Vec4::splat(context.near);
    let (front0, front1) = (depth0.cmpge(near), depth1.cmpge(near));
    let in_front = front0.bitmask() | front1.bitmask() << 4;
    if in_front == 0 {
        return ScreenRange::NotVisible; // wholly behind the near plane
    }
    let (scale_x, scale_y) = (Vec4::splat(geometry.scale_x), Vec4::splat(geometry.scale_y));
    let (inverse0, inverse1) = (Vec4::ONE / depth0, Vec4::ONE / depth1);
    let (ndc_x0, ndc_y0) = (scale_x * x0 * inverse0, scale_y * y0 * inverse0);
    let (ndc_x1, ndc_y1) = (scale_x * x1 * inverse1, scale_y * y1 * inverse1);
    // (x_ndc, y_ndc, depth) bounds in one vector each: corners are finite (checked by the
    // caller), so the plain SIMD min/max is exact.
    let (low, high) = if in_front == 0xff {
        reduce_lanes(
            (ndc_x0.min(ndc_x1), ndc_y0.min(ndc_y1), depth0.min(depth1)),
            (ndc_x0.max(ndc_x1), ndc_y0.max(ndc_y1), depth0.max(depth1)),
        )
    } else {
        bounds_across_near_plane(
            &NearPlaneLanes {
                view: [[x0, y0, z0], [x1, y1, z1]],
                projected: [[ndc_x0, ndc_y0, depth0], [ndc_x1, ndc_y1, depth1]],
                in_front: [front0, front1],
                in_front_bits: in_front,
            },
            volume,
            context,
        )
    };
    let (min_ndc, max_ndc) = ([low.x, low.y], [high.x, high.y]);
    let (min_depth, max_depth) = (low.z, high.z);
    if min_depth > context.far {
        return ScreenRange::NotVisible; // past the far plane
    }
    if max_ndc[0] < -1.0 || min_ndc[0] > 1.0 || max_ndc[1] < -1.0 || min_ndc[1] > 1.0 {
        return ScreenRange::NotVisible; // off screen
    }
    // Widen by a hair so a corner exactly on a cell border keeps both cells.
    const NDC_MARGIN: f32 = 1e-4;
    // The four cell bounds at once: (first x, last x, first y, last y), each
    // `(ndc from the left or top) · dim / 2` clamped into the grid (max then min is the clamp).
    let from_left_or_top = Vec4::new(
        min_ndc[0] - NDC_MARGIN + 1.0,
        max_ndc[0] + NDC_MARGIN + 1.0,
        1.0 - max_ndc[1] - NDC_MARGIN,
        1.0 - min_ndc[1] + NDC_MARGIN,
    );
    let [dims, last_cells] = context.cell_dims;
    let clamped = (from_left_or_top * 0.5 * dims)
        .max(Vec4::ZERO)
        .min(last_cells);
    let cells = if context.small_grid {
        truncate_below_2_pow_23(clamped)
    } else {
        clamped.as_uvec4()
    };
    let (x, y) = ((cells.x, cells.y), (cells.z, cells.w));
    let depth_margin = |depth: f32| depth * 1e-5 + SEPARATION_TOLERANCE_METRES;
    let slice = (
        context
            .slices
            .slice_of_depth(min_depth - depth_margin(min_depth)),
        context
            .slices
            .slice_of_depth(max_depth + depth_margin(max_depth)),
    );
    let coverage = (max_ndc[0].min(1.0) - min_ndc[0].max(-1.0))
        * (max_ndc[1].min(1.0) - min_ndc[1].max(-1.0))
        * 0.25;
    ScreenRange::Visible(CellRange { x, y, slice }, coverage.max(0.0))
}

fn prepare_item(
    volume: &ConvexVolume,
    context: &ViewContext,
    candidates: CandidateCells,
) -> Option<PreparedItem> {
    let (range, importance) = match screen_range(volume, context) {
        ScreenRange::Invalid => return None,
        ScreenRange::NotVisible => (None, 0.0),
        ScreenRange::Visible(range, coverage) => (Some(range), coverage),
    };
    // The fast build never tests an item out of view, so it skips that item's planes.
    let mut planes = ClipPlanes::NEVER_TESTED;
    if range.is_some() || candidates == CandidateCells::Everything {
        clip_planes(volume, context, &mut planes);
    }
    Some(PreparedItem {
        planes,
        range,
        importance,
    })
}

/// Cell-independent terms for one slice: per plane, `constant + min over the slice of c·s`.
#[inline]
fn slice_terms(planes: &ClipPlanes, inverse_depth_low: f32, inverse_depth_high: f32) -> [Vec4; 2] {
    [0, 1].map(|half| {
        let coefficient = planes.inverse_depth[half];
        planes.constant[half]
            + (coefficient * inverse_depth_low).min(coefficient * inverse_depth_high)
    })
}

/// Adds `min over [low, high] of coefficient·t` per plane.
#[inline]
fn add_axis_terms(terms: [Vec4; 2], coefficients: &[Vec4; 2], low: f32, high: f32) -> [Vec4; 2] {
    [
        terms[0] + (coefficients[0] * low).min(coefficients[0] * high),
        terms[1] + (coefficients[1] * low).min(coefficients[1] * high),
    ]
}

/// The talk's refinement: the cell is kept unless it lies wholly outside one plane.
#[inline]
fn cell_inside_all_planes(terms: [Vec4; 2], tolerance: Vec4) -> bool {
    !(terms[0].cmpgt(tolerance).any() || terms[1].cmpgt(tolerance).any())
}

/// One kind's packed items (packed index = position) and what the slice jobs read of them.
#[derive(Default)]
struct PackedKind {
    /// Packed index -> item index (the output's `packed_*` list).
    items: Vec<u32>,
    importance: Vec<f32>,
    /// First candidate slice and further slices per packed item: slice `s` is a candidate
    /// when `s - first` (wrapping) is at most `further`, one compare. Padded to a multiple of
    /// 32 with spans that hold no slice.
    first_slice: Vec<u32>,
    further_slices: Vec<u32>,
}

/// NDC ranges of every column and row, computed once per build.
struct CellTables {
    columns: Vec<(f32, f32)>,
    rows: Vec<(f32, f32)>,
}

impl CellTables {
    fn new(geometry: &GridGeometry) -> CellTables {
        CellTables {
            columns: (0..geometry.dims[0])
                .map(|x| geometry.column_ndc(x))
                .collect(),
            rows: (0..geometry.dims[1]).map(|y| geometry.row_ndc(y)).collect(),
        }
    }
}

/// What every slice job reads.
struct SliceInputs<'a> {
    geometry: &'a GridGeometry,
    tables: &'a CellTables,
    prepared: &'a [&'a [Option<PreparedItem>]; KIND_COUNT],
    packed: &'a [PackedKind; KIND_COUNT],
    cell_limits: [usize; KIND_COUNT],
    candidates: CandidateCells,
}

/// One slice's packed rows and, per cell, its first row and three counts.
struct SliceOutput {
    cells: Vec<(u32, [u16; KIND_COUNT])>,
    rows: Vec<u32>,
    cells_over_row_limit: usize,
    references_dropped: [usize; KIND_COUNT],
    /// References kept per kind and the largest row count, so the usual (within capacity)
    /// build needs no pass over the offsets for its stats.
    references: [usize; KIND_COUNT],
    max_rows_in_cell: usize,
    cell_tests: u64,
}

/// Keeps the `keep` most important of `list` (packed indices), in increasing index order.
fn keep_most_important(list: &mut [u16], keep: usize, importance: &[f32]) -> usize {
    list.sort_by(|left, right| {
        importance[usize::from(*right)]
            .total_cmp(&importance[usize::from(*left)])
            .then(left.cmp(right))
    });
    list[..keep].sort_unstable();
    keep
}

/// Over the item-list capacity: one cell re-packed into the `room` rows left, each kind cut to
/// its most important items (`importance` per kind, by packed index). `rows` start at the cell's
/// first row and `counts` are its entry's. Returns the cell's new offset entry.
fn repack_cell_within(
    room: usize,
    rows: &[u32],
    counts: [u16; KIND_COUNT],
    importance: [&[f32]; KIND_COUNT],
    item_rows: &mut Vec<u32>,
    kind_stats: &mut [KindStats; KIND_COUNT],
    stats: &mut ClusterStats,
) -> u64 {
    let mut cell_lists: [Vec<u16>; KIND_COUNT] = Default::default();
    for kind in 0..KIND_COUNT {
        let shift = [0, 12, 24][kind];
        let mask = if kind == KIND_PROBE { 0xff } else { 0xfff };
        let mut list: Vec<u16> = rows[..usize::from(counts[kind])]
            .iter()
            .map(|row| ((row >> shift) & mask) as u16)
            .collect();
        if list.len() > room {
            kind_stats[kind].cell_references_dropped += list.len() - room;
            keep_most_important(&mut list, room, importance[kind]);
            list.truncate(room);
        }
        cell_lists[kind] = list;
    }
    if counts.iter().any(|count| usize::from(*count) > room) {
        stats.cells_truncated_by_capacity += 1;
    }
    let probes: Vec<u8> = cell_lists[KIND_PROBE]
        .iter()
        .map(|probe| *probe as u8)
        .collect();
    pack::append_cell(
        item_rows,
        &cell_lists[KIND_LIGHT],
        &cell_lists[KIND_DECAL],
        &probes,
    )
}

/// Entries a cell holds in the slice job's fixed-size lists; more spill to an overflow list.
const DIRECT_ENTRIES_PER_CELL: usize = 256;

/// One kind's working lists in a slice job: fixed-size per-cell lists, their counts and the
/// entries that spilled past them.
#[derive(Default)]
struct KindScratch {
    lists: Vec<u16>,
    counts: Vec<u32>,
    overflow: Vec<(u32, u16)>,
}

impl KindScratch {
    fn reset(&mut self, cells_per_slice: usize) {
        if self.lists.len() < cells_per_slice * DIRECT_ENTRIES_PER_CELL {
            self.lists
                .resize(cells_per_slice * DIRECT_ENTRIES_PER_CELL, 0);
        }
        self.counts.clear();
        self.counts.resize(cells_per_slice, 0);
        self.overflow.clear();
    }

    fn append(&mut self, cell: usize, packed: u16) {
        let count = self.counts[cell] as usize;
        if count < DIRECT_ENTRIES_PER_CELL {
            self.lists[cell * DIRECT_ENTRIES_PER_CELL + count] = packed;
        } else {
            self.overflow.push((cell as u32, packed));
        }
        self.counts[cell] += 1;
    }

    /// Appends `packed` to every cell of a run (one row's kept cells).
    fn append_run(&mut self, cells: std::ops::Range<usize>, packed: u16) {
        let first = cells.start;
        for (cell, count) in (first..).zip(&mut self.counts[cells]) {
            let slot = *count as usize;
            if slot < DIRECT_ENTRIES_PER_CELL {
                self.lists[cell * DIRECT_ENTRIES_PER_CELL + slot] = packed;
            } else {
                self.overflow.push((cell as u32, packed));
            }
            *count += 1;
        }
    }

    /// The entries of `cell` held in its fixed-size list.
    fn direct(&self, cell: usize) -> &[u16] {
        let start = cell * DIRECT_ENTRIES_PER_CELL;
        &self.lists[start..start + (self.counts[cell] as usize).min(DIRECT_ENTRIES_PER_CELL)]
    }
}

/// Per-thread scratch of a slice job, reused across slices and builds so the hot loop never
/// allocates.
#[derive(Default)]
struct SliceScratch {
    kinds: [KindScratch; KIND_COUNT],
    cell_list: Vec<u16>,
    slice_items: Vec<u16>,
}

thread_local! {
    static SLICE_SCRATCH: std::cell::RefCell<SliceScratch> = std::cell::RefCell::new(SliceScratch::default());
}

/// The packed items whose slice span holds `slice`, in packed order: a bit mask per 32 items,
/// then its set bits (no branch per item: which items reach a slice is unpredictable).
#[inline]
fn slice_items(packed_kind: &PackedKind, slice: u32, slice_items: &mut Vec<u16>) {
    slice_items.clear();
    for (chunk, (firsts, furthers)) in packed_kind
        .first_slice
        .chunks_exact(32)
        .zip(packed_kind.further_slices.chunks_exact(32))
        .enumerate()
    {
        // Whole chunks (the spans are padded) of a fixed length, so the compares vectorise.
        let mut mask = 0u32;
        for bit in 0..32 {
            mask |= u32::from(slice.wrapping_sub(firsts[bit]) <= furthers[bit]) << bit;
        }
        while mask != 0 {
            slice_items.push((chunk * 32) as u16 + mask.trailing_zeros() as u16);
            mask &= mask - 1;
        }
    }
}

/// Rasterises every item of one kind that reaches `slice`, appending its packed index to each
/// cell it touches. Items come in increasing packed order, so every cell's list is sorted.
///
/// Within one row of cells the kept cells are contiguous: for each plane the cell's term
/// `min(c·low, c·high)` is monotonic in the column (rounding keeps that), so a plane rejects a
/// prefix or a suffix of the row, and the kept set is an intersection of intervals. So only the
/// cells from each end up to the first kept one are tested; those between are kept untested,
/// with exactly the result of testing them.
fn rasterise_kind<const SCREEN_RECTANGLE: bool>(
    slice: u32,
    kind: usize,
    inputs: &SliceInputs,
    scratch: &mut KindScratch,
    slice_items_list: &mut Vec<u16>,
) -> u64 {
    let geometry = inputs.geometry;
    // The screen-rectangle copy (the fast pipeline's reference) knows its mode. The baseline's
    // reads it at run time as it always has (`black_box` keeps the compiler from specialising
    // it), so its cost stays the reference the fast build is measured against.
    let candidates = if SCREEN_RECTANGLE {
        CandidateCells::ScreenRectangle
    } else {
        std::hint::black_box(inputs.candidates)
    };
    let [dim_x, dim_y, _] = geometry.dims;
    let (depth_near, depth_far) = geometry.slice_depths(slice);
    let (inverse_depth_low, inverse_depth_high) = (1.0 / depth_far, 1.0 / depth_near);
    // In clip space a plane value is the view value times 1/depth <= 1/depth_near; scaling the
    // tolerance by the slice's largest 1/depth keeps it at least the metric tolerance everywhere.
    let tolerance = Vec4::splat(SEPARATION_TOLERANCE_METRES * inverse_depth_high);
    let full = CellRange {
        x: (0, dim_x - 1),
        y: (0, dim_y - 1),
        slice: (slice, slice),
    };
    let packed_kind = &inputs.packed[kind];
    slice_items(packed_kind, slice, slice_items_list);
    let mut cell_tests = 0u64;
    for &packed in slice_items_list.iter() {
        let item_index = packed_kind.items[usize::from(packed)] as usize;
        let Some(item) = &inputs.prepared[kind][item_index] else {
            continue; // never: only prepared items are packed
        };
        let range = match candidates {
            CandidateCells::Everything => full,
            CandidateCells::ScreenRectangle => item.range.unwrap_or(full),
        };
        let slice_terms = slice_terms(&item.planes, inverse_depth_low, inverse_depth_high);
        let (x_first, x_end) = (range.x.0 as usize, range.x.1 as usize + 1);
        let columns = &inputs.tables.columns[x_first..x_end];
        for y in range.y.0 as usize..range.y.1 as usize + 1 {
            let (row_low, row_high) = inputs.tables.rows[y];
            let row_terms = add_axis_terms(slice_terms, &item.planes.y, row_low, row_high);
            let kept = |column: &usize| {
                let (low, high) = columns[*column];
                cell_inside_all_planes(
                    add_axis_terms(row_terms, &item.planes.x, low, high),
                    tolerance,
                )
            };
            let row_first_cell = dim_x as usize * y + x_first;
            if candidates == CandidateCells::Everything {
                // The baseline tests every cell.
                for column in 0..columns.len() {
                    if kept(&column) {
                        scratch.append(row_first_cell + column, packed);
                    }
                }
                continue;
            }
            let Some(first) = (0..columns.len()).find(kept) else {
                continue;
            };
            // From the right down to the first kept cell (known kept, so not tested again); a
            // plain loop, which compiles tighter than `rev().find`.
            let mut last = columns.len() - 1;
            while last > first && !kept(&last) {
                last -= 1;
            }
            debug_assert!(
                (first..last + 1).all(|column| kept(&column)),
                "the kept cells of a row are contiguous"
            );
            scratch.append_run(row_first_cell + first..row_first_cell + last + 1, packed);
        }
        cell_tests += u64::from(range.x.1 - range.x.0 + 1) * u64::from(range.y.1 - range.y.0 + 1);
    }
    cell_tests
}

/// The job of one depth slice: rasterise, apply per-cell limits, pack rows. Its working set is
/// thread-local scratch, so it stays in cache and allocates nothing but its output.
fn build_slice(slice: u32, inputs: &SliceInputs) -> SliceOutput {
    SLICE_SCRATCH.with(|scratch| build_slice_with(slice, inputs, &mut scratch.borrow_mut()))
}

fn build_slice_with(slice: u32, inputs: &SliceInputs, scratch: &mut SliceScratch) -> SliceOutput {
    let cells_per_slice = (inputs.geometry.dims[0] * inputs.geometry.dims[1]) as usize;
    let SliceScratch {
        kinds,
        cell_list,
        slice_items,
    } = scratch;
    let mut cell_tests = 0;
    for (kind, kind_scratch) in kinds.iter_mut().enumerate() {
        kind_scratch.reset(cells_per_slice);
        if !inputs.packed[kind].items.is_empty() {
            // A copy of the hot loop for the screen-rectangle mode, free of the baseline's
            // branches.
            cell_tests += if inputs.candidates == CandidateCells::ScreenRectangle {
                rasterise_kind::<true>(slice, kind, inputs, kind_scratch, slice_items)
            } else {
                rasterise_kind::<false>(slice, kind, inputs, kind_scratch, slice_items)
            };
        }
        // Spilled entries grouped by cell (a stable sort: each cell's stay in index order).
        kind_scratch.overflow.sort_by_key(|(cell, _)| *cell);
    }
    let mut cells = Vec::with_capacity(cells_per_slice);
    // Every cell has at most as many rows as entries found, so this never reallocates (a sum
    // over the counts costs far less than the growth copies).
    let found_entries: usize = (kinds.iter())
        .map(|kind_scratch| {
            (kind_scratch.counts.iter())
                .map(|count| *count as usize)
                .sum::<usize>()
        })
        .sum();
    let mut rows = Vec::with_capacity(found_entries);
    let mut cells_over_row_limit = 0;
    let mut references_dropped = [0usize; KIND_COUNT];
    let mut references = [0usize; KIND_COUNT];
    let mut max_rows_in_cell = 0;
    let mut overflow_cursors = [0usize; KIND_COUNT];
    for cell in 0..cells_per_slice {
        let found = [0, 1, 2].map(|kind| kinds[kind].counts[cell] as usize);
        let first_row = rows.len();
        if found == [0; KIND_COUNT] {
            cells.push((first_row as u32, [0; KIND_COUNT]));
            continue;
        }
        let kept = [0, 1, 2].map(|kind| found[kind].min(inputs.cell_limits[kind]));
        let row_count = kept.iter().copied().max().unwrap_or(0);
        rows.extend(std::iter::repeat_n(0u32, row_count)); // tighter than `resize`
        let cell_rows = &mut rows[first_row..];
        let mut over_limit = false;
        for kind in 0..KIND_COUNT {
            let kind_scratch = &kinds[kind];
            let list = if found[kind] <= kept[kind] && found[kind] <= DIRECT_ENTRIES_PER_CELL {
                kind_scratch.direct(cell)
            } else {
                // Rare: the cell spilled or is over its limit; gather it whole and cut it.
                cell_list.clear();
                cell_list.extend_from_slice(kind_scratch.direct(cell));
                let overflow = &kind_scratch.overflow;
                let cursor = &mut overflow_cursors[kind];
                while *cursor < overflow.len() && overflow[*cursor].0 as usize == cell {
                    cell_list.push(overflow[*cursor].1);
                    *cursor += 1;
                }
                if found[kind] > kept[kind] {
                    references_dropped[kind] += found[kind] - kept[kind];
                    keep_most_important(cell_list, kept[kind], &inputs.packed[kind].importance);
                    over_limit = true;
                }
                &cell_list[..kept[kind]]
            };
            // Fields past a kind's count stay 0.
            let shift = [0, 12, 24][kind];
            for (row, index) in cell_rows.iter_mut().zip(list) {
                *row |= u32::from(*index) << shift;
            }
        }
        cells_over_row_limit += usize::from(over_limit);
        for (references, kept) in references.iter_mut().zip(kept) {
            *references += kept;
        }
        max_rows_in_cell = max_rows_in_cell.max(row_count);
        cells.push((first_row as u32, kept.map(|count| count as u16)));
    }
    SliceOutput {
        cells,
        rows,
        cells_over_row_limit,
        references_dropped,
        references,
        max_rows_in_cell,
        cell_tests,
    }
}

/// The original pipeline: the baseline's (every cell) and, in screen-rectangle mode, the
/// reference for the fast pipeline's tests.
fn build(
    camera: &Camera,
    items: &ClusterItems,
    grid: &GridConfig,
    candidates: CandidateCells,
) -> Clusters {
    let geometry = GridGeometry::new(camera, grid);
    let context = ViewContext::new(camera, &geometry);
    let kinds = [&items.lights, &items.decals, &items.probes];
    let mut stats = ClusterStats::default();

    // 1. Prepare every item of every kind in one parallel pass.
    // Chained parallel iterators, not a serial list of all the volumes first.
    let all_prepared: Vec<Option<PreparedItem>> = (items.lights.par_iter())
        .chain(items.decals.par_iter())
        .chain(items.probes.par_iter())
        .with_min_len(32)
        .map(|volume| prepare_item(volume, &context, candidates))
        .collect();
    let (lights_prepared, rest) = all_prepared.split_at(items.lights.len());
    let (decals_prepared, probes_prepared) = rest.split_at(items.decals.len());
    let prepared: [&[Option<PreparedItem>]; KIND_COUNT] =
        [lights_prepared, decals_prepared, probes_prepared];

    // 2. Candidates: items in view (every finite item for brute force); past the index limit keep
    //    the most important. Packed order is item order, so decal sort order survives.
    let slice_count = geometry.dims[2] as usize;
    let mut packed: [PackedKind; KIND_COUNT] = Default::default();
    let mut kind_stats = [KindStats::default(); KIND_COUNT];
    for kind in 0..KIND_COUNT {
        let is_candidate =
            |item: &PreparedItem| candidates == CandidateCells::Everything || item.range.is_some();
        let statistics = &mut kind_stats[kind];
        statistics.given = kinds[kind].len();
        let slice_span = |item: &PreparedItem| match (candidates, item.range) {
            (CandidateCells::ScreenRectangle, Some(range)) => {
                (range.slice.0, range.slice.1 - range.slice.0)
            }
            _ => (0, slice_count as u32 - 1),
        };
        // One pass over the prepared items (they are large; the packed lists are small).
        let count = prepared[kind].len();
        let mut kind_packed = PackedKind {
            items: Vec::with_capacity(count),
            importance: Vec::with_capacity(count),
            first_slice: Vec::with_capacity(count),
            further_slices: Vec::with_capacity(count),
        };
        for (item, prepared_item) in prepared[kind].iter().enumerate() {
            match prepared_item {
                None => statistics.invalid += 1,
                Some(prepared_item) if is_candidate(prepared_item) => {
                    let (first, further) = slice_span(prepared_item);
                    kind_packed.items.push(item as u32);
                    kind_packed.importance.push(prepared_item.importance);
                    kind_packed.first_slice.push(first);
                    kind_packed.further_slices.push(further);
                }
                Some(_) => {}
            }
        }
        let visible_count = kind_packed.items.len();
        statistics.not_visible = statistics.given - statistics.invalid - visible_count;
        if visible_count > KIND_INDEX_LIMIT[kind] {
            // Rare: keep the most important, then rebuild the lists in item order.
            statistics.dropped_over_limit = visible_count - KIND_INDEX_LIMIT[kind];
            let prepared_of = |item: u32| {
                prepared[kind][item as usize]
                    .as_ref()
                    .expect("only prepared items are candidates")
            };
            let mut visible = kind_packed.items;
            visible.sort_by(|left, right| {
                prepared_of(*right)
                    .importance
                    .total_cmp(&prepared_of(*left).importance)
                    .then(left.cmp(right))
            });
            visible.truncate(KIND_INDEX_LIMIT[kind]);
            visible.sort_unstable();
            let (first_slice, further_slices) = (visible.iter())
                .map(|item| slice_span(prepared_of(*item)))
                .unzip();
            kind_packed = PackedKind {
                importance: (visible.iter())
                    .map(|item| prepared_of(*item).importance)
                    .collect(),
                first_slice,
                further_slices,
                items: visible,
            };
        }
        statistics.packed = kind_packed.items.len();
        let padded = kind_packed.items.len().next_multiple_of(32);
        kind_packed.first_slice.resize(padded, u32::MAX);
        kind_packed.further_slices.resize(padded, 0);
        packed[kind] = kind_packed;
    }

    // 3. One job per depth slice: rasterise within the rectangle and depth bounds, refine with
    //    the planes, sort, limit and pack.
    let tables = CellTables::new(&geometry);
    let row_limit = grid.max_rows_per_cell() as usize;
    let inputs = SliceInputs {
        geometry: &geometry,
        tables: &tables,
        prepared: &prepared,
        packed: &packed,
        cell_limits: KIND_CELL_LIMIT.map(|limit| limit.min(row_limit)),
        candidates,
    };
    let slices: Vec<SliceOutput> = (0..slice_count as u32)
        .into_par_iter()
        .map(|slice| build_slice(slice, &inputs))
        .collect();
    for slice in &slices {
        stats.cell_tests += slice.cell_tests;
        stats.cells_over_row_limit += slice.cells_over_row_limit;
        for (statistics, dropped) in kind_stats.iter_mut().zip(slice.references_dropped) {
            statistics.cell_references_dropped += dropped;
        }
    }

    // 4. Concatenate, within the item-list capacity.
    let capacity = grid.item_list_capacity() as usize;
    let total_rows: usize = slices.iter().map(|slice| slice.rows.len()).sum();
    let mut offsets = Vec::with_capacity(geometry.cell_count());
    let mut item_rows = Vec::with_capacity(total_rows.min(capacity));
    if total_rows <= capacity {
        for slice in &slices {
            let base = item_rows.len() as u32;
            for (first_row, counts) in &slice.cells {
                offsets.push(pack::pack_offset_entry(pack::OffsetEntry {
                    offset: base + first_row,
                    light_count: counts[KIND_LIGHT],
                    decal_count: counts[KIND_DECAL],
                    probe_count: counts[KIND_PROBE],
                }));
            }
            item_rows.extend_from_slice(&slice.rows);
        }
    } else {
        // Over capacity (rare): re-pack cell by cell, near slices first, cutting the cells that no
        // longer fit to their most important items.
        for slice in &slices {
            for (first_row, counts) in &slice.cells {
                offsets.push(repack_cell_within(
                    capacity - item_rows.len(),
                    &slice.rows[*first_row as usize..],
                    *counts,
                    [0, 1, 2].map(|kind| packed[kind].importance.as_slice()),
                    &mut item_rows,
                    &mut kind_stats,
                    &mut stats,
                ));
            }
        }
    }

    let mut max_rows_in_cell = 0;
    if total_rows <= capacity {
        for slice in &slices {
            max_rows_in_cell = max_rows_in_cell.max(slice.max_rows_in_cell);
            for (statistics, references) in kind_stats.iter_mut().zip(slice.references) {
                statistics.cell_references += references;
            }
        }
    } else {
        for entry in &offsets {
            let entry = pack::unpack_offset_entry(*entry);
            max_rows_in_cell = max_rows_in_cell.max(entry.row_count() as usize);
            kind_stats[KIND_LIGHT].cell_references += usize::from(entry.light_count);
            kind_stats[KIND_DECAL].cell_references += usize::from(entry.decal_count);
            kind_stats[KIND_PROBE].cell_references += usize::from(entry.probe_count);
        }
    }
    finish_clusters(
        geometry,
        offsets,
        item_rows,
        packed.map(|kind| kind.items),
        kind_stats,
        ClusterStats {
            max_rows_in_cell,
            ..stats
        },
    )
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
    use super::*;
    use crate::accuracy::{random_camera, random_items};
    use crate::rng::SplitMix64;

    /// The preparation code as it was before it went four corners (and four planes) at a time:
    /// the per-corner reference its bit-for-bit results are checked against.
    struct OldContext<'a> {
        geometry: &'a GridGeometry,
        world_to_view: glam::Mat4,
        near: f32,
        far: f32,
    }

    fn screen_range_per_corner(
        volume: &ConvexVolume,
        context: &OldContext,
    ) -> Option<(CellRange, f32)> {
        let geometry = context.geometry;
        let corner_count = volume.corners().len();
        let view = &context.world_to_view;
        // (x_ndc, y_ndc, depth) bounds in one vector each: corners are finite (checked by the
        // caller), so the plain SIMD min/max is exact.
        let (mut low, mut high) = (Vec4::INFINITY, Vec4::NEG_INFINITY);
        let scale = Vec4::new(geometry.scale_x, geometry.scale_y, 1.0, 1.0);
        // `depth` is `max(-z, near)`: `-z` for a corner in front, `near` for a crossing.
        let mut include = |point: Vec4, depth: f32| {
            // A lane select, not `with_z`: writing one lane goes through memory.
            let projected = Vec4::select(
                glam::BVec4A::new(false, false, true, false),
                Vec4::splat(depth),
                scale * point * (1.0 / depth),
            );
            low = low.min(projected);
            high = high.max(projected);
        };
        let mut view_corners = [Vec4::ZERO; 8];
        let mut corners_in_front = 0;
        for (view_corner, corner) in view_corners.iter_mut().zip(volume.corners()) {
            // `transform_point3`'s operations in its order, on whole SIMD columns (w unused).
            *view_corner = view.w_axis
                + (view.z_axis * corner.z + (view.y_axis * corner.y + view.x_axis * corner.x));
            let depth = -view_corner.z;
            if depth >= context.near {
                include(*view_corner, depth);
                corners_in_front += 1;
            }
        }
        // Where an edge crosses the near plane the clipped polytope gains a corner (no edge crosses
        // when every corner is on one side).
        let edges: &[[u8; 2]] = if corners_in_front == 0 || corners_in_front == corner_count {
            &[]
        } else {
            volume.edges
        };
        for [from, to] in edges {
            let (start, end) = (
                view_corners[*from as usize].truncate(),
                view_corners[*to as usize].truncate(),
            );
            let (start_depth, end_depth) = (-start.z, -end.z);
            if (start_depth < context.near) != (end_depth < context.near) {
                let blend = (context.near - start_depth) / (end_depth - start_depth);
                let mut crossing = start.lerp(end, blend);
                crossing.z = -context.near;
                include(crossing.extend(1.0), context.near);
            }
        }
        let (min_ndc, max_ndc) = ([low.x, low.y], [high.x, high.y]);
        let (min_depth, max_depth) = (low.z, high.z);
        if min_depth > max_depth || min_depth > context.far {
            return None; // wholly behind the near plane, or past the far plane
        }
        if max_ndc[0] < -1.0 || min_ndc[0] > 1.0 || max_ndc[1] < -1.0 || min_ndc[1] > 1.0 {
            return None; // off screen
        }
        // Widen by a hair so a corner exactly on a cell border keeps both cells.
        const NDC_MARGIN: f32 = 1e-4;
        // The four cell bounds at once: (first x, last x, first y, last y), each
        // `(ndc from the left or top) · dim / 2` clamped into the grid (max then min is the clamp).
        let [dim_x, dim_y, _] = geometry.dims.map(|dim| dim as f32);
        let from_left_or_top = Vec4::new(
            min_ndc[0] - NDC_MARGIN + 1.0,
            max_ndc[0] + NDC_MARGIN + 1.0,
            1.0 - max_ndc[1] - NDC_MARGIN,
            1.0 - min_ndc[1] + NDC_MARGIN,
        );
        let dims = Vec4::new(dim_x, dim_x, dim_y, dim_y);
        let cells = (from_left_or_top * 0.5 * dims)
            .max(Vec4::ZERO)
            .min(dims - 1.0)
            .as_uvec4();
        let (x, y) = ((cells.x, cells.y), (cells.z, cells.w));
        let depth_margin = |depth: f32| depth * 1e-5 + SEPARATION_TOLERANCE_METRES;
        let slice = (
            geometry.slice_of_depth(min_depth - depth_margin(min_depth)),
            geometry.slice_of_depth(max_depth + depth_margin(max_depth)),
        );
        let coverage = (max_ndc[0].min(1.0) - min_ndc[0].max(-1.0))
            * (max_ndc[1].min(1.0) - min_ndc[1].max(-1.0))
            * 0.25;
        Some((CellRange { x, y, slice }, coverage.max(0.0)))
    }

    fn clip_planes_per_plane(volume: &ConvexVolume, context: &OldContext) -> ClipPlanes {
        let view = &context.world_to_view;
        let (rotation_x, rotation_y, rotation_z) = (view.x_axis, view.y_axis, view.z_axis);
        let translation = view.w_axis;
        let inverse_scale_x = 1.0 / context.geometry.scale_x;
        let inverse_scale_y = 1.0 / context.geometry.scale_y;
        let plane_count = f32::from(volume.plane_count.min(6));
        let planes = &volume.planes;
        let half = |first: usize, group: [Vec4; 4]| {
            // Columns nx, ny, nz, w of four planes.
            let columns = glam::Mat4::from_cols(group[0], group[1], group[2], group[3]).transpose();
            let (n_x, n_y, n_z, w) = (
                columns.x_axis,
                columns.y_axis,
                columns.z_axis,
                columns.w_axis,
            );
            let along = |axis: usize| {
                Vec4::splat(rotation_x[axis]) * n_x
                    + Vec4::splat(rotation_y[axis]) * n_y
                    + Vec4::splat(rotation_z[axis]) * n_z
            };
            let (normal_x, normal_y, normal_z) = (along(0), along(1), along(2));
            let offset = w
                - (normal_x * translation.x + normal_y * translation.y + normal_z * translation.z);
            // Lanes past the volume's planes hold 0·p - 1.
            let used =
                (Vec4::new(0.0, 1.0, 2.0, 3.0) + first as f32).cmplt(Vec4::splat(plane_count));
            (
                Vec4::select(used, normal_x * inverse_scale_x, Vec4::ZERO),
                Vec4::select(used, normal_y * inverse_scale_y, Vec4::ZERO),
                Vec4::select(used, offset, Vec4::ZERO),
                Vec4::select(used, -normal_z, Vec4::NEG_ONE),
            )
        };
        let low = half(0, [planes[0], planes[1], planes[2], planes[3]]);
        let high = half(4, [planes[4], planes[5], Vec4::ZERO, Vec4::ZERO]);
        ClipPlanes {
            x: [low.0, high.0],
            y: [low.1, high.1],
            inverse_depth: [low.2, high.2],
            constant: [low.3, high.3],
        }
    }

    #[test]
    fn truncation_below_2_pow_23_is_as_u32() {
        let mut values = vec![0.0f32, 0.5, 1.0, 1.5, 2.5, 3.5, 4_194_304.0, 8_388_607.0];
        let mut rng = SplitMix64::new(3);
        for _ in 0..4000 {
            let whole = (rng.below(1 << 23)) as f32;
            let fraction = rng.unit();
            values.extend([
                whole,
                whole + fraction,
                whole + 0.5,
                whole.next_down().max(0.0),
                whole.next_up(),
                fraction * 16.0,
            ]);
        }
        values.retain(|value| *value < 8_388_608.0);
        for lanes in values.chunks_exact(4) {
            let lanes = Vec4::from_slice(lanes);
            assert_eq!(
                truncate_below_2_pow_23(lanes),
                lanes.as_uvec4(),
                "{lanes:?}"
            );
        }
    }

    fn bits(planes: &ClipPlanes) -> Vec<u32> {
        [planes.x, planes.y, planes.inverse_depth, planes.constant]
            .iter()
            .flatten()
            .flat_map(|lanes| lanes.to_array().map(f32::to_bits))
            .collect()
    }

    /// `screen_range` and `clip_planes` give exactly the per-corner code's results (cells,
    /// coverage bits, plane bits), and call an item invalid exactly when `is_finite` does, over
    /// random scenes and cameras (many items cross the near plane) and grids, with NaN and
    /// infinite numbers planted in corners and planes.
    #[test]
    fn preparation_matches_the_per_corner_code() {
        let grids = [
            GridConfig::default(),
            GridConfig::new([7, 5, 11], 2.0, 200.0).unwrap(),
            GridConfig::new([32, 18, 64], 0.5, 300.0).unwrap(),
            GridConfig::new([4, 4, 1], 2.0, 200.0).unwrap(),
        ];
        let mut rng = SplitMix64::new(23);
        let (mut visible, mut crossing) = (0, 0);
        for round in 0..60 {
            let mut items = random_items(&mut rng, 200, 200, 20);
            let camera = random_camera(&mut rng);
            let geometry = GridGeometry::new(&camera, &grids[round % grids.len()]);
            let context = ViewContext::new(&camera, &geometry);
            let old = OldContext {
                geometry: &geometry,
                world_to_view: camera.view_matrix(),
                near: camera.near(),
                far: camera.far(),
            };
            for (index, volume) in items.lights.iter_mut().enumerate().step_by(7) {
                let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][index % 3];
                match index % 4 {
                    0 => volume.corners[index % usize::from(volume.corner_count)].y = bad,
                    1 => volume.planes[index % usize::from(volume.plane_count)].w = bad,
                    // Past the counts: not part of the volume, so never looked at.
                    2 if volume.corner_count < 8 => volume.corners[7].x = bad,
                    3 if volume.plane_count < 6 => volume.planes[5].z = bad,
                    _ => {}
                }
            }
            // Volumes with fewer corners than their edges name (only a hand-made volume has
            // them), and none.
            for (index, volume) in items.decals.iter_mut().enumerate().step_by(5) {
                volume.corner_count = (index % 9) as u8;
            }
            for volume in items
                .lights
                .iter()
                .chain(&items.decals)
                .chain(&items.probes)
            {
                let found = screen_range(volume, &context);
                if !volume.is_finite() {
                    assert_eq!(found, ScreenRange::Invalid, "{volume:?}");
                    continue;
                }
                let expected = screen_range_per_corner(volume, &old);
                match (found, expected) {
                    (ScreenRange::NotVisible, None) => {}
                    (ScreenRange::Visible(range, coverage), Some((old_range, old_coverage))) => {
                        assert_eq!(range, old_range, "{volume:?}");
                        assert_eq!(coverage.to_bits(), old_coverage.to_bits(), "{volume:?}");
                        let mut planes = ClipPlanes::NEVER_TESTED;
                        clip_planes(volume, &context, &mut planes);
                        assert_eq!(
                            bits(&planes),
                            bits(&clip_planes_per_plane(volume, &old)),
                            "{volume:?}"
                        );
                        visible += 1;
                        let depths = volume
                            .corners()
                            .iter()
                            .map(|corner| -old.world_to_view.transform_point3(*corner).z);
                        crossing += usize::from(depths.clone().any(|depth| depth < old.near));
                    }
                    (found, expected) => panic!("{found:?} against {expected:?}: {volume:?}"),
                }
            }
        }
        assert!(
            visible > 5000 && crossing > 100,
            "{visible} visible, {crossing} crossing"
        );
    }
}
