//! What the deferred passes (`ssao`, `ssr`, `deferred_composite`, `debug_view`) share: one
//! fullscreen triangle (`vs_fullscreen` of shaders/fullscreen.wgsl) into the pass's one colour
//! attachment, group 0 the graph's resources, group 1 a settings uniform and a linear sampler.

use wgpu::util::DeviceExt;

use crate::registry::{PassInputs, SetupContext, SetupError};

/// A fullscreen pipeline into `target`; `settings` is group 1's layout (None: no group 1).
pub(super) fn pipeline(
    ctx: &SetupContext<'_>,
    settings: Option<&wgpu::BindGroupLayout>,
    target: wgpu::ColorTargetState,
) -> Result<wgpu::RenderPipeline, SetupError> {
    let own: Vec<&wgpu::BindGroupLayout> = settings.into_iter().collect();
    super::super::fullscreen_pipeline(
        ctx,
        &super::layout(ctx, &own),
        "vs_fullscreen",
        &[Some(target)],
    )
}

/// Group 1's layout and one bind group per settings variant: a uniform and a linear sampler,
/// then, for the passes with a ray-cast reference (`ssao`, `ssr`), the scene's boxes at binding 2.
pub(super) fn settings_groups(
    ctx: &SetupContext<'_>,
    variants: &[&[u8]],
    boxes: Option<&wgpu::Buffer>,
) -> (wgpu::BindGroupLayout, Vec<wgpu::BindGroup>) {
    let mut entries = super::uniform_sampler_entries(false, true);
    if boxes.is_some() {
        entries.push(super::raycast::storage_entry(2));
    }
    let layout = ctx
        .device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(ctx.name()),
            entries: &entries,
        });
    let sampler = super::linear_sampler(ctx.device, ctx.name());
    let groups = variants
        .iter()
        .map(|bytes| {
            let buffer = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(ctx.name()),
                    contents: bytes,
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let mut entries = vec![
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ];
            if let Some(boxes) = boxes {
                entries.push(wgpu::BindGroupEntry {
                    binding: 2,
                    resource: boxes.as_entire_binding(),
                });
            }
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(ctx.name()),
                layout: &layout,
                entries: &entries,
            })
        })
        .collect();
    (layout, groups)
}

/// Draws the triangle into the pass's first colour attachment, cleared or loaded.
pub(super) fn draw(
    encoder: &mut wgpu::CommandEncoder,
    inputs: &PassInputs<'_>,
    pipeline: &wgpu::RenderPipeline,
    settings: Option<&wgpu::BindGroup>,
    load: wgpu::LoadOp<wgpu::Color>,
) {
    let Some(target) = inputs
        .nth(fg_graph::desc::Usage::ColorAttachment, 0)
        .and_then(|b| b.view())
    else {
        return;
    };
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(inputs.label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    inputs.set_viewport_of(&mut pass, fg_graph::desc::Usage::ColorAttachment, 0);
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, inputs.bind_group, &[]);
    if let Some(settings) = settings {
        pass.set_bind_group(1, settings, &[]);
    }
    pass.draw(0..3, 0..1);
}
