//! `particle_light_atlas`: the talk's decoupled particle lighting (shaders/particle_light_atlas.wgsl).
//! Every smoke particle the frame draws owns a tile of the atlas (rgba16float; the talk's 4k atlas
//! is R11G11B10), 8, 16 or 32 texels a side from its billboard's width on screen this frame, up to
//! `max_tile` (particle_tiles.rs: the allocation, a pure function of the frame that `particles`
//! computes too). Every texel is lit once per frame at its point of the particle's own billboard
//! by the same light walk as the surfaces (`particle_light`, shaders/particle_lighting.wgsl,
//! through `direct_light`, shaders/cluster_lights.wgsl), the function the per-pixel reference
//! lights each fragment by. `particles` reads the tiles bicubically, and takes `max_tile`,
//! `ambient` and `shadows` from this pass; this pass takes the particles' clock
//! (`seconds_per_frame`) from the `particles` pass that samples the atlas.
//!
//! Draws the frame's scene (`inputs`). Params: `ambient` (default (0.03, 0.03, 0.035)); `shadows` (default true);
//! `max_tile` (the largest tile, texels a side: 8, 16, 32 or 64, default 32; the knob the sweep
//! charts the atlas's error against: 8 gives every particle 8x8); `fixed_tile` (default none:
//! sized by coverage as above; 8, 16, 32 or 64: every particle that tile whatever its size on
//! screen, in place of `max_tile`: the fixed settings the sweep charts the rule against). When
//! the atlas cannot hold every tile, the particles smallest on screen get smaller tiles, then are
//! dropped; each frame's sizes, lowered and dropped counts are in
//! [`super::particle_tiles::take_stats`].
//!
//! Reads: view (uniform), cluster offsets, cluster items, light data (storage), the shadow atlas
//! (sampled) and its records (storage); writes the atlas (storage). Shadows are the opaque
//! pass's PCF lookup, through the records the `shadow_atlas` pass writes.

use std::sync::Arc;

use fg_graph::desc::Usage;

use super::OwnGroup;
use super::particle_tiles::{
    self, DEFAULT_MAX_TILE, GpuParticle, MAX_TILES, MIN_TILE, frame_particles, particle_count,
};
use crate::decl::{KindDecl, ParamValue, SettingsDecl, params, settings, slot};
use crate::passes::clustered::room::{self, Room};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

params! {
    struct Params {
        /// Light from everything but the clustered lights (the probes are not read here).
        ambient: (f32, f32, f32) = (0.03, 0.03, 0.035), in [(0.0, 0.0, 0.0), (1e4, 1e4, 1e4)];
        /// Sample the shadow atlas (off: every light reaches every card point).
        shadows: bool = true;
        /// The largest tile a particle gets, texels a side (8 gives every particle 8x8; the knob the sweep charts against the per-pixel reference).
        max_tile: MaxTile = MaxTile(DEFAULT_MAX_TILE);
        /// Every particle this tile, whatever its coverage (unset: by coverage up to `max_tile`; the sweep's fixed sizes).
        fixed_tile: Option<MaxTile> = None;
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<AtlasSettings>("AtlasSettings")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("cluster_offsets", Usage::StorageRead),
        slot("cluster_items", Usage::StorageRead),
        slot("light_data", Usage::StorageRead),
        slot("shadow_atlas", Usage::Sampled),
        slot("shadow_casters", Usage::StorageRead),
        slot("particle_atlas", Usage::StorageWrite),
    ],
};

/// `max_tile`: one of [`MAX_TILES`], anything else refused at its line.
#[derive(Clone, Copy, Debug, PartialEq)]
struct MaxTile(u32);

impl<'de> serde::Deserialize<'de> for MaxTile {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let tile = u32::deserialize(deserializer)?;
        if MAX_TILES.contains(&tile) {
            Ok(MaxTile(tile))
        } else {
            Err(serde::de::Error::custom(format!(
                "{tile}: expected {}",
                MaxTile::choices()
            )))
        }
    }
}

impl MaxTile {
    fn choices() -> String {
        let all: Vec<String> = MAX_TILES.iter().map(u32::to_string).collect();
        let (last, rest) = all.split_last().expect("MAX_TILES is not empty");
        format!("{} or {last}", rest.join(", "))
    }
}

impl ParamValue for MaxTile {
    fn type_name() -> String {
        "u32".into()
    }
    fn render(&self) -> String {
        self.0.to_string()
    }
    fn valid() -> Option<String> {
        Some(MaxTile::choices())
    }
}

/// What `particles` takes from the atlas pass: its largest tile, ambient and shadows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtlasLighting {
    pub max_tile: u32,
    /// The smallest tile: `MIN_TILE`, or the fixed tile (then `max_tile` too).
    pub min_tile: u32,
    pub ambient: [f32; 3],
    pub shadows: bool,
}

/// The validated lighting params of the `particle_light_atlas` pass `pass` (errors point at it).
pub fn lighting_of(
    ctx: &SetupContext<'_>,
    pass: fg_graph::graph::PassId,
) -> Result<AtlasLighting, SetupError> {
    let params: Params = ctx.checked_params_of(pass)?;
    let (r, g, b) = params.ambient;
    Ok(AtlasLighting {
        max_tile: params.fixed_tile.unwrap_or(params.max_tile).0,
        min_tile: params.fixed_tile.map_or(MIN_TILE, |tile| tile.0),
        ambient: [r, g, b],
        shadows: params.shadows,
    })
}

/// An atlas must hold at least one tile of `max_tile`.
pub fn check_atlas(atlas: (u32, u32), max_tile: u32) -> Result<(), String> {
    if atlas.0 < max_tile || atlas.1 < max_tile {
        return Err(format!(
            "the particle atlas ({}x{}) is smaller than one tile of max_tile {max_tile}",
            atlas.0, atlas.1
        ));
    }
    Ok(())
}

/// The most workgroups a dispatch dimension may have (WebGPU's default limit).
const MAX_GROUPS: u32 = 65535;

settings! {
    struct AtlasSettings {
        /// rgb: ambient.
        ambient: [f32; 4],
        /// x: particles a frame; y: shadows; z: frames in the ring; w: 8x8 blocks a tile side.
        counts: [u32; 4],
    }
}

struct ParticleLightAtlas {
    pipeline: wgpu::ComputePipeline,
    own: OwnGroup,
    count: usize,
    max_tile: u32,
    min_tile: u32,
    atlas: (u32, u32),
    resolution: (u32, u32),
    seconds_per_frame: f32,
    room: Arc<Room>,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let lighting = lighting_of(ctx, ctx.pass)?;
    ctx.check_signature(DECL.signature)?;
    let room = room::load(ctx)?;
    let (atlas, _) = super::texture_access(ctx, Usage::StorageWrite, 0)?;
    let AtlasLighting {
        max_tile, min_tile, ..
    } = lighting;
    check_atlas(atlas, max_tile).map_err(|e| ctx.error(e))?;
    let atlas_resource = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::StorageWrite)
        .map(|a| a.resource)
        .expect("checked above");
    let seconds_per_frame = match super::particles::reader_of(ctx, atlas_resource) {
        Some(pass) => super::particles::seconds_per_frame_of(ctx, pass)?,
        None => super::particles::DEFAULT_SECONDS_PER_FRAME,
    };
    let count = particle_count(&room.scene);
    let slots = super::ring_slots(ctx);
    let [r, g, b] = lighting.ambient;
    let settings = AtlasSettings {
        ambient: [r, g, b, 0.0],
        counts: [
            count as u32,
            u32::from(lighting.shadows),
            slots as u32,
            max_tile.div_ceil(8),
        ],
    };
    let ring = vec![GpuParticle::default(); count * slots as usize];
    let own = OwnGroup::with_shadow_sampler(
        ctx,
        bytemuck::bytes_of(&settings),
        Some(bytemuck::cast_slice(&ring)),
    );
    let pipeline = super::compute_pipeline(ctx, &own)?;
    Ok(Box::new(ParticleLightAtlas {
        pipeline,
        own,
        count,
        max_tile,
        min_tile,
        atlas,
        resolution: ctx.graph.resolution,
        seconds_per_frame,
        room,
    }))
}

impl Pass for ParticleLightAtlas {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        if self.count == 0 {
            return;
        }
        let seconds = super::particles::seconds_of(inputs.scene_frame, self.seconds_per_frame);
        let camera = self.room.camera(inputs.scene_frame, self.resolution);
        let (particles, mut stats) = frame_particles(
            &self.room.scene,
            &camera,
            self.resolution,
            seconds,
            self.atlas,
            (self.min_tile, self.max_tile),
        );
        let slot = inputs.frame % self.own.slots;
        let bytes: &[u8] = bytemuck::cast_slice(&particles);
        self.own.write_storage(slot * bytes.len() as u64, bytes);
        stats.frame = inputs.frame;
        particle_tiles::record_stats(stats);
        let offset = self.own.tick(inputs.frame, f64::from(seconds));
        // particle_light_atlas.wgsl: x the 8x8 blocks of a tile, y + z * 65535 the particle.
        let blocks = self.max_tile.div_ceil(8);
        let count = self.count as u32;
        let (rows, layers) = (count.min(MAX_GROUPS), count.div_ceil(MAX_GROUPS));
        super::dispatch(
            encoder,
            inputs,
            &self.pipeline,
            &self.own,
            offset,
            (blocks * blocks, rows, layers),
        );
    }
}
