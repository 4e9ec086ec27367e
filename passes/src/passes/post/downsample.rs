//! `downsample`: one level of the rough-glass blur chain (shaders/downsample.wgsl), drawn from
//! the level above with a 13-tap box-tent filter. doom.ron's glass_blur0 reads hdr and writes
//! mip 0 of `glass_chain` (half resolution); glass_blur1..3 each read mip k - 1 and write mip k.
//!
//! Reads: the source level (sampled, exactly one mip); writes the target level (colour attachment).

use fg_graph::desc::Usage;

use super::OwnGroup;
use crate::decl::{KindDecl, NoParams, SettingsDecl, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

settings! {
    struct DownsampleSettings {
        /// xy: 1 / the target level's size.
        target_texel: [f32; 4],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <NoParams as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<DownsampleSettings>("DownsampleSettings")),
    signature: &[
        slot("source", Usage::Sampled),
        slot("target", Usage::ColorAttachment),
    ],
};

struct Downsample {
    pipeline: wgpu::RenderPipeline,
    own: OwnGroup,
    /// The target level's size (its mip's, which the view does not tell).
    size: (u32, u32),
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    ctx.no_params()?;
    ctx.check_signature(DECL.signature)?;
    for access in ctx.graph.accesses_of(ctx.pass) {
        if access.mips.1 != 1 {
            return Err(ctx.error(format!(
                "a 'downsample' pass reads one mip and writes one mip; '{}' is accessed at {} mips (give `mips: (level, 1)`)",
                ctx.graph.resource(access.resource).name,
                access.mips.1
            )));
        }
    }
    let ((width, height), _) = super::texture_access(ctx, Usage::ColorAttachment, 0)?;
    let settings = DownsampleSettings {
        target_texel: [1.0 / width as f32, 1.0 / height as f32, 0.0, 0.0],
    };
    let own = OwnGroup::new(ctx, bytemuck::bytes_of(&settings), None);
    let target = super::format_of(ctx, Usage::ColorAttachment, 0)?;
    let pipeline = super::super::fullscreen_pipeline(
        ctx,
        &super::layout(ctx, &own),
        "vs_main",
        &[Some(target.into())],
    )?;
    Ok(Box::new(Downsample {
        pipeline,
        own,
        size: (width, height),
    }))
}

impl Pass for Downsample {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(target) = inputs.nth(Usage::ColorAttachment, 0).and_then(|b| b.view()) else {
            return;
        };
        let offset = self.own.tick_at(inputs, 0.0);
        let mut pass = super::begin_render(encoder, inputs.label, target, true, None);
        inputs.set_viewport(&mut pass, self.size);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.own.group, &[offset]);
        pass.draw(0..3, 0..1);
    }
}
