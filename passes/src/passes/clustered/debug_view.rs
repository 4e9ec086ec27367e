//! `debug_view`: one G-buffer or intermediate texture as colour (shaders/debug_view.wgsl) into an
//! rgba8 colour attachment. Reads one sampled texture. Params: `show`, `"normals"` (default: the
//! octahedral rg16float normals as `n * 0.5 + 0.5`) or `"red"` (the first channel as grey, e.g.
//! the SSAO term; `fgc sweep` reads a technique's own output this way).

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Show { Normals = "normals", Red = "red" }
}

params! {
    struct Params {
        /// What to show: the octahedral normals as `n * 0.5 + 0.5`, or the first channel as grey.
        show: Show = Show::Normals;
    }
}

settings! {
    struct DebugSettings {
        /// 0: normals, 1: the red channel as grey.
        show: u32,
        pad: u32,
        pad2: [u32; 2],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<DebugSettings>("DebugSettings")),
    signature: &[
        slot("source", Usage::Sampled),
        slot("target", Usage::ColorAttachment),
    ],
};

struct DebugView {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let settings = DebugSettings {
        show: params.show.code(),
        pad: 0,
        pad2: [0; 2],
    };
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (layout, mut groups) =
        super::fullscreen::settings_groups(ctx, &[bytemuck::bytes_of(&settings)], None);
    let pipeline = super::fullscreen::pipeline(ctx, Some(&layout), format.into())?;
    Ok(Box::new(DebugView {
        pipeline,
        settings: groups.remove(0),
    }))
}

impl Pass for DebugView {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            Some(&self.settings),
            wgpu::LoadOp::Clear(wgpu::Color::BLACK),
        );
    }
}
