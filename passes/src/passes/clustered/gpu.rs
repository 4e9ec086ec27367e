//! The GPU layouts of the clustered data (shaders/doom_view.wgsl, cluster_lights.wgsl,
//! clustered_lighting.wgsl and probes.wgsl) and their construction from an fg-scene scene, camera
//! and cluster build. Declared with `settings!`, so a test holds each to its WGSL struct through
//! naga's layouter.

use fg_scene::{Camera, Clusters, ConvexVolume, Decal, Light, LightShape, Probe, Scene};
use glam::{Mat3, Mat4};

use crate::decl::settings;

settings! {
    pub struct View {
        pub view_proj: [[f32; 4]; 4],
        pub prev_view_proj: [[f32; 4]; 4],
        pub world_to_view: [[f32; 4]; 4],
        pub camera_position: [f32; 4],
        pub resolution: [f32; 4],
        pub grid: [u32; 4],
        pub slice_log: [f32; 4],
        pub counts: [u32; 4],
        /// Clip to world: the deferred passes rebuild positions from depth.
        pub inv_view_proj: [[f32; 4]; 4],
        /// xy: dynamic resolution's share of each full-size target rendered (`PassInputs::render_scale`).
        pub render_scale: [f32; 4],
    }
}

settings! {
    pub struct ClusterLight {
        pub planes: [[f32; 4]; 6],
        pub position: [f32; 4],
        pub colour: [f32; 4],
        pub axis_x: [f32; 4],
        pub axis_y: [f32; 4],
        pub axis_z: [f32; 4],
    }
}

settings! {
    pub struct ClusterDecal {
        pub projection: [[f32; 4]; 4],
        pub scale_bias: [f32; 4],
        pub axis_x: [f32; 4],
        pub axis_y: [f32; 4],
        pub axis_z: [f32; 4],
    }
}

settings! {
    pub struct ClusterProbe {
        pub position: [f32; 4],
        pub center: [f32; 4],
        pub half_extents: [f32; 4],
        pub axis_x: [f32; 4],
        pub axis_y: [f32; 4],
        pub axis_z: [f32; 4],
    }
}

pub fn view_proj(camera: &Camera) -> Mat4 {
    camera.projection_matrix() * camera.view_matrix()
}

pub fn view(
    camera: &Camera,
    previous: &Camera,
    render: RenderSize,
    clusters: &Clusters,
    counts: [u32; 3],
) -> View {
    let g = &clusters.geometry;
    let (w, h) = (render.size.0 as f32, render.size.1 as f32);
    View {
        view_proj: view_proj(camera).to_cols_array_2d(),
        prev_view_proj: view_proj(previous).to_cols_array_2d(),
        world_to_view: camera.view_matrix().to_cols_array_2d(),
        camera_position: camera.position().extend(0.0).to_array(),
        resolution: [w, h, 1.0 / w, 1.0 / h],
        grid: [g.dims[0], g.dims[1], g.dims[2], 0],
        slice_log: [g.slice_log_scale, g.slice_log_bias, 0.0, 0.0],
        counts: [counts[0], counts[1], counts[2], 0],
        inv_view_proj: view_proj(camera).inverse().to_cols_array_2d(),
        render_scale: [render.scale[0], render.scale[1], 0.0, 0.0],
    }
}

/// The rectangle the frame renders: its size in pixels and its share of the output per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSize {
    pub size: (u32, u32),
    pub scale: [f32; 2],
}

impl RenderSize {
    /// At `scale` (`PassInputs::render_scale`) of an output of `resolution`.
    pub fn new(resolution: (u32, u32), scale: [f32; 2]) -> RenderSize {
        let axis = |n: u32, k: f32| ((n as f32 * k).round() as u32).max(1);
        RenderSize {
            size: (axis(resolution.0, scale[0]), axis(resolution.1, scale[1])),
            scale,
        }
    }
}

/// Upload order: the cluster build's packed items first (the indices the item list holds), then
/// every other item of the scene in scene order, so the reference path sees every item.
pub fn upload_order(total: usize, packed: &[u32]) -> Vec<usize> {
    let mut seen = vec![false; total];
    let mut order: Vec<usize> = packed.iter().map(|&i| i as usize).collect();
    for &i in &order {
        seen[i] = true;
    }
    order.extend((0..total).filter(|i| !seen[*i]));
    order
}

fn axes4(m: Mat3, w: [f32; 3]) -> [[f32; 4]; 3] {
    [
        m.x_axis.extend(w[0]).to_array(),
        m.y_axis.extend(w[1]).to_array(),
        m.z_axis.extend(w[2]).to_array(),
    ]
}

/// `scene_index` goes into `axis_z.w` (as f32, exact below 2^24): the shadow pass's records are
/// indexed by scene light, while the upload order changes with the camera.
pub fn light(light: &Light, scene_index: usize) -> ClusterLight {
    let index = scene_index as f32;
    let volume = ConvexVolume::from(&light.volume());
    let mut planes = [[0.0, 0.0, 0.0, -1.0]; 6];
    for (slot, plane) in planes.iter_mut().zip(volume.planes()) {
        *slot = plane.to_array();
    }
    let colour = light.color * light.intensity;
    match light.shape {
        LightShape::Point(obb) => {
            let [x, y, z] = axes4(Mat3::from_quat(obb.rotation), [0.0, 0.0, index]);
            ClusterLight {
                planes,
                position: obb.center.extend(0.0).to_array(),
                colour: colour
                    .extend(obb.half_extents.max_element().max(1e-3))
                    .to_array(),
                axis_x: x,
                axis_y: y,
                axis_z: z,
            }
        }
        LightShape::Projector(p) => {
            let [x, y, z] = axes4(
                Mat3::from_quat(p.rotation),
                [
                    p.tan_half_width.max(1e-4),
                    p.tan_half_height.max(1e-4),
                    index,
                ],
            );
            ClusterLight {
                planes,
                position: p.apex.extend(1.0).to_array(),
                colour: colour.extend(p.range.max(1e-3)).to_array(),
                axis_x: x,
                axis_y: y,
                axis_z: z,
            }
        }
    }
}

pub fn decal(decal: &Decal) -> ClusterDecal {
    let [x, y, z] = axes4(Mat3::from_quat(decal.obb.rotation), [0.0; 3]);
    ClusterDecal {
        projection: decal.projection_matrix().to_cols_array_2d(),
        scale_bias: decal.atlas_scale_bias.to_array(),
        axis_x: x,
        axis_y: y,
        axis_z: z,
    }
}

pub fn probe(probe: &Probe, scene_index: usize) -> ClusterProbe {
    let obb = probe.influence;
    let [x, y, z] = axes4(Mat3::from_quat(obb.rotation), [0.0; 3]);
    ClusterProbe {
        position: probe.position.extend(6.0 * scene_index as f32).to_array(),
        center: obb.center.extend(0.0).to_array(),
        half_extents: obb.half_extents.extend(0.0).to_array(),
        axis_x: x,
        axis_y: y,
        axis_z: z,
    }
}

/// Every item of `scene` in upload order (see [`upload_order`]).
pub fn items(
    scene: &Scene,
    clusters: &Clusters,
) -> (Vec<ClusterLight>, Vec<ClusterDecal>, Vec<ClusterProbe>) {
    let lights = upload_order(scene.lights.len(), &clusters.packed_lights)
        .into_iter()
        .map(|i| light(&scene.lights[i], i))
        .collect();
    let decals = upload_order(scene.decals.len(), &clusters.packed_decals)
        .into_iter()
        .map(|i| decal(&scene.decals[i]))
        .collect();
    let probes = upload_order(scene.probes.len(), &clusters.packed_probes)
        .into_iter()
        .map(|i| probe(&scene.probes[i], i))
        .collect();
    (lights, decals, probes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decl::{SettingsDecl, check_layout};

    #[test]
    fn upload_order_puts_the_packed_items_first_and_keeps_every_item() {
        let order = upload_order(6, &[4, 1, 2]);
        assert_eq!(order, vec![4, 1, 2, 0, 3, 5]);
        assert_eq!(upload_order(3, &[]), vec![0, 1, 2]);
    }

    #[test]
    fn layouts_match_the_wgsl_structs() {
        // A shader that includes every one of them (doom_view, cluster_lights,
        // clustered_lighting, probes.wgsl), laid out by naga: a field added, moved or
        // resized on one side fails here.
        let registry = crate::Registry::builtin();
        let shader = registry
            .shader("forward_opaque")
            .unwrap()
            .expect("forward_opaque has a shader");
        for decl in [
            SettingsDecl::of::<View>("View"),
            SettingsDecl::of::<ClusterLight>("ClusterLight"),
            SettingsDecl::of::<ClusterDecal>("ClusterDecal"),
            SettingsDecl::of::<ClusterProbe>("ClusterProbe"),
        ] {
            if let Err(error) = check_layout(&shader.module, &decl) {
                panic!("{error}");
            }
        }
    }
}
