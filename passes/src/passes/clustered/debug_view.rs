//! `debug_view`: one G-buffer or intermediate texture as colour (shaders/debug_view.wgsl) into an
//! rgba8 colour attachment. Reads one sampled texture. Params: `show`, `"normals"` (default: the
//! octahedral rg16float normals as `n * 0.5 + 0.5`) or `"red"` (the first channel as grey, e.g.
//! the SSAO term; `fgc sweep` reads a technique's own output this way).

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    show: String,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            show: "normals".into(),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    /// 0: normals, 1: the red channel as grey.
    show: u32,
    pad: [u32; 3],
}

struct DebugView {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::ColorAttachment, 1)?;
    ctx.expect(Usage::Sampled, 1)?;
    let show = match params.show.as_str() {
        "normals" => 0,
        "red" => 1,
        other => {
            return Err(ctx.error(format!("show '{other}': expected \"normals\" or \"red\"")));
        }
    };
    let settings = Settings { show, pad: [0; 3] };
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
