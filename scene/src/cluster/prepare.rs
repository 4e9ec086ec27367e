//! Stage 1: each item's screen rectangle, depth bounds and clip-space planes.
//!
//! The polytope is clipped against the camera near plane and its clipped corners projected,
//! which bounds it on screen and in depth (the talk's "rasterization bounded by screen space
//! min/max and depth bounds"); its planes are moved into the build's clip space
//! `(x_ndc, y_ndc, 1/depth)`, where every cell is an axis-aligned box. Corners and planes go
//! four at a time through `Vec4` lanes, each lane running the scalar formula's operations in
//! its order, so the results are bit for bit the per-corner and per-plane ones.

use super::SEPARATION_TOLERANCE_METRES;
use crate::camera::Camera;
use crate::grid::{GridGeometry, SliceLookup};
use crate::volume::ConvexVolume;
use glam::{Vec3, Vec4};

/// Inclusive cell ranges an item may touch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct CellRange {
    pub(super) x: (u32, u32),
    pub(super) y: (u32, u32),
    pub(super) slice: (u32, u32),
}

/// Up to 8 planes in clip space, structure-of-arrays so one `Vec4` op tests four planes. Unused
/// lanes hold `0·p - 1`, which every cell satisfies. Aligned to a cache line, so one item's
/// planes are two lines, not three.
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
pub(super) struct ClipPlanes {
    pub(super) x: [Vec4; 2],
    pub(super) y: [Vec4; 2],
    pub(super) inverse_depth: [Vec4; 2],
    pub(super) constant: [Vec4; 2],
}

impl ClipPlanes {
    /// The planes of an item that is never tested (every lane `0·p - 1`).
    pub(super) const NEVER_TESTED: ClipPlanes = ClipPlanes {
        x: [Vec4::ZERO; 2],
        y: [Vec4::ZERO; 2],
        inverse_depth: [Vec4::ZERO; 2],
        constant: [Vec4::NEG_ONE; 2],
    };
}

/// What the candidate stage needs to know of one item.
#[derive(Clone, Copy, Debug)]
pub(super) enum ItemView {
    /// A NaN or infinite corner or plane.
    Invalid,
    /// Wholly behind the near plane, off screen or past the far plane.
    NotVisible,
    Visible {
        range: CellRange,
        importance: f32,
    },
}

/// One item's view and, when it is visible, its clip-space planes (an item out of view is
/// never tested, so it skips them).
#[inline(always)]
pub(super) fn prepare_item(volume: &ConvexVolume, context: &ViewContext) -> (ItemView, ClipPlanes) {
    let mut planes = ClipPlanes::NEVER_TESTED;
    let view = match screen_range(volume, context) {
        ScreenRange::Visible(range, importance) => {
            clip_planes(volume, context, &mut planes);
            ItemView::Visible { range, importance }
        }
        ScreenRange::NotVisible => ItemView::NotVisible,
        ScreenRange::Invalid => ItemView::Invalid,
    };
    (view, planes)
}

/// Per-camera constants for preparation, set up once per build so the per-item code reads them
/// as whole vectors instead of splatting them again for every item.
pub(super) struct ViewContext<'a> {
    pub(super) geometry: &'a GridGeometry,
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
    pub(super) fn new(camera: &Camera, geometry: &'a GridGeometry) -> ViewContext<'a> {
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
/// the result is bit for bit the per-plane one.
#[inline(always)]
pub(super) fn clip_planes(volume: &ConvexVolume, context: &ViewContext, out: &mut ClipPlanes) {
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
pub(super) enum ScreenRange {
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
pub(super) fn screen_range(volume: &ConvexVolume, context: &ViewContext) -> ScreenRange {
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
    // Into the rasterised image's NDC (the camera's under no jitter), where the grid is regular.
    let [shift_x, shift_y] = context.geometry.ndc_offset;
    let (min_ndc, max_ndc) = (
        [low.x + shift_x, low.y + shift_y],
        [high.x + shift_x, high.y + shift_y],
    );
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{random_camera, random_items};
    use crate::grid::GridConfig;
    use crate::rng::SplitMix64;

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

    /// `screen_range` calls an item invalid exactly when `is_finite` does (it checks the lanes
    /// as it loads them), over random scenes with NaN and infinite numbers planted in corners
    /// and planes, and in the unused slots past the counts, which it must not read; volumes
    /// with fewer corners than their edges name, and none, are handled.
    #[test]
    fn an_item_is_invalid_exactly_when_it_is_not_finite() {
        let mut rng = SplitMix64::new(23);
        let (mut invalid, mut visible) = (0, 0);
        for _ in 0..30 {
            let mut items = random_items(&mut rng, 200, 200, 20);
            let camera = random_camera(&mut rng);
            let geometry = GridGeometry::new(&camera, &GridConfig::default());
            let context = ViewContext::new(&camera, &geometry);
            for (index, volume) in items.lights.iter_mut().enumerate().step_by(7) {
                let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][index % 3];
                match index % 4 {
                    0 => volume.corners[index % usize::from(volume.corner_count)].y = bad,
                    1 => volume.planes[index % usize::from(volume.plane_count)].w = bad,
                    2 if volume.corner_count < 8 => volume.corners[7].x = bad,
                    3 if volume.plane_count < 6 => volume.planes[5].z = bad,
                    _ => {}
                }
            }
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
                assert_eq!(
                    found == ScreenRange::Invalid,
                    !volume.is_finite(),
                    "{volume:?}"
                );
                invalid += usize::from(found == ScreenRange::Invalid);
                visible += usize::from(matches!(found, ScreenRange::Visible(..)));
            }
        }
        assert!(
            invalid > 300 && visible > 3000,
            "{invalid} invalid, {visible} visible"
        );
    }
}
