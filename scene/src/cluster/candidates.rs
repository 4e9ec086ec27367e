//! Stage 2: the visible items of each kind, cut to the packing limits and listed by depth
//! slice.
//!
//! Past the packing limits (4096 lights, 4096 decals, 256 probes) the least important visible
//! items are dropped ("limited to 4k per view frustum"). Importance is screen coverage: the
//! area of the item's clamped screen rectangle (nearer and bigger items shade more pixels);
//! ties keep the lower index. Packed order is item order, so decal sort order survives.

use super::prepare::{CellRange, ItemView};
use super::{KIND_INDEX_LIMIT, KindStats};

/// One kind's packed items and the members of each depth slice.
pub(super) struct Candidates {
    /// Packed index -> item index (the output's `packed_*` list).
    pub(super) items: Vec<u32>,
    /// Packed index -> importance, for the per-cell limits.
    pub(super) importance: Vec<f32>,
    /// Slice `s` holds the packed items `slice_members[slice_starts[s]..slice_starts[s + 1]]`,
    /// in packed order: the items whose depth bounds reach it, listed once per build instead
    /// of every slice job scanning every item.
    slice_starts: Vec<u32>,
    slice_members: Vec<Member>,
    /// Per slice, the rectangle rows of its members: at most one run each (a `usize`: a tall
    /// grid's rows times 4096 members need not fit 32 bits).
    slice_rows: Vec<usize>,
}

impl Candidates {
    /// The members of `slice`, in packed order, and their rectangles' rows in all.
    pub(super) fn slice(&self, slice: u32) -> (&[Member], usize) {
        let slice = slice as usize;
        let members = self.slice_starts[slice] as usize..self.slice_starts[slice + 1] as usize;
        (&self.slice_members[members], self.slice_rows[slice])
    }
}

/// One item of a slice, with what its slice job reads of it (one sequential read per member).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Member {
    /// Its index among the kind's items (its planes).
    pub(super) item: u32,
    pub(super) packed: u16,
    pub(super) columns: (u32, u32),
    pub(super) rows: (u32, u32),
}

/// Stage 2 for one kind (`kind` indexes the limits): the visible items, cut to the packing
/// limit by importance (ties keep the lower index), in item order, and listed by slice; with
/// what happened to the kind's items.
pub(super) fn list_candidates(
    views: &[ItemView],
    kind: usize,
    slice_count: usize,
) -> (Candidates, KindStats) {
    let mut statistics = KindStats {
        given: views.len(),
        ..KindStats::default()
    };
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
    let mut slice_members = vec![Member::default(); first as usize];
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
            slice_members[*cursor as usize] = member;
            *cursor += 1;
            *slice_rows += rows;
        }
    }
    let candidates = Candidates {
        items: visible.iter().map(|(item, ..)| *item).collect(),
        importance: visible.iter().map(|(.., importance)| *importance).collect(),
        slice_starts,
        slice_members,
        slice_rows,
    };
    (candidates, statistics)
}
