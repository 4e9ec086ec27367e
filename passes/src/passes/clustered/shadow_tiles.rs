//! The shadow atlas's tiles, apart from the GPU work (shadow_atlas.rs): each tile's view-projection
//! and the box around its frustum, when a moving object makes a tile stale, and which held
//! lights keep, lose or take tiles from frame to frame.

use fg_scene::LightShape;
use glam::{Mat3, Mat4, Vec3};

/// Near plane of every shadow frustum (metres).
pub(super) const SHADOW_NEAR: f32 = 0.1;

#[derive(Clone, Copy, PartialEq)]
pub(super) struct TileContent {
    pub(super) light: usize,
    pub(super) shape: LightShape,
}

/// A held light's tiles: what they show and the scene time each tile (a cube's six faces, or
/// a projector's one in the first entry) was last rendered at.
pub(super) type Held = (TileContent, [f32; 6]);

/// The light's view-projection for one tile: a projector's frustum, or face `face` of a point
/// light's cube (looking along `cube_face_basis(face)`, 90 degrees, as the probes are captured).
pub(super) fn tile_view_proj(shape: &LightShape, face: usize) -> Mat4 {
    match shape {
        LightShape::Projector(p) => {
            let basis = Mat3::from_quat(p.rotation);
            let tan_x = p.tan_half_width.max(1e-4);
            let tan_y = p.tan_half_height.max(1e-4);
            let projection = glam::camera::rh::proj::directx::perspective(
                2.0 * tan_y.atan(),
                tan_x / tan_y,
                SHADOW_NEAR,
                projector_far(shape),
            );
            let view =
                glam::camera::rh::view::look_at_mat4(p.apex, p.apex + basis.z_axis, basis.y_axis);
            projection * view
        }
        LightShape::Point(obb) => {
            let projection = glam::camera::rh::proj::directx::perspective(
                std::f32::consts::FRAC_PI_2,
                1.0,
                SHADOW_NEAR,
                projector_far(shape),
            );
            let (forward, up) = super::probe_capture::cube_face_basis(face);
            projection * glam::camera::rh::view::look_at_mat4(obb.center, obb.center + forward, up)
        }
    }
}

/// Far plane of the light's tiles: where it stops lighting.
pub(super) fn projector_far(shape: &LightShape) -> f32 {
    match shape {
        LightShape::Projector(p) => p.range.max(SHADOW_NEAR * 2.0),
        // The clipped box's corners are the furthest the light reaches.
        LightShape::Point(obb) => obb.half_extents.length().max(SHADOW_NEAR * 2.0),
    }
}

/// The box around tile `face`'s frustum (its eight corners, from the inverse view-projection):
/// nothing outside it is drawn into the tile.
pub fn tile_bounds(shape: &LightShape, face: usize) -> (Vec3, Vec3) {
    let inverse = tile_view_proj(shape, face).inverse();
    let mut bounds = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for corner in 0..8 {
        let ndc = Vec3::new(
            if corner & 1 == 0 { -1.0 } else { 1.0 },
            if corner & 2 == 0 { -1.0 } else { 1.0 },
            if corner & 4 == 0 { 0.0 } else { 1.0 },
        );
        let p = inverse.project_point3(ndc);
        bounds = (bounds.0.min(p), bounds.1.max(p));
    }
    bounds
}

/// Whether tile `face` of the light, rendered at scene time `then`, is stale at `now`: a moving
/// object of `scene` stands elsewhere now and is in the tile's bounds at either time.
pub fn tile_is_stale(
    scene: &fg_scene::Scene,
    shape: &LightShape,
    face: usize,
    then: f32,
    now: f32,
) -> bool {
    let (min, max) = tile_bounds(shape, face);
    let inside = |b: fg_scene::SceneBox| b.min.cmple(max).all() && b.max.cmpge(min).all();
    scene.moving_objects.iter().any(|object| {
        let (before, after) = (object.box_at(then), object.box_at(now));
        before != after && (inside(before) || inside(after))
    })
}

/// Where the light stands, for its importance.
pub(super) fn light_origin(shape: &LightShape) -> Vec3 {
    match shape {
        LightShape::Projector(p) => p.apex,
        LightShape::Point(obb) => obb.center,
    }
}

/// Whether the sphere at `center` of `radius` can touch the camera's view (a cone around the
/// view direction as wide as the frustum's diagonal).
pub(super) fn in_view(camera: &fg_scene::Camera, center: Vec3, radius: f32) -> bool {
    let to = center - camera.position();
    let distance = to.length();
    if distance <= radius {
        return true;
    }
    let forward = (camera.target() - camera.position()).normalize_or_zero();
    let tan_y = (camera.fov_y_radians() * 0.5).tan();
    let diagonal = (tan_y * (1.0 + camera.aspect() * camera.aspect()).sqrt()).atan();
    let angle = (to.dot(forward) / distance).clamp(-1.0, 1.0).acos();
    angle <= diagonal + (radius / distance).min(1.0).asin()
}

/// Keeps the tiles of lights still `wanted`, frees the others, gives free tiles to new lights;
/// returns the tiles to render at scene time `now` as (index into `tiles`, face below `faces`,
/// whether only because `moved(content, face, rendered_at)` says geometry moved in that tile
/// since its last render), and how many are so.
pub(super) fn allocate(
    tiles: &mut [Option<Held>],
    wanted: &[TileContent],
    faces: usize,
    keep_cache: bool,
    now: f32,
    moved: &dyn Fn(&TileContent, usize, f32) -> bool,
) -> (Vec<(usize, usize, bool)>, usize) {
    for tile in tiles.iter_mut() {
        if let Some((content, _)) = tile
            && !wanted.iter().any(|w| w.light == content.light)
        {
            *tile = None;
        }
    }
    let (mut dirty, mut by_motion) = (Vec::new(), 0);
    for content in wanted {
        let held = tiles
            .iter()
            .position(|t| t.is_some_and(|(c, _)| c.light == content.light));
        let Some(slot) = held.or_else(|| tiles.iter().position(Option::is_none)) else {
            continue;
        };
        match tiles[slot].as_mut().filter(|(c, _)| c == content) {
            Some((_, rendered_at)) if keep_cache => {
                for (face, at) in rendered_at.iter_mut().enumerate().take(faces) {
                    if moved(content, face, *at) {
                        dirty.push((slot, face, true));
                        by_motion += 1;
                        *at = now;
                    }
                }
            }
            _ => {
                dirty.extend((0..faces).map(|face| (slot, face, false)));
                tiles[slot] = Some((*content, [now; 6]));
            }
        }
    }
    (dirty, by_motion)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fg_scene::Obb;

    fn light(index: usize, x: f32) -> TileContent {
        TileContent {
            light: index,
            shape: LightShape::Point(Obb::from_min_max(
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 1.0, 1.0, 1.0),
            )),
        }
    }

    #[test]
    fn allocation_keeps_held_tiles_reuses_freed_ones_and_dirties_only_changes() {
        let still: &dyn Fn(&TileContent, usize, f32) -> bool = &|_, _, _| false;
        let tiles_of = |dirty: Vec<(usize, usize, bool)>| {
            dirty.into_iter().map(|(s, _, _)| s).collect::<Vec<_>>()
        };
        let mut tiles = vec![None; 2];
        // First frame without a cache: every wanted light is dirty (one face each here).
        let (dirty, _) = allocate(
            &mut tiles,
            &[light(3, 0.0), light(5, 0.0)],
            1,
            false,
            0.0,
            still,
        );
        assert_eq!(tiles_of(dirty), vec![0, 1]);
        // Same lights, cached: nothing to render.
        let (dirty, _) = allocate(
            &mut tiles,
            &[light(5, 0.0), light(3, 0.0)],
            1,
            true,
            0.0,
            still,
        );
        assert_eq!(dirty, vec![]);
        // Light 3 leaves, light 7 takes its tile; light 5 keeps tile 1.
        let (dirty, _) = allocate(
            &mut tiles,
            &[light(5, 0.0), light(7, 0.0)],
            1,
            true,
            0.0,
            still,
        );
        assert_eq!(tiles_of(dirty), vec![0]);
        assert_eq!(tiles[1].map(|(t, _)| t.light), Some(5));
        // Light 5 moves: its tile is re-rendered.
        let (dirty, _) = allocate(
            &mut tiles,
            &[light(5, 2.0), light(7, 0.0)],
            1,
            true,
            0.0,
            still,
        );
        assert_eq!(tiles_of(dirty), vec![1]);
        // More lights than tiles: the extra one gets none.
        let wanted = [light(5, 2.0), light(7, 0.0), light(9, 0.0)];
        assert_eq!(allocate(&mut tiles, &wanted, 1, true, 0.0, still).0, vec![]);
        // An object moves into face 4 of light 7's cube: that one tile is re-rendered, by motion.
        let mut cubes = vec![None; 2];
        allocate(
            &mut cubes,
            &[light(5, 2.0), light(7, 0.0)],
            6,
            false,
            0.0,
            still,
        );
        let near_seven =
            |content: &TileContent, face: usize, _: f32| content.light == 7 && face == 4;
        let wanted = [light(5, 2.0), light(7, 0.0)];
        assert_eq!(
            allocate(&mut cubes, &wanted, 6, true, 1.0, &near_seven),
            (vec![(1, 4, true)], 1)
        );
        assert_eq!(
            cubes[1].map(|(t, at)| (t.light, at[4], at[3])),
            Some((7, 1.0, 0.0))
        );
        // Without the cache every tile renders, none counted as motion.
        let (dirty, moved) = allocate(&mut cubes, &wanted, 6, false, 2.0, &near_seven);
        assert_eq!((dirty.len(), moved), (12, 0));
    }

    #[test]
    fn a_tile_is_stale_only_when_an_object_moved_and_is_in_it() {
        // A box orbiting the origin at 1.2 m, a quarter turn a second; a point light at the origin
        // reaching 1.5 m along each axis (half extents 0.866).
        let object = fg_scene::MovingObject {
            half_extents: Vec3::splat(0.25),
            material: 0,
            orbit_center: Vec3::ZERO,
            orbit_radius: 1.2,
            angular_speed: std::f32::consts::FRAC_PI_2,
            phase: 0.0,
        };
        let scene = fg_scene::Scene {
            name: "orbit".into(),
            boxes: Vec::new(),
            lights: Vec::new(),
            decals: Vec::new(),
            probes: Vec::new(),
            moving_objects: vec![object],
            camera_path: fg_scene::CameraPath {
                keyframes: Vec::new(),
            },
            lens: fg_scene::Lens {
                fov_y_degrees: 60.0,
                near: 0.1,
                far: 100.0,
            },
            emitters: Vec::new(),
            glass_panes: Vec::new(),
        };
        let shape = LightShape::Point(Obb::from_min_max(Vec3::splat(-0.866), Vec3::splat(0.866)));
        // At t = 0 the box is on +X (face 0), at t = 1 on +Z (face 4).
        assert!(!tile_is_stale(&scene, &shape, 0, 0.0, 0.0), "nothing moved");
        assert!(tile_is_stale(&scene, &shape, 0, 0.0, 1.0), "it left face 0");
        assert!(
            tile_is_stale(&scene, &shape, 4, 0.0, 1.0),
            "it entered face 4"
        );
        // A little later it is still on the +X side: face 1 (-X) keeps its tile, face 0 not.
        assert!(tile_is_stale(&scene, &shape, 0, 0.0, 0.1));
        assert!(
            !tile_is_stale(&scene, &shape, 1, 0.0, 0.1),
            "it never was behind -X"
        );
    }

    #[test]
    fn tile_bounds_hold_the_frustum_and_nothing_far_outside() {
        let obb = Obb::from_min_max(Vec3::splat(-1.0), Vec3::splat(1.0));
        let shape = LightShape::Point(obb);
        let far = projector_far(&shape);
        // The six faces' bounds together are the cube of half-size `far` around the light.
        let (mut min, mut max) = (Vec3::ZERO, Vec3::ZERO);
        for face in 0..6 {
            let (a, b) = tile_bounds(&shape, face);
            (min, max) = (min.min(a), max.max(b));
        }
        assert!(
            min.abs_diff_eq(Vec3::splat(-far), 1e-3) && max.abs_diff_eq(Vec3::splat(far), 1e-3),
            "{min} {max}"
        );
        // Face +X (face 0) holds points in front of the light along +x only.
        let (a, b) = tile_bounds(&shape, 0);
        assert!(a.x > -0.01 && (b.x - far).abs() < 1e-3, "{a} {b}");
    }
}
