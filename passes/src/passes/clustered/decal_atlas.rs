//! `decal_atlas`: generates the decal atlas (shaders/decal_atlas.wgsl) into its Persistent
//! texture on the pass's first frame: layer 0 albedo + coverage, layer 1 normal / specular /
//! smoothness, every mip rendered from the pattern itself (prefiltered). Later frames record nothing.

use fg_graph::desc::Usage;
use wgpu::util::DeviceExt;

use crate::decl::{KindDecl, SettingsDecl, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

params! {
    struct Params {
        /// Render on the pass's first recorded frame only (the atlas is Persistent); `false` renders every frame.
        once: bool = true;
    }
}

settings! {
    /// One mip's uniform (each at a 256-byte offset of one buffer).
    struct AtlasMip {
        /// 1 / (mip width), 1 / (mip height).
        texel: [f32; 2],
        pad: [f32; 2],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<AtlasMip>("AtlasMip")),
    signature: &[slot("atlas", Usage::ColorAttachment)],
};

struct Atlas {
    pipeline: wgpu::RenderPipeline,
    group: wgpu::BindGroup,
    mips: u32,
    once: bool,
    done: bool,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (mips, layers) = super::texture_shape(ctx, Usage::ColorAttachment, 0)?;
    if layers != 2 {
        return Err(ctx.error(format!(
            "the decal atlas needs 2 layers (albedo, normal/specular), it has {layers}"
        )));
    }
    let access = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::ColorAttachment)
        .expect("checked above");
    let (width, height) = match &ctx.graph.resource(access.resource).kind {
        fg_graph::graph::ResourceKind::Texture(t) => (t.width, t.height),
        _ => return Err(ctx.error("the atlas is a texture")),
    };
    let mut uniforms = vec![0u8; 256 * mips as usize];
    for mip in 0..mips {
        let w = (width >> mip).max(1) as f32;
        let h = (height >> mip).max(1) as f32;
        let values = AtlasMip {
            texel: [1.0 / w, 1.0 / h],
            pad: [0.0; 2],
        };
        let start = 256 * mip as usize;
        uniforms[start..start + 16].copy_from_slice(bytemuck::bytes_of(&values));
    }
    let buffer = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(ctx.name()),
            contents: &uniforms,
            usage: wgpu::BufferUsages::UNIFORM,
        });
    let group_layout = super::uniform_sampler_layout(ctx.device, ctx.name(), true, false);
    let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(ctx.name()),
        layout: &group_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &buffer,
                offset: 0,
                size: wgpu::BufferSize::new(16),
            }),
        }],
    });
    let pipeline = super::super::fullscreen_pipeline(
        ctx,
        &super::layout(ctx, &[&group_layout]),
        "vs_main",
        &[Some(format.into()), Some(format.into())],
    )?;
    Ok(Box::new(Atlas {
        pipeline,
        group,
        mips,
        once: params.once,
        done: false,
    }))
}

impl Pass for Atlas {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        if self.once && self.done {
            return;
        }
        let Some(texture) = inputs
            .nth(Usage::ColorAttachment, 0)
            .and_then(|b| b.texture())
        else {
            return;
        };
        for mip in 0..self.mips {
            let views = [
                super::layer_view(texture, mip, 0),
                super::layer_view(texture, mip, 1),
            ];
            let attachments: Vec<_> = views
                .iter()
                .map(|view| {
                    Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })
                })
                .collect();
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(inputs.name),
                color_attachments: &attachments,
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(1, &self.group, &[256 * mip]);
            pass.draw(0..3, 0..1);
        }
        self.done = true;
    }
}
