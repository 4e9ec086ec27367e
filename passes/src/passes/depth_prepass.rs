//! `depth_prepass`: the scene's depth, so the forward pass shades each pixel once.

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, NoParams, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

pub const DECL: KindDecl = KindDecl {
    params: <NoParams as crate::decl::Params>::specs,
    settings: None,
    signature: &[slot("depth", Usage::DepthWrite)],
};
use crate::scene::{Scene, Vertex};

struct DepthPrepass {
    pipeline: wgpu::RenderPipeline,
    scene: Scene,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    ctx.no_params()?;
    ctx.check_signature(DECL.signature)?;
    let format = super::forward::attachment_format(ctx, Usage::DepthWrite)?;
    let pipeline = ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(ctx.name()),
            layout: Some(&super::pipeline_layout(
                ctx.device,
                ctx.name(),
                ctx.resource_layout,
                &[&ctx.scene.camera_layout],
            )),
            vertex: wgpu::VertexState {
                module: ctx.shader_module()?,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(Vertex::LAYOUT)],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(super::depth_state(format, true)),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
    Ok(Box::new(DepthPrepass {
        pipeline,
        scene: ctx.scene.clone(),
    }))
}

impl Pass for DepthPrepass {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(depth) = inputs.nth(Usage::DepthWrite, 0).and_then(|b| b.view()) else {
            return;
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(inputs.label),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        self.scene.draw(&mut pass);
    }
}
