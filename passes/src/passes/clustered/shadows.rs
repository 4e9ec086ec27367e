//! `shadow_atlas`: the cached shadow atlas of the talk ("shadows are cached / packed into an
//! atlas"; "light doesn't move? cache"). Each frame the `lights` most important projector lights
//! (intensity over squared distance to the camera) hold one square tile of the Persistent depth
//! atlas; a tile is re-rendered only when its light is new to the atlas or its matrix changed
//! (`cached: false` re-renders every tile every frame: the reference). Writes the atlas
//! (DepthWrite) and the shadow records (CopyDst buffer, `ShadowCaster` of shaders/shadows.wgsl,
//! one per scene light, indexed by the scene index the light data carries in `axis_z.w`).
//!
//! Only projectors cast shadows: a projector is one frustum, one tile; the room's point lights
//! are small boxes clipped by walls and would need six faces each. The room mesh is drawn as every
//! room pass draws it (moving objects at time 0), so no geometry moves inside a tile; a tile whose
//! light moves or changes shape is re-rendered because its matrix changes.

use std::cell::RefCell;
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;
use fg_scene::LightShape;
use glam::{Mat3, Mat4, Vec3};
use serde::Deserialize;

use super::room::{self, Room, SceneParams};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    scene: SceneParams,
    /// Keep tiles whose light did not change (false: render every tile every frame).
    cached: bool,
    /// How many projector lights cast shadows (each holds one tile).
    lights: u32,
    /// Tile edge in texels.
    tile: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            scene: SceneParams::default(),
            cached: true,
            lights: 16,
            tile: 512,
        }
    }
}

/// shaders/shadows.wgsl's `ShadowCaster`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ShadowCaster {
    pub view_proj: [[f32; 4]; 4],
    pub rect: [f32; 4],
    pub filtering: [f32; 4],
}

/// What one frame of a `shadow_atlas` pass did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShadowFrameStats {
    pub frame: u64,
    /// Lights holding a tile this frame.
    pub casters: usize,
    /// Tiles rendered this frame (the rest came from the cache).
    pub rendered_tiles: usize,
}

thread_local! {
    /// Every frame's stats of the `shadow_atlas` passes recorded on this thread (the executor
    /// records on its caller's thread, so each test sees its own).
    static STATS: RefCell<Vec<ShadowFrameStats>> = const { RefCell::new(Vec::new()) };
}

/// Takes the stats recorded on this thread so far.
pub fn take_stats() -> Vec<ShadowFrameStats> {
    STATS.with(|stats| std::mem::take(&mut *stats.borrow_mut()))
}

/// Near plane of every shadow frustum (metres).
const SHADOW_NEAR: f32 = 0.1;
/// Dynamic-offset stride of the per-tile matrices.
const TILE_STRIDE: u64 = 256;

#[derive(Clone, Copy, PartialEq)]
struct TileContent {
    light: usize,
    view_proj: Mat4,
}

struct Shadows {
    room: Arc<Room>,
    pipeline: wgpu::RenderPipeline,
    clear: wgpu::RenderPipeline,
    vertices: wgpu::Buffer,
    queue: wgpu::Queue,
    /// One staging buffer per frame slot: tile matrices, then the records copied to the graph buffer.
    ring: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    records_offset: u64,
    records_bytes: u64,
    cached: bool,
    max_lights: usize,
    tile: u32,
    atlas_size: (u32, u32),
    /// What each tile holds (None: free).
    tiles: Vec<Option<TileContent>>,
    /// False until the whole atlas has been cleared once.
    initialised: bool,
    resolution: (u32, u32),
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::DepthWrite, 1)?;
    ctx.expect(Usage::CopyDst, 1)?;
    let room = room::load(ctx, &params.scene)?;
    let format = super::attachment_format(ctx, Usage::DepthWrite, 0)?;
    let pass = ctx.graph.pass(ctx.pass);
    let atlas_size = ctx
        .graph
        .pass(ctx.pass)
        .accesses
        .iter()
        .find(|a| a.usage == Usage::DepthWrite)
        .and_then(|a| match &ctx.graph.resource(a.resource).kind {
            ResourceKind::Texture(t) => Some((t.width, t.height)),
            _ => None,
        })
        .ok_or_else(|| ctx.error("shadow_atlas writes a depth texture"))?;
    if params.tile == 0 || params.tile > atlas_size.0.min(atlas_size.1) {
        return Err(ctx.error(format!(
            "tile {} must be between 1 and the atlas's edge ({})",
            params.tile,
            atlas_size.0.min(atlas_size.1)
        )));
    }
    let capacity = (atlas_size.0 / params.tile) * (atlas_size.1 / params.tile);
    if params.lights > capacity {
        return Err(ctx.error(format!(
            "{} shadowed lights need {} tiles of {}, the {}x{} atlas holds {capacity}",
            params.lights, params.lights, params.tile, atlas_size.0, atlas_size.1
        )));
    }
    let records_bytes = (room.scene.lights.len() * std::mem::size_of::<ShadowCaster>()) as u64;
    let have = pass
        .accesses
        .iter()
        .find(|a| a.usage == Usage::CopyDst)
        .map(|a| match &ctx.graph.resource(a.resource).kind {
            ResourceKind::Buffer { bytes } => *bytes,
            _ => 0,
        })
        .unwrap_or(0);
    if have < records_bytes {
        return Err(ctx.error(format!(
            "the shadow records buffer has {have} bytes, the scene's {} lights need {records_bytes}",
            room.scene.lights.len()
        )));
    }
    let layout = super::uniform_sampler_layout(ctx.device, ctx.name(), true, false);
    let pipeline = super::pipeline::room_pipeline(ctx, ctx.name(), &[&layout], format, true, None)?;
    let clear = clear_pipeline(ctx, &layout, format)?;
    let records_offset = params.lights.max(1) as u64 * TILE_STRIDE;
    let ring = (0..ctx.schedule.frames.max(1) + 1)
        .map(|slot| {
            let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("{} staging {slot}", ctx.name())),
                size: records_offset + records_bytes.max(4),
                usage: wgpu::BufferUsages::UNIFORM
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(ctx.name()),
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(64),
                    }),
                }],
            });
            (buffer, group)
        })
        .collect();
    Ok(Box::new(Shadows {
        vertices: room.vertex_buffer(ctx.device, ctx.name()),
        room,
        pipeline,
        clear,
        queue: ctx.queue.clone(),
        ring,
        records_offset,
        records_bytes,
        cached: params.cached,
        max_lights: params.lights as usize,
        tile: params.tile,
        atlas_size,
        tiles: vec![None; params.lights as usize],
        initialised: false,
        resolution: ctx.graph.resolution,
    }))
}

/// Resets the viewport's tile to the far plane: a triangle at depth 1, compared Always.
fn clear_pipeline(
    ctx: &SetupContext<'_>,
    layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
) -> Result<wgpu::RenderPipeline, SetupError> {
    let mut depth = super::super::depth_state(format, true);
    depth.depth_compare = Some(wgpu::CompareFunction::Always);
    Ok(ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(&format!("{} clear tile", ctx.name())),
            layout: Some(&super::layout(ctx, &[layout])),
            vertex: wgpu::VertexState {
                module: ctx.shader_module()?,
                entry_point: Some("vs_clear"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: Some(depth),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        }))
}

/// The light's shadow frustum (projectors only).
fn projector_view_proj(shape: &LightShape) -> Option<(Mat4, f32)> {
    let LightShape::Projector(p) = shape else {
        return None;
    };
    let basis = Mat3::from_quat(p.rotation);
    let tan_x = p.tan_half_width.max(1e-4);
    let tan_y = p.tan_half_height.max(1e-4);
    let far = p.range.max(SHADOW_NEAR * 2.0);
    // The light as a camera: fg-scene's right-handed view and 0..1-depth projection.
    let camera = fg_scene::Camera::new(
        p.apex,
        p.apex + basis.z_axis,
        basis.y_axis,
        (2.0 * tan_y.atan()).to_degrees(),
        tan_x / tan_y,
        SHADOW_NEAR,
        far,
    )
    .ok()?;
    Some((super::gpu::view_proj(&camera), tan_x.max(tan_y)))
}

impl Shadows {
    /// The `max_lights` projectors that matter most from `eye`, best first.
    fn select(&self, eye: Vec3) -> Vec<usize> {
        let mut ranked: Vec<(f32, usize)> = self
            .room
            .scene
            .lights
            .iter()
            .enumerate()
            .filter_map(|(index, light)| match light.shape {
                LightShape::Projector(p) => {
                    let power = light.intensity * light.color.max_element();
                    Some((power / (1.0 + p.apex.distance_squared(eye)), index))
                }
                LightShape::Point(_) => None,
            })
            .collect();
        ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        ranked
            .into_iter()
            .take(self.max_lights)
            .map(|(_, i)| i)
            .collect()
    }

    fn tile_origin(&self, slot: usize) -> (u32, u32) {
        let per_row = (self.atlas_size.0 / self.tile) as usize;
        (
            (slot % per_row) as u32 * self.tile,
            (slot / per_row) as u32 * self.tile,
        )
    }

    /// Assigns this frame's lights to tiles; returns the tiles to render.
    fn allocate(&mut self, wanted: &[(usize, Mat4)]) -> Vec<usize> {
        // Tiles of lights no longer wanted are free.
        for tile in self.tiles.iter_mut() {
            if let Some(content) = tile
                && !wanted.iter().any(|(light, _)| *light == content.light)
            {
                *tile = None;
            }
        }
        let mut dirty = Vec::new();
        for &(light, view_proj) in wanted {
            let content = TileContent { light, view_proj };
            let held = self
                .tiles
                .iter()
                .position(|t| t.is_some_and(|c| c.light == light));
            let slot = match held {
                Some(slot) => slot,
                None => match self.tiles.iter().position(Option::is_none) {
                    Some(slot) => slot,
                    None => continue,
                },
            };
            if !self.cached || !self.initialised || self.tiles[slot] != Some(content) {
                dirty.push(slot);
            }
            self.tiles[slot] = Some(content);
        }
        dirty
    }
}

impl Pass for Shadows {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(atlas) = inputs.nth(Usage::DepthWrite, 0).and_then(|b| b.view()) else {
            return;
        };
        let Some((records_buffer, records_at, records_size)) =
            inputs.nth(Usage::CopyDst, 0).and_then(|b| b.buffer())
        else {
            return;
        };
        let eye = self.room.camera(inputs.frame, self.resolution).position();
        let wanted: Vec<(usize, Mat4, f32)> = self
            .select(eye)
            .into_iter()
            .filter_map(|light| {
                projector_view_proj(&self.room.scene.lights[light].shape)
                    .map(|(m, tan)| (light, m, tan))
            })
            .collect();
        let pairs: Vec<(usize, Mat4)> = wanted.iter().map(|(l, m, _)| (*l, *m)).collect();
        let dirty = self.allocate(&pairs);
        let clear_all = !self.initialised;
        self.initialised = true;

        // Tile matrices (dynamic offsets) and the records, into this frame's staging slot.
        let (staging, group) = &self.ring[(inputs.frame % self.ring.len() as u64) as usize];
        let mut bytes = vec![0u8; (self.records_offset + self.records_bytes) as usize];
        let mut records = vec![ShadowCaster::default(); self.room.scene.lights.len()];
        let texel = 1.0 / self.atlas_size.0.max(self.atlas_size.1) as f32;
        for (slot, tile) in self.tiles.iter().enumerate() {
            let Some(content) = tile else { continue };
            let at = slot * TILE_STRIDE as usize;
            bytes[at..at + 64]
                .copy_from_slice(bytemuck::bytes_of(&content.view_proj.to_cols_array_2d()));
            let tan = wanted
                .iter()
                .find(|(l, _, _)| *l == content.light)
                .map_or(1.0, |w| w.2);
            let (x, y) = self.tile_origin(slot);
            records[content.light] = ShadowCaster {
                view_proj: content.view_proj.to_cols_array_2d(),
                rect: [
                    x as f32 / self.atlas_size.0 as f32,
                    y as f32 / self.atlas_size.1 as f32,
                    self.tile as f32 / self.atlas_size.0 as f32,
                    self.tile as f32 / self.atlas_size.1 as f32,
                ],
                // A tile texel spans 2 tan / tile metres per metre of distance: offset 1.5 of them.
                filtering: [texel, 3.0 * tan / self.tile as f32, 2e-5, 0.0],
            };
        }
        let at = self.records_offset as usize;
        bytes[at..].copy_from_slice(bytemuck::cast_slice(&records));
        self.queue.write_buffer(staging, 0, &bytes);
        let length = self.records_bytes.min(records_size) / 4 * 4;
        if length > 0 {
            encoder.copy_buffer_to_buffer(
                staging,
                self.records_offset,
                records_buffer,
                records_at,
                length,
            );
        }

        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(inputs.label),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: atlas,
                depth_ops: Some(wgpu::Operations {
                    load: if clear_all {
                        wgpu::LoadOp::Clear(1.0)
                    } else {
                        wgpu::LoadOp::Load
                    },
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        for &slot in &dirty {
            let (x, y) = self.tile_origin(slot);
            let size = self.tile as f32;
            pass.set_viewport(x as f32, y as f32, size, size, 0.0, 1.0);
            pass.set_scissor_rect(x, y, self.tile, self.tile);
            let offset = (slot as u64 * TILE_STRIDE) as u32;
            pass.set_bind_group(1, group, &[offset]);
            if !clear_all {
                pass.set_pipeline(&self.clear);
                pass.draw(0..3, 0..1);
            }
            pass.set_pipeline(&self.pipeline);
            pass.draw(0..self.room.vertex_count(), 0..1);
        }
        drop(pass);
        STATS.with(|stats| {
            stats.borrow_mut().push(ShadowFrameStats {
                frame: inputs.frame,
                casters: self.tiles.iter().flatten().count(),
                rendered_tiles: dirty.len(),
            })
        });
    }
}
