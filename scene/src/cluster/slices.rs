//! Stage 3: one rayon job per depth slice (the talk's "1 job per depth slice").
//!
//! Every item whose depth bounds reach the slice is tested against the cells of its screen
//! rectangle ([`super::rows`]), which gives one run of kept cells per row. Items arrive in
//! packed order, so the runs give sorted per-cell lists. The job counts each cell's entries
//! from the runs with a difference list, cuts each cell to the per-cell limit (least important
//! first), lays out the slice's rows and offset entries (offsets relative to the slice's first
//! row, so stage 4 only adds each slice's base), then writes each packed index straight into
//! its field of its cells' rows (light, decal and probe fields of one `u32`). A cell over the
//! per-cell limit gets its kind's entries in spill rows past the slice's rows first, cut by
//! selection to the most important.

use super::candidates::Candidates;
use super::limits::keep_most_important;
use super::prepare::ClipPlanes;
use super::rows::{CellTables, MemberRows, RowCells, Run, item_runs, slice_terms};
use super::{KIND_COUNT, KIND_DECAL, KIND_LIGHT, KIND_PROBE, SEPARATION_TOLERANCE_METRES};
use crate::grid::GridGeometry;
use crate::pack;
use glam::Vec4;
use rayon::prelude::*;

/// What every slice job reads.
pub(super) struct SliceInputs<'a> {
    pub(super) geometry: &'a GridGeometry,
    pub(super) tables: &'a CellTables,
    /// Clip-space planes per kind, in item order.
    pub(super) planes: [&'a [ClipPlanes]; KIND_COUNT],
    pub(super) kinds: &'a [Candidates; KIND_COUNT],
    pub(super) cell_limits: [usize; KIND_COUNT],
}

/// One slice's item rows and its cells' offset entries (offsets relative to the slice's first
/// row), with its share of the stats.
#[derive(Default)]
pub(super) struct SliceOutput {
    pub(super) offsets: Vec<u64>,
    pub(super) rows: Vec<u32>,
    pub(super) cells_over_row_limit: usize,
    pub(super) references_dropped: [usize; KIND_COUNT],
    pub(super) references: [usize; KIND_COUNT],
    pub(super) max_rows_in_cell: usize,
    pub(super) cell_tests: u64,
}

/// Every slice's job, in parallel, one rayon task each: a thread that steals work takes one
/// slice, not half of those left, so a thread the system preempts holds up the build by at
/// most one slice.
pub(super) fn build_slices(inputs: &SliceInputs) -> Vec<SliceOutput> {
    (0..inputs.geometry.dims[2])
        .into_par_iter()
        .with_max_len(1)
        .map_init(SliceScratch::default, |scratch, slice| {
            build_slice(slice, inputs, scratch)
        })
        .collect()
}

/// Where each kind's packed index sits in an item row, and its mask (the [`crate::pack`] layout).
pub(super) const FIELD_SHIFT: [u32; KIND_COUNT] = [0, 12, 24];
pub(super) const FIELD_MASK: [u32; KIND_COUNT] = [0xfff, 0xfff, 0xff];

/// A slice job's working lists.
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

/// One kind in one slice: every member of the slice tested against the cells of its screen
/// rectangle, its kept cells listed row by row as runs at the start of `runs`. Returns the runs
/// and the rectangle cells (the `cell_tests` stat).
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
    // In clip space a plane value is the view value times 1/depth <= 1/depth_near; scaling the
    // tolerance by the slice's largest 1/depth keeps it at least the metric tolerance everywhere.
    let tolerance = Vec4::splat(SEPARATION_TOLERANCE_METRES * inverse_depth_high);
    let (members, rows_at_most) = inputs.kinds[kind].slice(slice);
    // Room for a run per rectangle row of every member, so no write below reallocates.
    if runs.len() < rows_at_most {
        runs.resize(rows_at_most, Run::default());
    }
    let mut run_count = 0;
    let mut cell_tests = 0u64;
    let planes = inputs.planes[kind];
    for (index, member) in members.iter().enumerate() {
        // The planes of the member four ahead: written by whichever thread prepared them, they
        // are often in another core's cache, and each member would start with two misses.
        if let Some(ahead) = members.get(index + 4) {
            prefetch(&planes[ahead.item as usize]);
        }
        let (x_first, x_end) = (member.columns.0 as usize, member.columns.1 as usize + 1);
        let (y_first, y_end) = (member.rows.0 as usize, member.rows.1 as usize + 1);
        let item_planes = &planes[member.item as usize];
        let rows = MemberRows {
            planes: item_planes,
            slice_terms: slice_terms(item_planes, inverse_depth_low, inverse_depth_high),
            rows: &inputs.tables.rows[y_first..y_end],
            row_cells: RowCells {
                first: (dim_x * y_first + x_first) as u32,
                stride: dim_x as u32,
            },
            tolerance,
            packed: member.packed,
        };
        let columns = &inputs.tables.columns[x_first..x_end];
        run_count += item_runs(&rows, columns, &mut runs[run_count..]);
        cell_tests += ((x_end - x_first) * (y_end - y_first)) as u64;
    }
    (run_count, cell_tests)
}

/// Asks for the cache lines of `value` ahead of its use: only a hint, which changes nothing the
/// program can observe. It pays in the slice stage (compare `cluster_timing`'s
/// `FG_PROFILE=fast:4096:400` under `perf stat` with and without it).
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let start = (value as *const T).cast::<i8>();
        for offset in (0..std::mem::size_of::<T>()).step_by(64) {
            // SAFETY: a prefetch never faults and has no observable effect, whatever the
            // address (here, within a live reference).
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

/// The job of one depth slice: rasterise every kind into runs, count each cell's entries and lay
/// out its rows (applying the per-cell limits), then write every run's index into its cells'
/// rows.
fn build_slice(slice: u32, inputs: &SliceInputs, scratch: &mut SliceScratch) -> SliceOutput {
    let mut output = SliceOutput::default();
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
        if !inputs.kinds[kind].items.is_empty() {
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
                keep_most_important(cell_list, keep, &inputs.kinds[kind].importance);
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
    output
}
