//! `shadow_atlas`: the cached shadow atlas of the talk ("shadows are cached / packed into an
//! atlas"; "light doesn't move? cache"). Each frame the most important lights (intensity over
//! squared distance to the camera) hold tiles of the Persistent depth atlas: up to
//! `point_lights` point lights six tiles each (a cube, faces laid out like the probes'), up to
//! `projectors` projectors one tile each. The atlas is `tile`-texel tiles in rows; each row holds
//! one point light's six faces, then projector tiles. The talk's split: a second texture of the
//! atlas's size keeps each tile's static level ("cache static geometry shadow map"), rendered
//! only when its light is new to the atlas or its shape changed. An atlas tile is updated when
//! its static tile was, or when a moving object that stands elsewhere than at the tile's last
//! update is in the tile's frustum bounds (the box around the frustum) now or then ("update?
//! composite dynamic geometry with cached result"): the static tile is copied in and the moving
//! objects drawn on top. `cached: false` renders every tile, static and moving, every frame:
//! the reference.
//! Writes the atlas (DepthWrite) and the shadow records (CopyDst buffer, `ShadowCaster` of
//! shaders/shadows.wgsl, one per scene light, indexed by the scene index the light data carries
//! in `axis_z.w`).
//!
//! The room mesh is drawn as every room pass draws it: the moving objects where the frame's scene
//! time has them.

use std::cell::RefCell;
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;
use fg_scene::LightShape;
use serde::Deserialize;

use super::room::{self, Room, RoomMesh};
use super::shadow_tiles::{
    Held, SHADOW_NEAR, TileContent, allocate, in_view, light_origin, projector_far, tile_view_proj,
};
pub use super::shadow_tiles::{tile_bounds, tile_is_stale};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    /// Keep tiles whose light did not change (false: render every tile every frame).
    cached: bool,
    /// How many point lights cast shadows (six tiles each, one atlas row each at most).
    point_lights: Option<u32>,
    /// How many projectors cast shadows (one tile each, after the cubes in each row).
    projectors: Option<u32>,
    /// Tile edge in texels.
    tile: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            cached: true,
            point_lights: None,
            projectors: None,
            tile: 256,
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
    pub center: [f32; 4],
    pub depth_range: [f32; 4],
}

/// What one frame of a `shadow_atlas` pass did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShadowFrameStats {
    pub frame: u64,
    /// Scene indices of the lights holding tiles this frame.
    pub casters: Vec<usize>,
    /// Atlas tiles updated this frame (a point light has six; the rest came from the cache).
    pub rendered_tiles: usize,
    /// Static tiles rendered this frame (lights new to the atlas; none without the cache).
    pub static_tiles: usize,
    /// Of those, the tiles of lights that kept their tiles and shape, re-rendered because a
    /// moving object moved since the tile's last render and is in its frustum bounds now or was
    /// then.
    pub moved_tiles: usize,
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

/// Tiles a light of this shape holds.
pub fn tiles_of(shape: &LightShape) -> usize {
    match shape {
        LightShape::Point(_) => 6,
        LightShape::Projector(_) => 1,
    }
}

/// The smallest tile the atlas accepts (texels on a side).
const MIN_TILE: u32 = 16;

/// Dynamic-offset stride of the per-tile matrices.
const TILE_STRIDE: u64 = 256;

struct Shadows {
    room: Arc<Room>,
    pipeline: wgpu::RenderPipeline,
    clear: wgpu::RenderPipeline,
    /// Copies a static tile into the atlas (`fs_restore`).
    restore: wgpu::RenderPipeline,
    /// The static level's depth, laid out as the atlas (used with the cache only).
    statics: wgpu::TextureView,
    statics_group: wgpu::BindGroup,
    mesh: RoomMesh,
    queue: wgpu::Queue,
    /// One staging buffer per frame slot: tile matrices, then the records copied to the graph buffer.
    ring: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    records_offset: u64,
    records_bytes: u64,
    cached: bool,
    tile: u32,
    atlas_size: (u32, u32),
    columns: u32,
    /// What each row's cube holds, and each projector tile (None: free).
    cubes: Vec<Option<Held>>,
    spots: Vec<Option<Held>>,
    /// False until the whole atlas has been cleared once.
    initialised: bool,
    resolution: (u32, u32),
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::DepthWrite, 1)?;
    ctx.expect(Usage::CopyDst, 1)?;
    let room = room::load(ctx)?;
    let format = super::attachment_format(ctx, Usage::DepthWrite, 0)?;
    let atlas_size = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::DepthWrite)
        .and_then(|a| match &ctx.graph.resource(a.resource).kind {
            ResourceKind::Texture(t) => Some((t.width, t.height)),
            _ => None,
        })
        .ok_or_else(|| ctx.error("shadow_atlas writes a depth texture"))?;
    // Below 16 texels a tile is useless, and the per-tile staging (a matrix slot per tile)
    // would grow without bound.
    if params.tile < MIN_TILE
        || params.tile.saturating_mul(6) > atlas_size.0
        || params.tile > atlas_size.1
    {
        return Err(ctx.error(format!(
            "tile {}: it must be at least {MIN_TILE} texels, and six tiles must fit across the {}x{} atlas",
            params.tile, atlas_size.0, atlas_size.1
        )));
    }
    let (columns, rows) = (atlas_size.0 / params.tile, atlas_size.1 / params.tile);
    let spot_capacity = rows * (columns - 6);
    let point_lights = params.point_lights.unwrap_or(rows);
    let projectors = params.projectors.unwrap_or(spot_capacity);
    if point_lights > rows || projectors > spot_capacity {
        return Err(ctx.error(format!(
            "{point_lights} point lights and {projectors} projectors do not fit: tiles of {} make \
             {rows} rows of {columns}, room for {rows} cubes and {spot_capacity} projectors",
            params.tile
        )));
    }
    let records_bytes = (room.scene.lights.len() * std::mem::size_of::<ShadowCaster>()) as u64;
    let have = ctx
        .graph
        .accesses_of(ctx.pass)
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
    // The static cache costs a second atlas; the reference does without.
    let statics_size = if params.cached { atlas_size } else { (1, 1) };
    let statics = ctx
        .device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(&format!("{} static tiles", ctx.name())),
            size: wgpu::Extent3d {
                width: statics_size.0,
                height: statics_size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default());
    let statics_layout = ctx
        .device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(ctx.name()),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    // Read with textureLoad as a float: GL has no textureLoad of depth.
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
    let statics_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(ctx.name()),
        layout: &statics_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(&statics),
        }],
    });
    let restore = restore_pipeline(ctx, &[&layout, &statics_layout], format)?;
    let records_offset = (rows * columns).max(1) as u64 * TILE_STRIDE;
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
        mesh: room.gpu_mesh(ctx, ctx.name()),
        room,
        pipeline,
        clear,
        restore,
        statics,
        statics_group,
        queue: ctx.queue.clone(),
        ring,
        records_offset,
        records_bytes,
        cached: params.cached,
        tile: params.tile,
        atlas_size,
        columns,
        cubes: vec![None; point_lights as usize],
        spots: vec![None; projectors as usize],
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

/// A render pass into the depth texture `view` alone.
fn depth_pass<'a>(
    label: &'a str,
    view: &'a wgpu::TextureView,
    load: wgpu::LoadOp<f32>,
) -> wgpu::RenderPassDescriptor<'a> {
    wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    }
}

/// Copies the static tile under the viewport into the atlas: `vs_clear`'s triangle, the depth
/// from `fs_restore`, compared Always.
fn restore_pipeline(
    ctx: &SetupContext<'_>,
    layouts: &[&wgpu::BindGroupLayout],
    format: wgpu::TextureFormat,
) -> Result<wgpu::RenderPipeline, SetupError> {
    let module = ctx.shader_module()?;
    let mut depth = super::super::depth_state(format, true);
    depth.depth_compare = Some(wgpu::CompareFunction::Always);
    Ok(ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(&format!("{} restore tile", ctx.name())),
            layout: Some(&super::layout(ctx, layouts)),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_clear"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: Some(depth),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs_restore"),
                compilation_options: Default::default(),
                targets: &[],
            }),
            multiview_mask: None,
            cache: None,
        }))
}

impl Shadows {
    /// The `count` lights of one kind that matter most to `camera`, best first: in view, then by
    /// power times the square of their reach over the squared distance (their screen coverage).
    fn select(&self, camera: &fg_scene::Camera, point: bool, count: usize) -> Vec<TileContent> {
        let eye = camera.position();
        let mut ranked: Vec<(f32, usize)> = self
            .room
            .scene
            .lights
            .iter()
            .enumerate()
            .filter(|(_, light)| matches!(light.shape, LightShape::Point(_)) == point)
            .map(|(index, light)| {
                let power = light.intensity * light.color.max_element();
                let origin = light_origin(&light.shape);
                let reach = projector_far(&light.shape);
                let seen = if in_view(camera, origin, reach) {
                    1.0
                } else {
                    1e-3
                };
                let distance2 = origin.distance_squared(eye);
                (seen * power * reach * reach / (1.0 + distance2), index)
            })
            .collect();
        ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        ranked
            .into_iter()
            .take(count)
            .map(|(_, light)| TileContent {
                light,
                shape: self.room.scene.lights[light].shape,
            })
            .collect()
    }

    /// Atlas tile (column, row) of face `face` of cube `slot`, or of projector tile `slot`.
    fn tile_cell(&self, cube: bool, slot: usize, face: usize) -> (u32, u32) {
        if cube {
            (face as u32, slot as u32)
        } else {
            let per_row = (self.columns - 6) as usize;
            (6 + (slot % per_row) as u32, (slot / per_row) as u32)
        }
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
        let camera = self.room.camera(inputs.scene_frame, self.resolution);
        let keep_cache = self.cached && self.initialised;
        let wanted_cubes = self.select(&camera, true, self.cubes.len());
        let wanted_spots = self.select(&camera, false, self.spots.len());
        let now = self.room.time(inputs.scene_frame);
        let scene = &self.room.scene;
        // A tile shows the world at `rendered_at`.
        let moved = |content: &TileContent, face: usize, rendered_at: f32| {
            tile_is_stale(scene, &content.shape, face, rendered_at, now)
        };
        let (dirty_cubes, moved_cubes) =
            allocate(&mut self.cubes, &wanted_cubes, 6, keep_cache, now, &moved);
        let (dirty_spots, moved_spots) =
            allocate(&mut self.spots, &wanted_spots, 1, keep_cache, now, &moved);
        let clear_all = !self.initialised;
        self.initialised = true;

        // Every held tile's matrix (dynamic offsets) and the records, into this frame's staging slot.
        let (staging, group) = &self.ring[(inputs.frame % self.ring.len() as u64) as usize];
        let mut bytes = vec![0u8; (self.records_offset + self.records_bytes) as usize];
        let mut records = vec![ShadowCaster::default(); self.room.scene.lights.len()];
        let texel = 1.0 / self.atlas_size.0.max(self.atlas_size.1) as f32;
        let tile_uv = [
            self.tile as f32 / self.atlas_size.0 as f32,
            self.tile as f32 / self.atlas_size.1 as f32,
        ];
        let held = self
            .cubes
            .iter()
            .enumerate()
            .map(|(slot, t)| (true, slot, t))
            .chain(
                self.spots
                    .iter()
                    .enumerate()
                    .map(|(slot, t)| (false, slot, t)),
            );
        for (cube, slot, tile) in held {
            let Some((content, _)) = tile else { continue };
            for face in 0..if cube { 6 } else { 1 } {
                let (column, row) = self.tile_cell(cube, slot, face);
                let at = ((row * self.columns + column) as u64 * TILE_STRIDE) as usize;
                let matrix = tile_view_proj(&content.shape, face).to_cols_array_2d();
                bytes[at..at + 64].copy_from_slice(bytemuck::bytes_of(&matrix));
            }
            let (column, row) = self.tile_cell(cube, slot, 0);
            let tan = match content.shape {
                LightShape::Projector(p) => p.tan_half_width.max(p.tan_half_height),
                LightShape::Point(_) => 1.0,
            };
            records[content.light] = ShadowCaster {
                view_proj: tile_view_proj(&content.shape, 0).to_cols_array_2d(),
                rect: [
                    column as f32 * tile_uv[0],
                    row as f32 * tile_uv[1],
                    tile_uv[0],
                    tile_uv[1],
                ],
                // A tile texel spans 2 tan / tile metres per metre of distance: offset 1.5 of them.
                filtering: [
                    texel,
                    3.0 * tan / self.tile as f32,
                    2e-5,
                    if cube { 1.0 } else { 0.0 },
                ],
                center: light_origin(&content.shape).extend(0.0).to_array(),
                depth_range: [SHADOW_NEAR, projector_far(&content.shape), 0.0, 0.0],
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

        let instances = self.mesh.prepare(inputs);
        // (column, row, whether the static tile stands: only moving geometry changed).
        let dirty_tiles: Vec<(u32, u32, bool)> = dirty_cubes
            .iter()
            .map(|&(slot, face, moved)| (true, slot, face, moved))
            .chain(
                dirty_spots
                    .iter()
                    .map(|&(slot, face, moved)| (false, slot, face, moved)),
            )
            .map(|(cube, slot, face, moved)| {
                let (column, row) = self.tile_cell(cube, slot, face);
                (column, row, moved)
            })
            .collect();
        let static_tiles: Vec<(u32, u32)> = if self.cached {
            dirty_tiles
                .iter()
                .filter(|t| !t.2)
                .map(|&(column, row, _)| (column, row))
                .collect()
        } else {
            Vec::new()
        };
        let load = if clear_all {
            wgpu::LoadOp::Clear(1.0)
        } else {
            wgpu::LoadOp::Load
        };
        let open = |encoder: &mut wgpu::CommandEncoder, view| {
            encoder
                .begin_render_pass(&depth_pass(inputs.label, view, load))
                .forget_lifetime()
        };
        // Selects the tile's viewport, scissor and matrix.
        let select = |pass: &mut wgpu::RenderPass<'_>, column: u32, row: u32| {
            let (x, y) = (column * self.tile, row * self.tile);
            let size = self.tile as f32;
            pass.set_viewport(x as f32, y as f32, size, size, 0.0, 1.0);
            pass.set_scissor_rect(x, y, self.tile, self.tile);
            let offset = ((row * self.columns + column) as u64 * TILE_STRIDE) as u32;
            pass.set_bind_group(1, group, &[offset]);
        };
        if !static_tiles.is_empty() || (self.cached && clear_all) {
            let mut pass = open(encoder, &self.statics);
            for &(column, row) in &static_tiles {
                select(&mut pass, column, row);
                if !clear_all {
                    pass.set_pipeline(&self.clear);
                    pass.draw(0..3, 0..1);
                }
                pass.set_pipeline(&self.pipeline);
                self.mesh.draw_static(&mut pass, instances);
            }
        }
        let mut pass = open(encoder, atlas);
        for &(column, row, _) in &dirty_tiles {
            select(&mut pass, column, row);
            if self.cached {
                // The static tile, then the moving objects nearer than it.
                pass.set_pipeline(&self.restore);
                pass.set_bind_group(2, &self.statics_group, &[]);
                pass.draw(0..3, 0..1);
                pass.set_pipeline(&self.pipeline);
                self.mesh.draw_moving(&mut pass, instances);
            } else {
                if !clear_all {
                    pass.set_pipeline(&self.clear);
                    pass.draw(0..3, 0..1);
                }
                pass.set_pipeline(&self.pipeline);
                self.mesh.draw(&mut pass, instances);
            }
        }
        drop(pass);
        let casters = self
            .cubes
            .iter()
            .chain(&self.spots)
            .flatten()
            .map(|(t, _)| t.light)
            .collect();
        STATS.with(|stats| {
            stats.borrow_mut().push(ShadowFrameStats {
                frame: inputs.frame,
                casters,
                rendered_tiles: dirty_tiles.len(),
                static_tiles: static_tiles.len(),
                moved_tiles: moved_cubes + moved_spots,
            })
        });
    }
}

/// The sampler of the one PCF lookup (shaders/shadows.wgsl): bilinear depth comparisons.
pub(crate) fn comparison_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("shadow comparison"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        compare: Some(wgpu::CompareFunction::LessEqual),
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_record_matches_the_wgsl_struct() {
        // shaders/shadows.wgsl's ShadowCaster: a mat4x4 and four vec4.
        assert_eq!(std::mem::size_of::<ShadowCaster>(), 128);
    }
}
