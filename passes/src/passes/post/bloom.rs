//! `bloom` (async compute): bright pass and Gaussian blur at the bloom target's resolution
//! (quarter resolution in doom.ron) in one dispatch (shaders/bloom.wgsl): each target texel
//! averages four soft-thresholded bilinear taps of its block of the source, and a 9x9 Gaussian
//! over workgroup memory spreads it.
//!
//! Reads: the anti-aliased image (sampled); writes bloom (storage).

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    /// Luminance above which light blooms (only the excess does).
    threshold: f32,
    /// Gaussian sigma in bloom texels, up to 2 (the kernel is 9x9: a wider one would be cut).
    sigma: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            threshold: 1.0,
            sigma: 2.0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    threshold: [f32; 4],
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::Sampled, 1)?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let threshold = super::check_param(ctx, "threshold", params.threshold, 0.0..=1e4)?;
    let sigma = super::check_param(ctx, "sigma", params.sigma, 0.1..=2.0)?;
    let settings = Settings {
        threshold: [threshold, sigma, 0.0, 0.0],
    };
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}
