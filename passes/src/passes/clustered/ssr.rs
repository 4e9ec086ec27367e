//! `ssr`: half-resolution screen-space reflections (shaders/ssr.wgsl). Reads the view (uniform),
//! depth, normals, specular + smoothness and last frame's anti-aliased image (`taa_history`,
//! `previous: true`); writes rgba16float, alpha the confidence. On the pass's first frame the
//! history holds no image, so every confidence is 0 (the composite then uses the probes).
//! Params: `max_distance` (metres), `thickness` (metres), `steps`, `min_smoothness`.

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    max_distance: f32,
    thickness: f32,
    steps: u32,
    min_smoothness: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            max_distance: 12.0,
            thickness: 0.25,
            steps: 32,
            min_smoothness: 0.3,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    max_distance: f32,
    thickness: f32,
    steps: u32,
    history_valid: u32,
    min_smoothness: f32,
    pad: [f32; 3],
}

struct Ssr {
    pipeline: wgpu::RenderPipeline,
    /// Settings without and with a valid history.
    first_frame: wgpu::BindGroup,
    later_frames: wgpu::BindGroup,
    first: Option<u64>,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::ColorAttachment, 1)?;
    let finite_positive = |x: f32| x.is_finite() && x > 0.0;
    if !finite_positive(params.max_distance) || !finite_positive(params.thickness) {
        return Err(ctx.error("max_distance and thickness must be finite numbers of metres > 0"));
    }
    if !(1..=256).contains(&params.steps) {
        return Err(ctx.error(format!("steps {}: expected 1..=256", params.steps)));
    }
    if !(0.0..=1.0).contains(&params.min_smoothness) {
        return Err(ctx.error("min_smoothness must be in 0..=1"));
    }
    let settings = |history_valid: u32| Settings {
        max_distance: params.max_distance,
        thickness: params.thickness,
        steps: params.steps,
        history_valid,
        min_smoothness: params.min_smoothness,
        pad: [0.0; 3],
    };
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (layout, mut groups) = super::fullscreen::settings_groups(
        ctx,
        &[
            bytemuck::bytes_of(&settings(0)),
            bytemuck::bytes_of(&settings(1)),
        ],
    );
    let pipeline = super::fullscreen::pipeline(ctx, Some(&layout), format.into())?;
    let later_frames = groups.pop().expect("two settings variants");
    let first_frame = groups.pop().expect("two settings variants");
    Ok(Box::new(Ssr {
        pipeline,
        first_frame,
        later_frames,
        first: None,
    }))
}

impl Pass for Ssr {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let first = *self.first.get_or_insert(inputs.frame);
        let settings = if inputs.frame == first {
            &self.first_frame
        } else {
            &self.later_frames
        };
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            Some(settings),
            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
        );
    }
}
