//! `tonemap_upsample` (async compute): the anti-aliased image plus bloom through the display
//! transform `tonemap` uses (shaders/tonemap_operator.wgsl, one WGSL function for both kinds)
//! into the 8-bit target (shaders/tonemap_upsample.wgsl). Bloom is upsampled bilinearly.
//!
//! Dynamic resolution is no param here: the scale is the executor's, per frame
//! (`ExecOptions::scale`, `fgc run --scale`), and the upsample from the rendered rectangle is
//! TAA's (also on the compute queue), whose history is full size. So this pass reads a full-size
//! source 1:1 at any scale.
//!
//! Reads: the anti-aliased image and bloom (sampled); writes ldr (storage).

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, params, settings, slot};
use crate::registry::{Pass, SetupContext, SetupError};

use super::super::tonemap::Operator;

params! {
    struct Params {
        /// Multiplies the radiance before the curve (as `tonemap`).
        exposure: f32 = 1.0, in [0.0, 1e4];
        /// Reinhard, or the ACES fit (as `tonemap`).
        operator: Operator = Operator::Reinhard;
        /// How much of the bloom texture is added to the radiance.
        bloom_strength: f32 = 0.5, in [0.0, 100.0];
    }
}

settings! {
    struct TonemapSettings {
        exposure: f32,
        curve: u32,
        bloom_strength: f32,
        pad: f32,
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<TonemapSettings>("TonemapSettings")),
    signature: &[
        slot("source", Usage::Sampled),
        slot("bloom", Usage::Sampled),
        slot("ldr", Usage::StorageWrite),
    ],
};

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let settings = TonemapSettings {
        exposure: params.exposure,
        curve: params.operator.code(),
        bloom_strength: params.bloom_strength,
        pad: 0.0,
    };
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}
