//! `particles`: the scene's particle emitters as camera-facing billboards blended into the HDR
//! L-buffer (shaders/particles.wgsl), depth-tested against pre-Z without writing. Smoke is lit from
//! its emitter's tile of the particle atlas (`particle_light_atlas`, read through a bicubic
//! kernel) and covers what is behind it (premultiplied alpha); embers are emissive and only add. Every particle is a function of
//! its emitter, its index and the time `frame * seconds_per_frame`: deterministic, no state.
//!
//! Reads: the view (uniform), the particle atlas (sampled), depth (depth read); writes hdr
//! (colour attachment, loaded: the pass blends over what opaque and composite left).
//!
//! Params: `scene`, `seconds_per_frame`; `lighting`: `"atlas"` (default, production: smoke
//! reads its tile) or `"per_pixel"` (the reference: every smoke fragment lit at its own world
//! point by `particle_light`, the function the atlas texels are lit by, with the atlas pass's
//! `ambient` and `shadows`). The reference binds the cluster lists, lights and shadow atlas,
//! which production does not declare: a frame that selects it adds, after the atlas, the reads
//! cluster_offsets, cluster_items, light_data (`StorageRead`), shadow_atlas (`Sampled`) and
//! shadow_data (`StorageRead`) (tests/frames/particles_reference.ron). The tile size, ambient and
//! shadows come from the `particle_light_atlas` pass that writes the atlas.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use fg_graph::graph::PassId;
use fg_scene::{EmitterKind, MAX_PARTICLES_PER_EMITTER, Scene};
use serde::Deserialize;

use super::OwnGroup;
use super::particle_light_atlas::{self, AtlasLighting};
use crate::passes::clustered::room::{self, Room, SceneParams};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

/// Texels per side of an emitter's atlas tile by default (`particle_light_atlas`'s `tile_size`;
/// the talk's adaptive 8..32 is not modelled: every emitter gets the same).
pub const TILE_SIZE: u32 = 32;

/// The WGSL `Emitter` (shaders/particle_common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuEmitter {
    origin: [f32; 4],
    colour: [f32; 4],
    motion: [f32; 4],
    bounds: [f32; 4],
    tile: [u32; 4],
}

/// The scene's emitters as the shaders read them, tile `k` (`tile` texels a side) of an atlas
/// `atlas.0` wide. An error when the atlas has no room for every emitter's tile.
pub fn gpu_emitters(
    scene: &Scene,
    atlas: (u32, u32),
    tile: u32,
) -> Result<Vec<GpuEmitter>, String> {
    let tile = tile.max(1);
    let per_row = atlas.0 / tile;
    let rows = atlas.1 / tile;
    let room_for = per_row as usize * rows as usize;
    if scene.emitters.len() > room_for {
        return Err(format!(
            "the particle atlas ({}x{}) holds {room_for} tiles of {tile}x{tile}, the scene has {} emitters",
            atlas.0,
            atlas.1,
            scene.emitters.len()
        ));
    }
    Ok(scene
        .emitters
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let (centre, radius) = e.bounds();
            let kind = match e.kind {
                EmitterKind::Smoke => 0.0,
                EmitterKind::Embers => 1.0,
            };
            let k = k as u32;
            GpuEmitter {
                origin: e.position.extend(e.spread).to_array(),
                colour: e.colour.extend(e.size).to_array(),
                motion: [e.rise, e.lifetime, kind, e.count as f32],
                bounds: centre.extend(radius).to_array(),
                tile: [(k % per_row) * tile, (k / per_row) * tile, tile, 0],
            }
        })
        .collect())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    scene: SceneParams,
    /// Animation seconds per frame (independent of the camera's `scene.seconds_per_frame`, so a
    /// test can hold the camera and still animate).
    seconds_per_frame: f32,
    /// `"atlas"` (production) or `"per_pixel"` (the reference).
    lighting: String,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            scene: SceneParams::default(),
            seconds_per_frame: 1.0 / 30.0,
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
    counts: Vec<u32>,
    seconds_per_frame: f32,
    _room: Arc<Room>,
}

/// The `particle_light_atlas` pass that writes `atlas` (None when no pass of that kind does).
fn atlas_writer(ctx: &SetupContext<'_>, atlas: fg_graph::graph::ResourceId) -> Option<PassId> {
    (0..ctx.graph.passes.len() as u32)
        .map(PassId)
        .find(|&pass| {
            ctx.graph.pass(pass).kind == "particle_light_atlas"
                && ctx
                    .graph
                    .accesses_of(pass)
                    .iter()
                    .any(|a| a.resource == atlas && a.usage == Usage::StorageWrite)
        })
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
    let room = room::load(ctx, &params.scene)?;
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
            tile_size: TILE_SIZE,
            ambient: [0.03, 0.03, 0.035],
            shadows: true,
        },
    };
    let emitters =
        gpu_emitters(&room.scene, atlas, lighting.tile_size).map_err(|e| ctx.error(e))?;
    let [r, g, b] = lighting.ambient;
    let settings = Settings {
        atlas: [atlas.0 as f32, atlas.1 as f32, 0.0, 0.0],
        ambient: [r, g, b, 0.0],
        counts: [u32::from(lighting.shadows), 0, 0, 0],
    };
    let storage = Some(bytemuck::cast_slice(&emitters[..]));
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
    let counts = room
        .scene
        .emitters
        .iter()
        .map(|e| e.count.min(MAX_PARTICLES_PER_EMITTER))
        .collect();
    Ok(Box::new(Particles {
        pipeline,
        own,
        counts,
        seconds_per_frame,
        _room: room,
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
        let seconds = inputs.scene_frame as f64 * f64::from(self.seconds_per_frame);
        let offset = self.own.tick(inputs.frame, seconds);
        let mut pass = super::begin_render(encoder, inputs.label, target, false, Some(depth));
        inputs.set_viewport_of(&mut pass, Usage::DepthRead, 0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.own.group, &[offset]);
        for (k, count) in self.counts.iter().enumerate() {
            // Instance `emitter * MAX + i` is particle i of the emitter (particles.wgsl).
            let first = k as u32 * MAX_PARTICLES_PER_EMITTER;
            pass.draw(0..6, first..first + count);
        }
    }
}
