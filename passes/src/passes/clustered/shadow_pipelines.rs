//! The shadow atlas's GPU objects (shadow_atlas.rs records with them): the static tiles' texture,
//! the pipelines that clear a tile and copy a static tile into the atlas, the depth-only render
//! pass, and the comparison sampler of the one PCF lookup.

use crate::registry::{SetupContext, SetupError};

/// The static level's depth texture of `size` (the atlas's, or 1 x 1 without the cache), with
/// the layout and bind group `fs_restore` reads it through.
pub(super) fn static_tiles(
    ctx: &SetupContext<'_>,
    format: wgpu::TextureFormat,
    statics_size: (u32, u32),
) -> (wgpu::TextureView, wgpu::BindGroupLayout, wgpu::BindGroup) {
    let statics = ctx
        .device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(&format!("{} static tiles", ctx.name())),
            size: wgpu::Extent3d {
                width: statics_size.0,
                height: statics_size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default());
    let statics_layout = ctx
        .device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(ctx.name()),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    // Read with textureLoad as a float: GL has no textureLoad of depth.
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
    let statics_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(ctx.name()),
        layout: &statics_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(&statics),
        }],
    });
    (statics, statics_layout, statics_group)
}

/// A render pass into the depth texture `view` alone.
pub(super) fn depth_pass<'a>(
    label: &'a str,
    view: &'a wgpu::TextureView,
    load: wgpu::LoadOp<f32>,
) -> wgpu::RenderPassDescriptor<'a> {
    wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    }
}

/// A triangle over the viewport's tile, its depth compared Always: `fragment: None` resets the
/// tile to the far plane (`vs_clear`'s depth 1), `Some("fs_restore")` copies the static tile
/// under it into the atlas.
pub(super) fn tile_pipeline(
    ctx: &SetupContext<'_>,
    what: &str,
    layouts: &[&wgpu::BindGroupLayout],
    format: wgpu::TextureFormat,
    fragment: Option<&str>,
) -> Result<wgpu::RenderPipeline, SetupError> {
    let module = ctx.shader_module()?;
    let mut depth = super::super::depth_state(format, true);
    depth.depth_compare = Some(wgpu::CompareFunction::Always);
    Ok(ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(&format!("{} {what}", ctx.name())),
            layout: Some(&super::layout(ctx, layouts)),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_clear"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: Some(depth),
            multisample: Default::default(),
            fragment: fragment.map(|entry| wgpu::FragmentState {
                module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                targets: &[],
            }),
            multiview_mask: None,
            cache: None,
        }))
}

/// The sampler of the one PCF lookup (shaders/shadows.wgsl): bilinear depth comparisons.
pub(crate) fn comparison_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("shadow comparison"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        compare: Some(wgpu::CompareFunction::LessEqual),
        ..Default::default()
    })
}
