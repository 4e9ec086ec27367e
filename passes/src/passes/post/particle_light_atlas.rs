//! `particle_light_atlas`: the talk's decoupled particle lighting (shaders/particle_light_atlas.wgsl).
//! Each emitter of the scene owns a 32x32 tile of the atlas (rgba16float; the talk's 4k atlas is
//! R11G11B10); every texel is lit once per frame at its world point by the same light walk as
//! the surfaces (`direct_light`, shaders/cluster_lights.wgsl), so particle lighting costs the
//! same at any screen resolution. `particles` reads the tiles.
//!
//! Reads: view (uniform), cluster offsets, cluster items, light data (storage), the shadow atlas
//! (sampled) and its records (storage); writes the atlas (storage). Shadows are the opaque
//! pass's PCF lookup, through the records the `shadow_atlas` pass writes.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use super::OwnGroup;
use super::particles::{TILE_SIZE, gpu_emitters};
use crate::passes::clustered::room::{self, Room, SceneParams};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    scene: SceneParams,
    /// Light from everything but the clustered lights (the probes are not read here).
    ambient: (f32, f32, f32),
    /// Sample the shadow atlas (off: every light reaches every card point).
    shadows: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            scene: SceneParams::default(),
            ambient: (0.03, 0.03, 0.035),
            shadows: true,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    ambient: [f32; 4],
    counts: [u32; 4],
}

struct ParticleLightAtlas {
    pipeline: wgpu::ComputePipeline,
    own: OwnGroup,
    emitters: u32,
    _room: Arc<Room>,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::Uniform, 1)?;
    ctx.expect(Usage::StorageRead, 4)?;
    ctx.expect(Usage::Sampled, 1)?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let room = room::load(ctx, &params.scene)?;
    let (atlas, _) = super::texture_access(ctx, Usage::StorageWrite, 0)?;
    let emitters = gpu_emitters(&room.scene, atlas).map_err(|e| ctx.error(e))?;
    let (r, g, b) = params.ambient;
    for (name, value) in [("ambient.r", r), ("ambient.g", g), ("ambient.b", b)] {
        super::check_param(ctx, name, value, 0.0..=1e4)?;
    }
    let settings = Settings {
        ambient: [r, g, b, 0.0],
        counts: [emitters.len() as u32, u32::from(params.shadows), 0, 0],
    };
    let own = OwnGroup::with_shadow_sampler(
        ctx,
        bytemuck::bytes_of(&settings),
        Some(bytemuck::cast_slice(&emitters)),
    );
    let pipeline = super::compute_pipeline(ctx, &own)?;
    Ok(Box::new(ParticleLightAtlas {
        pipeline,
        own,
        emitters: emitters.len() as u32,
        _room: room,
    }))
}

impl Pass for ParticleLightAtlas {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        if self.emitters == 0 {
            return;
        }
        let offset = self.own.tick(inputs.frame, 0.0);
        let groups = TILE_SIZE.div_ceil(8);
        super::dispatch(
            encoder,
            inputs,
            &self.pipeline,
            &self.own,
            offset,
            (groups, groups, self.emitters),
        );
    }
}
