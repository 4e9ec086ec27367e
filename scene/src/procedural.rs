//! The procedural DOOM-like level: rooms in a row down -Z joined by corridors, pillars and
//! crates, lights clipped to their room, decals on floors and walls, probes covering the rooms,
//! a few moving boxes and a camera walk. Everything comes from one seed (SplitMix64), so a scene
//! file names a scene exactly. It models no more than the frame needs: boxes, not meshes.
//!
//! Point lights get an OBB clip volume that is their falloff box intersected with their room,
//! which is what the talk's clip volumes are for ("help art preventing light leaking").

use crate::camera::{CameraKeyframe, CameraPath};
use crate::desc::{
    DecalDesc, LensDesc, LightShapeDesc, ObbDesc, ProbeDesc, ProceduralDesc, ProjectorDesc,
    SceneDesc, SceneError,
};
use crate::limits::Checked as _;
use crate::rng::SplitMix64;
use crate::scene::{Decal, Lens, Light, LightShape, MovingObject, Probe, Scene, SceneBox};
use crate::volume::{Obb, Projector};
use glam::{EulerRot, Mat3, Quat, Vec3, Vec4};

/// Room size (metres): width (x), height (y), depth (z); corridor length, width, height.
pub const ROOM_SIZE: Vec3 = Vec3::new(24.0, 8.0, 30.0);
pub const CORRIDOR_LENGTH: f32 = 10.0;
pub const CORRIDOR_WIDTH: f32 = 6.0;
pub const CORRIDOR_HEIGHT: f32 = 4.0;
const WALL: f32 = 0.5;
const EYE_HEIGHT: f32 = 1.7;
/// Materials of the static boxes.
pub const MATERIAL_FLOOR: u32 = 0;
pub const MATERIAL_WALL: u32 = 1;
pub const MATERIAL_PILLAR: u32 = 2;
pub const MATERIAL_CRATE: u32 = 3;
pub const MATERIAL_MOVING: u32 = 4;
/// The decal atlas is addressed as an 8 x 8 grid of equal rectangles.
const ATLAS_TILES: u32 = 8;

/// The interior of room `room`: x in [-w/2, w/2], y in [0, h], z from `-room * pitch` down.
pub fn room_bounds(room: u32) -> (Vec3, Vec3) {
    let start_z = -(room as f32) * (ROOM_SIZE.z + CORRIDOR_LENGTH);
    (
        Vec3::new(-ROOM_SIZE.x * 0.5, 0.0, start_z - ROOM_SIZE.z),
        Vec3::new(ROOM_SIZE.x * 0.5, ROOM_SIZE.y, start_z),
    )
}

fn rotation_from_degrees(yaw_pitch_roll: [f32; 3]) -> Quat {
    let [yaw, pitch, roll] = yaw_pitch_roll.map(f32::to_radians);
    Quat::from_euler(EulerRot::YXZ, yaw, pitch, roll)
}

fn obb_from_desc(desc: &ObbDesc, what: &str) -> Result<Obb, SceneError> {
    desc.check().map_err(|message| invalid(what, message))?;
    Ok(Obb {
        center: Vec3::from(desc.center),
        half_extents: Vec3::from(desc.half_extents),
        rotation: rotation_from_degrees(desc.yaw_pitch_roll_degrees),
    })
}

fn invalid(what: &str, message: String) -> SceneError {
    SceneError::Invalid {
        what: what.to_string(),
        message,
    }
}

fn projector_from_desc(desc: &ProjectorDesc, what: &str) -> Result<Projector, SceneError> {
    desc.check().map_err(|message| invalid(what, message))?;
    let (apex, target, up) = (
        Vec3::from(desc.apex),
        Vec3::from(desc.target),
        Vec3::from(desc.up),
    );
    let forward = (target - apex).normalize_or_zero();
    let right = up.cross(forward).normalize_or_zero();
    // Local +Z is the projection direction, local +Y is as close to `up` as possible.
    let rotation = Quat::from_mat3(&Mat3::from_cols(right, forward.cross(right), forward));
    Ok(Projector {
        apex,
        rotation,
        tan_half_width: (desc.fov_x_degrees.to_radians() * 0.5).tan(),
        tan_half_height: (desc.fov_y_degrees.to_radians() * 0.5).tan(),
        range: desc.range,
    })
}

/// The procedural level the cluster-build benchmarks measure: `item_count` cluster items (half
/// lights, the other half decals and 8 probes), the camera path's default walk. Shared by the
/// bench and the timing and identity examples so they measure the same scenes.
pub fn bench_scene_desc(item_count: u32) -> SceneDesc {
    let probes = 8;
    SceneDesc {
        name: format!("bench {item_count}"),
        seed: 2016,
        camera: LensDesc {
            fov_y_degrees: 74.0,
            near: 0.05,
            far: 500.0,
        },
        procedural: Some(ProceduralDesc {
            lights: item_count / 2,
            decals: (item_count / 2).saturating_sub(probes),
            probes,
            ..ProceduralDesc::default()
        }),
        camera_path: Vec::new(),
        lights: Vec::new(),
        decals: Vec::new(),
        probes: Vec::new(),
        emitters: Vec::new(),
        glass: Vec::new(),
    }
}

/// Builds the runtime scene: the procedural level (when asked) followed by the explicit items.
/// Every count is checked against [`crate::limits`] before anything is allocated.
pub fn build_scene(desc: &SceneDesc) -> Result<Scene, SceneError> {
    crate::limits::check_desc(desc)?;
    desc.camera
        .check()
        .map_err(|message| invalid("camera", message))?;
    for (index, keyframe) in desc.camera_path.iter().enumerate() {
        keyframe
            .check()
            .map_err(|message| invalid(&format!("camera_path[{index}]"), message))?;
    }
    let mut scene = Scene {
        name: desc.name.clone(),
        boxes: Vec::new(),
        lights: Vec::new(),
        decals: Vec::new(),
        probes: Vec::new(),
        moving_objects: Vec::new(),
        camera_path: CameraPath {
            keyframes: Vec::new(),
        },
        lens: Lens {
            fov_y_degrees: desc.camera.fov_y_degrees,
            near: desc.camera.near,
            far: desc.camera.far,
        },
        emitters: Vec::new(),
        glass_panes: Vec::new(),
    };
    if let Some(procedural) = &desc.procedural {
        generate_level(&mut scene, procedural, desc.seed);
    }
    for (index, light) in desc.lights.iter().enumerate() {
        let what = format!("lights[{index}]");
        let shape = match &light.shape {
            LightShapeDesc::Point(obb) => LightShape::Point(obb_from_desc(obb, &what)?),
            LightShapeDesc::Projector(projector) => {
                LightShape::Projector(projector_from_desc(projector, &what)?)
            }
        };
        scene.lights.push(Light {
            shape,
            color: Vec3::from(light.color),
            intensity: light.intensity,
        });
    }
    for (
        index,
        DecalDesc {
            obb,
            atlas_scale_bias,
            sort_order,
        },
    ) in desc.decals.iter().enumerate()
    {
        let obb = obb_from_desc(obb, &format!("decals[{index}]"))?;
        scene.decals.push(Decal {
            obb,
            atlas_scale_bias: Vec4::from(*atlas_scale_bias),
            sort_order: *sort_order,
        });
    }
    for (
        index,
        ProbeDesc {
            position,
            influence,
        },
    ) in desc.probes.iter().enumerate()
    {
        let influence = obb_from_desc(influence, &format!("probes[{index}]"))?;
        scene.probes.push(Probe {
            position: Vec3::from(*position),
            influence,
        });
    }
    for (index, emitter) in desc.emitters.iter().enumerate() {
        scene
            .emitters
            .push(crate::effects::emitter_from_desc(emitter, index)?);
    }
    for (index, pane) in desc.glass.iter().enumerate() {
        scene
            .glass_panes
            .push(crate::effects::glass_pane_from_desc(pane, index)?);
    }
    if !desc.camera_path.is_empty() {
        let mut keyframes: Vec<CameraKeyframe> = desc
            .camera_path
            .iter()
            .map(|keyframe| CameraKeyframe {
                time: keyframe.time,
                position: Vec3::from(keyframe.position),
                target: Vec3::from(keyframe.target),
            })
            .collect();
        keyframes.sort_by(|left, right| left.time.total_cmp(&right.time));
        scene.camera_path = CameraPath { keyframes };
    }
    // The invariant of Scene::decals: blend order is index order.
    scene.decals.sort_by_key(|decal| decal.sort_order);
    Ok(scene)
}

fn push_box(boxes: &mut Vec<SceneBox>, min: Vec3, max: Vec3, material: u32) {
    boxes.push(SceneBox {
        min: min.min(max),
        max: min.max(max),
        material,
    });
}

/// The depth along a ceiling projector's axis at which its whole footprint has met the floor
/// (y = 0): the deepest of its four corner rays' floor hits. Corner rays that do not point
/// down enough are capped at twice the apex height.
fn range_to_floor(apex: Vec3, rotation: Quat, tan_half: f32) -> f32 {
    let cap = 2.0 * apex.y;
    [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
        .into_iter()
        .map(|(sx, sy)| {
            // The corner ray at depth 1 along the axis; its drop per unit of depth.
            let ray = rotation * Vec3::new(sx * tan_half, sy * tan_half, 1.0);
            let drop = -ray.y;
            if drop * cap > apex.y {
                apex.y / drop
            } else {
                cap
            }
        })
        .fold(0.0, f32::max)
}

fn generate_level(scene: &mut Scene, desc: &ProceduralDesc, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let rooms = desc.rooms.max(1); // at least 1 (crate::limits::ROOMS): also for `below`
    let boxes = &mut scene.boxes;
    for room in 0..rooms {
        let (low, high) = room_bounds(room);
        push_box(
            boxes,
            Vec3::new(low.x, -WALL, low.z),
            Vec3::new(high.x, 0.0, high.z),
            MATERIAL_FLOOR,
        );
        push_box(
            boxes,
            Vec3::new(low.x, high.y, low.z),
            Vec3::new(high.x, high.y + WALL, high.z),
            MATERIAL_WALL,
        );
        push_box(
            boxes,
            Vec3::new(low.x - WALL, 0.0, low.z),
            Vec3::new(low.x, high.y, high.z),
            MATERIAL_WALL,
        );
        push_box(
            boxes,
            Vec3::new(high.x, 0.0, low.z),
            Vec3::new(high.x + WALL, high.y, high.z),
            MATERIAL_WALL,
        );
        // End walls with a doorway the corridor's size.
        for wall_z in [high.z, low.z] {
            let (z0, z1) = (wall_z - WALL * 0.5, wall_z + WALL * 0.5);
            let door = CORRIDOR_WIDTH * 0.5;
            push_box(
                boxes,
                Vec3::new(low.x, 0.0, z0),
                Vec3::new(-door, high.y, z1),
                MATERIAL_WALL,
            );
            push_box(
                boxes,
                Vec3::new(door, 0.0, z0),
                Vec3::new(high.x, high.y, z1),
                MATERIAL_WALL,
            );
            push_box(
                boxes,
                Vec3::new(-door, CORRIDOR_HEIGHT, z0),
                Vec3::new(door, high.y, z1),
                MATERIAL_WALL,
            );
        }
        for pillar in 0..desc.pillars_per_room {
            let column = if pillar % 2 == 0 { -0.3 } else { 0.3 };
            let along = (pillar / 2 + 1) as f32 / (desc.pillars_per_room.div_ceil(2) + 1) as f32;
            let center = Vec3::new(column * ROOM_SIZE.x, 0.0, high.z - along * ROOM_SIZE.z);
            push_box(
                boxes,
                center - Vec3::new(0.6, 0.0, 0.6),
                center + Vec3::new(0.6, ROOM_SIZE.y, 0.6),
                MATERIAL_PILLAR,
            );
        }
        for _ in 0..desc.crates_per_room {
            let size = rng.range(0.6, 1.6);
            let center = rng.vec3(low + Vec3::splat(2.0), high - Vec3::splat(2.0));
            let base = Vec3::new(center.x, 0.0, center.z);
            push_box(
                boxes,
                base - Vec3::new(size, 0.0, size) * 0.5,
                base + Vec3::new(size * 0.5, size, size * 0.5),
                MATERIAL_CRATE,
            );
        }
        if room + 1 < rooms {
            let (z0, z1) = (low.z - CORRIDOR_LENGTH, low.z);
            let half = CORRIDOR_WIDTH * 0.5;
            push_box(
                boxes,
                Vec3::new(-half, -WALL, z0),
                Vec3::new(half, 0.0, z1),
                MATERIAL_FLOOR,
            );
            push_box(
                boxes,
                Vec3::new(-half, CORRIDOR_HEIGHT, z0),
                Vec3::new(half, CORRIDOR_HEIGHT + WALL, z1),
                MATERIAL_WALL,
            );
            push_box(
                boxes,
                Vec3::new(-half - WALL, 0.0, z0),
                Vec3::new(-half, CORRIDOR_HEIGHT, z1),
                MATERIAL_WALL,
            );
            push_box(
                boxes,
                Vec3::new(half, 0.0, z0),
                Vec3::new(half + WALL, CORRIDOR_HEIGHT, z1),
                MATERIAL_WALL,
            );
        }
    }

    let projector_every = if desc.projector_percent == 0 {
        u32::MAX
    } else {
        (100 / desc.projector_percent.min(100)).max(1)
    };
    for index in 0..desc.lights {
        let (low, high) = room_bounds(rng.below(rooms));
        let color = Vec3::new(1.0, rng.range(0.4, 1.0), rng.range(0.2, 0.9));
        let intensity = rng.range(5.0, 40.0);
        let shape = if index % projector_every == projector_every - 1 {
            // Ceiling projectors pointing down with a tilt.
            let apex = Vec3::new(
                rng.range(low.x + 1.0, high.x - 1.0),
                high.y - 0.3,
                rng.range(low.z + 1.0, high.z - 1.0),
            );
            let tilt = Quat::from_euler(
                EulerRot::YXZ,
                rng.range(0.0, std::f32::consts::TAU),
                rng.range(-0.5, 0.5),
                0.0,
            );
            let rotation = tilt * Quat::from_rotation_arc(Vec3::Z, Vec3::NEG_Y);
            let half_angle = rng.range(15.0f32, 40.0).to_radians();
            // The pyramid ends just past the floor it lights, as a level designer sizes a spot's
            // clip volume: shorter, the spot lit only air; longer, it ran on under the floor.
            let margin = rng.range(0.2, 0.8);
            let range = range_to_floor(apex, rotation, half_angle.tan()) + margin;
            LightShape::Projector(Projector {
                apex,
                rotation,
                tan_half_width: half_angle.tan(),
                tan_half_height: half_angle.tan(),
                range,
            })
        } else {
            let center = rng.vec3(
                low + Vec3::new(0.5, 0.5, 0.5),
                high - Vec3::new(0.5, 0.3, 0.5),
            );
            let radius = rng.range(1.5, 5.0);
            // Falloff box clipped by the room: the clip volume that stops the light leaking.
            let box_low = (center - Vec3::splat(radius)).max(low);
            let box_high = (center + Vec3::splat(radius)).min(high);
            LightShape::Point(Obb::from_min_max(box_low, box_high))
        };
        scene.lights.push(Light {
            shape,
            color,
            intensity,
        });
    }

    for _ in 0..desc.decals {
        let (low, high) = room_bounds(rng.below(rooms));
        let half = Vec3::new(rng.range(0.3, 1.5), rng.range(0.3, 1.5), 0.1);
        let on_floor = rng.unit() < 0.5;
        let obb = if on_floor {
            let center = Vec3::new(
                rng.range(low.x + 1.0, high.x - 1.0),
                0.0,
                rng.range(low.z + 1.0, high.z - 1.0),
            );
            // Local z (projection axis) along world y: the decal lies on the floor.
            let rotation = Quat::from_rotation_y(rng.range(0.0, std::f32::consts::TAU))
                * Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
            Obb {
                center,
                half_extents: half,
                rotation,
            }
        } else {
            let left_wall = rng.unit() < 0.5;
            let center = Vec3::new(
                if left_wall { low.x } else { high.x },
                rng.range(0.8, high.y - 1.0),
                rng.range(low.z + 1.0, high.z - 1.0),
            );
            let rotation = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)
                * Quat::from_rotation_z(rng.range(-0.3, 0.3));
            Obb {
                center,
                half_extents: half,
                rotation,
            }
        };
        let tile = rng.below(ATLAS_TILES * ATLAS_TILES);
        let tile_size = 1.0 / ATLAS_TILES as f32;
        let atlas_scale_bias = Vec4::new(
            tile_size,
            tile_size,
            (tile % ATLAS_TILES) as f32 * tile_size,
            (tile / ATLAS_TILES) as f32 * tile_size,
        );
        scene.decals.push(Decal {
            obb,
            atlas_scale_bias,
            sort_order: rng.below(4) as i32,
        });
    }

    // Probes split each room along its depth into as many boxes as the room gets probes.
    let probes_per_room = desc.probes.div_ceil(rooms).max(1);
    for index in 0..desc.probes {
        let (room, part) = (index % rooms, index / rooms);
        let (low, high) = room_bounds(room);
        let part_depth = ROOM_SIZE.z / probes_per_room as f32;
        let part_high = high.z - part as f32 * part_depth;
        let influence = Obb::from_min_max(
            Vec3::new(low.x, low.y, part_high - part_depth),
            Vec3::new(high.x, high.y, part_high),
        );
        scene.probes.push(Probe {
            position: Vec3::new(0.0, EYE_HEIGHT, influence.center.z),
            influence,
        });
    }

    for index in 0..desc.moving_objects {
        let (low, high) = room_bounds(index % rooms);
        let center = (low + high) * 0.5;
        scene.moving_objects.push(MovingObject {
            half_extents: Vec3::new(0.6, 0.9, 0.6),
            material: MATERIAL_MOVING,
            orbit_center: Vec3::new(center.x, 0.9, center.z),
            orbit_radius: rng.range(3.0, 8.0),
            angular_speed: rng.range(0.3, 1.2),
            phase: rng.range(0.0, std::f32::consts::TAU),
        });
    }

    // A walk down the rooms at eye height, 6 s per room, looking ahead with a little sway.
    let mut keyframes = Vec::new();
    for room in 0..rooms {
        let (low, high) = room_bounds(room);
        for (step, along) in [0.1f32, 0.9].iter().enumerate() {
            let z = high.z + (low.z - high.z) * along;
            let sway = if step == 0 { -2.0 } else { 2.0 };
            keyframes.push(CameraKeyframe {
                time: (room * 2 + step as u32) as f32 * 3.0,
                position: Vec3::new(sway * 0.5, EYE_HEIGHT, z),
                target: Vec3::new(sway, EYE_HEIGHT - 0.2, z - 10.0),
            });
        }
    }
    scene.camera_path = CameraPath { keyframes };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::desc::{LensDesc, LightDesc};

    fn procedural_desc(seed: u64) -> SceneDesc {
        SceneDesc {
            name: "test".to_string(),
            seed,
            camera: LensDesc {
                fov_y_degrees: 74.0,
                near: 0.05,
                far: 500.0,
            },
            procedural: Some(ProceduralDesc::default()),
            camera_path: Vec::new(),
            lights: Vec::new(),
            decals: Vec::new(),
            probes: Vec::new(),
            emitters: Vec::new(),
            glass: Vec::new(),
        }
    }

    /// Every ceiling spot's pyramid ends past the floor under all four corner rays (or at its
    /// cap, twice the apex height, where a corner ray runs too flat): no spot lights only air.
    #[test]
    fn projectors_reach_the_floor_they_light() {
        let scene = build_scene(&procedural_desc(2016)).unwrap();
        let mut projectors = 0;
        for light in &scene.lights {
            let LightShape::Projector(p) = light.shape else {
                continue;
            };
            projectors += 1;
            let cap = 2.0 * p.apex.y;
            assert!(p.range > p.apex.y && p.range <= cap + 1.0, "{p:?}");
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let ray =
                    p.rotation * Vec3::new(sx * p.tan_half_width, sy * p.tan_half_height, 1.0);
                let far_corner = p.apex + ray * p.range;
                assert!(
                    far_corner.y < 0.0 || p.range >= cap,
                    "{p:?}: corner at {far_corner}"
                );
            }
        }
        assert!(projectors > 50, "{projectors} projectors");
    }

    #[test]
    fn default_counts_and_determinism() {
        let first = build_scene(&procedural_desc(2016)).unwrap();
        assert_eq!(
            (first.lights.len(), first.decals.len(), first.probes.len()),
            (256, 128, 8)
        );
        assert_eq!(first.moving_objects.len(), 4);
        assert_eq!(first, build_scene(&procedural_desc(2016)).unwrap());
        assert_ne!(
            first.lights,
            build_scene(&procedural_desc(2017)).unwrap().lights
        );
        assert!(
            first
                .decals
                .windows(2)
                .all(|pair| pair[0].sort_order <= pair[1].sort_order)
        );
        let projectors = first
            .lights
            .iter()
            .filter(|light| matches!(light.shape, LightShape::Projector(_)))
            .count();
        assert_eq!(projectors, 64);
    }

    #[test]
    fn point_light_clip_volumes_stay_in_their_room() {
        let scene = build_scene(&procedural_desc(5)).unwrap();
        let rooms: Vec<_> = (0..3).map(room_bounds).collect();
        for light in &scene.lights {
            if let LightShape::Point(obb) = light.shape {
                let (low, high) = (obb.center - obb.half_extents, obb.center + obb.half_extents);
                let inside = rooms.iter().any(|(room_low, room_high)| {
                    low.cmpge(*room_low - 1e-4).all() && high.cmple(*room_high + 1e-4).all()
                });
                assert!(inside, "{obb:?}");
            }
        }
    }

    #[test]
    fn projector_desc_points_at_its_target() {
        let desc = ProjectorDesc {
            apex: [0.0, 4.0, 0.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, -1.0],
            fov_x_degrees: 60.0,
            fov_y_degrees: 30.0,
            range: 5.0,
        };
        let projector = projector_from_desc(&desc, "lights[0]").unwrap();
        assert!((projector.rotation * Vec3::Z).abs_diff_eq(Vec3::NEG_Y, 1e-5));
        assert!((projector.tan_half_width - 30f32.to_radians().tan()).abs() < 1e-5);
        let mut scene_desc = procedural_desc(1);
        scene_desc.procedural = None;
        scene_desc.lights.push(LightDesc {
            shape: LightShapeDesc::Projector(ProjectorDesc {
                target: [0.0, 4.0, 0.0],
                ..desc
            }),
            color: [1.0; 3],
            intensity: 1.0,
        });
        let error = build_scene(&scene_desc).unwrap_err();
        assert!(
            error
                .to_string()
                .starts_with("lights[0]: target must differ"),
            "{error}"
        );
    }

    #[test]
    fn camera_path_walks_forward() {
        let scene = build_scene(&procedural_desc(3)).unwrap();
        let start = scene.camera_at(0.0, 16.0 / 9.0).unwrap();
        let later = scene
            .camera_at(scene.camera_path.duration(), 16.0 / 9.0)
            .unwrap();
        assert!(later.position().z < start.position().z - 50.0);
    }
}
