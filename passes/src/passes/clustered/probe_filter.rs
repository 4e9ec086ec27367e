//! The probes' roughness mips (shaders/probe_filter.wgsl), filled after `probe_capture` renders
//! mip 0: either the production 2x2 box filter of each mip from the one above, or the reference,
//! Karis' split-sum GGX prefilter (N = V = R) of mip 0 into every mip, importance-sampled at a
//! fixed Hammersley sequence. Mip `m` holds roughness `m / LOD_PER_ROUGHNESS` (probes.wgsl reads
//! `lod = roughness * 3`), at most 1. Public so that a test can filter a cube it made itself.

/// probes.wgsl's `lod = roughness * 3.0`.
pub const LOD_PER_ROUGHNESS: f32 = 3.0;

/// How the mips below mip 0 are made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Filter {
    /// 2x2 box of the mip above (production).
    #[default]
    Box,
    /// GGX prefilter of mip 0 (the reference).
    Ggx,
}

impl Filter {
    /// The param's spelling: `"box"` or `"ggx"`.
    pub fn parse(name: &str) -> Option<Filter> {
        match name {
            "box" => Some(Filter::Box),
            "ggx" => Some(Filter::Ggx),
            _ => None,
        }
    }
}

/// The GGX roughness mip `mip` is filtered to.
pub fn mip_roughness(mip: u32) -> f32 {
    (mip as f32 / LOD_PER_ROUGHNESS).min(1.0)
}

crate::decl::settings! {
    /// One target mip's uniform (shaders/probe_filter.wgsl's `FilterSettings`).
    struct FilterSettings {
        mode: u32,
        samples: u32,
        roughness: f32,
        size: f32,
    }
}

/// The filter's shader: its own module, not part of `probe_capture`'s.
const SOURCE: [&str; 2] = [
    include_str!("../../../../shaders/cube_faces.wgsl"),
    include_str!("../../../../shaders/probe_filter.wgsl"),
];

/// Uniform slots are 256 bytes apart (the minimum uniform offset alignment).
const SLOT: u64 = 256;

pub struct ProbeFilter {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    filter: Filter,
    samples: u32,
}

impl ProbeFilter {
    /// A filter into `format` targets; `samples` is used by [`Filter::Ggx`] only.
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        filter: Filter,
        samples: u32,
    ) -> Result<ProbeFilter, String> {
        let source = SOURCE.concat();
        // Handed to wgpu as naga IR, like every kind's shader (WGSL source would carry an
        // OpSource the Vulkan validation layer does not know).
        let checked = crate::shader::check_shader("probe_filter.wgsl", &source)?;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("probe_filter"),
            source: wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(checked.module)),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty,
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("probe_filter"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                ),
                entry(
                    1,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(
                    2,
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                ),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("probe_filter"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("probe_filter"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        Ok(ProbeFilter {
            pipeline,
            layout,
            sampler: super::linear_sampler(device, "probe_filter"),
            filter,
            samples,
        })
    }

    /// Records mips `1..mips` of layers `0..layers` of `texture` from its mip 0.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        mips: u32,
        layers: u32,
    ) {
        use wgpu::util::DeviceExt;
        if mips < 2 || layers == 0 {
            return;
        }
        let mut slots = vec![0u8; (SLOT * u64::from(mips)) as usize];
        for mip in 1..mips {
            let settings = FilterSettings {
                mode: u32::from(self.filter == Filter::Ggx),
                samples: self.samples,
                roughness: mip_roughness(mip),
                size: (texture.width() >> mip).max(1) as f32,
            };
            let start = (SLOT * u64::from(mip)) as usize;
            slots[start..start + std::mem::size_of::<FilterSettings>()]
                .copy_from_slice(bytemuck::bytes_of(&settings));
        }
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe_filter settings"),
            contents: &slots,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        for mip in 1..mips {
            // The box reads the mip above, GGX always mip 0.
            let base = if self.filter == Filter::Ggx {
                0
            } else {
                mip - 1
            };
            let source = texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("probe_filter source"),
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                base_mip_level: base,
                mip_level_count: Some(1),
                ..Default::default()
            });
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("probe_filter"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&source),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &uniforms,
                            offset: SLOT * u64::from(mip),
                            size: wgpu::BufferSize::new(
                                std::mem::size_of::<FilterSettings>() as u64
                            ),
                        }),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&self.sampler),
                    },
                ],
            });
            for layer in 0..layers {
                let target = super::layer_view(texture, mip, layer);
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("probe mips"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &group, &[]);
                pass.draw(0..3, layer..layer + 1); // the instance is the layer
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_uniform_matches_its_wgsl_struct() {
        let checked = crate::shader::check_shader("probe_filter.wgsl", &SOURCE.concat()).unwrap();
        let decl = crate::decl::SettingsDecl::of::<FilterSettings>("FilterSettings");
        assert_eq!(crate::decl::check_layout(&checked.module, &decl), Ok(()));
    }
}
