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
//! which production does not declare: a frame that selects it adds, after the atlas, the reads
//! cluster_offsets, cluster_items, light_data (`StorageRead`), shadow_atlas (`Sampled`) and
//! shadow_data (`StorageRead`) (tests/frames/particles_reference.ron). The reference draws the
//! particles a full atlas dropped. `max_tile`, ambient and shadows come from the
//! `particle_light_atlas` pass that writes the atlas.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use fg_graph::graph::{PassId, ResourceId};
use serde::Deserialize;

use super::OwnGroup;
use super::particle_light_atlas::{self, AtlasLighting};
use super::particle_tiles::{
    DEFAULT_MAX_TILE, GpuParticle, MIN_TILE, frame_particles, particle_count,
};
use crate::passes::clustered::room::{self, Room};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

/// `seconds_per_frame` by default.
pub const DEFAULT_SECONDS_PER_FRAME: f32 = 1.0 / 30.0;

/// The particles' time at scene frame `scene_frame` (the clock both particle passes use).
pub fn seconds_of(scene_frame: u64, seconds_per_frame: f32) -> f32 {
    (scene_frame as f64 * f64::from(seconds_per_frame)) as f32
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    /// Animation seconds per frame (independent of the camera's `inputs.seconds_per_frame`, so a
    /// test can hold the camera and still animate).
    seconds_per_frame: f32,
    /// `"atlas"` (production) or `"per_pixel"` (the reference).
    lighting: String,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            seconds_per_frame: DEFAULT_SECONDS_PER_FRAME,
            lighting: "atlas".into(),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    atlas: [f32; 4],
    ambient: [f32; 4],
    counts: [u32; 4],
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

/// The validated `seconds_per_frame` of the `particles` pass `pass`.
pub fn seconds_per_frame_of(ctx: &SetupContext<'_>, pass: PassId) -> Result<f32, SetupError> {
    let params: Params = ctx.params_of(pass)?;
    let value = params.seconds_per_frame;
    if !(value.is_finite() && (0.0..=10.0).contains(&value)) {
        let name = &ctx.graph.pass(pass).name;
        return Err(ctx.error(format!(
            "seconds_per_frame of '{name}' must be a number in [0, 10], not {value}"
        )));
    }
    Ok(value)
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::Uniform, 1)?;
    ctx.expect(Usage::DepthRead, 1)?;
    ctx.expect(Usage::ColorAttachment, 1)?;
    let per_pixel = match params.lighting.as_str() {
        "atlas" => false,
        "per_pixel" => true,
        other => {
            return Err(ctx.error(format!(
                "lighting must be \"atlas\" or \"per_pixel\", not {other:?}"
            )));
        }
    };
    // The reference's reads (module doc), declared or not at all.
    let declares_lights =
        ctx.expect(Usage::Sampled, 2).is_ok() && ctx.expect(Usage::StorageRead, 4).is_ok();
    if !declares_lights {
        ctx.expect(Usage::Sampled, 1)?;
        ctx.expect(Usage::StorageRead, 0)?;
    }
    if per_pixel && !declares_lights {
        return Err(ctx.error(
            "lighting \"per_pixel\" lights each fragment: declare, after particle_atlas, the reads cluster_offsets, cluster_items, light_data (StorageRead), shadow_atlas (Sampled), shadow_data (StorageRead)",
        ));
    }
    let seconds_per_frame = super::check_param(
        ctx,
        "seconds_per_frame",
        params.seconds_per_frame,
        0.0..=10.0,
    )?;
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
    let settings = Settings {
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
