//! The runtime scene: what the frame needs and no more. Static geometry is a list of boxes with a
//! material id; lights, decals and probes carry the volumes the cluster build bins; moving
//! objects and a camera path drive multi-frame runs.
//!
//! Invariant: `Scene::decals` is sorted by `sort_order` (stable, so equal orders keep their
//! authored order). The cluster build keeps index order per cell, so index order is blend order.

use crate::camera::{Camera, CameraError, CameraPath};
use crate::cluster::ClusterItems;
use crate::volume::{ConvexVolume, Obb, Projector, Volume};
use glam::{Mat4, Vec3, Vec4};

/// An axis-aligned box of static level geometry (floor, wall, pillar, crate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneBox {
    pub min: Vec3,
    pub max: Vec3,
    pub material: u32,
}

impl SceneBox {
    /// The box as 12 world-space triangles (36 vertices, outward-facing, counter-clockwise).
    pub fn triangles(&self) -> [[Vec3; 3]; 12] {
        let corner = |index: usize| {
            Vec3::new(
                if index & 1 != 0 {
                    self.max.x
                } else {
                    self.min.x
                },
                if index & 2 != 0 {
                    self.max.y
                } else {
                    self.min.y
                },
                if index & 4 != 0 {
                    self.max.z
                } else {
                    self.min.z
                },
            )
        };
        // Faces as corner quads wound counter-clockwise seen from outside.
        const FACES: [[usize; 4]; 6] = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let mut triangles = [[Vec3::ZERO; 3]; 12];
        for (face, quad) in FACES.iter().enumerate() {
            triangles[face * 2] = [corner(quad[0]), corner(quad[1]), corner(quad[2])];
            triangles[face * 2 + 1] = [corner(quad[0]), corner(quad[2]), corner(quad[3])];
        }
        triangles
    }
}

/// A light's shape, which is also its clip volume (the talk: "most lights are OBBs: acts as
/// implicit clip volume"; "projector is a pyramid").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightShape {
    /// A point light at the box center, clipped to the box.
    Point(Obb),
    Projector(Projector),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub shape: LightShape,
    pub color: Vec3,
    pub intensity: f32,
}

impl Light {
    pub fn volume(&self) -> Volume {
        match self.shape {
            LightShape::Point(obb) => Volume::Obb(obb),
            LightShape::Projector(projector) => Volume::Projector(projector),
        }
    }
}

/// A box-projected decal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decal {
    pub obb: Obb,
    /// Atlas rectangle: `uv_atlas = uv_decal * scale_bias.xy + scale_bias.zw`.
    pub atlas_scale_bias: Vec4,
    /// Artist blend order: lower draws first.
    pub sort_order: i32,
}

impl Decal {
    /// The talk's `M_decalProj = M_scale · M_decal⁻¹`: world position to decal space, where the
    /// box spans [0, 1]³ (x, y: atlas uv before scale/bias; z: projection depth).
    pub fn projection_matrix(&self) -> Mat4 {
        let [e0, e1, e2] = self.obb.axes();
        let decal = Mat4::from_cols(
            e0.extend(0.0),
            e1.extend(0.0),
            e2.extend(0.0),
            self.obb.center.extend(1.0),
        );
        // A zero extent would divide by zero; such a decal projects everything to its plane.
        let half = self.obb.half_extents.max(Vec3::splat(1e-6));
        let scale = Mat4::from_cols(
            Vec4::new(0.5 / half.x, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 0.5 / half.y, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 0.5 / half.z, 0.0),
            Vec4::new(0.5, 0.5, 0.5, 1.0),
        );
        scale * decal.inverse()
    }
}

/// An environment probe: a cube-map capture point and the box it influences.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    pub position: Vec3,
    pub influence: Obb,
}

/// A box moving on a horizontal circle (a door, a lift, a monster stand-in).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingObject {
    pub half_extents: Vec3,
    pub material: u32,
    pub orbit_center: Vec3,
    pub orbit_radius: f32,
    /// Radians per second.
    pub angular_speed: f32,
    pub phase: f32,
}

impl MovingObject {
    pub fn center_at(&self, time: f32) -> Vec3 {
        let angle = self.phase + self.angular_speed * time;
        self.orbit_center + Vec3::new(angle.cos(), 0.0, angle.sin()) * self.orbit_radius
    }

    pub fn box_at(&self, time: f32) -> SceneBox {
        let center = self.center_at(time);
        SceneBox {
            min: center - self.half_extents,
            max: center + self.half_extents,
            material: self.material,
        }
    }
}

/// Lens of the scene camera; the aspect ratio comes from the render target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lens {
    pub fov_y_degrees: f32,
    pub near: f32,
    pub far: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub name: String,
    pub boxes: Vec<SceneBox>,
    pub lights: Vec<Light>,
    /// Sorted by `sort_order` (see the module doc).
    pub decals: Vec<Decal>,
    pub probes: Vec<Probe>,
    pub moving_objects: Vec<MovingObject>,
    pub camera_path: CameraPath,
    pub lens: Lens,
    pub emitters: Vec<crate::effects::Emitter>,
    pub glass_panes: Vec<crate::effects::GlassPane>,
}

impl Scene {
    /// The camera on the path at `time` for a target of aspect `aspect` (width / height).
    pub fn camera_at(&self, time: f32, aspect: f32) -> Result<Camera, CameraError> {
        let (position, target) = self.camera_path.evaluate(time);
        Camera::new(
            position,
            target,
            Vec3::Y,
            self.lens.fov_y_degrees,
            aspect,
            self.lens.near,
            self.lens.far,
        )
    }

    /// Every light, decal and probe as a convex volume, in scene order (decals in sort order),
    /// so cluster indices are scene indices.
    pub fn cluster_items(&self) -> ClusterItems {
        ClusterItems {
            lights: self
                .lights
                .iter()
                .map(|light| ConvexVolume::from(&light.volume()))
                .collect(),
            decals: self
                .decals
                .iter()
                .map(|decal| ConvexVolume::from(&decal.obb))
                .collect(),
            probes: self
                .probes
                .iter()
                .map(|probe| ConvexVolume::from(&probe.influence))
                .collect(),
        }
    }

    /// Static boxes plus the moving objects where they are at `time`.
    pub fn boxes_at(&self, time: f32) -> Vec<SceneBox> {
        self.boxes
            .iter()
            .copied()
            .chain(self.moving_objects.iter().map(|object| object.box_at(time)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn decal_projection_maps_box_to_unit_cube() {
        let decal = Decal {
            obb: Obb {
                center: Vec3::new(1.0, 2.0, 3.0),
                half_extents: Vec3::new(2.0, 1.0, 0.5),
                rotation: Quat::from_rotation_y(0.5),
            },
            atlas_scale_bias: Vec4::new(0.125, 0.125, 0.5, 0.25),
            sort_order: 0,
        };
        let projection = decal.projection_matrix();
        assert!(
            projection
                .transform_point3(decal.obb.center)
                .abs_diff_eq(Vec3::splat(0.5), 1e-5)
        );
        let [e0, e1, e2] = decal.obb.axes();
        let corner = decal.obb.center + e0 * 2.0 + e1 * 1.0 + e2 * 0.5;
        assert!(
            projection
                .transform_point3(corner)
                .abs_diff_eq(Vec3::ONE, 1e-5)
        );
        let corner = decal.obb.center - e0 * 2.0 - e1 * 1.0 - e2 * 0.5;
        assert!(
            projection
                .transform_point3(corner)
                .abs_diff_eq(Vec3::ZERO, 1e-5)
        );
    }

    #[test]
    fn box_triangles_face_outward() {
        let scene_box = SceneBox {
            min: Vec3::ZERO,
            max: Vec3::new(1.0, 2.0, 3.0),
            material: 0,
        };
        let center = Vec3::new(0.5, 1.0, 1.5);
        for [a, b, c] in scene_box.triangles() {
            let normal = (b - a).cross(c - a);
            assert!(normal.dot(a - center) > 0.0);
        }
    }

    #[test]
    fn moving_object_orbits() {
        let object = MovingObject {
            half_extents: Vec3::ONE,
            material: 1,
            orbit_center: Vec3::ZERO,
            orbit_radius: 2.0,
            angular_speed: std::f32::consts::PI,
            phase: 0.0,
        };
        assert!(
            object
                .center_at(0.0)
                .abs_diff_eq(Vec3::new(2.0, 0.0, 0.0), 1e-5)
        );
        assert!(
            object
                .center_at(1.0)
                .abs_diff_eq(Vec3::new(-2.0, 0.0, 0.0), 1e-5)
        );
    }
}
