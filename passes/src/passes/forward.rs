//! `forward`: shades the scene with every light of the light list, depth-tested against the pre-pass.

use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;

use crate::decl::{KindDecl, SettingsDecl, params, settings, slot};
use crate::formats::texture_format;
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};
use crate::scene::{Scene, Vertex, settings_group};

params! {
    struct Params {
        /// Finite, >= 0 (linear colour): the light every surface gets besides the list's.
        ambient: (f32, f32, f32) = (0.02, 0.02, 0.03);
    }
}

settings! {
    struct Shading {
        ambient: [f32; 4],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<Shading>("Shading")),
    signature: &[
        slot("depth", Usage::DepthRead),
        slot("list", Usage::StorageRead),
        slot("hdr", Usage::ColorAttachment),
    ],
};

struct Forward {
    pipeline: wgpu::RenderPipeline,
    shading: wgpu::BindGroup,
    scene: Scene,
}

/// The wgpu format of the pass's (single) access with `usage`.
pub(super) fn attachment_format(
    ctx: &SetupContext<'_>,
    usage: Usage,
) -> Result<wgpu::TextureFormat, SetupError> {
    let access = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == usage);
    match access.map(|a| &ctx.graph.resource(a.resource).kind) {
        Some(ResourceKind::Texture(t)) => texture_format(t.format.name)
            .ok_or_else(|| ctx.error(format!("format {} is not supported", t.format.name))),
        _ => Err(ctx.error("needs a texture here")),
    }
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let depth = attachment_format(ctx, Usage::DepthRead)?;
    let colour = attachment_format(ctx, Usage::ColorAttachment)?;
    let shading = Shading {
        ambient: super::check_colour(ctx, "ambient", params.ambient)?,
    };
    let (layout, shading) = settings_group(
        ctx.device,
        &format!("{} shading", ctx.name()),
        wgpu::ShaderStages::FRAGMENT,
        bytemuck::bytes_of(&shading),
    );
    let module = ctx.shader_module()?;
    let pipeline = ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(ctx.name()),
            layout: Some(&super::pipeline_layout(
                ctx.device,
                ctx.name(),
                ctx.resource_layout,
                &[&ctx.scene.camera_layout, &layout],
            )),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(Vertex::LAYOUT)],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(super::depth_state(depth, false)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: colour,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
    Ok(Box::new(Forward {
        pipeline,
        shading,
        scene: ctx.scene.clone(),
    }))
}

impl Pass for Forward {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(depth) = inputs.nth(Usage::DepthRead, 0).and_then(|b| b.view()) else {
            return;
        };
        let Some(colour) = inputs.nth(Usage::ColorAttachment, 0).and_then(|b| b.view()) else {
            return;
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(inputs.label),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: 0.01,
                        g: 0.01,
                        b: 0.02,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: None,
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(2, &self.shading, &[]);
        self.scene.draw(&mut pass);
    }
}
