//! `depth_velocity`: the room's pre-Z with velocity. Reads the frame's view (uniform, written by
//! `cluster_upload`), writes depth and rg16float screen-space motion (current minus previous
//! frame, in uv units) of camera and object motion together: each moving object at this scene
//! frame's place and, for the previous position, at the previous scene frame's.

use fg_graph::desc::Usage;

use super::room::{self, RoomMesh};
use crate::decl::{KindDecl, NoParams, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

pub const DECL: KindDecl = KindDecl {
    params: <NoParams as crate::decl::Params>::specs,
    settings: None,
    signature: &[
        slot("view", Usage::Uniform),
        slot("depth", Usage::DepthWrite),
        slot("velocity", Usage::ColorAttachment),
    ],
};

struct Prez {
    pipeline: wgpu::RenderPipeline,
    mesh: RoomMesh,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    ctx.checked_params::<NoParams>()?;
    ctx.check_signature(DECL.signature)?;
    let room = room::load(ctx)?;
    let depth = super::attachment_format(ctx, Usage::DepthWrite, 0)?;
    let velocity = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let pipeline = super::pipeline::room_pipeline(
        ctx,
        ctx.name(),
        &[],
        depth,
        true,
        Some(&[Some(velocity.into())]),
    )?;
    Ok(Box::new(Prez {
        pipeline,
        mesh: room.gpu_mesh(ctx, ctx.name()),
    }))
}

impl Pass for Prez {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(depth) = inputs.nth(Usage::DepthWrite, 0).and_then(|b| b.view()) else {
            return;
        };
        let Some(velocity) = inputs.nth(Usage::ColorAttachment, 0).and_then(|b| b.view()) else {
            return;
        };
        let instances = self.mesh.prepare(inputs);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(inputs.name),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: velocity,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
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
        inputs.set_viewport_of(&mut pass, Usage::DepthWrite, 0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        self.mesh.draw(&mut pass, instances);
    }
}
