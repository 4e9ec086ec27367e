//! Lights evaluated per pixel over lights truly reaching it, on the CPU: the opaque pass's
//! `mode: "count"` metric recomputed by casting one ray per pixel centre into the scene's boxes,
//! so grid settings can be swept in seconds and the waste located (per depth slice, per light
//! shape). A light "truly reaches" a surface point inside its clip volume (every plane, with the
//! shader's 0.5 mm tolerance); it is "evaluated" there when it is in the point's cell list.

use crate::camera::Camera;
use crate::cluster::{ClusterItems, build_clusters};
use crate::grid::GridConfig;
use crate::scene::{LightShape, Scene, SceneBox};
use glam::{Mat4, Vec3, Vec4};

/// The shader's inside test tolerance (`PLANE_TOLERANCE` in shaders/cluster_lights.wgsl).
const PLANE_TOLERANCE: f32 = 5e-4;

/// Sums over the pixels of one or more views.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LightRatio {
    /// Pixels that hit a surface.
    pub pixels: u64,
    /// Cell-list entries walked, summed over pixels.
    pub evaluated: u64,
    /// Lights whose clip volume holds the pixel's surface point, summed over pixels.
    pub reaching: u64,
    /// Pixels where a reaching light was not in the cell list (zero unless a limit dropped it).
    pub misses: u64,
    /// `evaluated` and `reaching` of point lights and projectors.
    pub point: (u64, u64),
    pub projector: (u64, u64),
    /// `(pixels, evaluated, reaching)` per depth slice.
    pub per_slice: Vec<(u64, u64, u64)>,
}

impl LightRatio {
    /// Lights evaluated per light reaching (the goal is <= 2.0 with the default grid).
    pub fn ratio(&self) -> f64 {
        self.evaluated as f64 / self.reaching.max(1) as f64
    }

    pub fn add(&mut self, other: &LightRatio) {
        self.pixels += other.pixels;
        self.evaluated += other.evaluated;
        self.reaching += other.reaching;
        self.misses += other.misses;
        self.point = (self.point.0 + other.point.0, self.point.1 + other.point.1);
        self.projector = (
            self.projector.0 + other.projector.0,
            self.projector.1 + other.projector.1,
        );
        if self.per_slice.len() < other.per_slice.len() {
            self.per_slice.resize(other.per_slice.len(), (0, 0, 0));
        }
        for (sum, slice) in self.per_slice.iter_mut().zip(&other.per_slice) {
            *sum = (sum.0 + slice.0, sum.1 + slice.1, sum.2 + slice.2);
        }
    }
}

/// The metric for the view of `scene` at `time`, one ray per pixel centre of a `width` x `height`
/// image, with the cluster lists `build_clusters` makes for `grid`.
pub fn measure_light_ratio(
    scene: &Scene,
    items: &ClusterItems,
    time: f32,
    (width, height): (u32, u32),
    grid: &GridConfig,
) -> Option<LightRatio> {
    let camera = scene.camera_at(time, width as f32 / height as f32).ok()?;
    let clusters = build_clusters(&camera, items, grid);
    let boxes = scene.boxes_at(time);
    let geometry = &clusters.geometry;
    let view_to_world = camera.view_matrix().inverse();
    let [dim_x, dim_y, dim_z] = geometry.dims;
    let mut sums = LightRatio {
        per_slice: vec![(0, 0, 0); dim_z as usize],
        ..LightRatio::default()
    };
    for py in 0..height {
        for px in 0..width {
            let u = (px as f32 + 0.5) / width as f32;
            let v = (py as f32 + 0.5) / height as f32;
            // The pixel centre in the camera's NDC (the grid's may be moved by a jitter).
            let [shift_x, shift_y] = geometry.ndc_offset;
            let (ndc_x, ndc_y) = (2.0 * u - 1.0 - shift_x, 1.0 - 2.0 * v - shift_y);
            let Some((point, depth)) = surface_at(&camera, view_to_world, &boxes, ndc_x, ndc_y)
            else {
                continue;
            };
            let x = ((u * dim_x as f32) as u32).min(dim_x - 1);
            let y = ((v * dim_y as f32) as u32).min(dim_y - 1);
            let slice = geometry.slice_of_depth(depth);
            let cell = clusters.cell_items(geometry.cell_index(x, y, slice));
            let mut found = 0;
            for &light in &cell.lights {
                let light = light as usize;
                let reached = inside(items.lights[light].planes(), point);
                found += u64::from(reached);
                let shape = match scene.lights[light].shape {
                    LightShape::Point(_) => &mut sums.point,
                    LightShape::Projector(_) => &mut sums.projector,
                };
                *shape = (shape.0 + 1, shape.1 + u64::from(reached));
            }
            let reaching = items
                .lights
                .iter()
                .filter(|volume| inside(volume.planes(), point))
                .count() as u64;
            sums.pixels += 1;
            sums.evaluated += cell.lights.len() as u64;
            sums.reaching += reaching;
            sums.misses += u64::from(found != reaching);
            let row = &mut sums.per_slice[slice as usize];
            *row = (
                row.0 + 1,
                row.1 + cell.lights.len() as u64,
                row.2 + reaching,
            );
        }
    }
    Some(sums)
}

/// The nearest surface along the pixel ray through (`ndc_x`, `ndc_y`): its world position and
/// view depth. `view_to_world` is the camera's inverse view matrix (one per view, not per ray).
fn surface_at(
    camera: &Camera,
    view_to_world: Mat4,
    boxes: &[SceneBox],
    ndc_x: f32,
    ndc_y: f32,
) -> Option<(Vec3, f32)> {
    // A view direction with z = -1, so the ray parameter is the view depth.
    let view = Vec3::new(ndc_x / camera.scale_x(), ndc_y / camera.scale_y(), -1.0);
    let direction = view_to_world.transform_vector3(view);
    let origin = camera.position();
    let inverse = direction.recip();
    let depth = boxes
        .iter()
        .filter_map(|b| {
            let t0 = (b.min - origin) * inverse;
            let t1 = (b.max - origin) * inverse;
            let (enter, exit) = (t0.min(t1).max_element(), t0.max(t1).min_element());
            (enter <= exit && enter > 0.0).then_some(enter)
        })
        .fold(f32::INFINITY, f32::min);
    depth
        .is_finite()
        .then(|| (origin + direction * depth, depth))
}

fn inside(planes: &[Vec4], point: Vec3) -> bool {
    planes
        .iter()
        .all(|plane| plane.truncate().dot(point) + plane.w <= PLANE_TOLERANCE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{build_scene, parse_scene_desc};

    fn room(lights: u32) -> Scene {
        let source = include_str!("../scenes/doom_room.ron");
        let mut desc = parse_scene_desc(source, "doom_room.ron").unwrap();
        desc.procedural.as_mut().unwrap().lights = lights;
        build_scene(&desc).unwrap()
    }

    #[test]
    fn the_clusters_miss_no_reaching_light_and_list_more_than_reach() {
        let scene = room(256);
        let items = scene.cluster_items();
        let sums =
            measure_light_ratio(&scene, &items, 0.0, (96, 54), &GridConfig::default()).unwrap();
        assert_eq!(sums.misses, 0);
        assert!(sums.pixels > 96 * 54 / 2, "{} pixels hit", sums.pixels);
        assert!(sums.reaching > 0);
        assert!(sums.ratio() > 1.0 && sums.ratio() < 4.0, "{}", sums.ratio());
        let per_slice: u64 = sums.per_slice.iter().map(|s| s.1).sum();
        assert_eq!(per_slice, sums.evaluated);
        assert_eq!(sums.point.0 + sums.projector.0, sums.evaluated);
    }

    /// A finer grid lists fewer lights that do not reach: the metric measures the grid.
    #[test]
    fn a_finer_grid_has_a_lower_ratio() {
        let scene = room(256);
        let items = scene.cluster_items();
        let ratio = |dims| {
            let grid = GridConfig::new(dims, 2.0, 100.0).unwrap();
            measure_light_ratio(&scene, &items, 0.0, (96, 54), &grid)
                .unwrap()
                .ratio()
        };
        assert!(ratio([32, 16, 48]) < ratio([16, 8, 24]));
    }
}
