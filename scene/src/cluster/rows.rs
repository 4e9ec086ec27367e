//! The plane test (the talk's "N planes vs cell AABB") and the search for one item's kept cells
//! in each row of its screen rectangle.
//!
//! A cell is kept unless it lies wholly outside one plane: per plane the cell's least value is
//! `constant + min(c_s·s) + min(c_y·y) + min(c_x·x)` over its box in clip space, four planes per
//! `Vec4`. The slice's and the row's terms are the same for every cell they hold, so they are
//! summed once and the cells add only their x terms.
//!
//! Within one row the kept cells are contiguous: for each plane the cell's term
//! `min(c·low, c·high)` is monotonic in the column (rounding keeps that), so a plane rejects a
//! prefix or a suffix of the row, and the kept set is an intersection of intervals. So only the
//! cells from each end up to the first kept one are tested; those between are kept untested,
//! with exactly the result of testing them, and each row yields one run of cells.

use super::prepare::ClipPlanes;
use crate::grid::GridGeometry;
use glam::Vec4;

/// Cell-independent terms for one slice: per plane, `constant + min over the slice of c·s`.
#[inline]
pub(super) fn slice_terms(
    planes: &ClipPlanes,
    inverse_depth_low: f32,
    inverse_depth_high: f32,
) -> [Vec4; 2] {
    [0, 1].map(|half| {
        let coefficient = planes.inverse_depth[half];
        planes.constant[half]
            + (coefficient * inverse_depth_low).min(coefficient * inverse_depth_high)
    })
}

/// Adds `min over [low, high] of coefficient·t` per plane.
#[inline]
pub(super) fn add_axis_terms(
    terms: [Vec4; 2],
    coefficients: &[Vec4; 2],
    low: f32,
    high: f32,
) -> [Vec4; 2] {
    [
        terms[0] + (coefficients[0] * low).min(coefficients[0] * high),
        terms[1] + (coefficients[1] * low).min(coefficients[1] * high),
    ]
}

/// The talk's refinement: the cell is kept unless it lies wholly outside one plane.
#[inline]
pub(super) fn cell_inside_all_planes(terms: [Vec4; 2], tolerance: Vec4) -> bool {
    !(terms[0].cmpgt(tolerance).any() || terms[1].cmpgt(tolerance).any())
}

/// NDC ranges of every column and row, computed once per build.
pub(super) struct CellTables {
    pub(super) columns: Vec<(f32, f32)>,
    pub(super) rows: Vec<(f32, f32)>,
}

impl CellTables {
    pub(super) fn new(geometry: &GridGeometry) -> CellTables {
        CellTables {
            columns: (0..geometry.dims[0])
                .map(|x| geometry.column_ndc(x))
                .collect(),
            rows: (0..geometry.dims[1]).map(|y| geometry.row_ndc(y)).collect(),
        }
    }
}

/// One row's kept cells of one item in one slice: cells `first..end`, numbered within the slice.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Run {
    pub(super) first: u32,
    pub(super) end: u32,
    pub(super) packed: u16,
}

/// What the row search reads of one member of a slice: its planes, its terms for the slice, its
/// rectangle's rows and where their cells start, the slice's tolerance and its packed index.
#[derive(Clone, Copy)]
pub(super) struct MemberRows<'a> {
    pub(super) planes: &'a ClipPlanes,
    pub(super) slice_terms: [Vec4; 2],
    pub(super) rows: &'a [(f32, f32)],
    pub(super) row_cells: RowCells,
    pub(super) tolerance: Vec4,
    pub(super) packed: u16,
}

/// Where an item's rectangle rows start in the slice: its first row's first cell, and the cells
/// from one row to the next.
#[derive(Clone, Copy)]
pub(super) struct RowCells {
    pub(super) first: u32,
    pub(super) stride: u32,
}

/// One item in one slice: the kept run of each row of its rectangle (`columns` are the
/// rectangle's, its rows the member's), searched from each end of the row ([`kept_columns`]),
/// written to the start of `runs` (room for one per row); returns how many. Written by index
/// rather than pushed, so no allocator call sits in the loop.
#[inline(never)]
pub(super) fn item_runs(member: &MemberRows, columns: &[(f32, f32)], runs: &mut [Run]) -> usize {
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
/// result is always the per-cell one. Many rows are empty (the rectangle bounds the item over
/// all its depths, a slice cuts a thinner piece), nearly all of them rejected whole by one
/// plane.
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
