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
}

impl Default for Params {
    fn default() -> Self {
        Params {
            exposure: 1.0,
            operator: Operator::Reinhard,
            bloom_strength: 0.5,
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
    let settings = Settings {
        exposure,
        curve: params.operator.code(),
        bloom_strength,
        pad: 0.0,
    };
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}
