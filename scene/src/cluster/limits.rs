//! The per-cell and item-list limits, and stage 4: the slices' lists end to end.
//!
//! A cell holds at most `max_rows_per_cell` of each kind (and never more than its count fields
//! hold); the item list holds at most `item_list_capacity` rows, and past it cells are cut, far
//! slices first. What is cut is always the least important (smallest screen coverage, ties
//! keep the lower index), and it is counted in the stats.

use super::candidates::Candidates;
use super::slices::{FIELD_MASK, FIELD_SHIFT, SliceOutput};
use super::{
    ClusterStats, Clusters, KIND_COUNT, KIND_DECAL, KIND_LIGHT, KIND_PROBE, KindStats,
    finish_clusters,
};
use crate::grid::{GridConfig, GridGeometry};
use crate::pack;

/// Keeps the `keep` most important of `list` (packed indices), in increasing index order: what
/// a sort by (importance, lower index first) keeps, found by selection instead.
pub(super) fn keep_most_important(list: &mut [u16], keep: usize, importance: &[f32]) {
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

/// Over the item-list capacity: one cell re-packed into the `room` rows left, each kind cut to
/// its most important items (`importance` per kind, by packed index). `rows` start at the cell's
/// first row and `counts` are its entry's. Returns the cell's new offset entry.
pub(super) fn repack_cell_within(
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
        let (shift, mask) = (FIELD_SHIFT[kind], FIELD_MASK[kind]);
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

/// Stage 4: the slices' offset entries and rows end to end (each slice's entries moved by the
/// rows before it), within the item-list capacity, with the stats the slices counted.
pub(super) fn concatenate(
    geometry: GridGeometry,
    slices: &[SliceOutput],
    kinds: [Candidates; KIND_COUNT],
    grid: &GridConfig,
    mut kind_stats: [KindStats; KIND_COUNT],
    mut stats: ClusterStats,
) -> Clusters {
    for slice in slices {
        stats.cell_tests += slice.cell_tests;
        stats.cells_over_row_limit += slice.cells_over_row_limit;
        for (statistics, dropped) in kind_stats.iter_mut().zip(slice.references_dropped) {
            statistics.cell_references_dropped += dropped;
        }
    }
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
            // Offsets stay below the item-list capacity (a u32), so adding the base never
            // reaches the count bits.
            let base = item_rows.len() as u64;
            offsets.extend(slice.offsets.iter().map(|entry| entry + base));
            item_rows.extend_from_slice(&slice.rows);
        }
    } else {
        // Over capacity (rare): re-pack cell by cell, near slices first, cutting the cells that
        // no longer fit to their most important items.
        for slice in slices {
            for entry in &slice.offsets {
                let entry = pack::unpack_offset_entry(*entry);
                let entry = repack_cell_within(
                    capacity - item_rows.len(),
                    &slice.rows[entry.offset as usize..],
                    [entry.light_count, entry.decal_count, entry.probe_count],
                    [0, 1, 2].map(|kind| kinds[kind].importance.as_slice()),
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
        kinds.map(|kind| kind.items),
        kind_stats,
        ClusterStats {
            max_rows_in_cell,
            ..stats
        },
    )
}
