//! `ssao`: half-resolution hemisphere ambient occlusion (shaders/ssao.wgsl) from the frame's view
//! (uniform), depth and the G-buffer normals (sampled), into an r8unorm colour attachment (1 open,
//! 0 occluded). Params: `radius` (metres, default 1), `strength` (1.5), `samples` (12), `bias`
//! (metres, 0.02).

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    radius: f32,
    strength: f32,
    samples: u32,
    bias: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            radius: 1.0,
            strength: 1.5,
            samples: 12,
            bias: 0.02,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    radius: f32,
    strength: f32,
    samples: u32,
    bias: f32,
}

struct Ssao {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::ColorAttachment, 1)?;
    if !(params.radius.is_finite() && params.radius > 0.0) {
        return Err(ctx.error("radius must be a finite number of metres > 0"));
    }
    if !(params.strength.is_finite() && params.strength >= 0.0 && params.bias.is_finite()) {
        return Err(ctx.error("strength must be finite and >= 0, bias finite"));
    }
    if !(1..=64).contains(&params.samples) {
        return Err(ctx.error(format!("samples {}: expected 1..=64", params.samples)));
    }
    let settings = Settings {
        radius: params.radius,
        strength: params.strength,
        samples: params.samples,
        bias: params.bias,
    };
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (layout, mut groups) =
        super::fullscreen::settings_groups(ctx, &[bytemuck::bytes_of(&settings)]);
    let pipeline = super::fullscreen::pipeline(ctx, Some(&layout), format.into())?;
    Ok(Box::new(Ssao {
        pipeline,
        settings: groups.remove(0),
    }))
}

impl Pass for Ssao {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            Some(&self.settings),
            wgpu::LoadOp::Clear(wgpu::Color::WHITE),
        );
    }
}
