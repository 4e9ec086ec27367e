//! The render pipeline every room pass builds: the room's vertices and instances (room.rs), back faces culled,
//! `vs_main`/`fs_main` of the kind's shader, group 0 the graph's resources.

use crate::registry::{SetupContext, SetupError};

/// A room pipeline labelled `label` (its layout is labelled with the pass's name), depth-testing
/// against `depth` as [`super::super::depth_state`] does; `targets: None` is a depth-only
/// pipeline (no fragment stage).
pub(super) fn room_pipeline(
    ctx: &SetupContext<'_>,
    label: &str,
    own: &[&wgpu::BindGroupLayout],
    depth: wgpu::TextureFormat,
    depth_write: bool,
    targets: Option<&[Option<wgpu::ColorTargetState>]>,
) -> Result<wgpu::RenderPipeline, SetupError> {
    let module = ctx.shader_module()?;
    Ok(ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&super::layout(ctx, own)),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(super::room::RoomVertex::LAYOUT),
                    Some(super::room::RoomInstance::LAYOUT),
                ],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: Some(wgpu::Face::Back),
                ..Default::default()
            },
            depth_stencil: Some(super::super::depth_state(depth, depth_write)),
            multisample: Default::default(),
            fragment: targets.map(|targets| wgpu::FragmentState {
                module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        }))
}
