//! `ssao`: half-resolution hemisphere ambient occlusion (shaders/ssao.wgsl) from the frame's view
//! (uniform), depth and the G-buffer normals (sampled), into an r8unorm colour attachment (1 open,
//! 0 occluded). Params: `radius` (metres, default 1), `strength` (1.5), `samples` (12), `bias`
//! (metres, 0.02); `mode`: "screen" (default, the screen-space approximation) or "reference"
//! (a uniform branch of the same shader: `reference_rays` (default 256, 1..=4096)
//! cosine-weighted rays of `radius` metres from each pixel's world point against the scene's
//! boxes; AO is the fraction that escape, `strength`, `samples` and `bias` unused). The
//! reference needs the frame's scene (`inputs: (scene: ..)`, the room passes' scene) for its
//! boxes, which it binds in group 1 (binding 2) beside its settings.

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
    /// "screen" or "reference".
    mode: String,
    reference_rays: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            radius: 1.0,
            strength: 1.5,
            // The knee of the samples chart (docs/RESULTS.md): 12 cost 27% more for the same term.
            samples: 8,
            bias: 0.02,
            mode: "screen".into(),
            reference_rays: 256,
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
    mode: u32,
    reference_rays: u32,
    box_count: u32,
    pad: u32,
}

struct Ssao {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
    /// The reference's boxes, moving with the frame.
    boxes: super::raycast::FrameBoxes,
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
    let mode = match params.mode.as_str() {
        "screen" => 0,
        "reference" => 1,
        other => {
            return Err(ctx.error(format!(
                "mode '{other}': expected \"screen\" or \"reference\""
            )));
        }
    };
    if !(1..=4096).contains(&params.reference_rays) {
        return Err(ctx.error(format!(
            "reference_rays {}: expected 1..=4096",
            params.reference_rays
        )));
    }
    let boxes = super::raycast::reference_boxes(ctx, mode == 1)?;
    let box_count = boxes.count;
    let settings = Settings {
        radius: params.radius,
        strength: params.strength,
        samples: params.samples,
        bias: params.bias,
        mode,
        reference_rays: params.reference_rays,
        box_count,
        pad: 0,
    };
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (layout, mut groups) = super::fullscreen::settings_groups(
        ctx,
        &[bytemuck::bytes_of(&settings)],
        Some(&boxes.buffer),
    );
    let settings = groups.remove(0);
    let pipeline = super::fullscreen::pipeline(ctx, Some(&layout), format.into())?;
    Ok(Box::new(Ssao {
        pipeline,
        settings,
        boxes,
    }))
}

impl Pass for Ssao {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        self.boxes.update(encoder, inputs);
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            Some(&self.settings),
            wgpu::LoadOp::Clear(wgpu::Color::WHITE),
        );
    }
}
