//! `particle_light_atlas`: the talk's decoupled particle lighting (shaders/particle_light_atlas.wgsl).
//! Each emitter of the scene owns a `tile_size` x `tile_size` tile of the atlas (default 32;
//! rgba16float; the talk's 4k atlas is R11G11B10); every texel is lit once per frame at its world
//! point by the same light walk as the surfaces (`particle_light`, shaders/particle_lighting.wgsl,
//! through `direct_light`, shaders/cluster_lights.wgsl), so particle lighting costs the same at
//! any screen resolution. `particles` reads the tiles, and takes the tile size, `ambient` and
//! `shadows` from this pass (its per-pixel reference lights like the atlas).
//!
//! Params: `scene`; `ambient` (default (0.03, 0.03, 0.035)); `shadows` (default true);
//! `tile_size` (texels per side of an emitter's tile, default 32, 8..=1024: the knob the sweep
//! charts the atlas's error against).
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
    /// Texels per side of an emitter's tile.
    tile_size: u32,
}

/// What `particles` takes from the atlas pass: its tile size, ambient and shadows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtlasLighting {
    pub tile_size: u32,
    pub ambient: [f32; 3],
    pub shadows: bool,
}

/// The bicubic read keeps 2 texels inside the tile (particles.wgsl): fewer than 8 leaves no
/// interior; more than 1024 fills the largest atlas with one tile.
const TILE_SIZES: std::ops::RangeInclusive<u32> = 8..=1024;

/// The validated lighting params of the `particle_light_atlas` pass `pass`.
pub fn lighting_of(
    ctx: &SetupContext<'_>,
    pass: fg_graph::graph::PassId,
) -> Result<AtlasLighting, SetupError> {
    let params: Params = ctx.params_of(pass)?;
    let name = &ctx.graph.pass(pass).name;
    if !TILE_SIZES.contains(&params.tile_size) {
        return Err(ctx.error(format!(
            "tile_size of '{name}' must be in {}..={}, not {}",
            TILE_SIZES.start(),
            TILE_SIZES.end(),
            params.tile_size
        )));
    }
    let (r, g, b) = params.ambient;
    for (label, value) in [("ambient.r", r), ("ambient.g", g), ("ambient.b", b)] {
        if !(value.is_finite() && (0.0..=1e4).contains(&value)) {
            return Err(ctx.error(format!(
                "{label} of '{name}' must be a number in [0, 10000], not {value}"
            )));
        }
    }
    Ok(AtlasLighting {
        tile_size: params.tile_size,
        ambient: [r, g, b],
        shadows: params.shadows,
    })
}

impl Default for Params {
    fn default() -> Self {
        Params {
            scene: SceneParams::default(),
            ambient: (0.03, 0.03, 0.035),
            shadows: true,
            tile_size: TILE_SIZE,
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
    tile_size: u32,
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
    let (r, g, b) = params.ambient;
    for (name, value) in [("ambient.r", r), ("ambient.g", g), ("ambient.b", b)] {
        super::check_param(ctx, name, value, 0.0..=1e4)?;
    }
    let tile_size = lighting_of(ctx, ctx.pass)?.tile_size;
    let emitters = gpu_emitters(&room.scene, atlas, tile_size).map_err(|e| ctx.error(e))?;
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
        tile_size,
        _room: room,
    }))
}

impl Pass for ParticleLightAtlas {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        if self.emitters == 0 {
            return;
        }
        let offset = self.own.tick(inputs.frame, 0.0);
        let groups = self.tile_size.div_ceil(8);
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
