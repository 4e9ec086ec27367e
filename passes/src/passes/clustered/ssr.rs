//! `ssr`: half-resolution screen-space reflections (shaders/ssr.wgsl). Reads the view (uniform),
//! depth, normals, specular + smoothness and last frame's anti-aliased image (`taa_history`,
//! `previous: true`); writes rgba16float, alpha the confidence. On the pass's first frame the
//! history holds no image, so every confidence is 0 (the composite then uses the probes).
//! Params: `max_distance` (metres, default 12), `thickness` (metres, 0.25), `steps` (32),
//! `min_smoothness` (0.3); `mode`: "screen" (default, the march) or "reference" (a uniform
//! branch of the same shader: the same mirror ray's exact nearest hit against the scene's boxes
//! within `max_distance`, `steps` and `thickness` unused). The reference keeps a hit only where
//! the frame sees it: inside the viewport, and the depth buffer's surface at the hit's texel on
//! the plane of the face hit within `reference_tolerance` metres (default 0.02); there it fetches
//! the history and fades the confidence as the march does, elsewhere it writes the march's "no
//! hit" (confidence 0), so the composite's probe fallback takes over as it does for the march.
//! It is the reference of the march (its steps, thickness and distance), not of reflections:
//! shading hits off screen or behind occluders (with the lighting function) is not part of it;
//! the probes stand in for both. It needs the frame's scene (`inputs: (scene: ..)`, the room
//! passes' scene) for its boxes, which it binds in group 1 (binding 2) beside its settings.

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
    /// "screen" or "reference".
    mode: String,
    reference_tolerance: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            max_distance: 12.0,
            thickness: 0.25,
            steps: 32,
            min_smoothness: 0.3,
            mode: "screen".into(),
            reference_tolerance: 0.02,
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
    mode: u32,
    box_count: u32,
    reference_tolerance: f32,
}

struct Ssr {
    pipeline: wgpu::RenderPipeline,
    /// Settings without and with a valid history.
    first_frame: wgpu::BindGroup,
    later_frames: wgpu::BindGroup,
    first: Option<u64>,
    /// The reference's boxes, moving with the frame.
    boxes: super::raycast::FrameBoxes,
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
    let mode = match params.mode.as_str() {
        "screen" => 0,
        "reference" => 1,
        other => {
            return Err(ctx.error(format!(
                "mode '{other}': expected \"screen\" or \"reference\""
            )));
        }
    };
    if !(params.reference_tolerance.is_finite() && params.reference_tolerance > 0.0) {
        return Err(ctx.error("reference_tolerance must be a finite number of metres > 0"));
    }
    let boxes = super::raycast::reference_boxes(ctx, mode == 1)?;
    let box_count = boxes.count;
    let settings = |history_valid: u32| Settings {
        max_distance: params.max_distance,
        thickness: params.thickness,
        steps: params.steps,
        history_valid,
        min_smoothness: params.min_smoothness,
        mode,
        box_count,
        reference_tolerance: params.reference_tolerance,
    };
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (layout, mut groups) = super::fullscreen::settings_groups(
        ctx,
        &[
            bytemuck::bytes_of(&settings(0)),
            bytemuck::bytes_of(&settings(1)),
        ],
        Some(&boxes.buffer),
    );
    let later_frames = groups.remove(1);
    let first_frame = groups.remove(0);
    let pipeline = super::fullscreen::pipeline(ctx, Some(&layout), format.into())?;
    Ok(Box::new(Ssr {
        pipeline,
        first_frame,
        later_frames,
        first: None,
        boxes,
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
        self.boxes.update(encoder, inputs);
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            Some(settings),
            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
        );
    }
}
