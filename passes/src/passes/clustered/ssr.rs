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

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Mode { Screen = "screen", Reference = "reference" }
}

params! {
    struct Params {
        /// Metres the march goes.
        max_distance: f32 = 12.0, in [1e-6, 1e4];
        /// Metres behind a surface a step still hits it.
        thickness: f32 = 0.25, in [1e-6, 1e4];
        /// March steps.
        steps: u32 = 32, in [1, 256];
        /// Below this smoothness the probes alone reflect.
        min_smoothness: f32 = 0.3, in [0.0, 1.0];
        /// The march above, or the reference ray cast against the scene's boxes.
        mode: Mode = Mode::Screen;
        /// Metres: the reference's visibility test.
        reference_tolerance: f32 = 0.02, in [1e-6, 1e4];
    }
}

settings! {
    struct SsrSettings {
        max_distance: f32,
        thickness: f32,
        steps: u32,
        history_valid: u32,
        min_smoothness: f32,
        mode: u32,
        box_count: u32,
        reference_tolerance: f32,
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<SsrSettings>("SsrSettings")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("depth", Usage::Sampled),
        slot("normals", Usage::Sampled),
        slot("specular", Usage::Sampled),
        slot("history", Usage::Sampled),
        slot("reflections", Usage::ColorAttachment),
    ],
};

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
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let mode = params.mode.code();
    let boxes = super::raycast::reference_boxes(ctx, mode == 1)?;
    let box_count = boxes.count;
    let settings = |history_valid: u32| SsrSettings {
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
