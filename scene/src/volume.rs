//! Item volumes: the oriented box (OBB) and the projector pyramid, both lowered to one
//! [`ConvexVolume`] (corners, edges, outward planes) so the cluster build runs the same code for
//! every light, decal and probe, as the talk asks ("same code for all volumes").
//!
//! This file also holds the exact ground truth: [`convex_volume_overlaps_frustum_piece`], a
//! separating-axis test in f64 between an item's convex polytope and a cell's exact frustum piece
//! (not the cell's view-space AABB). The cluster build's plane test is conservative against it:
//! it may keep a cell the exact test rejects (a false positive) but must never drop one the exact
//! test keeps (a miss).

use glam::{DMat4, DVec3, Mat3, Quat, Vec3, Vec3A, Vec4};
use serde::{Deserialize, Serialize};

/// An oriented box: `center`, `half_extents` along the box's local axes, and `rotation` taking the
/// local axes to world space. A zero half extent is allowed (a flat or degenerate box).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Obb {
    pub center: Vec3,
    pub half_extents: Vec3,
    pub rotation: Quat,
}

impl Obb {
    /// An axis-aligned box from its minimum and maximum corners.
    pub fn from_min_max(min: Vec3, max: Vec3) -> Obb {
        Obb {
            center: (min + max) * 0.5,
            half_extents: (max - min).abs() * 0.5,
            rotation: Quat::IDENTITY,
        }
    }

    /// The world-space unit axes of the box (columns e0, e1, e2 of the talk's M_decal).
    pub fn axes(&self) -> [Vec3; 3] {
        let basis = Mat3::from_quat(self.rotation);
        [basis.x_axis, basis.y_axis, basis.z_axis]
    }
}

/// A projector's pyramid: `apex`, `rotation` taking local +Z to the projection direction, the
/// tangents of the half opening angles, and `range` (the far plane distance along +Z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Projector {
    pub apex: Vec3,
    pub rotation: Quat,
    pub tan_half_width: f32,
    pub tan_half_height: f32,
    pub range: f32,
}

/// The two shapes the talk names for items ("OBB or a frustum (projector)").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Volume {
    Obb(Obb),
    Projector(Projector),
}

/// Corner pairs of a box's 12 edges; corner `i` has local sign bits (x: bit 0, y: bit 1, z: bit 2).
const OBB_EDGES: [[u8; 2]; 12] = [
    [0, 1],
    [2, 3],
    [4, 5],
    [6, 7],
    [0, 2],
    [1, 3],
    [4, 6],
    [5, 7],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];
/// Corner pairs of a pyramid's 8 edges; corner 0 is the apex, 1..=4 the far rectangle.
const PYRAMID_EDGES: [[u8; 2]; 8] = [
    [0, 1],
    [0, 2],
    [0, 3],
    [0, 4],
    [1, 2],
    [2, 4],
    [4, 3],
    [3, 1],
];

/// A convex polytope in world space: at most 8 corners, at most 6 outward planes.
/// A point `p` is inside when `plane.xyz · p + plane.w <= 0` for every plane. Plane normals are
/// unit length (the `From` conversions guarantee it), so the cluster build's separation
/// tolerance is in metres; `edges` index `corners` and are what near-plane clipping walks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvexVolume {
    pub corners: [Vec3; 8],
    pub corner_count: u8,
    pub planes: [Vec4; 6],
    pub plane_count: u8,
    pub edges: &'static [[u8; 2]],
}

impl ConvexVolume {
    pub fn corners(&self) -> &[Vec3] {
        &self.corners[..self.corner_count as usize]
    }

    pub fn planes(&self) -> &[Vec4] {
        &self.planes[..self.plane_count as usize]
    }

    /// True when every corner and plane is a finite number (a NaN item is skipped, not built).
    pub fn is_finite(&self) -> bool {
        // `x·0` is zero for every finite `x` and NaN otherwise, so one sum checks every number
        // without a branch each (the cluster build checks every item of every view).
        let corners = (self.corners().iter())
            .fold(Vec3A::ZERO, |sum, corner| sum + Vec3A::from(*corner) * 0.0);
        let planes = (self.planes().iter()).fold(Vec4::ZERO, |sum, plane| sum + *plane * 0.0);
        corners.cmpeq(Vec3A::ZERO).all() && planes.cmpeq(Vec4::ZERO).all()
    }

    /// Center and radius of a sphere holding every corner (used for importance and candidate
    /// filtering; not tight, only conservative).
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let corners = self.corners();
        let center = corners.iter().copied().sum::<Vec3>() / corners.len() as f32;
        let radius = corners
            .iter()
            .map(|corner| corner.distance(center))
            .fold(0.0, f32::max);
        (center, radius)
    }
}

/// Unit outward plane through `point` with normal `normal` (normalised here).
fn plane_from_normal_and_point(normal: Vec3, point: Vec3) -> Vec4 {
    let unit = normal.normalize_or_zero();
    unit.extend(-unit.dot(point))
}

impl From<&Obb> for ConvexVolume {
    fn from(obb: &Obb) -> ConvexVolume {
        let axes = obb.axes();
        let half = obb.half_extents;
        let mut corners = [Vec3::ZERO; 8];
        for (index, corner) in corners.iter_mut().enumerate() {
            let sign = |bit: usize| if index & (1 << bit) != 0 { 1.0 } else { -1.0 };
            *corner = obb.center
                + axes[0] * (half.x * sign(0))
                + axes[1] * (half.y * sign(1))
                + axes[2] * (half.z * sign(2));
        }
        let mut planes = [Vec4::ZERO; 6];
        for axis in 0..3 {
            let extent = half[axis];
            planes[axis * 2] =
                plane_from_normal_and_point(axes[axis], obb.center + axes[axis] * extent);
            planes[axis * 2 + 1] =
                plane_from_normal_and_point(-axes[axis], obb.center - axes[axis] * extent);
        }
        ConvexVolume {
            corners,
            corner_count: 8,
            planes,
            plane_count: 6,
            edges: &OBB_EDGES,
        }
    }
}

impl From<&Projector> for ConvexVolume {
    fn from(projector: &Projector) -> ConvexVolume {
        let basis = Mat3::from_quat(projector.rotation);
        let (tan_x, tan_y, range) = (
            projector.tan_half_width,
            projector.tan_half_height,
            projector.range,
        );
        let to_world = |local: Vec3| projector.apex + basis * local;
        let mut corners = [Vec3::ZERO; 8];
        corners[0] = projector.apex;
        // Far corners in local space; order matches PYRAMID_EDGES (1: -x-y, 2: +x-y, 3: -x+y, 4: +x+y).
        let far = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)];
        for (slot, (sign_x, sign_y)) in far.iter().enumerate() {
            corners[slot + 1] = to_world(Vec3::new(
                sign_x * tan_x * range,
                sign_y * tan_y * range,
                range,
            ));
        }
        // Side normals from the half angles, not from corner cross products, so a zero range or a
        // zero angle still gives well-defined planes (a degenerate slab, never NaN).
        let side_normals_local = [
            Vec3::new(1.0, 0.0, -tan_x),
            Vec3::new(-1.0, 0.0, -tan_x),
            Vec3::new(0.0, 1.0, -tan_y),
            Vec3::new(0.0, -1.0, -tan_y),
        ];
        let mut planes = [Vec4::ZERO; 6];
        for (slot, normal) in side_normals_local.iter().enumerate() {
            planes[slot] = plane_from_normal_and_point(basis * *normal, projector.apex);
        }
        planes[4] =
            plane_from_normal_and_point(basis * Vec3::Z, to_world(Vec3::new(0.0, 0.0, range)));
        ConvexVolume {
            corners,
            corner_count: 5,
            planes,
            plane_count: 5,
            edges: &PYRAMID_EDGES,
        }
    }
}

impl From<&Volume> for ConvexVolume {
    fn from(volume: &Volume) -> ConvexVolume {
        match volume {
            Volume::Obb(obb) => ConvexVolume::from(obb),
            Volume::Projector(projector) => ConvexVolume::from(projector),
        }
    }
}

/// One cell's exact shape in view space (right-handed, camera looking down -Z): the piece of the
/// view frustum between view depths `depth_near..depth_far` whose projected x/y fall in
/// `[ndc_min, ndc_max]`. `scale_x`/`scale_y` are the projection's x and y scales
/// (`ndc_x = scale_x * x / depth`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrustumPiece {
    pub ndc_min: [f64; 2],
    pub ndc_max: [f64; 2],
    pub depth_near: f64,
    pub depth_far: f64,
    pub scale_x: f64,
    pub scale_y: f64,
}

impl FrustumPiece {
    /// The 8 view-space corners: index bit 0 picks x max, bit 1 y max, bit 2 the far depth.
    pub fn corners(&self) -> [DVec3; 8] {
        let mut corners = [DVec3::ZERO; 8];
        for (index, corner) in corners.iter_mut().enumerate() {
            let ndc_x = if index & 1 != 0 {
                self.ndc_max[0]
            } else {
                self.ndc_min[0]
            };
            let ndc_y = if index & 2 != 0 {
                self.ndc_max[1]
            } else {
                self.ndc_min[1]
            };
            let depth = if index & 4 != 0 {
                self.depth_far
            } else {
                self.depth_near
            };
            *corner = DVec3::new(
                ndc_x * depth / self.scale_x,
                ndc_y * depth / self.scale_y,
                -depth,
            );
        }
        corners
    }
}

/// Interval of `points` projected on `axis`.
fn project_interval(points: &[DVec3], axis: DVec3) -> (f64, f64) {
    points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), point| {
            let distance = point.dot(axis);
            (low.min(distance), high.max(distance))
        })
}

/// Exact overlap of an item's convex polytope with one cell's frustum piece, by the separating
/// axis theorem for two convex polyhedra: the candidate axes are both sets of face normals and
/// every cross product of an item edge with a cell edge. Touching counts as overlapping
/// (closed sets). `world_to_view` is the camera's view matrix. Computed in f64 so it is the
/// reference, not another approximation.
pub fn convex_volume_overlaps_frustum_piece(
    volume: &ConvexVolume,
    world_to_view: &DMat4,
    cell: &FrustumPiece,
) -> bool {
    let item_points: Vec<DVec3> = volume
        .corners()
        .iter()
        .map(|corner| world_to_view.transform_point3(corner.as_dvec3()))
        .collect();
    let cell_points = cell.corners();

    let mut item_edges: Vec<DVec3> = volume
        .edges
        .iter()
        .map(|[from, to]| item_points[*to as usize] - item_points[*from as usize])
        .collect();
    // Face normals of the item from its corners' plane normals, rotated into view space.
    let mut axes: Vec<DVec3> = volume
        .planes()
        .iter()
        .map(|plane| world_to_view.transform_vector3(plane.truncate().as_dvec3()))
        .collect();
    // Degenerate volumes (zero extents) lose edges; their planes still bound them, so the face
    // normals plus the surviving edges remain a complete axis set.
    item_edges.retain(|edge| edge.length_squared() > 1e-24);

    let cell_edges = [
        DVec3::X,
        DVec3::Y,
        cell_points[4] - cell_points[0],
        cell_points[5] - cell_points[1],
        cell_points[6] - cell_points[2],
        cell_points[7] - cell_points[3],
    ];
    // Cell faces: near/far (Z) and the four side planes through the eye.
    axes.push(DVec3::Z);
    axes.push((cell_points[4] - cell_points[0]).cross(cell_points[6] - cell_points[4])); // x min side
    axes.push((cell_points[5] - cell_points[1]).cross(cell_points[7] - cell_points[5])); // x max side
    axes.push((cell_points[4] - cell_points[0]).cross(cell_points[5] - cell_points[4])); // y min side
    axes.push((cell_points[6] - cell_points[2]).cross(cell_points[7] - cell_points[6])); // y max side
    for item_edge in &item_edges {
        for cell_edge in &cell_edges {
            axes.push(item_edge.cross(*cell_edge));
        }
    }

    let scale = item_points
        .iter()
        .chain(cell_points.iter())
        .map(|point| point.abs().max_element())
        .fold(1.0, f64::max);
    for axis in axes {
        let length = axis.length();
        if length < 1e-12 * scale {
            continue; // parallel edges: no axis
        }
        let unit = axis / length;
        let (item_low, item_high) = project_interval(&item_points, unit);
        let (cell_low, cell_high) = project_interval(&cell_points, unit);
        // Strictly separated by more than rounding noise: disjoint.
        let tolerance = 1e-9 * scale;
        if item_high < cell_low - tolerance || cell_high < item_low - tolerance {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cell() -> FrustumPiece {
        FrustumPiece {
            ndc_min: [-0.25, -0.25],
            ndc_max: [0.25, 0.25],
            depth_near: 4.0,
            depth_far: 6.0,
            scale_x: 1.0,
            scale_y: 1.0,
        }
    }

    #[test]
    fn obb_planes_contain_its_corners_and_center() {
        let obb = Obb {
            center: Vec3::new(1.0, 2.0, 3.0),
            half_extents: Vec3::new(1.0, 0.5, 2.0),
            rotation: Quat::from_rotation_y(0.7),
        };
        let volume = ConvexVolume::from(&obb);
        for plane in volume.planes() {
            assert!(plane.truncate().dot(obb.center) + plane.w < 0.0);
            for corner in volume.corners() {
                assert!(plane.truncate().dot(*corner) + plane.w < 1e-5);
            }
        }
    }

    #[test]
    fn projector_planes_contain_its_corners() {
        let projector = Projector {
            apex: Vec3::ZERO,
            rotation: Quat::from_rotation_x(0.3),
            tan_half_width: 0.5,
            tan_half_height: 0.25,
            range: 4.0,
        };
        let volume = ConvexVolume::from(&projector);
        for plane in volume.planes() {
            for corner in volume.corners() {
                assert!(
                    plane.truncate().dot(*corner) + plane.w < 1e-5,
                    "{plane:?} {corner:?}"
                );
            }
        }
        let inside = Quat::from_rotation_x(0.3) * Vec3::new(0.0, 0.0, 2.0);
        assert!(
            volume
                .planes()
                .iter()
                .all(|plane| plane.truncate().dot(inside) + plane.w < 0.0)
        );
    }

    #[test]
    fn exact_test_separates_and_overlaps() {
        let cell = unit_cell();
        let view = DMat4::IDENTITY;
        let inside = Obb {
            center: Vec3::new(0.0, 0.0, -5.0),
            half_extents: Vec3::splat(0.1),
            rotation: Quat::IDENTITY,
        };
        assert!(convex_volume_overlaps_frustum_piece(
            &ConvexVolume::from(&inside),
            &view,
            &cell
        ));
        let beside = Obb {
            center: Vec3::new(3.0, 0.0, -5.0),
            half_extents: Vec3::splat(0.1),
            rotation: Quat::IDENTITY,
        };
        assert!(!convex_volume_overlaps_frustum_piece(
            &ConvexVolume::from(&beside),
            &view,
            &cell
        ));
        let behind = Obb {
            center: Vec3::new(0.0, 0.0, 5.0),
            half_extents: Vec3::splat(3.0),
            rotation: Quat::IDENTITY,
        };
        assert!(!convex_volume_overlaps_frustum_piece(
            &ConvexVolume::from(&behind),
            &view,
            &cell
        ));
        // A box just outside the side plane at the near corner but inside the cell's view AABB:
        // the exact frustum piece rejects it where an AABB test would not.
        let corner_box = Obb {
            center: Vec3::new(1.45, 0.0, -4.1),
            half_extents: Vec3::splat(0.05),
            rotation: Quat::IDENTITY,
        };
        assert!(!convex_volume_overlaps_frustum_piece(
            &ConvexVolume::from(&corner_box),
            &view,
            &cell
        ));
    }

    #[test]
    fn exact_test_handles_edge_edge_separation() {
        // A thin rotated slab crossing near a cell edge: only an edge-cross-edge axis separates it.
        let cell = FrustumPiece {
            ndc_min: [-1.0, -1.0],
            ndc_max: [1.0, 1.0],
            depth_near: 1.0,
            depth_far: 2.0,
            scale_x: 1.0,
            scale_y: 1.0,
        };
        let stick = Obb {
            center: Vec3::new(2.2, 2.2, -1.5),
            half_extents: Vec3::new(0.01, 0.01, 3.0),
            rotation: Quat::from_rotation_arc(Vec3::Z, Vec3::new(1.0, -1.0, 0.0).normalize()),
        };
        assert!(!convex_volume_overlaps_frustum_piece(
            &ConvexVolume::from(&stick),
            &DMat4::IDENTITY,
            &cell
        ));
    }

    #[test]
    fn degenerate_volumes_stay_finite() {
        let point = Obb {
            center: Vec3::new(0.0, 0.0, -5.0),
            half_extents: Vec3::ZERO,
            rotation: Quat::IDENTITY,
        };
        let volume = ConvexVolume::from(&point);
        assert!(volume.is_finite());
        assert!(convex_volume_overlaps_frustum_piece(
            &volume,
            &DMat4::IDENTITY,
            &unit_cell()
        ));
        let flat_projector = Projector {
            apex: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            tan_half_width: 0.0,
            tan_half_height: 0.0,
            range: 0.0,
        };
        assert!(ConvexVolume::from(&flat_projector).is_finite());
    }
}
