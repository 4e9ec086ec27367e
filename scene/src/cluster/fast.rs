//! The fast build's pipeline ([`super::build_clusters`]); the stages are the module doc's. It
//! computes exactly what the shared baseline pipeline computes for the screen-rectangle mode (the
//! same plane test on the same cells, the same limits and stats), laid out for less work per
//! reference and per item:
//!
//! - Preparation writes what the serial candidate pass reads (a small [`ItemView`] per item)
//!   apart from the planes only the slice jobs read, so that pass stays in cache; both lists are
//!   kept between builds ([`PrepareBuffers`]), as fresh ones cost page faults on every call, and
//!   runs of items write their slots in place ([`prepare_items`]).
//! - The candidate pass lists each kind's packed items by depth slice once ([`FastKind`]), each
//!   with what its slice jobs read of it ([`Member`]), so a slice job reads only its own items,
//!   in order.
//! - A slice job searches one item's rows in a function of its own ([`item_runs`]): per row
//!   only the cells from each end up to the first kept one are tested, a row whose first cell
//!   is out first tests the rest as one box (an empty row then costs two tests), and the x
//!   terms of the first and last cell and of that box are computed once per item. Runs are
//!   written by index into room sized by the candidate pass, so no allocator call sits in the
//!   loop, and the planes of the members a few places ahead are prefetched (the slice jobs read
//!   most items' planes, often from the other core's cache).
//! - Where the CPU has AVX-512F, a rectangle at most 16 columns wide (every one on the default
//!   grid) has each row's cells tested at once instead, one column per lane
//!   ([`RowTest::SixteenColumnsAtOnce`]): no branch then depends on the cells, and the
//!   single-threaded slice stage at 4096 items went 548-560 -> 395-404 us fastest.
//! - It keeps the kept cells as runs (one per row), counts each cell's entries from them with a
//!   difference list, lays out the slice's rows (per-cell limits applied) and then ORs each
//!   packed index straight into its field of its cells' rows (light, decal and probe fields of
//!   one `u32`): no per-cell lists to copy out or clear. A cell over the per-cell limit gets
//!   its kind's entries in spill rows past the slice's rows first, cut by selection (not a full
//!   sort) to the most important.
//! - Every stage's jobs (stage 1's runs of items, stage 2's kinds, stage 3's slices, stage 4's
//!   slice copies) are handed out from both ends of one list ([`from_both_ends`]): the calling
//!   thread takes them from the front, the pool's other threads from the back. No thread then
//!   waits on a job another one took from it, which rayon's split of a parallel iterator often
//!   ends in, and a thread left without jobs waits for the stage's last one spinning. An idle
//!   rayon worker sleeps within ~10 us on this machine and takes 10-30 us to wake: each such
//!   sleep cost a build that much (the median build at 4096 items went 557 -> 496 us with the
//!   hand-out, 490 -> 465 us with the spinning wait and stage 4 on every thread).
//! - Slice jobs hand back finished offset entries relative to the slice, so concatenation only
//!   adds each slice's base. They write into lists kept between builds; the calling thread
//!   allocates the lists it returns and every thread copies slices into them: a build in steady
//!   state allocates only what it returns, on the heap of the thread that frees it, and takes no
//!   page faults (a fresh 360 KB list per build took up to ~60 faults, ~1 us each on this
//!   machine).

use super::{
    CellRange, CellTables, ClipPlanes, ClusterItems, ClusterStats, Clusters, KIND_CELL_LIMIT,
    KIND_COUNT, KIND_DECAL, KIND_INDEX_LIMIT, KIND_LIGHT, KIND_PROBE, KindStats, PackedKind,
    SEPARATION_TOLERANCE_METRES, ScreenRange, StageTimes, ViewContext, add_axis_terms,
    cell_inside_all_planes, clip_planes, finish_clusters, repack_cell_within, screen_range,
    slice_terms,
};
use crate::camera::Camera;
use crate::grid::{GridConfig, GridGeometry};
use crate::pack;
use crate::volume::ConvexVolume;
use glam::Vec4;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

/// What the serial candidate pass needs to know of one item.
#[derive(Clone, Copy, Debug)]
enum ItemView {
    /// A NaN or infinite corner or plane.
    Invalid,
    /// Wholly behind the near plane, off screen or past the far plane.
    NotVisible,
    Visible {
        range: CellRange,
        importance: f32,
    },
}

/// Stage 1 for a run of items: each one's view and, when visible, its clip-space planes (the
/// rest never read theirs, and get [`ClipPlanes::NEVER_TESTED`]), written straight into its
/// slots.
fn prepare_items(
    volumes: &[ConvexVolume],
    context: &ViewContext,
    views: &mut [ItemView],
    planes: &mut [ClipPlanes],
) {
    for (index, ((volume, view), planes)) in volumes.iter().zip(views).zip(planes).enumerate() {
        if let Some(ahead) = volumes.get(index + 4) {
            prefetch(ahead);
        }
        *view = match screen_range(volume, context) {
            ScreenRange::Visible(range, importance) => {
                clip_planes(volume, context, planes);
                ItemView::Visible { range, importance }
            }
            found => {
                *planes = ClipPlanes::NEVER_TESTED;
                if found == ScreenRange::Invalid {
                    ItemView::Invalid
                } else {
                    ItemView::NotVisible
                }
            }
        };
    }
}

/// One kind's packed items (packed order), beside the shared lists, and the members of each
/// depth slice.
struct FastKind {
    packed: PackedKind,
    /// Slice `s` holds the packed items `slice_members[slice_starts[s]..slice_starts[s + 1]]`,
    /// in packed order: the items whose depth bounds reach it, listed once per build instead
    /// of every slice job scanning every item.
    slice_starts: Vec<u32>,
    slice_members: Vec<Member>,
    /// Per slice, the rectangle rows of its members: at most one run each (a `usize`: a tall
    /// grid's rows times 4096 members need not fit 32 bits).
    slice_rows: Vec<usize>,
}

/// One item of a slice, with what its slice job reads of it (one sequential read per member,
/// where looking its item and rectangle up by packed index took two scattered ones).
#[derive(Clone, Copy, Debug)]
struct Member {
    /// Its index among the kind's items (its planes).
    item: u32,
    packed: u16,
    columns: (u32, u32),
    rows: (u32, u32),
}

/// Stage 2 for one kind: the visible items, cut to the packing limit by importance (ties keep
/// the lower index), in item order, and listed by slice.
fn pack_kind(
    views: &[ItemView],
    kind: usize,
    slice_count: usize,
    statistics: &mut KindStats,
) -> FastKind {
    statistics.given = views.len();
    // One list pushed per item (pushing to several costs more than the passes that split it).
    let mut visible: Vec<(u32, CellRange, f32)> = Vec::with_capacity(views.len());
    for (item, view) in views.iter().enumerate() {
        match view {
            ItemView::Invalid => statistics.invalid += 1,
            ItemView::NotVisible => {}
            ItemView::Visible { range, importance } => {
                visible.push((item as u32, *range, *importance));
            }
        }
    }
    statistics.not_visible = statistics.given - statistics.invalid - visible.len();
    if visible.len() > KIND_INDEX_LIMIT[kind] {
        // Rare: keep the most important (ties keep the lower index), in item order.
        statistics.dropped_over_limit = visible.len() - KIND_INDEX_LIMIT[kind];
        visible.sort_by(|left, right| right.2.total_cmp(&left.2).then(left.0.cmp(&right.0)));
        visible.truncate(KIND_INDEX_LIMIT[kind]);
        visible.sort_unstable_by_key(|(item, ..)| *item);
    }
    statistics.packed = visible.len();
    // Members per slice (+1 where an item's span starts, -1 past its end, wrapping: the sums
    // are counts), then each slice's first member, then the members in packed order.
    let mut slice_starts = vec![0u32; slice_count + 1];
    for (_, range, _) in &visible {
        let (start, end) = (range.slice.0 as usize, range.slice.1 as usize + 1);
        slice_starts[start] = slice_starts[start].wrapping_add(1);
        slice_starts[end] = slice_starts[end].wrapping_sub(1);
    }
    let (mut members, mut first) = (0u32, 0);
    for start in &mut slice_starts {
        members = members.wrapping_add(*start);
        *start = first;
        first += members;
    }
    let mut cursors = slice_starts.clone();
    let mut slice_members: Vec<Member> = Vec::with_capacity(first as usize);
    let members_room = &mut slice_members.spare_capacity_mut()[..first as usize];
    let mut slice_rows = vec![0usize; slice_count];
    for (packed, (item, range, _)) in visible.iter().enumerate() {
        let slices = range.slice.0 as usize..range.slice.1 as usize + 1;
        let rows = (range.y.1 - range.y.0 + 1) as usize;
        let member = Member {
            item: *item,
            packed: packed as u16,
            columns: range.x,
            rows: range.y,
        };
        for (cursor, slice_rows) in cursors[slices.clone()]
            .iter_mut()
            .zip(&mut slice_rows[slices])
        {
            members_room[*cursor as usize].write(member);
            *cursor += 1;
            *slice_rows += rows;
        }
    }
    // Each slice's cursor ran from its first member to the next slice's: every member was
    // written, once.
    assert_eq!(cursors[..slice_count], slice_starts[1..]);
    // SAFETY: the assert above: the members of slice `s` are the slots
    // `slice_starts[s]..slice_starts[s + 1]`, and its cursor wrote each of them in turn; the
    // slots of all slices are the first `first`.
    unsafe { slice_members.set_len(first as usize) };
    FastKind {
        packed: PackedKind {
            items: visible.iter().map(|(item, ..)| *item).collect(),
            importance: visible.iter().map(|(.., importance)| *importance).collect(),
            // The slice spans the baseline's slice jobs scan; these use `slice_members`.
            first_slice: Vec::new(),
            further_slices: Vec::new(),
        },
        slice_starts,
        slice_members,
        slice_rows,
    }
}

/// Keeps the `keep` most important of `list` (packed indices), in increasing index order: what
/// the baseline's sort by (importance, lower index first) keeps, found by selection instead.
fn keep_most_important(list: &mut [u16], keep: usize, importance: &[f32]) {
    if keep == 0 {
        return;
    }
    if keep < list.len() {
        // The order is total (indices differ), so the first `keep` after selecting element
        // `keep - 1` are exactly the first `keep` of the sorted list.
        list.select_nth_unstable_by(keep - 1, |left, right| {
            importance[usize::from(*right)]
                .total_cmp(&importance[usize::from(*left)])
                .then(left.cmp(right))
        });
    }
    list[..keep].sort_unstable();
}

/// What every slice job reads.
struct SliceInputs<'a> {
    geometry: &'a GridGeometry,
    tables: &'a CellTables,
    /// How each member's rows are tested.
    row_test: RowTest,
    /// The columns in lanes, for [`RowTest::SixteenColumnsAtOnce`].
    #[cfg(target_arch = "x86_64")]
    column_lanes: &'a sixteen_columns::ColumnLanes,
    /// Clip-space planes per kind, in item order.
    planes: [&'a [ClipPlanes]; KIND_COUNT],
    kinds: &'a [FastKind; KIND_COUNT],
    cell_limits: [usize; KIND_COUNT],
}

/// One slice's item rows and its cells' offset entries (offsets relative to the slice's first
/// row), with its share of the stats.
#[derive(Default)]
struct SliceOutput {
    offsets: Vec<u64>,
    rows: Vec<u32>,
    cells_over_row_limit: usize,
    references_dropped: [usize; KIND_COUNT],
    references: [usize; KIND_COUNT],
    max_rows_in_cell: usize,
    cell_tests: u64,
}

/// Where each kind's packed index sits in an item row, and its mask (the [`crate::pack`] layout).
const FIELD_SHIFT: [u32; KIND_COUNT] = [0, 12, 24];
const FIELD_MASK: [u32; KIND_COUNT] = [0xfff, 0xfff, 0xff];

/// One row's kept cells of one item in one slice: cells `first..end`, numbered within the slice.
#[derive(Clone, Copy, Debug, Default)]
struct Run {
    first: u32,
    end: u32,
    packed: u16,
}

/// A slice job's working lists, reused across slices and builds (thread-local).
#[derive(Default)]
struct SliceScratch {
    /// Per kind, room for the slice's kept runs, which fill its start in packed order (an item's
    /// rows in row order).
    runs: [Vec<Run>; KIND_COUNT],
    /// Per kind, entries found per cell: first a difference list over the runs (one more entry
    /// than cells), then summed.
    found: [Vec<u32>; KIND_COUNT],
    /// Per kind and cell, the row its next entry is written to.
    next_row: [Vec<u32>; KIND_COUNT],
    /// Cells of one kind over the per-cell limit: (cell, first row, spill row). Their entries are
    /// written past the slice's rows first, then cut.
    over_limit: [Vec<(u32, u32, u32)>; KIND_COUNT],
    cell_list: Vec<u16>,
}

thread_local! {
    static SLICE_SCRATCH: std::cell::RefCell<SliceScratch> =
        std::cell::RefCell::new(SliceScratch::default());
}

/// Stage 3 for one kind in one slice: every packed item whose depth bounds reach the slice, tested
/// against the cells of its screen rectangle, its kept cells listed row by row as runs at the
/// start of `runs`. Returns the runs and the rectangle cells (the `cell_tests` stat).
///
/// Within one row the kept cells are contiguous (see the baseline's `rasterise_kind`), so only
/// the cells from each end up to the first kept one are tested. Not inlined into the slice job:
/// on its own its loop needs fewer registers than it would there (1% fewer instructions).
#[inline(never)]
fn rasterise_kind(
    slice: u32,
    kind: usize,
    inputs: &SliceInputs,
    runs: &mut Vec<Run>,
) -> (usize, u64) {
    let geometry = inputs.geometry;
    let dim_x = geometry.dims[0] as usize;
    let (depth_near, depth_far) = geometry.slice_depths(slice);
    let (inverse_depth_low, inverse_depth_high) = (1.0 / depth_far, 1.0 / depth_near);
    let tolerance = Vec4::splat(SEPARATION_TOLERANCE_METRES * inverse_depth_high);
    let fast_kind = &inputs.kinds[kind];
    let members = &fast_kind.slice_starts[slice as usize..slice as usize + 2];
    let members = &fast_kind.slice_members[members[0] as usize..members[1] as usize];
    // Room for a run per rectangle row of every member, so no write below reallocates.
    let rows_at_most = fast_kind.slice_rows[slice as usize];
    if runs.len() < rows_at_most {
        runs.resize(rows_at_most, Run::default());
    }
    let mut run_count = 0;
    let mut cell_tests = 0u64;
    let planes = inputs.planes[kind];
    for (index, member) in members.iter().enumerate() {
        // The planes of the member four ahead (about the time of the pairs in between). The slice
        // jobs read the planes of most items, written by whichever thread prepared them, so
        // without the hint each item-slice pair starts with two cache misses (the worst stall
        // of the slice stage in a time profile).
        if let Some(ahead) = members.get(index + 4) {
            prefetch(&planes[ahead.item as usize]);
        }
        let (item, packed) = (member.item as usize, member.packed);
        let (x_first, x_end) = (member.columns.0 as usize, member.columns.1 as usize + 1);
        let (y_first, y_end) = (member.rows.0 as usize, member.rows.1 as usize + 1);
        let item_planes = &planes[item];
        let member = MemberRows {
            planes: item_planes,
            slice_terms: slice_terms(item_planes, inverse_depth_low, inverse_depth_high),
            rows: &inputs.tables.rows[y_first..y_end],
            row_cells: RowCells {
                first: (dim_x * y_first + x_first) as u32,
                stride: dim_x as u32,
            },
            tolerance,
            packed,
        };
        let runs = &mut runs[run_count..];
        run_count += match inputs.row_test {
            #[cfg(target_arch = "x86_64")]
            RowTest::SixteenColumnsAtOnce(avx512) if x_end - x_first <= 16 => {
                sixteen_columns::item_runs(
                    avx512,
                    &member,
                    inputs.column_lanes.from(x_first, x_end),
                    runs,
                )
            }
            _ => item_runs(&member, &inputs.tables.columns[x_first..x_end], runs),
        };
        cell_tests += ((x_end - x_first) * (y_end - y_first)) as u64;
    }
    (run_count, cell_tests)
}

/// How a slice job finds the kept cells of each row of an item's rectangle. Both give exactly
/// the baseline's runs (each cell's result is its per-cell test's); the build takes the fastest
/// the CPU has ([`RowTest::fastest`]), and the tests check every one it has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum RowTest {
    /// The cells from each end up to the first kept one, four planes per vector
    /// ([`item_runs`]): any CPU, any rectangle.
    FromEachEnd,
    /// Every cell of a row at once, one column per lane of a 16-lane vector
    /// ([`sixteen_columns::item_runs`]); wider rectangles are searched from each end. Needs
    /// AVX-512F, which its token proves.
    #[cfg(target_arch = "x86_64")]
    SixteenColumnsAtOnce(sixteen_columns::Avx512),
}

impl RowTest {
    /// The row tests this CPU can run, the search from each end first.
    #[cfg(test)]
    pub(super) fn available() -> Vec<RowTest> {
        let mut available = vec![RowTest::FromEachEnd];
        #[cfg(target_arch = "x86_64")]
        available.extend(sixteen_columns::Avx512::detect().map(RowTest::SixteenColumnsAtOnce));
        available
    }

    /// The fastest this CPU has, unless `FG_CLUSTER_AVX512=0` is set (read once): then
    /// [`RowTest::FromEachEnd`], to measure the two side by side or to keep 512-bit vectors
    /// out of a process.
    pub(super) fn fastest() -> RowTest {
        static FASTEST: std::sync::OnceLock<RowTest> = std::sync::OnceLock::new();
        *FASTEST.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            if std::env::var_os("FG_CLUSTER_AVX512").is_none_or(|value| value != "0")
                && let Some(avx512) = sixteen_columns::Avx512::detect()
            {
                return RowTest::SixteenColumnsAtOnce(avx512);
            }
            RowTest::FromEachEnd
        })
    }
}

/// [`RowTest::SixteenColumnsAtOnce`].
#[cfg(target_arch = "x86_64")]
mod sixteen_columns {
    use super::{CellTables, MemberRows, Run, add_axis_terms};
    use std::arch::x86_64::{
        __m512, _CMP_NGT_UQ, _mm512_add_ps, _mm512_loadu_ps, _mm512_mask_cmp_ps_mask,
        _mm512_min_ps, _mm512_mul_ps, _mm512_set1_ps,
    };

    /// The columns' ndc bounds as two lists, for loading 16 columns into lanes: `low[x]` and
    /// `high[x]` are column `x`'s, and copies of the last column follow it so that 16 lanes load
    /// from any column.
    pub(super) struct ColumnLanes {
        low: Vec<f32>,
        high: Vec<f32>,
    }

    impl ColumnLanes {
        const PADDING: usize = 15;

        pub(super) fn new(tables: &CellTables) -> ColumnLanes {
            let last = tables.columns[tables.columns.len() - 1];
            let padded = || (tables.columns.iter().copied()).chain([last; Self::PADDING]);
            ColumnLanes {
                low: padded().map(|(low, _)| low).collect(),
                high: padded().map(|(_, high)| high).collect(),
            }
        }

        /// Columns `first..end` (at most 16) and the lanes after them.
        pub(super) fn from(&self, first: usize, end: usize) -> RectangleColumns<'_> {
            // A wider rectangle's columns would not fit the 16-bit mask of kept cells.
            assert!(end - first <= 16, "{} columns in 16 lanes", end - first);
            RectangleColumns {
                low: self.low[first..first + 16].try_into().expect("16 lanes"),
                high: self.high[first..first + 16].try_into().expect("16 lanes"),
                count: end - first,
            }
        }
    }

    /// The lanes of a rectangle's columns: the first `count` are its columns.
    pub(super) struct RectangleColumns<'a> {
        low: &'a [f32; 16],
        high: &'a [f32; 16],
        count: usize,
    }

    /// Proof that the CPU has AVX-512F: only [`Avx512::detect`] makes one.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub(in crate::cluster) struct Avx512(());

    impl Avx512 {
        pub(in crate::cluster) fn detect() -> Option<Avx512> {
            std::arch::is_x86_feature_detected!("avx512f").then_some(Avx512(()))
        }
    }

    /// Planes tested: a volume has at most six (lanes 6 and 7 hold `0·p - 1`, which every cell
    /// satisfies).
    const PLANES: usize = 6;

    /// [`super::item_runs`] for a rectangle at most 16 columns wide, every cell of a row at once.
    ///
    /// Columns are the lanes: per plane `p` and column `x` a lane holds the per-cell test's
    /// lane `p`, `row_terms[p] + min(c_p·low_x, c_p·high_x)`, the same operations on the same
    /// values, so each cell's result is its per-cell test's, and a row's run is its first to
    /// last kept cell, as the searches from each end find them. The x terms are the same in
    /// every row, computed once. No branch depends on the cells (the searches from each end
    /// mispredict 1.2 times a row at 4096 items in cachegrind's branch simulation): a run is
    /// written in every row and counted when the row has a kept cell.
    #[inline(always)]
    pub(super) fn item_runs(
        avx512: Avx512,
        member: &MemberRows,
        columns: RectangleColumns,
        runs: &mut [Run],
    ) -> usize {
        let Avx512(()) = avx512;
        // SAFETY: the token proves the CPU has AVX-512F, the one feature the function enables.
        unsafe { item_runs_avx512(member, columns, runs) }
    }

    #[target_feature(enable = "avx512f")]
    fn item_runs_avx512(member: &MemberRows, columns: RectangleColumns, runs: &mut [Run]) -> usize {
        // SAFETY: each pointer is to 16 floats (a `&[f32; 16]`).
        let (low, high) = unsafe {
            (
                _mm512_loadu_ps(columns.low.as_ptr()),
                _mm512_loadu_ps(columns.high.as_ptr()),
            )
        };
        let x_terms: [__m512; PLANES] = std::array::from_fn(|plane| {
            let coefficient = _mm512_set1_ps(member.planes.x[plane / 4][plane % 4]);
            _mm512_min_ps(
                _mm512_mul_ps(coefficient, low),
                _mm512_mul_ps(coefficient, high),
            )
        });
        let tolerance = _mm512_set1_ps(member.tolerance.x);
        let rectangle = ((1u32 << columns.count) - 1) as u16;
        let mut row_first_cell = member.row_cells.first;
        let mut run_count = 0;
        for (row_low, row_high) in member.rows {
            let row_terms =
                add_axis_terms(member.slice_terms, &member.planes.y, *row_low, *row_high);
            // Kept: not outside any plane (`!(term > tolerance)`, as the per-cell test), each
            // compare masked by the ones before.
            let mut kept = rectangle;
            for plane in 0..PLANES {
                let row_term = _mm512_set1_ps(row_terms[plane / 4][plane % 4]);
                kept = _mm512_mask_cmp_ps_mask::<_CMP_NGT_UQ>(
                    kept,
                    _mm512_add_ps(row_term, x_terms[plane]),
                    tolerance,
                );
            }
            let kept = u32::from(kept);
            runs[run_count] = Run {
                first: row_first_cell + kept.trailing_zeros(),
                end: row_first_cell + 32 - kept.leading_zeros(),
                packed: member.packed,
            };
            run_count += usize::from(kept != 0);
            row_first_cell += member.row_cells.stride;
        }
        run_count
    }
}

/// Asks for the cache lines of `value` ahead of its use.
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let start = (value as *const T).cast::<i8>();
        for offset in (0..std::mem::size_of::<T>()).step_by(64) {
            // SAFETY: a prefetch is only a hint to the cache: it never faults and changes
            // nothing the program can observe, whatever the address (here, within a live
            // reference).
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

/// What a row test reads of one member of a slice: its planes, its terms for the slice, its
/// rectangle's rows and where their cells start, the slice's tolerance and its packed index.
#[derive(Clone, Copy)]
struct MemberRows<'a> {
    planes: &'a ClipPlanes,
    slice_terms: [Vec4; 2],
    rows: &'a [(f32, f32)],
    row_cells: RowCells,
    tolerance: Vec4,
    packed: u16,
}

/// Where an item's rectangle rows start in the slice: its first row's first cell, and the cells
/// from one row to the next.
#[derive(Clone, Copy)]
struct RowCells {
    first: u32,
    stride: u32,
}

/// One item in one slice: the kept run of each row of its rectangle (`columns` are the
/// rectangle's, its rows the member's), searched from each end of the row ([`kept_columns`]),
/// written to the start of `runs` (room for one per row); returns how many.
/// A function of its own, so its loop keeps what it needs in registers; writing by index rather
/// than pushing keeps any call to the allocator out of the loop (around one, every vector
/// register would live on the stack).
#[inline(never)]
fn item_runs(member: &MemberRows, columns: &[(f32, f32)], runs: &mut [Run]) -> usize {
    // The terms of the first and last column and of the box past the first column are the
    // same in every row: computed once (a row usually tests only these).
    let last_column = columns.len() - 1;
    let edges = EdgeTerms {
        first: x_terms(&member.planes.x, columns[0]),
        last: x_terms(&member.planes.x, columns[last_column]),
        rest: x_terms(
            &member.planes.x,
            (columns[last_column.min(1)].0, columns[last_column].1),
        ),
    };
    let mut row_first_cell = member.row_cells.first;
    let mut run_count = 0;
    for (row_low, row_high) in member.rows {
        let row_terms = add_axis_terms(member.slice_terms, &member.planes.y, *row_low, *row_high);
        if let Some((first, last)) = kept_columns(
            row_terms,
            &member.planes.x,
            columns,
            &edges,
            member.tolerance,
        ) {
            runs[run_count] = Run {
                first: row_first_cell + first as u32,
                end: row_first_cell + last as u32 + 1,
                packed: member.packed,
            };
            run_count += 1;
        }
        row_first_cell += member.row_cells.stride;
    }
    run_count
}

/// Per plane, `min over the column range of c·x`: the x part of a cell's (or box's) terms, as
/// [`add_axis_terms`] adds it.
#[inline(always)]
fn x_terms(planes_x: &[Vec4; 2], (low, high): (f32, f32)) -> [Vec4; 2] {
    [
        (planes_x[0] * low).min(planes_x[0] * high),
        (planes_x[1] * low).min(planes_x[1] * high),
    ]
}

/// The x terms of a row's first and last cell and of the box of its cells past the first.
struct EdgeTerms {
    first: [Vec4; 2],
    last: [Vec4; 2],
    rest: [Vec4; 2],
}

/// The plane test of a cell (or box) from its row's terms and its x terms: the same sums as
/// `add_axis_terms(row_terms, planes_x, low, high)`, so the same result.
#[inline(always)]
fn cell_kept(row_terms: [Vec4; 2], x_terms: [Vec4; 2], tolerance: Vec4) -> bool {
    cell_inside_all_planes(
        [row_terms[0] + x_terms[0], row_terms[1] + x_terms[1]],
        tolerance,
    )
}

/// The first and last kept cell of one row of an item's rectangle, `None` when none is kept.
///
/// When the first cell is out, the rest of the row is first tested as one box (the cells'
/// union). A box outside one plane has every one of its cells outside that plane, rounding
/// included: a cell's term `min(c·low, c·high)` is at least the box's (the products round
/// monotonically), and so is the rounded sum with the row's terms. So the row is empty, found
/// without a test per cell; when the box is not rejected the cells are tested as before, so the
/// result is always the per-cell one. A quarter of the rows are empty at 4096 items (the
/// rectangle bounds the item over all its depths, a slice cuts a thinner piece), nearly all of
/// them rejected whole by one plane.
#[inline(always)]
fn kept_columns(
    row_terms: [Vec4; 2],
    planes_x: &[Vec4; 2],
    columns: &[(f32, f32)],
    edges: &EdgeTerms,
    tolerance: Vec4,
) -> Option<(usize, usize)> {
    let kept = |column: usize| cell_kept(row_terms, x_terms(planes_x, columns[column]), tolerance);
    let last_column = columns.len() - 1;
    let first = if cell_kept(row_terms, edges.first, tolerance) {
        0
    } else {
        if last_column == 0 || !cell_kept(row_terms, edges.rest, tolerance) {
            return None;
        }
        (1..last_column + 1).find(|column| kept(*column))?
    };
    let mut last = last_column;
    if last > first && !cell_kept(row_terms, edges.last, tolerance) {
        last -= 1;
        while last > first && !kept(last) {
            last -= 1;
        }
    }
    Some((first, last))
}

/// The job of one depth slice: rasterise every kind into runs, count each cell's entries and lay
/// out its rows (applying the per-cell limits), then write every run's index into its cells'
/// rows.
fn build_slice(slice: u32, inputs: &SliceInputs, output: &mut SliceOutput) {
    SLICE_SCRATCH.with(|scratch| build_slice_with(slice, inputs, &mut scratch.borrow_mut(), output))
}

fn build_slice_with(
    slice: u32,
    inputs: &SliceInputs,
    scratch: &mut SliceScratch,
    output: &mut SliceOutput,
) {
    let cells_per_slice = (inputs.geometry.dims[0] * inputs.geometry.dims[1]) as usize;
    let SliceScratch {
        runs,
        found,
        next_row,
        over_limit,
        cell_list,
    } = scratch;
    let mut cell_tests = 0;
    // Per kind, the slice's runs (`runs[kind]` is room for them, longer than the runs).
    let mut slice_runs: [&[Run]; KIND_COUNT] = [&[]; KIND_COUNT];
    for (kind, kind_runs) in runs.iter_mut().enumerate() {
        if !inputs.kinds[kind].packed.items.is_empty() {
            let (run_count, kind_cell_tests) = rasterise_kind(slice, kind, inputs, kind_runs);
            slice_runs[kind] = &kind_runs[..run_count];
            cell_tests += kind_cell_tests;
        }
        // Entries per cell: +1 where a run starts, -1 where it ends, summed below (wrapping).
        let found = &mut found[kind];
        found.clear();
        found.resize(cells_per_slice + 1, 0);
        // A plain slice, so its start and length stay in registers through the stores.
        let found = &mut found[..];
        for run in slice_runs[kind] {
            found[run.first as usize] = found[run.first as usize].wrapping_add(1);
            found[run.end as usize] = found[run.end as usize].wrapping_sub(1);
        }
        let mut sum = 0u32;
        for count in found.iter_mut() {
            sum = sum.wrapping_add(*count);
            *count = sum;
        }
        next_row[kind].clear();
        next_row[kind].resize(cells_per_slice, 0);
        over_limit[kind].clear();
    }

    // Lay out each cell's rows: as many as its longest (cut) list. A kind over the per-cell limit
    // writes its entries to spill rows past the slice's rows, which are cut and cleared after.
    // Written by index, as the runs are (no allocator call inside the loop).
    output.offsets.resize(cells_per_slice, 0);
    let offsets = &mut output.offsets[..cells_per_slice];
    let mut row_count_total = 0u32;
    let mut spill_rows = 0u32;
    let mut cells_over_row_limit = 0;
    let mut references_dropped = [0usize; KIND_COUNT];
    let mut references = [0usize; KIND_COUNT];
    let mut max_rows_in_cell = 0;
    // Each kind's lists cut to the slice's cells up front, so the loop indexes them unchecked.
    let [found_lights, found_decals, found_probes] =
        found.each_ref().map(|list| &list[..cells_per_slice]);
    let [next_lights, next_decals, next_probes] =
        next_row.each_mut().map(|list| &mut list[..cells_per_slice]);
    for cell in 0..cells_per_slice {
        if found_lights[cell] | found_decals[cell] | found_probes[cell] == 0 {
            // Most cells at low item counts, and the far slices at any: no rows, and no run
            // reads their next rows.
            offsets[cell] = pack::pack_offset_entry(pack::OffsetEntry {
                offset: row_count_total,
                ..pack::OffsetEntry::default()
            });
            continue;
        }
        let cell_found = [found_lights[cell], found_decals[cell], found_probes[cell]]
            .map(|count| count as usize);
        let limits = inputs.cell_limits;
        let kept = [0, 1, 2].map(|kind| cell_found[kind].min(limits[kind]));
        // Compared field by field: comparing the arrays went through the stack, a stalled
        // store-to-load forward in every cell.
        let over_limit_here =
            (cell_found[0] > limits[0]) | (cell_found[1] > limits[1]) | (cell_found[2] > limits[2]);
        let row_count = kept[0].max(kept[1]).max(kept[2]);
        let first_row = row_count_total;
        row_count_total += row_count as u32;
        next_lights[cell] = first_row;
        next_decals[cell] = first_row;
        next_probes[cell] = first_row;
        if over_limit_here {
            // Rare: spill rows are numbered from 0 here and moved past the slice's rows below.
            for kind in 0..KIND_COUNT {
                if cell_found[kind] > kept[kind] {
                    over_limit[kind].push((cell as u32, first_row, spill_rows));
                    spill_rows += cell_found[kind] as u32;
                    references_dropped[kind] += cell_found[kind] - kept[kind];
                }
            }
            cells_over_row_limit += 1;
        }
        for (references, kept) in references.iter_mut().zip(kept) {
            *references += kept;
        }
        max_rows_in_cell = max_rows_in_cell.max(row_count);
        offsets[cell] = pack::pack_offset_entry(pack::OffsetEntry {
            offset: first_row,
            light_count: kept[KIND_LIGHT] as u16,
            decal_count: kept[KIND_DECAL] as u16,
            probe_count: kept[KIND_PROBE] as u16,
        });
    }
    for kind in 0..KIND_COUNT {
        for (cell, _, spill_row) in &mut over_limit[kind] {
            *spill_row += row_count_total;
            next_row[kind][*cell as usize] = *spill_row;
        }
    }

    // Write each run's index into its cells' next rows. Runs come in packed order, so every
    // cell's list is sorted; fields past a kind's count stay 0.
    let rows = &mut output.rows;
    rows.clear();
    rows.resize((row_count_total + spill_rows) as usize, 0);
    // Lights come first, into rows still zero: stored, not ORed (no load per reference). The
    // lists are taken as plain slices first, so their starts stay in registers.
    let rows = &mut rows[..];
    let next_lights = &mut next_row[KIND_LIGHT][..];
    for run in slice_runs[KIND_LIGHT] {
        let field = u32::from(run.packed);
        for next in &mut next_lights[run.first as usize..run.end as usize] {
            rows[*next as usize] = field;
            *next += 1;
        }
    }
    for kind in [KIND_DECAL, KIND_PROBE] {
        let next_row = &mut next_row[kind][..];
        for run in slice_runs[kind] {
            let field = u32::from(run.packed) << FIELD_SHIFT[kind];
            for next in &mut next_row[run.first as usize..run.end as usize] {
                rows[*next as usize] |= field;
                *next += 1;
            }
        }
    }
    if spill_rows > 0 {
        // Rare: cut each over-limit list to its most important entries, in index order.
        for kind in 0..KIND_COUNT {
            let (shift, mask) = (FIELD_SHIFT[kind], FIELD_MASK[kind]);
            for &(cell, first_row, spill_row) in &over_limit[kind] {
                let cell_found = found[kind][cell as usize] as usize;
                let keep = cell_found.min(inputs.cell_limits[kind]);
                cell_list.clear();
                cell_list.extend(
                    (rows[spill_row as usize..][..cell_found].iter())
                        .map(|row| ((row >> shift) & mask) as u16),
                );
                keep_most_important(cell_list, keep, &inputs.kinds[kind].packed.importance);
                for (row, index) in rows[first_row as usize..]
                    .iter_mut()
                    .zip(&cell_list[..keep])
                {
                    *row |= u32::from(*index) << shift;
                }
            }
        }
        output.rows.truncate(row_count_total as usize);
    }
    output.cells_over_row_limit = cells_over_row_limit;
    output.references_dropped = references_dropped;
    output.references = references;
    output.max_rows_in_cell = max_rows_in_cell;
    output.cell_tests = cell_tests;
}

/// Stage 1's output, kept by the calling thread between builds. Taken out for the build (a
/// nested build on the same thread, say from a rayon worker, just starts empty ones).
#[derive(Default)]
struct PrepareBuffers {
    views: Vec<ItemView>,
    planes: Vec<ClipPlanes>,
}

thread_local! {
    static PREPARE_BUFFERS: std::cell::Cell<PrepareBuffers> =
        std::cell::Cell::new(PrepareBuffers::default());
}

/// The lights', decals' and probes' parts of a list over all items.
fn split_by_kind<'a, T>(all: &'a [T], items: &ClusterItems) -> [&'a [T]; KIND_COUNT] {
    let (lights, rest) = all.split_at(items.lights.len());
    let (decals, probes) = rest.split_at(items.decals.len());
    [lights, decals, probes]
}

/// Stage 1's work in runs of 64 items, each volume beside its slots (runs of 32 took twice the
/// hand-outs, and each moves the queue's lock between the cores: 2-threaded preparation at 4096
/// items took 101-104 us at the median against 98-100 us in runs of 64).
fn runs<'a>(
    volumes: &'a [ConvexVolume],
    views: &'a mut [ItemView],
    planes: &'a mut [ClipPlanes],
) -> impl DoubleEndedIterator<
    Item = (
        (&'a [ConvexVolume], &'a mut [ItemView]),
        &'a mut [ClipPlanes],
    ),
> + Send
+ 'a {
    const RUN: usize = 64;
    (volumes.chunks(RUN))
        .zip(views.chunks_mut(RUN))
        .zip(planes.chunks_mut(RUN))
}

/// Runs `job` on every job of `jobs`, on every thread of the pool: the calling thread takes
/// them from the front, the others from the back, until none is left.
///
/// Each thread so works through neighbouring jobs (neighbouring slices share most of their
/// items, whose planes stay in that core's cache: handing out slices one by one in turn was
/// slower), and the only wait is the calling thread's for the others' last jobs. Split as a
/// parallel iterator, the jobs balance as well, but a thread that runs out steals part of the
/// other's share, which then waits on that part: at 4096 items the slice stage returned a
/// median ~70 us after its last slice ended (a sleep and a wake-up), of ~330 us of slices.
fn from_both_ends<T: Send>(
    jobs: impl DoubleEndedIterator<Item = T> + Send,
    job: impl Fn(T) + Sync,
) {
    // How many jobs were taken, beside the jobs left; and how many of those have finished.
    let queue = Mutex::new((jobs, 0usize));
    let finished = AtomicUsize::new(0);
    let take_jobs = |from_front: bool| loop {
        let (next, taken) = {
            let mut queue = queue.lock().unwrap_or_else(PoisonError::into_inner);
            let (jobs, taken) = &mut *queue;
            let next = if from_front {
                jobs.next()
            } else {
                jobs.next_back()
            };
            *taken += usize::from(next.is_some());
            (next, *taken)
        };
        let Some(next) = next else {
            // None left, so `taken` is the total: wait for the other threads' last jobs here,
            // awake, so that no thread sleeps between the stages.
            spin_until(|| finished.load(Ordering::Acquire) == taken);
            break;
        };
        let _counted = CountOnDrop(&finished);
        job(next);
    };
    rayon::scope(|scope| {
        for _ in 1..rayon::current_num_threads() {
            scope.spawn(|_| take_jobs(false));
        }
        take_jobs(true);
    });
}

/// Adds one to its counter when dropped, so a job counts as finished even if it panics (the
/// other threads then stop waiting for it, and the scope passes the panic on).
struct CountOnDrop<'a>(&'a AtomicUsize);

impl Drop for CountOnDrop<'_> {
    fn drop(&mut self) {
        self.0.fetch_add(1, Ordering::Release);
    }
}

/// Spins until `done`, yielding the core after ~4096 spins (~0.2 ms; a wait is normally one job,
/// under 50 us), so a thread that was preempted in its job gets it back.
fn spin_until(done: impl Fn() -> bool) {
    let mut spins = 0u32;
    while !done() {
        if spins < 1 << 12 {
            std::hint::spin_loop();
            spins += 1;
        } else {
            std::thread::yield_now();
        }
    }
}

/// [`split_by_kind`] for writing.
fn split_by_kind_mut<'a, T>(all: &'a mut [T], items: &ClusterItems) -> [&'a mut [T]; KIND_COUNT] {
    let (lights, rest) = all.split_at_mut(items.lights.len());
    let (decals, probes) = rest.split_at_mut(items.decals.len());
    [lights, decals, probes]
}

/// The fast build: the module doc's four stages, with how long each took; `row_test` says how
/// the slice jobs test a row's cells ([`RowTest::fastest`] unless a test asks for another).
pub(super) fn build(
    camera: &Camera,
    items: &ClusterItems,
    grid: &GridConfig,
    row_test: RowTest,
) -> (Clusters, StageTimes) {
    let start = Instant::now();
    // Stages 1-3 are led by one pool thread, so they hand over without waking the calling
    // thread in between (a thread already in the pool just leads them). Stage 4 is led from
    // here, so the lists handed back come from the calling thread's heap, where the caller frees
    // them: freed into a pool thread's heap they can be handed back to the system and fault in
    // again on the next build (~1 us a page, 90 pages of items at 4096 items).
    let mut slices = SLICE_OUTPUTS.take();
    let mut built = None;
    rayon::scope(|_| built = Some(build_slices(camera, items, grid, row_test, &mut slices)));
    let built = built.expect("the scope ran the build");
    let slices_done = Instant::now();
    let [prepared, candidates_listed] = built.stage_ends;
    let clusters = concatenate(built, &slices, grid);
    SLICE_OUTPUTS.set(slices);
    let times = StageTimes {
        prepare: prepared - start,
        candidates: candidates_listed - prepared,
        slices: slices_done - candidates_listed,
        concatenate: slices_done.elapsed(),
    };
    (clusters, times)
}

thread_local! {
    /// The slice jobs' outputs, kept by the calling thread between builds (their lists are
    /// cleared and refilled, not allocated again).
    static SLICE_OUTPUTS: std::cell::Cell<Vec<SliceOutput>> = const { std::cell::Cell::new(Vec::new()) };
}

/// What stages 1-3 hand to stage 4 beside the slices' outputs.
struct BuiltSlices {
    /// When stages 1 and 2 ended.
    stage_ends: [Instant; 2],
    geometry: GridGeometry,
    kinds: [FastKind; KIND_COUNT],
    kind_stats: [KindStats; KIND_COUNT],
    stats: ClusterStats,
}

fn build_slices(
    camera: &Camera,
    items: &ClusterItems,
    grid: &GridConfig,
    row_test: RowTest,
    slices: &mut Vec<SliceOutput>,
) -> BuiltSlices {
    let geometry = GridGeometry::new(camera, grid);
    let context = ViewContext::new(camera, &geometry);
    let mut stats = ClusterStats::default();

    // 1. Prepare every item of every kind in one parallel pass, into the calling thread's reused
    //    buffers (fresh ones each build cost page faults on every call).
    let PrepareBuffers {
        mut views,
        mut planes,
    } = PREPARE_BUFFERS.take();
    //    Runs of items go to the threads, each written in place by a plain loop (collecting
    //    (view, planes) pairs copied the planes once more per item). Every slot is written, so
    //    the buffers are only resized, not cleared.
    let item_count = items.lights.len() + items.decals.len() + items.probes.len();
    views.resize(item_count, ItemView::Invalid);
    planes.resize(item_count, ClipPlanes::NEVER_TESTED);
    let [light_views, decal_views, probe_views] = split_by_kind_mut(&mut views, items);
    let [light_planes, decal_planes, probe_planes] = split_by_kind_mut(&mut planes, items);
    from_both_ends(
        runs(&items.lights, light_views, light_planes)
            .chain(runs(&items.decals, decal_views, decal_planes))
            .chain(runs(&items.probes, probe_views, probe_planes)),
        |((volumes, views), planes)| prepare_items(volumes, &context, views, planes),
    );
    let prepared = Instant::now();
    let views_by_kind = split_by_kind(&views, items);
    let planes_by_kind = split_by_kind(&planes, items);

    // 2. Candidates, cut to the packing limits.
    let mut kind_stats = [KindStats::default(); KIND_COUNT];
    let slice_count = geometry.dims[2] as usize;
    // Each kind on its own job; lights and decals are most of the items, so they are packed side
    // by side. Handed out as the other stages' jobs are, so a thread done first waits awake (in
    // a `rayon::join` it fell asleep before the slice stage and started it ~20 us late).
    let mut packed: [Option<FastKind>; KIND_COUNT] = [None, None, None];
    from_both_ends(
        (packed.iter_mut().zip(&mut kind_stats).zip(views_by_kind)).enumerate(),
        |(kind, ((packed, statistics), views))| {
            *packed = Some(pack_kind(views, kind, slice_count, statistics));
        },
    );
    let kinds = packed.map(|kind| kind.expect("every kind was packed"));
    let candidates_listed = Instant::now();

    // 3. One job per depth slice.
    let tables = CellTables::new(&geometry);
    #[cfg(target_arch = "x86_64")]
    let column_lanes = sixteen_columns::ColumnLanes::new(&tables);
    let row_limit = grid.max_rows_per_cell() as usize;
    let inputs = SliceInputs {
        geometry: &geometry,
        tables: &tables,
        row_test,
        #[cfg(target_arch = "x86_64")]
        column_lanes: &column_lanes,
        planes: planes_by_kind,
        kinds: &kinds,
        cell_limits: KIND_CELL_LIMIT.map(|limit| limit.min(row_limit)),
    };
    slices.resize_with(slice_count, SliceOutput::default);
    from_both_ends(slices.iter_mut().enumerate(), |(slice, output)| {
        build_slice(slice as u32, &inputs, output)
    });
    PREPARE_BUFFERS.set(PrepareBuffers { views, planes });
    for slice in slices.iter() {
        stats.cell_tests += slice.cell_tests;
        stats.cells_over_row_limit += slice.cells_over_row_limit;
        for (statistics, dropped) in kind_stats.iter_mut().zip(slice.references_dropped) {
            statistics.cell_references_dropped += dropped;
        }
    }
    BuiltSlices {
        stage_ends: [prepared, candidates_listed],
        geometry,
        kinds,
        kind_stats,
        stats,
    }
}

/// Stage 4: the slices' lists end to end, within the item-list capacity.
fn concatenate(built: BuiltSlices, slices: &[SliceOutput], grid: &GridConfig) -> Clusters {
    let BuiltSlices {
        stage_ends: _,
        geometry,
        kinds,
        mut kind_stats,
        mut stats,
    } = built;
    let capacity = grid.item_list_capacity() as usize;
    let total_rows: usize = slices.iter().map(|slice| slice.rows.len()).sum();
    let mut offsets = Vec::with_capacity(geometry.cell_count());
    let mut item_rows = Vec::with_capacity(total_rows.min(capacity));
    let mut max_rows_in_cell = 0;
    if total_rows <= capacity {
        for slice in slices {
            max_rows_in_cell = max_rows_in_cell.max(slice.max_rows_in_cell);
            for (statistics, references) in kind_stats.iter_mut().zip(slice.references) {
                statistics.cell_references += references;
            }
        }
        copy_slices_end_to_end(slices, &mut offsets, &mut item_rows);
    } else {
        // Over capacity (rare): re-pack cell by cell, near slices first, cutting the cells that no
        // longer fit to their most important items.
        for slice in slices {
            for entry in &slice.offsets {
                let entry = pack::unpack_offset_entry(*entry);
                let entry = repack_cell_within(
                    capacity - item_rows.len(),
                    &slice.rows[entry.offset as usize..],
                    [entry.light_count, entry.decal_count, entry.probe_count],
                    [0, 1, 2].map(|kind| kinds[kind].packed.importance.as_slice()),
                    &mut item_rows,
                    &mut kind_stats,
                    &mut stats,
                );
                let unpacked = pack::unpack_offset_entry(entry);
                max_rows_in_cell = max_rows_in_cell.max(unpacked.row_count() as usize);
                kind_stats[KIND_LIGHT].cell_references += usize::from(unpacked.light_count);
                kind_stats[KIND_DECAL].cell_references += usize::from(unpacked.decal_count);
                kind_stats[KIND_PROBE].cell_references += usize::from(unpacked.probe_count);
                offsets.push(entry);
            }
        }
    }
    finish_clusters(
        geometry,
        offsets,
        item_rows,
        kinds.map(|kind| kind.packed.items),
        kind_stats,
        ClusterStats {
            max_rows_in_cell,
            ..stats
        },
    )
}

/// The slices' offset entries and rows into `offsets` and `rows` (empty, with room for them all),
/// a slice per job on every thread: the pool's other threads stay busy to the build's end, so
/// they are awake when the next build starts (an idle one sleeps within ~10 us here and takes
/// 10-30 us to wake).
fn copy_slices_end_to_end(slices: &[SliceOutput], offsets: &mut Vec<u64>, rows: &mut Vec<u32>) {
    let offset_count: usize = slices.iter().map(|slice| slice.offsets.len()).sum();
    let row_count: usize = slices.iter().map(|slice| slice.rows.len()).sum();
    assert!(offsets.is_empty() && offsets.capacity() >= offset_count);
    assert!(rows.is_empty() && rows.capacity() >= row_count);
    let mut offsets_left = &mut offsets.spare_capacity_mut()[..offset_count];
    let mut rows_left = &mut rows.spare_capacity_mut()[..row_count];
    let mut jobs = Vec::with_capacity(slices.len());
    let mut base = 0u64;
    for slice in slices {
        let slice_offsets;
        let slice_rows;
        (slice_offsets, offsets_left) = offsets_left.split_at_mut(slice.offsets.len());
        (slice_rows, rows_left) = rows_left.split_at_mut(slice.rows.len());
        jobs.push((slice, base, slice_offsets, slice_rows));
        base += slice.rows.len() as u64;
    }
    from_both_ends(jobs.into_iter(), |(slice, base, offsets, rows)| {
        // Offsets stay below the item-list capacity (a u32), so adding the base never reaches
        // the count bits.
        for (to, entry) in offsets.iter_mut().zip(&slice.offsets) {
            to.write(entry + base);
        }
        for (to, row) in rows.iter_mut().zip(&slice.rows) {
            to.write(*row);
        }
    });
    // SAFETY: the jobs above wrote every element up to these lengths (the chunks split the
    // first `offset_count` and `row_count` slots, each written whole from a list of its
    // length), and a job's panic would have passed through `from_both_ends` before this.
    unsafe {
        offsets.set_len(offset_count);
        rows.set_len(row_count);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{CandidateCells, build as reference_build};
    use super::{RowTest, SliceOutput, copy_slices_end_to_end, from_both_ends};
    use crate::accuracy::{random_camera, random_items};
    use crate::grid::GridConfig;
    use crate::rng::SplitMix64;
    use std::sync::atomic::{AtomicU32, Ordering};

    fn pool_of(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    /// Every job runs exactly once, whatever the pool's size (one thread takes them all).
    #[test]
    fn from_both_ends_runs_every_job_once() {
        for threads in [1, 2, 3] {
            let pool = pool_of(threads);
            for jobs in [0, 1, 2, 97] {
                let runs: Vec<AtomicU32> = (0..jobs).map(|_| AtomicU32::new(0)).collect();
                pool.install(|| {
                    from_both_ends(runs.iter(), |run| {
                        run.fetch_add(1, Ordering::Relaxed);
                    })
                });
                assert!(
                    runs.iter().all(|run| run.load(Ordering::Relaxed) == 1),
                    "{threads} threads, {jobs} jobs"
                );
            }
        }
    }

    /// A job's panic reaches the caller, and no thread is left waiting for the job (its thread
    /// counts it finished as it unwinds).
    #[test]
    fn from_both_ends_passes_a_panic_on() {
        for threads in [1, 2, 3] {
            let pool = pool_of(threads);
            let runs: Vec<AtomicU32> = (0..40).map(|_| AtomicU32::new(0)).collect();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                pool.install(|| {
                    from_both_ends(runs.iter().enumerate(), |(index, run)| {
                        run.fetch_add(1, Ordering::Relaxed);
                        assert_ne!(index, 17, "job 17 fails");
                    })
                })
            }));
            let message = result.expect_err("the panic reaches the caller");
            let message = message
                .downcast_ref::<String>()
                .map(String::as_str)
                .unwrap_or_default();
            assert!(
                message.contains("job 17 fails"),
                "{threads} threads: {message}"
            );
            assert!(
                runs.iter().all(|run| run.load(Ordering::Relaxed) <= 1),
                "{threads} threads: no job ran twice"
            );
        }
    }

    /// Stage 4's copy puts each slice's rows after the previous slices' and adds that base to its
    /// offset entries: the same lists as copying the slices one after another.
    #[test]
    fn slices_are_copied_end_to_end() {
        let mut rng = SplitMix64::new(11);
        let slices: Vec<SliceOutput> = (0..30)
            .map(|slice| SliceOutput {
                offsets: (0..5).map(|cell| (slice * 5 + cell) << 32).collect(),
                rows: (0..rng.next_u64() % 40)
                    .map(|_| rng.next_u64() as u32)
                    .collect(),
                ..SliceOutput::default()
            })
            .collect();
        let mut expected_offsets = Vec::new();
        let mut expected_rows = Vec::new();
        for slice in &slices {
            let base = expected_rows.len() as u64;
            expected_offsets.extend(slice.offsets.iter().map(|entry| entry + base));
            expected_rows.extend_from_slice(&slice.rows);
        }
        let mut offsets = Vec::with_capacity(expected_offsets.len());
        let mut rows = Vec::with_capacity(expected_rows.len() + 7);
        copy_slices_end_to_end(&slices, &mut offsets, &mut rows);
        assert_eq!(offsets, expected_offsets);
        assert_eq!(rows, expected_rows);
    }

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

    /// The fast pipeline is the reference pipeline's screen-rectangle mode, output for output
    /// (stats too), over random scenes, NaN items and grids that hit every limit.
    #[test]
    fn fast_pipeline_matches_the_reference_pipeline() {
        let grids = [
            GridConfig::default(),
            GridConfig::new([7, 5, 11], 2.0, 200.0).unwrap(),
            GridConfig::new([32, 18, 32], 2.0, 200.0)
                .unwrap()
                .with_max_rows_per_cell(3),
            GridConfig::default().with_item_list_capacity(500),
        ];
        let mut rng = SplitMix64::new(11);
        for round in 0..40 {
            let counts = [600, 600, 40].map(|limit| rng.below(limit) as usize);
            let mut items = random_items(&mut rng, counts[0], counts[1], counts[2]);
            if round % 4 == 0 && !items.lights.is_empty() {
                items.lights[0].corners[0].y = f32::NAN;
            }
            let camera = random_camera(&mut rng);
            let grid = &grids[round % grids.len()];
            let reference = reference_build(&camera, &items, grid, CandidateCells::ScreenRectangle);
            for row_test in RowTest::available() {
                assert_eq!(
                    super::build(&camera, &items, grid, row_test).0,
                    reference,
                    "round {round}, {row_test:?}"
                );
            }
        }
    }
}
