//! The ray cast of shaders/box_raycast.wgsl on the CPU, step for step (the tests check the GPU
//! references against it), and the boxes' upload: a storage buffer of `RayBox`es that a pass
//! binds in its own group 1 (group 0 stays the graph's accesses), rewritten each frame with the
//! moving objects where the frame's scene time has them ([`FrameBoxes`]).

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_scene::SceneBox;
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::room::Room;
use crate::registry::PassInputs;

/// shaders/box_raycast.wgsl's `RayBox`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct RayBox {
    pub min: [f32; 4],
    pub max: [f32; 4],
}

/// The lift of a reference ray's origin off its surface (box_raycast.wgsl's RAY_ORIGIN_OFFSET).
pub const RAY_ORIGIN_OFFSET: f32 = 0.01;

/// The boxes buffer of a screen-space pass with a ray-cast reference (`ssao`, `ssr`): the
/// frame's scene's boxes (its `inputs.scene`) for the reference, an unread placeholder when the
/// pass runs in screen space; the reference in a frame without a scene is an error.
pub(super) fn reference_boxes(
    ctx: &crate::registry::SetupContext<'_>,
    reference: bool,
) -> Result<FrameBoxes, crate::registry::SetupError> {
    let room = if reference {
        if super::room::SceneParams::of(ctx.graph).is_none() {
            return Err(ctx.error(
                "mode \"reference\" casts rays against the scene's boxes: name the scene in the \
                 frame's inputs, `inputs: (scene: \"scene/scenes/doom_room.ron\")`",
            ));
        }
        Some(super::room::load(ctx)?)
    } else {
        None
    };
    Ok(FrameBoxes::new(ctx, room))
}

/// A pass's storage buffer of the room's boxes (static, then the moving objects), rewritten each
/// frame for the frame's scene time: a ring of staging slots (several frames are recorded into
/// one submission) copied in the encoder before the pass draws.
pub struct FrameBoxes {
    pub buffer: wgpu::Buffer,
    /// How many boxes the buffer holds (a storage binding cannot be empty: with none it holds
    /// one that the count leaves unread).
    pub count: u32,
    room: Option<Arc<Room>>,
    ring: Vec<wgpu::Buffer>,
    queue: wgpu::Queue,
}

fn ray_boxes(boxes: &[SceneBox]) -> Vec<RayBox> {
    let mut data: Vec<RayBox> = boxes
        .iter()
        .map(|b| RayBox {
            min: b.min.extend(0.0).to_array(),
            max: b.max.extend(0.0).to_array(),
        })
        .collect();
    if data.is_empty() {
        data.push(RayBox::zeroed());
    }
    data
}

impl FrameBoxes {
    pub(super) fn new(ctx: &crate::registry::SetupContext<'_>, room: Option<Arc<Room>>) -> Self {
        let boxes = room.as_ref().map_or_else(Vec::new, |room| room.boxes(0));
        let data = ray_boxes(&boxes);
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let buffer = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{} boxes", ctx.name())),
                contents: bytemuck::cast_slice(&data),
                usage,
            });
        let moving = room
            .as_ref()
            .is_some_and(|room| !room.scene.moving_objects.is_empty());
        let slots = if moving {
            ctx.schedule.frames.max(1) + 1
        } else {
            0
        };
        let ring = (0..slots)
            .map(|slot| {
                ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(&format!("{} boxes staging {slot}", ctx.name())),
                    size: std::mem::size_of_val(data.as_slice()) as u64,
                    usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            })
            .collect();
        FrameBoxes {
            buffer,
            count: boxes.len() as u32,
            room,
            ring,
            queue: ctx.queue.clone(),
        }
    }

    /// Records the upload of the boxes where the frame's scene time has them (nothing when no
    /// box moves). Call before the pass that reads them opens.
    pub fn update(&self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let (Some(room), false) = (&self.room, self.ring.is_empty()) else {
            return;
        };
        let data = ray_boxes(&room.boxes(inputs.scene_frame));
        let staging = &self.ring[(inputs.frame % self.ring.len() as u64) as usize];
        self.queue
            .write_buffer(staging, 0, bytemuck::cast_slice(&data));
        encoder.copy_buffer_to_buffer(staging, 0, &self.buffer, 0, staging.size());
    }
}

/// A read-only storage buffer entry for a fragment shader's group 1.
pub(super) fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// `ray_inverse`: 1 / direction, zero components nudged.
pub fn ray_inverse(direction: Vec3) -> Vec3 {
    let nudge = |d: f32| {
        if d.abs() < 1e-12 {
            if d < 0.0 { -1e-12 } else { 1e-12 }
        } else {
            d
        }
    };
    Vec3::new(
        1.0 / nudge(direction.x),
        1.0 / nudge(direction.y),
        1.0 / nudge(direction.z),
    )
}

/// `ray_enters_box`: the ray enters the box at some 0 <= t < t_max.
pub fn ray_enters_box(origin: Vec3, inverse: Vec3, t_max: f32, b: &SceneBox) -> bool {
    let t0 = (b.min - origin) * inverse;
    let t1 = (b.max - origin) * inverse;
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    near <= far && near >= 0.0 && near < t_max
}

/// `ray_box_entry`: the t in 0..t_max at which the ray enters the box, if it does.
pub fn ray_box_entry(origin: Vec3, inverse: Vec3, t_max: f32, b: &SceneBox) -> Option<f32> {
    let t0 = (b.min - origin) * inverse;
    let t1 = (b.max - origin) * inverse;
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    (near <= far && near >= 0.0 && near < t_max).then_some(near)
}

/// `box_face_normal`: the outward normal of the box's face nearest to `point` (x, y, z first on
/// a tie).
pub fn box_face_normal(b: &SceneBox, point: Vec3) -> Vec3 {
    let low = (point - b.min).abs();
    let high = (b.max - point).abs();
    let d = low.min(high);
    let side = |axis: usize| if low[axis] < high[axis] { -1.0 } else { 1.0 };
    if d.x <= d.y && d.x <= d.z {
        Vec3::new(side(0), 0.0, 0.0)
    } else if d.y <= d.z {
        Vec3::new(0.0, side(1), 0.0)
    } else {
        Vec3::new(0.0, 0.0, side(2))
    }
}

/// The nearest box the ray `origin + t * direction` enters at 0 <= t < t_max: (t, box index).
/// The loop of shaders/ssr.wgsl's reference: a later box replaces the hit only when nearer.
pub fn nearest_hit(
    boxes: &[SceneBox],
    origin: Vec3,
    direction: Vec3,
    t_max: f32,
) -> Option<(f32, usize)> {
    let inverse = ray_inverse(direction);
    let mut best: Option<(f32, usize)> = None;
    for (index, b) in boxes.iter().enumerate() {
        let limit = best.map_or(t_max, |(t, _)| t);
        if let Some(t) = ray_box_entry(origin, inverse, limit, b) {
            best = Some((t, index));
        }
    }
    best
}

/// `cosine_direction`: ray k of `count` of the Fibonacci spiral over the cosine-weighted
/// hemisphere around `normal`.
pub fn cosine_direction(k: u32, count: u32, normal: Vec3) -> Vec3 {
    let helper = if normal.x.abs() > 0.5 {
        Vec3::Z
    } else {
        Vec3::X
    };
    let tangent = helper.cross(normal).normalize();
    let bitangent = normal.cross(tangent);
    let t = (k as f32 + 0.5) / count as f32;
    let angle = std::f32::consts::TAU * (k as f32 * 0.618034).fract();
    let sin_theta = t.sqrt();
    tangent * (angle.cos() * sin_theta)
        + bitangent * (angle.sin() * sin_theta)
        + normal * (1.0 - t).max(0.0).sqrt()
}

/// The AO reference at `point` (on a surface facing `normal`): the fraction of `rays`
/// cosine-weighted rays that leave `radius` metres without entering a box.
pub fn ambient_occlusion(
    boxes: &[SceneBox],
    point: Vec3,
    normal: Vec3,
    radius: f32,
    rays: u32,
) -> f32 {
    let origin = point + normal * RAY_ORIGIN_OFFSET;
    let open = (0..rays)
        .filter(|&k| {
            let inverse = ray_inverse(cosine_direction(k, rays, normal));
            !boxes
                .iter()
                .any(|b| ray_enters_box(origin, inverse, radius, b))
        })
        .count();
    open as f32 / rays.max(1) as f32
}

/// The shadow reference: whether the segment from `point` (lifted along `normal`) to `light`
/// enters no box.
pub fn light_visible(boxes: &[SceneBox], point: Vec3, normal: Vec3, light: Vec3) -> bool {
    let origin = point + normal * RAY_ORIGIN_OFFSET;
    let inverse = ray_inverse(light - origin);
    !boxes
        .iter()
        .any(|b| ray_enters_box(origin, inverse, 1.0, b))
}
