//! The original generic pipeline, kept as the oracle and the baseline: in screen-rectangle mode
//! it is the reference the production pipeline is tested against, output for output (stats
//! too); with every cell as a candidate it is [`super::brute_force_clusters`], the slow
//! baseline the benches measure the build against.
//!
//! It shares the per-item preparation and the plane test with the production pipeline, and
//! differs in how it finds the work: every slice job scans every packed item for the ones that
//! reach it, tests every cell from the left of a row to its first kept one (and, in brute
//! force, every cell), appends each kept cell's index to per-cell lists, and sorts a cell over
//! its limit whole.

use super::limits::repack_cell_within;
use super::prepare::{CellRange, ClipPlanes, ScreenRange, ViewContext, clip_planes, screen_range};
use super::rows::{CellTables, add_axis_terms, cell_inside_all_planes, slice_terms};
use super::{
    ClusterItems, ClusterStats, Clusters, KIND_CELL_LIMIT, KIND_COUNT, KIND_DECAL,
    KIND_INDEX_LIMIT, KIND_LIGHT, KIND_PROBE, KindStats, SEPARATION_TOLERANCE_METRES,
    finish_clusters,
};
use crate::camera::Camera;
use crate::grid::{GridConfig, GridGeometry};
use crate::pack;
use crate::volume::ConvexVolume;
use glam::Vec4;
use rayon::prelude::*;

/// Which cells an item is tested against.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum CandidateCells {
    /// Those of its screen rectangle and depth bounds (the reference).
    ScreenRectangle,
    /// Every cell (brute force).
    Everything,
}

#[derive(Clone, Copy, Debug)]
struct PreparedItem {
    planes: ClipPlanes,
    /// `None` when no part of the item is in front of the near plane and on screen.
    range: Option<CellRange>,
    importance: f32,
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
    // The screen-rectangle mode never tests an item out of view, so it skips that item's planes.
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

/// A slice job's working lists, reused by the next slice its rayon task takes.
#[derive(Default)]
struct SliceScratch {
    kinds: [KindScratch; KIND_COUNT],
    cell_list: Vec<u16>,
    slice_items: Vec<u16>,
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
    // The screen-rectangle copy (the production pipeline's reference) knows its mode. The
    // baseline's reads it at run time as it always has (`black_box` keeps the compiler from
    // specialising it), so its cost stays the one the build is measured against.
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

/// The job of one depth slice: rasterise, apply per-cell limits, pack rows.
fn build_slice(slice: u32, inputs: &SliceInputs, scratch: &mut SliceScratch) -> SliceOutput {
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

/// The generic pipeline: the baseline's (every cell) and, in screen-rectangle mode, the
/// reference for the production pipeline's tests.
pub(super) fn build(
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
        .map_init(SliceScratch::default, |scratch, slice| {
            build_slice(slice, &inputs, scratch)
        })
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

#[cfg(test)]
mod tests {
    use super::{CandidateCells, build};
    use crate::accuracy::{random_camera, random_items};
    use crate::grid::GridConfig;
    use crate::rng::SplitMix64;

    /// The production pipeline is the reference pipeline's screen-rectangle mode, output for
    /// output (stats too), over random scenes, NaN items and grids that hit every limit.
    #[test]
    fn production_pipeline_matches_the_reference_pipeline() {
        let grids = [
            GridConfig::default(),
            GridConfig::new([7, 5, 11], 2.0, 200.0).unwrap(),
            GridConfig::new([32, 18, 32], 2.0, 200.0)
                .unwrap()
                .with_max_rows_per_cell(3),
            GridConfig::default().with_item_list_capacity(500),
            GridConfig::new([32, 16, 48], 2.0, 100.0)
                .unwrap()
                .with_ndc_offset([-0.006, 0.004]),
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
            assert_eq!(
                crate::build_clusters(&camera, &items, grid),
                build(&camera, &items, grid, CandidateCells::ScreenRectangle),
                "round {round}"
            );
        }
    }
}
