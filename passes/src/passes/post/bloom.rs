//! `bloom` (async compute): bright pass and Gaussian blur at the bloom target's resolution
//! (quarter resolution in doom.ron) in one dispatch (shaders/bloom.wgsl): each target texel
//! averages four soft-thresholded bilinear taps of its block of the source, and a 9x9 Gaussian
//! over workgroup memory spreads it.
//!
//! `mode: "reference"` is what that chain approximates: the full-resolution Gaussian over every
//! source pixel's own bright pass, of the width the chain gives in source pixels. The chain's
//! spread, per axis, is the sum of three variances, f = 1 / `chain_resolution` being the chain's
//! texel in source pixels: the 9-tap Gaussian cut at 4 texels (f^2 times its discrete variance,
//! a little under `sigma`^2), the f x f block the four taps average ((f^2 - 1) / 12) and
//! tonemap_upsample's bilinear fetch (a tent f wide: f^2 / 6). doom.ron's defaults give 7.67
//! source pixels. The reference is evaluated at the target's texel centres, so it is the
//! full-resolution reference when the frame declares `bloom` at the source's size
//! (`size: Relative(1.0)`; tonemap_upsample then reads it 1:1); at the chain's quarter size it
//! is the same Gaussian sampled there, and the upsample widens it by another tent. It is summed
//! separably (the shader's `reference`), exactly the square window's sum.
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
    /// "chain" (the quarter-resolution blur) or "reference" (the full-resolution Gaussian).
    mode: String,
    /// The chain's bloom size relative to its source, which sets the reference's width.
    chain_resolution: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            threshold: 1.0,
            sigma: 2.0,
            mode: "chain".into(),
            chain_resolution: 0.25,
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
    let chain_resolution =
        super::check_param(ctx, "chain_resolution", params.chain_resolution, 0.01..=1.0)?;
    let reference = match params.mode.as_str() {
        "chain" => 0.0,
        "reference" => 1.0,
        other => {
            return Err(ctx.error(format!(
                "mode '{other}': expected \"chain\" or \"reference\""
            )));
        }
    };
    let reference_sigma = chain_sigma(sigma, 1.0 / chain_resolution);
    // (8 sigma + 1)^2 reads a texel: a kernel past this would stall the GPU for seconds.
    let radius = (4.0 * reference_sigma).ceil();
    if reference != 0.0 && radius > MAX_REFERENCE_RADIUS {
        return Err(ctx.error(format!(
            "mode 'reference': the chain's width at chain_resolution {chain_resolution} and sigma \
             {sigma} needs a kernel of radius {radius} source pixels, over the {MAX_REFERENCE_RADIUS} \
             the reference reads"
        )));
    }
    let settings = Settings {
        threshold: [threshold, sigma, reference_sigma, reference],
    };
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}

/// The widest reference kernel (source pixels from the centre).
const MAX_REFERENCE_RADIUS: f32 = 128.0;

/// The chain's spread in source pixels (standard deviation per axis) for `sigma` in bloom texels
/// and bloom texels `scale` source pixels wide: the cut Gaussian, the block average and the
/// bilinear upsample, their variances added.
pub fn chain_sigma(sigma: f32, scale: f32) -> f32 {
    let (sigma, f) = (f64::from(sigma), f64::from(scale));
    let weight = |x: f64| (-x * x / (2.0 * sigma * sigma)).exp();
    let taps = -4..=4;
    let total: f64 = taps.clone().map(|x| weight(f64::from(x))).sum();
    let cut: f64 = taps
        .map(|x| f64::from(x * x) * weight(f64::from(x)))
        .sum::<f64>()
        / total;
    (f * f * cut + (f * f - 1.0) / 12.0 + f * f / 6.0).sqrt() as f32
}
