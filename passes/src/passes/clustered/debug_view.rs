//! `debug_view`: the G-buffer's world normals as colour (n * 0.5 + 0.5, shaders/debug_view.wgsl)
//! into an rgba8 colour attachment. Reads one sampled texture, the octahedral rg16float normals.

use fg_graph::desc::Usage;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

struct DebugView {
    pipeline: wgpu::RenderPipeline,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    ctx.no_params()?;
    ctx.expect(Usage::ColorAttachment, 1)?;
    ctx.expect(Usage::Sampled, 1)?;
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let pipeline = super::fullscreen::pipeline(ctx, None, format.into())?;
    Ok(Box::new(DebugView { pipeline }))
}

impl Pass for DebugView {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            None,
            wgpu::LoadOp::Clear(wgpu::Color::BLACK),
        );
    }
}
