//! `shadow_atlas`: the cached shadow atlas of the talk ("shadows are cached / packed into an
//! atlas"; "light doesn't move? cache"; "variable resolution based on distance"; "time slicing
//! also based on distance"). Each frame the most important lights (intensity over squared
//! distance to the camera) hold tiles of the Persistent depth atlas: up to `point_lights` point
//! lights six tiles each (a cube), up to `projectors` projectors one tile each. A light's tile
//! edge is `tile` within `lod_distance` of the camera and halves with each doubling of the
//! distance, down to `min_tile` (default `tile`: one size); the tiles are square cells of a buddy
//! allocator over the atlas (shadow_pack.rs). When the wanted tiles do not fit, the least
//! important lights are lowered first, then dropped (both in the stats and the warnings).
//! The talk's split: a second texture of the atlas's size keeps each tile's static level
//! ("cache static geometry shadow map"), rendered only when its light took its cells (new to
//! the atlas, resized, or its shape changed). An atlas tile is updated when its static tile
//! was, or when a moving object that stands elsewhere than at the tile's last update is in the
//! tile's frustum bounds now or then ("update? composite dynamic geometry with cached
//! result"): the static tile is copied in and the moving objects drawn on top. Time slicing:
//! `max_updates` caps the tile updates a frame (the longest waiting first, then the most
//! important), and `far_refresh` has a light `k` halvings below `tile` look for motion every
//! `2^k` frames; a light with a tile never rendered casts no shadow until it is. `cached:
//! false` renders every tile, static and moving, every frame: the reference.
//! Writes the atlas (DepthWrite) and the shadow records (CopyDst buffer, `ShadowCaster` of
//! shaders/shadows.wgsl, one per scene light, indexed by the scene index the light data carries
//! in `axis_z.w`).
//!
//! The room mesh is drawn as every room pass draws it: the moving objects where the frame's scene
//! time has them.

use std::cell::RefCell;
use std::sync::Arc;

use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;
use fg_scene::LightShape;

use super::room::{self, Room, RoomMesh};
use super::shadow_pack::{Packer, size_for_distance};
pub(crate) use super::shadow_pipelines::comparison_sampler;
use super::shadow_pipelines::{depth_pass, static_tiles, tile_pipeline};
use super::shadow_tiles::{
    Held, SHADOW_NEAR, Slicing, TileContent, Wanted, due_updates, in_view, light_origin, place,
    projector_far, tile_view_proj,
};
pub use super::shadow_tiles::{tile_bounds, tile_is_stale, tiles_of};
use crate::decl::{KindDecl, SettingsDecl, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

params! {
    struct Params {
        /// Keep tiles whose light did not change; `false` re-renders every held tile every frame (the reference).
        cached: bool = true;
        /// Point lights that cast shadows, six tiles each (None: `cells / 8`, cells the atlas's `tile`-texel squares); what does not fit is lowered, then dropped.
        point_lights: Option<u32> = None;
        /// Projectors that cast shadows, one tile each (None: `cells - 6 * point_lights`); the same.
        projectors: Option<u32> = None;
        /// The nearest lights' tile edge in texels: a power of two that fits the atlas's width and height.
        tile: u32 = 256, in [MIN_TILE, 1 << 16];
        /// The smallest tile edge distance or room may give a light, a power of two up to `tile` (None: `tile`, one size).
        min_tile: Option<u32> = None, in [Some(MIN_TILE), Some(1 << 16)];
        /// Metres from the camera within which a light gets `tile`; each doubling beyond halves it.
        lod_distance: f32 = 8.0, in [1e-6, 1e6];
        /// Tile updates a frame at most (None: every due one).
        max_updates: Option<u32> = None, in [Some(1), Some(u32::MAX)];
        /// A light `k` halvings below `tile` looks for moving objects in its tiles every `2^k` frames.
        far_refresh: bool = false;
    }
}

settings! {
    /// One tile's matrix (each at a [`TILE_STRIDE`] dynamic offset of a ring slot).
    struct ShadowTile {
        view_proj: [[f32; 4]; 4],
    }
}

settings! {
    /// shaders/shadows.wgsl's `ShadowCaster`: one per scene light.
    #[derive(Default)]
    pub struct ShadowCaster {
        pub view_proj: [[f32; 4]; 4],
        pub rect: [f32; 4],
        pub filtering: [f32; 4],
        pub center: [f32; 4],
        pub depth_range: [f32; 4],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<ShadowTile>("ShadowTile")),
    signature: &[
        slot("atlas", Usage::DepthWrite),
        slot("records", Usage::CopyDst),
    ],
};

/// What one frame of a `shadow_atlas` pass did.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowFrameStats {
    pub frame: u64,
    /// Scene indices of the lights holding tiles this frame, most important first.
    pub casters: Vec<usize>,
    /// Each caster's tile edge (texels).
    pub sizes: Vec<u32>,
    /// Each caster's tiles' texel origins in the atlas (six for a cube).
    pub cells: Vec<Vec<(u32, u32)>>,
    /// The lights that wanted tiles, most important first (casters and dropped).
    pub wanted: Vec<usize>,
    /// Atlas tiles updated this frame (a point light has six; the rest came from the cache).
    pub rendered_tiles: usize,
    /// Static tiles rendered this frame (lights new to the atlas; none without the cache).
    pub static_tiles: usize,
    /// Of those, the tiles of lights that kept their tiles and shape, re-rendered because a
    /// moving object moved since the tile's last render and is in its frustum bounds now or was
    /// then.
    pub moved_tiles: usize,
    /// Lights given smaller tiles than their distance asks, for room.
    pub lowered: Vec<usize>,
    /// Lights wanted but left without tiles: no room even at `min_tile`.
    pub dropped: Vec<usize>,
    /// Due tile updates the budget left for later: (light, tile, frames waited so far).
    pub waiting: Vec<(usize, usize, u64)>,
    /// Casters with a tile never rendered (waiting), unshadowed this frame.
    pub unshadowed: Vec<usize>,
    /// Tiles of shadowing casters that show the world as it was (a moving object moved in
    /// them since their render and their update waits, or their light's refresh is not due):
    /// (light, tile, seconds behind). Empty when every due update renders.
    pub stale: Vec<(usize, usize, f32)>,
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
    min_tile: u32,
    lod_distance: f32,
    slicing: Slicing,
    atlas_size: (u32, u32),
    point_lights: usize,
    projectors: usize,
    /// The atlas's free cells, and its whole area in `min_tile` cells.
    packer: Packer,
    capacity: u64,
    /// The lights holding tiles, most important first.
    held: Vec<Held>,
    /// What the run had to lower, drop or delay, for the warnings.
    shortfalls: Shortfalls,
    /// False until the whole atlas has been cleared once.
    initialised: bool,
    resolution: (u32, u32),
}

/// Frames on which the atlas lowered, dropped or delayed something, and the worst of each.
#[derive(Default)]
struct Shortfalls {
    lowered_frames: u64,
    most_lowered: usize,
    dropped_frames: u64,
    most_dropped: usize,
    waited_frames: u64,
    longest_wait: u64,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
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
    // would grow without bound (the declared ranges); the rest depends on the atlas.
    let min_tile = params.min_tile.unwrap_or(params.tile);
    if !params.tile.is_power_of_two() || params.tile > atlas_size.0.min(atlas_size.1) {
        return Err(ctx.param_error(
            "tile",
            format!(
                "tile {}: it must be a power of two and fit the {}x{} atlas",
                params.tile, atlas_size.0, atlas_size.1
            ),
        ));
    }
    if !min_tile.is_power_of_two() || min_tile > params.tile {
        return Err(ctx.param_error(
            "min_tile",
            format!(
                "min_tile {min_tile}: it must be a power of two from {MIN_TILE} to tile ({})",
                params.tile
            ),
        ));
    }
    let (columns, rows) = (atlas_size.0 / params.tile, atlas_size.1 / params.tile);
    let cells = columns * rows;
    let point_lights = params.point_lights.unwrap_or(cells / 8);
    let projectors = params
        .projectors
        .unwrap_or(cells.saturating_sub(point_lights.saturating_mul(6)));
    let packer = Packer::new(columns, rows, params.tile, min_tile);
    let capacity = packer.free_cells();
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
    let clear = tile_pipeline(ctx, "clear tile", &[&layout], format, None)?;
    // The static cache costs a second atlas; the reference does without.
    let statics_size = if params.cached { atlas_size } else { (1, 1) };
    let (statics, statics_layout, statics_group) = static_tiles(ctx, format, statics_size);
    let restore = tile_pipeline(
        ctx,
        "restore tile",
        &[&layout, &statics_layout],
        format,
        Some("fs_restore"),
    )?;
    // A matrix slot for each tile a held light may have: no more lights than the scene has,
    // nor than the atlas has cells.
    let holders = (u64::from(point_lights) + u64::from(projectors))
        .min(room.scene.lights.len() as u64)
        .min(capacity);
    let records_offset = (holders * 6).max(1) * TILE_STRIDE;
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
                        size: wgpu::BufferSize::new(std::mem::size_of::<ShadowTile>() as u64),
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
        min_tile,
        lod_distance: params.lod_distance,
        slicing: Slicing {
            max_updates: params.max_updates,
            far_refresh: params.far_refresh,
            tile: params.tile,
        },
        atlas_size,
        point_lights: point_lights as usize,
        projectors: projectors as usize,
        packer,
        capacity,
        held: Vec::new(),
        shortfalls: Shortfalls::default(),
        initialised: false,
        resolution: ctx.graph.resolution,
    }))
}

impl Shadows {
    /// The lights that get tiles, most important first: the best `point_lights` point lights
    /// and `projectors` projectors, ranked in view first, then by power times the square of
    /// their reach over the squared distance (their screen coverage); each with the tile edge
    /// its distance to `camera` asks for.
    fn select(&self, camera: &fg_scene::Camera) -> Vec<Wanted> {
        let eye = camera.position();
        let mut ranked: Vec<(f32, usize)> = self
            .room
            .scene
            .lights
            .iter()
            .enumerate()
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
        let (mut points, mut spots) = (0, 0);
        ranked
            .into_iter()
            .filter(|&(_, light)| {
                let (taken, limit) = match self.room.scene.lights[light].shape {
                    LightShape::Point(_) => (&mut points, self.point_lights),
                    LightShape::Projector(_) => (&mut spots, self.projectors),
                };
                *taken += 1;
                *taken <= limit
            })
            .map(|(_, light)| {
                let shape = self.room.scene.lights[light].shape;
                let distance = light_origin(&shape).distance(eye);
                Wanted {
                    content: TileContent { light, shape },
                    size: size_for_distance(distance, self.tile, self.min_tile, self.lod_distance),
                }
            })
            .collect()
    }

    /// The light's record: a projector's matrix and tile; a cube's six tile origins (in the
    /// matrix's columns, two faces a column) and its tile size.
    fn record_of(&self, held: &Held) -> ShadowCaster {
        let uv = |(x, y): (u32, u32)| {
            [
                x as f32 / self.atlas_size.0 as f32,
                y as f32 / self.atlas_size.1 as f32,
            ]
        };
        let size = [
            held.size as f32 / self.atlas_size.0 as f32,
            held.size as f32 / self.atlas_size.1 as f32,
        ];
        let (cube, tan, view_proj) = match held.content.shape {
            LightShape::Projector(p) => (
                false,
                p.tan_half_width.max(p.tan_half_height),
                tile_view_proj(&held.content.shape, 0).to_cols_array_2d(),
            ),
            LightShape::Point(_) => {
                let mut faces = [[0.0; 4]; 4];
                for (face, &cell) in held.cells.iter().enumerate() {
                    let [u, v] = uv(cell);
                    faces[face / 2][face % 2 * 2] = u;
                    faces[face / 2][face % 2 * 2 + 1] = v;
                }
                (true, 1.0, faces)
            }
        };
        let [u, v] = uv(held.cells[0]);
        ShadowCaster {
            view_proj,
            rect: [u, v, size[0], size[1]],
            // A tile texel spans 2 tan / size metres per metre of distance: offset 1.5 of them.
            filtering: [
                1.0 / self.atlas_size.0.max(self.atlas_size.1) as f32,
                3.0 * tan / held.size as f32,
                2e-5,
                if cube { 1.0 } else { 0.0 },
            ],
            center: light_origin(&held.content.shape).extend(0.0).to_array(),
            depth_range: [SHADOW_NEAR, projector_far(&held.content.shape), 0.0, 0.0],
        }
    }

    fn tally(&mut self, stats: &ShadowFrameStats) {
        let s = &mut self.shortfalls;
        if !stats.lowered.is_empty() {
            s.lowered_frames += 1;
            s.most_lowered = s.most_lowered.max(stats.lowered.len());
        }
        if !stats.dropped.is_empty() {
            s.dropped_frames += 1;
            s.most_dropped = s.most_dropped.max(stats.dropped.len());
        }
        if !stats.waiting.is_empty() {
            s.waited_frames += 1;
            let longest = stats.waiting.iter().map(|w| w.2).max().unwrap_or(0);
            s.longest_wait = s.longest_wait.max(longest);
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
        let wanted = self.select(&camera);
        let placement = place(
            &mut self.held,
            &mut self.packer,
            &wanted,
            self.min_tile,
            self.capacity,
        );
        let now = self.room.time(inputs.scene_frame);
        let scene = &self.room.scene;
        // A tile shows the world at `rendered_at`.
        let moved = |content: &TileContent, face: usize, rendered_at: f32| {
            tile_is_stale(scene, &content.shape, face, rendered_at, now)
        };
        let (updates, waiting) = due_updates(
            &mut self.held,
            keep_cache,
            &self.slicing,
            inputs.frame,
            now,
            &moved,
        );
        let clear_all = !self.initialised;
        self.initialised = true;

        // Every held tile's matrix (dynamic offsets) and the records of the lights whose tiles
        // all hold a render, into this frame's staging slot.
        let (staging, group) = &self.ring[(inputs.frame % self.ring.len() as u64) as usize];
        let mut bytes = vec![0u8; (self.records_offset + self.records_bytes) as usize];
        let mut records = vec![ShadowCaster::default(); self.room.scene.lights.len()];
        for (index, held) in self.held.iter().enumerate() {
            for face in 0..held.tiles() {
                let at = ((index * 6 + face) as u64 * TILE_STRIDE) as usize;
                let matrix = ShadowTile {
                    view_proj: tile_view_proj(&held.content.shape, face).to_cols_array_2d(),
                };
                bytes[at..at + std::mem::size_of::<ShadowTile>()]
                    .copy_from_slice(bytemuck::bytes_of(&matrix));
            }
            if held.ready() {
                records[held.content.light] = self.record_of(held);
            }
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
        let static_tiles: Vec<_> = if self.cached {
            updates.iter().filter(|u| !u.moved).collect()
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
        let held = &self.held;
        let select = |pass: &mut wgpu::RenderPass<'_>, index: usize, face: usize| {
            let (x, y) = held[index].cells[face];
            let size = held[index].size;
            pass.set_viewport(x as f32, y as f32, size as f32, size as f32, 0.0, 1.0);
            pass.set_scissor_rect(x, y, size, size);
            let offset = ((index * 6 + face) as u64 * TILE_STRIDE) as u32;
            pass.set_bind_group(1, group, &[offset]);
        };
        if !static_tiles.is_empty() || (self.cached && clear_all) {
            let mut pass = open(encoder, &self.statics);
            for update in &static_tiles {
                select(&mut pass, update.held, update.face);
                if !clear_all {
                    pass.set_pipeline(&self.clear);
                    pass.draw(0..3, 0..1);
                }
                pass.set_pipeline(&self.pipeline);
                self.mesh.draw_static(&mut pass, instances);
            }
        }
        let mut pass = open(encoder, atlas);
        for update in &updates {
            select(&mut pass, update.held, update.face);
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
        let light = |u: &super::shadow_tiles::Update| self.held[u.held].content.light;
        let mut stale = Vec::new();
        for h in self.held.iter().filter(|h| h.ready()) {
            for face in 0..h.tiles() {
                if let Some(at) = h.rendered_at[face]
                    && at < now
                    && moved(&h.content, face, at)
                {
                    stale.push((h.content.light, face, now - at));
                }
            }
        }
        let stats = ShadowFrameStats {
            frame: inputs.frame,
            casters: self.held.iter().map(|h| h.content.light).collect(),
            sizes: self.held.iter().map(|h| h.size).collect(),
            cells: self
                .held
                .iter()
                .map(|h| h.cells[..h.tiles()].to_vec())
                .collect(),
            wanted: wanted.iter().map(|w| w.content.light).collect(),
            rendered_tiles: updates.len(),
            static_tiles: static_tiles.len(),
            moved_tiles: updates.iter().filter(|u| u.moved).count(),
            lowered: placement.lowered,
            dropped: placement.dropped,
            waiting: waiting
                .iter()
                .map(|u| {
                    let since = self.held[u.held].waiting_since[u.face].unwrap_or(inputs.frame);
                    (light(u), u.face, inputs.frame - since + 1)
                })
                .collect(),
            unshadowed: self
                .held
                .iter()
                .filter(|h| !h.ready())
                .map(|h| h.content.light)
                .collect(),
            stale,
        };
        self.tally(&stats);
        STATS.with(|all| all.borrow_mut().push(stats));
    }

    fn warnings(&self) -> Vec<String> {
        let s = &self.shortfalls;
        let mut out = Vec::new();
        if s.lowered_frames > 0 || s.dropped_frames > 0 {
            out.push(format!(
                "the shadow atlas was full: on {} frame(s) up to {} light(s) got smaller tiles \
                 than their distance asks, on {} frame(s) up to {} light(s) got none (unshadowed). \
                 Give the atlas more texels, or lower `tile`, `min_tile`, `point_lights` or \
                 `projectors`",
                s.lowered_frames, s.most_lowered, s.dropped_frames, s.most_dropped
            ));
        }
        if s.waited_frames > 0 {
            out.push(format!(
                "shadow tile updates waited for the `max_updates` budget on {} frame(s), the \
                 longest {} frame(s) (a light whose tiles wait for their first render is \
                 unshadowed until then)",
                s.waited_frames, s.longest_wait
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tile_uniform_and_the_record_match_their_wgsl_structs() {
        // The record is read by the lit passes (shaders/shadows.wgsl in forward_opaque's
        // shader); the tile's uniform is the kind's own (the registry's test of every kind
        // checks it too).
        let registry = crate::Registry::builtin();
        let opaque = registry.shader("forward_opaque").unwrap().unwrap();
        let record = SettingsDecl::of::<ShadowCaster>("ShadowCaster");
        assert_eq!(crate::decl::check_layout(&opaque.module, &record), Ok(()));
        let atlas = registry.shader("shadow_atlas").unwrap().unwrap();
        let tile = DECL.settings.unwrap();
        assert_eq!(crate::decl::check_layout(&atlas.module, &tile), Ok(()));
    }
}
