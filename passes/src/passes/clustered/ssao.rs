//! `ssao`: half-resolution hemisphere ambient occlusion (shaders/ssao.wgsl) from the frame's view
//! (uniform), depth and the G-buffer normals (sampled), into an r8unorm colour attachment (1 open,
//! 0 occluded). Params: `radius` (metres, default 1), `strength` (1.5), `samples` (8), `bias`
//! (metres, 0.02); `mode`: "screen" (default, the screen-space approximation) or "reference"
//! (a uniform branch of the same shader: `reference_rays` (default 256, 1..=4096)
//! cosine-weighted rays of `radius` metres from each pixel's world point against the scene's
//! boxes; AO is the fraction that escape, `strength`, `samples` and `bias` unused). The
//! reference needs the frame's scene (`inputs: (scene: ..)`, the room passes' scene) for its
//! boxes, which it binds in group 1 (binding 2) beside its settings.

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Mode { Screen = "screen", Reference = "reference" }
}

params! {
    struct Params {
        /// Metres.
        radius: f32 = 1.0, in [1e-6, 1e4];
        /// The occlusion's weight.
        strength: f32 = 1.5, in [0.0, 1e4];
        /// Hemisphere samples per pixel (8: the knee of docs/RESULTS.md's chart; 12 cost 27% more for the same term).
        samples: u32 = 8, in [1, 64];
        /// Metres: the depth difference below which a sample is not occluded.
        bias: f32 = 0.02, in [-1e4, 1e4];
        /// The SSAO above, or the reference ray cast against the scene's boxes.
        mode: Mode = Mode::Screen;
        /// Rays per pixel of the reference.
        reference_rays: u32 = 256, in [1, 4096];
    }
}

settings! {
    struct SsaoSettings {
        radius: f32,
        strength: f32,
        samples: u32,
        bias: f32,
        mode: u32,
        reference_rays: u32,
        box_count: u32,
        pad: u32,
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<SsaoSettings>("SsaoSettings")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("depth", Usage::Sampled),
        slot("normals", Usage::Sampled),
        slot("ao", Usage::ColorAttachment),
    ],
};

struct Ssao {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
    /// The reference's boxes, moving with the frame.
    boxes: super::raycast::FrameBoxes,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let mode = params.mode.code();
    let boxes = super::raycast::reference_boxes(ctx, mode == 1)?;
    let box_count = boxes.count;
    let settings = SsaoSettings {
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
