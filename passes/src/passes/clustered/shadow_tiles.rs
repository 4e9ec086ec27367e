//! The shadow atlas's tiles, apart from the GPU work (shadow_atlas.rs): each tile's view-projection
//! and the box around its frustum, when a moving object makes a tile stale, which lights keep,
//! take, resize or lose tiles from frame to frame (`place`, over shadow_pack.rs's packer), and
//! which due updates a frame renders under the time-slicing budget (`due_updates`).

use fg_scene::LightShape;
use glam::{Mat3, Mat4, Vec3};

use super::shadow_pack::{Packer, plan_sizes};

/// Near plane of every shadow frustum (metres).
pub(super) const SHADOW_NEAR: f32 = 0.1;

#[derive(Clone, Copy, PartialEq)]
pub(super) struct TileContent {
    pub(super) light: usize,
    pub(super) shape: LightShape,
}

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

/// A light that wants tiles this frame, most important first.
#[derive(Clone, Copy)]
pub(super) struct Wanted {
    pub(super) content: TileContent,
    /// The tile edge its distance asks for.
    pub(super) size: u32,
}

/// A light holding tiles: what they show, where they are and when each was rendered.
#[derive(Clone, Copy)]
pub(super) struct Held {
    pub(super) content: TileContent,
    /// Tile edge in texels.
    pub(super) size: u32,
    /// Each tile's texel origin in the atlas (a projector uses the first).
    pub(super) cells: [(u32, u32); 6],
    /// Scene time each tile was last rendered at; None: not since the light took its cells.
    pub(super) rendered_at: [Option<f32>; 6],
    /// The frame since which each tile's due update has waited for the budget.
    pub(super) waiting_since: [Option<u64>; 6],
}

impl Held {
    pub(super) fn tiles(&self) -> usize {
        tiles_of(&self.content.shape)
    }

    /// Whether every tile holds a render of this light (else it casts no shadow yet).
    pub(super) fn ready(&self) -> bool {
        self.rendered_at[..self.tiles()].iter().all(Option::is_some)
    }
}

/// Tiles a light of this shape holds.
pub fn tiles_of(shape: &LightShape) -> usize {
    match shape {
        LightShape::Point(_) => 6,
        LightShape::Projector(_) => 1,
    }
}

/// What `place` did beyond keeping and placing: lights below the size their distance asks
/// (for room) and lights wanted but left without tiles.
#[derive(Debug, Default, PartialEq)]
pub(super) struct Placement {
    pub(super) lowered: Vec<usize>,
    pub(super) dropped: Vec<usize>,
}

/// Frees the tiles of lights no longer wanted, whose shape changed or whose planned size is
/// below the one they hold; places new lights (largest first, then by importance), a size
/// lower at a time where the packer has no cell left, dropped below `min`; moves lights whose
/// planned size grew when there is room (else they keep theirs). Sizes come from
/// [`plan_sizes`] over the packer's whole area. A light placed or moved has no rendered tiles.
pub(super) fn place(
    held: &mut Vec<Held>,
    packer: &mut Packer,
    wanted: &[Wanted],
    min: u32,
    capacity: u64,
) -> Placement {
    let asks: Vec<(usize, u32)> = wanted
        .iter()
        .map(|w| (tiles_of(&w.content.shape), w.size))
        .collect();
    let plan = plan_sizes(&asks, min, capacity);
    let planned = |content: &TileContent| {
        wanted
            .iter()
            .position(|w| w.content == *content)
            .and_then(|i| plan[i])
    };
    held.retain(|h| {
        let keep = planned(&h.content).is_some_and(|size| size >= h.size);
        if !keep {
            for &cell in &h.cells[..h.tiles()] {
                packer.free(cell, h.size);
            }
        }
        keep
    });
    // Takes `tiles` cells of `size`, all or none.
    let take = |packer: &mut Packer, tiles: usize, size: u32| {
        let mut cells = [(0, 0); 6];
        for t in 0..tiles {
            match packer.alloc(size) {
                Some(cell) => cells[t] = cell,
                None => {
                    for &cell in &cells[..t] {
                        packer.free(cell, size);
                    }
                    return None;
                }
            }
        }
        Some(cells)
    };
    let mut placement = Placement {
        lowered: Vec::new(),
        dropped: (0..wanted.len())
            .filter(|&i| plan[i].is_none())
            .map(|i| wanted[i].content.light)
            .collect(),
    };
    let mut new: Vec<usize> = (0..wanted.len())
        .filter(|&i| plan[i].is_some() && !held.iter().any(|h| h.content == wanted[i].content))
        .collect();
    new.sort_by_key(|&i| (std::cmp::Reverse(plan[i]), i));
    for i in new {
        let (tiles, mut size) = (asks[i].0, plan[i].unwrap_or(min));
        loop {
            if let Some(cells) = take(packer, tiles, size) {
                held.push(Held {
                    content: wanted[i].content,
                    size,
                    cells,
                    rendered_at: [None; 6],
                    waiting_since: [None; 6],
                });
                break;
            }
            if size / 2 < min {
                placement.dropped.push(wanted[i].content.light);
                break;
            }
            size /= 2;
        }
    }
    for h in held.iter_mut() {
        let size = planned(&h.content).unwrap_or(h.size);
        if size > h.size
            && let Some(cells) = take(packer, h.tiles(), size)
        {
            for &cell in &h.cells[..h.tiles()] {
                packer.free(cell, h.size);
            }
            (h.size, h.cells) = (size, cells);
            h.rendered_at = [None; 6];
        }
    }
    placement.lowered = wanted
        .iter()
        .filter_map(|w| {
            let h = held.iter().find(|h| h.content == w.content)?;
            (h.size < w.size.max(min)).then_some(w.content.light)
        })
        .collect();
    // Most important first, as the budget and the stats read them.
    held.sort_by_key(|h| wanted.iter().position(|w| w.content == h.content));
    placement
}

/// One tile update due this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Update {
    /// Index into the held lights, and the tile.
    pub(super) held: usize,
    pub(super) face: usize,
    /// Whether its static tile stands (only moving geometry changed): false renders it.
    pub(super) moved: bool,
}

/// How often held lights check for motion, and how many updates a frame may render.
pub(super) struct Slicing {
    /// At most this many tile updates a frame (None: every due one).
    pub(super) max_updates: Option<u32>,
    /// A light `k` halvings below `tile` checks its tiles for motion every `2^k` frames.
    pub(super) far_refresh: bool,
    pub(super) tile: u32,
}

/// The frame's updates: every tile of a light without a render, and (with the cache) every
/// tile a moving object moved in since its render (`moved(content, face, rendered_at)`), on
/// the frames its light's refresh period comes round; without the cache every tile. Within
/// the budget the longest waiting go first, then the most important lights. Returns the
/// updates to render (their tiles marked rendered at `now`) and the ones that wait (their
/// wait started if new).
pub(super) fn due_updates(
    held: &mut [Held],
    keep_cache: bool,
    slicing: &Slicing,
    frame: u64,
    now: f32,
    moved: &dyn Fn(&TileContent, usize, f32) -> bool,
) -> (Vec<Update>, Vec<Update>) {
    let mut due = Vec::new();
    for (index, h) in held.iter().enumerate() {
        let halvings = (slicing.tile / h.size.max(1)).max(1).trailing_zeros();
        let period = if slicing.far_refresh {
            1u64 << halvings
        } else {
            1
        };
        // Spread lights of one period over its frames.
        let refresh = (frame + h.content.light as u64).is_multiple_of(period);
        for face in 0..h.tiles() {
            let update = match h.rendered_at[face] {
                None => Some(false),
                Some(_) if !keep_cache => Some(false),
                Some(at) => (refresh && moved(&h.content, face, at)).then_some(true),
            };
            // A wait once started goes on until rendered, even off the light's refresh frames.
            let update = update.or(h.waiting_since[face].map(|_| true));
            if let Some(moved) = update {
                due.push(Update {
                    held: index,
                    face,
                    moved,
                });
            }
        }
    }
    due.sort_by_key(|u| {
        (
            held[u.held].waiting_since[u.face].unwrap_or(frame),
            u.held,
            u.face,
        )
    });
    let budget = slicing.max_updates.map_or(due.len(), |b| b as usize);
    let waiting = due.split_off(budget.min(due.len()));
    for u in &due {
        let h = &mut held[u.held];
        h.rendered_at[u.face] = Some(now);
        h.waiting_since[u.face] = None;
    }
    for u in &waiting {
        held[u.held].waiting_since[u.face].get_or_insert(frame);
    }
    (due, waiting)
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

    fn projector(index: usize, x: f32) -> TileContent {
        TileContent {
            light: index,
            shape: LightShape::Projector(fg_scene::Projector {
                apex: Vec3::new(x, 0.0, 0.0),
                rotation: glam::Quat::IDENTITY,
                tan_half_width: 1.0,
                tan_half_height: 1.0,
                range: 5.0,
            }),
        }
    }

    fn want(content: TileContent, size: u32) -> Wanted {
        Wanted { content, size }
    }

    /// No two live tiles share a texel, and every tile is inside the `w x h` atlas.
    fn assert_disjoint(held: &[Held], w: u32, h: u32) {
        let rects: Vec<(u32, u32, u32)> = held
            .iter()
            .flat_map(|l| l.cells[..l.tiles()].iter().map(|&(x, y)| (x, y, l.size)))
            .collect();
        for (i, &(ax, ay, a)) in rects.iter().enumerate() {
            assert!(ax + a <= w && ay + a <= h, "tile outside the atlas");
            for &(bx, by, b) in &rects[i + 1..] {
                let apart = ax + a <= bx || bx + b <= ax || ay + a <= by || by + b <= ay;
                assert!(apart, "({ax}, {ay}) {a} overlaps ({bx}, {by}) {b}");
            }
        }
    }

    #[test]
    fn placing_keeps_held_tiles_lowers_then_drops_for_room_and_never_overlaps() {
        // Two 256 roots, cells 64..=256: 32 cells of 64.
        let (mut packer, capacity) = (Packer::new(2, 1, 256, 64), 32);
        let mut held = Vec::new();
        // A cube near (256), a projector further (128), one far (64): 6 * 16 + 4 + 1 = 101
        // cells of 64 asked, 32 there: the projectors are least important and go to 64 first,
        // then the cube to 128 (6 * 4 = 24): 26 cells.
        let wanted = [
            want(light(0, 0.0), 256),
            want(projector(1, 0.0), 128),
            want(projector(2, 0.0), 64),
        ];
        let placement = place(&mut held, &mut packer, &wanted, 64, capacity);
        assert_eq!(placement.dropped, Vec::<usize>::new());
        assert_eq!(placement.lowered, vec![0, 1]);
        let sizes: Vec<(usize, u32)> = held.iter().map(|h| (h.content.light, h.size)).collect();
        assert_eq!(sizes, vec![(0, 128), (1, 64), (2, 64)]);
        assert_disjoint(&held, 512, 256);
        assert!(
            held.iter().all(|h| !h.ready()),
            "placed tiles have no render yet"
        );
        // Rendered once, the same wants again keep every cell.
        for h in &mut held {
            h.rendered_at = [Some(0.0); 6];
        }
        let before: Vec<[(u32, u32); 6]> = held.iter().map(|h| h.cells).collect();
        place(&mut held, &mut packer, &wanted, 64, capacity);
        assert_eq!(held.iter().map(|h| h.cells).collect::<Vec<_>>(), before);
        assert!(held.iter().all(Held::ready));
        // Light 1 leaves and a second cube comes: 24 + 24 + 1 > 32, so the new cube (least
        // important) goes to 64 (6 cells); light 2 keeps its tile and its render.
        let wanted = [
            want(light(0, 0.0), 256),
            want(projector(2, 0.0), 64),
            want(light(3, 0.0), 128),
        ];
        let placement = place(&mut held, &mut packer, &wanted, 64, capacity);
        let sizes: Vec<(usize, u32)> = held.iter().map(|h| (h.content.light, h.size)).collect();
        assert_eq!(sizes, vec![(0, 128), (2, 64), (3, 64)]);
        assert_eq!(placement.lowered, vec![0, 3]);
        assert!(held[1].ready() && !held[2].ready());
        assert_disjoint(&held, 512, 256);
        // Six cubes at the 64 minimum need 36 cells: the least important two are dropped.
        let wanted: Vec<Wanted> = (10..16).map(|i| want(light(i, 0.0), 64)).collect();
        let placement = place(&mut held, &mut packer, &wanted, 64, capacity);
        assert_eq!(placement.dropped, vec![15]);
        assert_eq!(held.len(), 5);
        assert_disjoint(&held, 512, 256);
        // Everything freed when nothing is wanted.
        place(&mut held, &mut packer, &[], 64, capacity);
        assert!(held.is_empty());
        assert_eq!(packer.free_cells(), capacity);
    }

    #[test]
    fn the_budget_renders_the_longest_waiting_first_and_far_lights_refresh_less_often() {
        let mut packer = Packer::new(4, 4, 256, 32);
        let mut held = Vec::new();
        // Light 0 at 256 (every frame), light 1 at 64 (every 4th frame: two halvings).
        let wanted = [want(light(0, 0.0), 256), want(light(1, 5.0), 64)];
        place(&mut held, &mut packer, &wanted, 32, 4 * 4 * 64);
        let slicing = Slicing {
            max_updates: Some(4),
            far_refresh: true,
            tile: 256,
        };
        let still: &dyn Fn(&TileContent, usize, f32) -> bool = &|_, _, _| false;
        // Twelve new tiles, four a frame: light 0's first, light 1 waits.
        let (render, waiting) = due_updates(&mut held, true, &slicing, 0, 0.0, still);
        assert_eq!((render.len(), waiting.len()), (4, 8));
        assert!(render.iter().all(|u| u.held == 0 && !u.moved));
        let (render, _) = due_updates(&mut held, true, &slicing, 1, 0.1, still);
        // The eight that waited since frame 0 go in their order: light 0's last two, then
        // light 1's first two.
        assert_eq!(
            render.iter().map(|u| (u.held, u.face)).collect::<Vec<_>>(),
            vec![(0, 4), (0, 5), (1, 0), (1, 1)]
        );
        assert!(held[0].ready() && !held[1].ready());
        let (render, waiting) = due_updates(&mut held, true, &slicing, 2, 0.2, still);
        assert_eq!((render.len(), waiting.len()), (4, 0));
        assert!(held[1].ready());
        // Everything moves now: light 0 checks every frame, light 1 when (frame + 1) % 4 == 0.
        let all: &dyn Fn(&TileContent, usize, f32) -> bool = &|_, _, _| true;
        let slicing = Slicing {
            max_updates: None,
            ..slicing
        };
        let per_frame: Vec<usize> = (3..11)
            .map(|frame| {
                let (render, _) = due_updates(&mut held, true, &slicing, frame, frame as f32, all);
                render.len()
            })
            .collect();
        assert_eq!(per_frame, vec![12, 6, 6, 6, 12, 6, 6, 6]);
        // Without the cache every tile renders every frame, moved or not.
        let (render, _) = due_updates(&mut held, false, &slicing, 11, 11.0, still);
        assert_eq!(render.len(), 12);
        assert!(render.iter().all(|u| !u.moved));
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
