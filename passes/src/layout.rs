//! `@group(0)`'s layout from a checked shader and the pass's declared accesses.

use fg_graph::graph::{Graph, Pass, ResourceKind};

use crate::binding_check::{bindable, binding_targets};
use crate::decl::KindDecl;
use crate::formats::texture_format;
use crate::shader::{BindingType, CheckedShader};

/// The layout of the graph resources a pass's shader binds; `None` when it binds none.
/// Call only after the binding check passed for the pass.
pub fn resource_layout(
    device: &wgpu::Device,
    graph: &Graph,
    pass: &Pass,
    decl: Option<&KindDecl>,
    shader: &CheckedShader,
) -> Option<wgpu::BindGroupLayout> {
    if shader.bindings.is_empty() {
        return None;
    }
    let accesses: Vec<_> = graph.accesses[pass.access_range()]
        .iter()
        .filter(|a| bindable(a.usage))
        .collect();
    let usages: Vec<_> = accesses.iter().map(|a| a.usage).collect();
    let targets = binding_targets(decl, &usages, &shader.bindings);
    let entries: Vec<wgpu::BindGroupLayoutEntry> = shader
        .bindings
        .iter()
        .zip(targets)
        .filter_map(|(binding, target)| {
            let access = accesses[target?];
            let resource = graph.resource(access.resource);
            let texture = match &resource.kind {
                ResourceKind::Texture(t) => Some(t),
                ResourceKind::Buffer { .. } => None,
            };
            let format = texture.and_then(|t| texture_format(t.format.name));
            let view_dimension = match texture {
                Some(t) if t.layers > 1 => wgpu::TextureViewDimension::D2Array,
                _ => wgpu::TextureViewDimension::D2,
            };
            let ty = match &binding.ty {
                BindingType::SampledTexture { depth, .. } => wgpu::BindingType::Texture {
                    sample_type: if *depth {
                        wgpu::TextureSampleType::Depth
                    } else {
                        let filterable = format
                            .and_then(|f| f.sample_type(None, Some(device.features())))
                            .is_some_and(|s| {
                                matches!(s, wgpu::TextureSampleType::Float { filterable: true })
                            });
                        wgpu::TextureSampleType::Float { filterable }
                    },
                    view_dimension,
                    multisampled: false,
                },
                BindingType::StorageTexture { read, write, .. } => {
                    wgpu::BindingType::StorageTexture {
                        access: match (read, write) {
                            (true, true) => wgpu::StorageTextureAccess::ReadWrite,
                            (true, false) => wgpu::StorageTextureAccess::ReadOnly,
                            _ => wgpu::StorageTextureAccess::WriteOnly,
                        },
                        format: format?,
                        view_dimension,
                    }
                }
                BindingType::UniformBuffer => wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                BindingType::StorageBuffer { read_only } => wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage {
                        read_only: *read_only,
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                BindingType::Other(_) => return None,
            };
            let writable = matches!(
                binding.ty,
                BindingType::StorageBuffer { read_only: false }
                    | BindingType::StorageTexture { write: true, .. }
            );
            let visibility = if writable {
                shader.stages - wgpu::ShaderStages::VERTEX
            } else {
                shader.stages
            };
            Some(wgpu::BindGroupLayoutEntry {
                binding: binding.binding,
                visibility,
                ty,
                count: None,
            })
        })
        .collect();
    Some(
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("{} resources", pass.name)),
            entries: &entries,
        }),
    )
}
