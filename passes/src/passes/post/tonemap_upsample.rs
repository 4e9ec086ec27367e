//! `tonemap_upsample` (async compute): the anti-aliased image plus bloom through the display
//! transform `tonemap` uses (shaders/tonemap_operator.wgsl, one WGSL function for both kinds)
//! into the 8-bit target (shaders/tonemap_upsample.wgsl). Bloom is upsampled bilinearly.
//!
//! `dynamic_resolution` is accepted at 1.0 only: the passes before TAA do not render into a
//! sub-rectangle of their targets yet, so there is no scaled viewport to upsample from. A value
//! below 1 is refused rather than faked.
//!
//! Reads: the anti-aliased image and bloom (sampled); writes ldr (storage).

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, SetupContext, SetupError};

use super::super::tonemap::Operator;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    exposure: f32,
    operator: Operator,
    /// How much of the bloom texture is added to the radiance.
    bloom_strength: f32,
    /// Share of the target the frame was rendered at (1.0: all of it; the only value supported).
    dynamic_resolution: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            exposure: 1.0,
            operator: Operator::Reinhard,
            bloom_strength: 0.5,
            dynamic_resolution: 1.0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    exposure: f32,
    curve: u32,
    bloom_strength: f32,
    pad: f32,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::Sampled, 2)?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let exposure = super::check_param(ctx, "exposure", params.exposure, 0.0..=1e4)?;
    let bloom_strength =
        super::check_param(ctx, "bloom_strength", params.bloom_strength, 0.0..=100.0)?;
    if params.dynamic_resolution != 1.0 {
        return Err(ctx.error(format!(
            "dynamic_resolution {} is not supported: the passes before TAA render the whole target \
             (no scaled viewport yet), so only 1.0 is accepted",
            params.dynamic_resolution
        )));
    }
    let settings = Settings {
        exposure,
        curve: params.operator.code(),
        bloom_strength,
        pad: 0.0,
    };
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}
