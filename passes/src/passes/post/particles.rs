//! `particles`: the scene's particle emitters as camera-facing billboards blended into the HDR
//! L-buffer (shaders/particles.wgsl), depth-tested against pre-Z without writing. Smoke is lit from
//! its own tile of the particle atlas (`particle_light_atlas`, read through a bicubic kernel)
//! and covers what is behind it (premultiplied alpha); embers are emissive and only add. Every
//! particle is a function of its emitter, its index and the time `frame * seconds_per_frame`
//! (`fg_scene::Emitter::particle`): deterministic, no state. Each frame this pass derives the
//! particles and their tiles as the atlas pass does (particle_tiles.rs) and draws them from a
//! per-frame ring; smoke the full atlas dropped is not drawn.
//!
//! Reads: the view (uniform), the particle atlas (sampled), depth (depth read); writes hdr
//! (colour attachment, loaded: the pass blends over what opaque and composite left).
//!
//! Draws the frame's scene (`inputs`). Params: `seconds_per_frame`; `lighting`: `"atlas"` (default, production: smoke
//! reads its tile) or `"per_pixel"` (the reference: every smoke fragment lit at its own world
//! point by `particle_light`, the function the atlas texels are lit by, with the atlas pass's
//! `ambient` and `shadows`). The reference binds the cluster lists, lights and shadow atlas,
//! which production does not declare: they are the signature's optional slots for
//! `lighting: "per_pixel"` (shadow_atlas sampled; cluster_offsets, cluster_items, light_data
//! and shadow_casters storage reads), all or none, which a frame selecting it declares
//! (tests/frames/particles_reference.ron) and an atlas-lit pass may declare to no effect. The
//! reference draws the particles a full atlas dropped. `max_tile`, ambient and shadows come
//! from the `particle_light_atlas` pass that writes the atlas.

use std::sync::Arc;

use fg_graph::desc::Usage;
use fg_graph::graph::{PassId, ResourceId};

use super::OwnGroup;
use super::particle_light_atlas::{self, AtlasLighting};
use super::particle_tiles::{
    DEFAULT_MAX_TILE, GpuParticle, MIN_TILE, frame_particles, particle_count,
};
use crate::decl::{KindDecl, SettingsDecl, choices, optional, params, settings, slot};
use crate::passes::clustered::room::{self, Room};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

/// `seconds_per_frame` by default.
pub const DEFAULT_SECONDS_PER_FRAME: f32 = 1.0 / 30.0;

/// The particles' time at scene frame `scene_frame` (the clock both particle passes use).
pub fn seconds_of(scene_frame: u64, seconds_per_frame: f32) -> f32 {
    (scene_frame as f64 * f64::from(seconds_per_frame)) as f32
}

choices! {
    enum Lighting { Atlas = "atlas", PerPixel = "per_pixel" }
}

params! {
    struct Params {
        /// Animation seconds per frame: the particles' own clock, independent of the camera's `inputs.seconds_per_frame` (a test can hold the camera and still animate).
        seconds_per_frame: f32 = DEFAULT_SECONDS_PER_FRAME, in [0.0, 10.0];
        /// Smoke lit from its atlas tile (production), or every fragment at its own point (the reference; reads the optional slots).
        lighting: Lighting = Lighting::Atlas;
    }
}

/// The condition of the reference's reads.
const PER_PIXEL: &str = "lighting: \"per_pixel\"";

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<ParticleSettings>("ParticleSettings")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("particle_atlas", Usage::Sampled),
        optional("shadow_atlas", Usage::Sampled, PER_PIXEL),
        optional("cluster_offsets", Usage::StorageRead, PER_PIXEL),
        optional("cluster_items", Usage::StorageRead, PER_PIXEL),
        optional("light_data", Usage::StorageRead, PER_PIXEL),
        optional("shadow_casters", Usage::StorageRead, PER_PIXEL),
        slot("depth", Usage::DepthRead),
        slot("hdr", Usage::ColorAttachment),
    ],
};

settings! {
    struct ParticleSettings {
        /// xy: atlas size in texels.
        atlas: [f32; 4],
        /// The per-pixel reference's rgb ambient (the atlas pass's).
        ambient: [f32; 4],
        /// x: shadows; y: particles a frame; z: frames in the ring; w: 1 per pixel.
        counts: [u32; 4],
    }
}

struct Particles {
    pipeline: wgpu::RenderPipeline,
    own: OwnGroup,
    count: usize,
    /// The atlas pass's (smallest, largest) tile.
    tiles: (u32, u32),
    atlas: (u32, u32),
    resolution: (u32, u32),
    seconds_per_frame: f32,
    room: Arc<Room>,
}

/// The `particle_light_atlas` pass that writes `atlas` (None when no pass of that kind does).
fn atlas_writer(ctx: &SetupContext<'_>, atlas: ResourceId) -> Option<PassId> {
    pass_of(ctx, "particle_light_atlas", atlas, Usage::StorageWrite)
}

/// The `particles` pass that samples `atlas` (None when no pass of that kind does).
pub fn reader_of(ctx: &SetupContext<'_>, atlas: ResourceId) -> Option<PassId> {
    pass_of(ctx, "particles", atlas, Usage::Sampled)
}

fn pass_of(
    ctx: &SetupContext<'_>,
    kind: &str,
    resource: ResourceId,
    usage: Usage,
) -> Option<PassId> {
    (0..ctx.graph.passes.len() as u32)
        .map(PassId)
        .find(|&pass| {
            ctx.graph.pass(pass).kind == kind
                && ctx
                    .graph
                    .accesses_of(pass)
                    .iter()
                    .any(|a| a.resource == resource && a.usage == usage)
        })
}

/// The validated `seconds_per_frame` of the `particles` pass `pass` (an error points at it).
pub fn seconds_per_frame_of(ctx: &SetupContext<'_>, pass: PassId) -> Result<f32, SetupError> {
    Ok(ctx.checked_params_of::<Params>(pass)?.seconds_per_frame)
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    let per_pixel = params.lighting == Lighting::PerPixel;
    // Declared while atlas-lit, the reference's reads change nothing (only its entry point
    // binds them).
    let required: &[&str] = if per_pixel { &[PER_PIXEL] } else { &[] };
    ctx.check_signature_for(DECL.signature, required)?;
    let seconds_per_frame = params.seconds_per_frame;
    let room = room::load(ctx)?;
    let (atlas, _) = super::texture_access(ctx, Usage::Sampled, 0)?;
    let atlas_resource = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::Sampled)
        .map(|a| a.resource)
        .expect("checked above");
    let lighting = match atlas_writer(ctx, atlas_resource) {
        Some(pass) => particle_light_atlas::lighting_of(ctx, pass)?,
        None => AtlasLighting {
            max_tile: DEFAULT_MAX_TILE,
            min_tile: MIN_TILE,
            ambient: [0.03, 0.03, 0.035],
            shadows: true,
        },
    };
    particle_light_atlas::check_atlas(atlas, lighting.max_tile).map_err(|e| ctx.error(e))?;
    let count = particle_count(&room.scene);
    let slots = super::ring_slots(ctx);
    let [r, g, b] = lighting.ambient;
    let settings = ParticleSettings {
        atlas: [atlas.0 as f32, atlas.1 as f32, 0.0, 0.0],
        ambient: [r, g, b, 0.0],
        counts: [
            u32::from(lighting.shadows),
            count as u32,
            slots as u32,
            u32::from(per_pixel),
        ],
    };
    let ring = vec![GpuParticle::default(); count * slots as usize];
    let storage = Some(bytemuck::cast_slice(&ring[..]));
    let own = if per_pixel {
        OwnGroup::with_shadow_sampler(ctx, bytemuck::bytes_of(&settings), storage)
    } else {
        OwnGroup::new(ctx, bytemuck::bytes_of(&settings), storage)
    };
    let module = ctx.shader_module()?;
    let target = super::format_of(ctx, Usage::ColorAttachment, 0)?;
    let depth = super::format_of(ctx, Usage::DepthRead, 0)?;
    let premultiplied = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    };
    let pipeline = ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(ctx.name()),
            layout: Some(&super::layout(ctx, &own)),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: Some(crate::passes::depth_state(depth, false)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some(if per_pixel {
                    "fs_per_pixel_reference"
                } else {
                    "fs_main"
                }),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target,
                    blend: Some(wgpu::BlendState {
                        color: premultiplied,
                        alpha: premultiplied,
                    }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
    Ok(Box::new(Particles {
        pipeline,
        own,
        count,
        tiles: (lighting.min_tile, lighting.max_tile),
        atlas,
        resolution: ctx.graph.resolution,
        seconds_per_frame,
        room,
    }))
}

impl Pass for Particles {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(depth) = inputs.nth(Usage::DepthRead, 0).and_then(|b| b.view()) else {
            return;
        };
        let Some(target) = inputs.nth(Usage::ColorAttachment, 0).and_then(|b| b.view()) else {
            return;
        };
        if self.count == 0 {
            return;
        }
        // The same particles and tiles the atlas pass lit this frame (particle_tiles.rs).
        let seconds = seconds_of(inputs.scene_frame, self.seconds_per_frame);
        let camera = self.room.camera(inputs.scene_frame, self.resolution);
        let (particles, _) = frame_particles(
            &self.room.scene,
            &camera,
            self.resolution,
            seconds,
            self.atlas,
            self.tiles,
        );
        let slot = inputs.frame % self.own.slots;
        let bytes: &[u8] = bytemuck::cast_slice(&particles);
        self.own.write_storage(slot * bytes.len() as u64, bytes);
        let offset = self.own.tick(inputs.frame, f64::from(seconds));
        let mut pass = super::begin_render(encoder, inputs.label, target, false, Some(depth));
        inputs.set_viewport_of(&mut pass, Usage::DepthRead, 0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.own.group, &[offset]);
        // Instance i is particle i of the frame (particles.wgsl).
        pass.draw(0..6, 0..self.count as u32);
    }
}
