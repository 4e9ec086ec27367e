//! The exercise's Vulkan pipelines: one per (kernel, attachment format), made on first use and
//! kept for the session (lavapipe compiles each with LLVM), with their layouts and, for
//! draws, one-attachment render passes.

use std::collections::HashMap;

use ash::vk;

use crate::gpu::Gpu;
use crate::kernels::{Binding, Kernel};

/// Pipelines by (kernel, attachment format), made on first use.
#[derive(Default)]
pub struct Kernels {
    pub set_layouts: HashMap<Binding, vk::DescriptorSetLayout>,
    layouts: HashMap<Binding, vk::PipelineLayout>,
    pipelines: HashMap<(Kernel, vk::Format), vk::Pipeline>,
    render_passes: HashMap<(Kernel, vk::Format), vk::RenderPass>,
    modules: Vec<vk::ShaderModule>,
}

impl Kernels {
    pub fn new() -> Kernels {
        Kernels::default()
    }

    pub fn layout(&mut self, gpu: &Gpu, binding: Binding) -> Result<vk::PipelineLayout, String> {
        if let Some(&l) = self.layouts.get(&binding) {
            return Ok(l);
        }
        let first = match binding {
            Binding::SampledImage => Some(vk::DescriptorType::SAMPLED_IMAGE),
            Binding::StorageImage => Some(vk::DescriptorType::STORAGE_IMAGE),
            Binding::StorageBuffer => Some(vk::DescriptorType::STORAGE_BUFFER),
            Binding::UniformBuffer => Some(vk::DescriptorType::UNIFORM_BUFFER),
            Binding::None => None,
        };
        let mut bindings = vec![
            vk::DescriptorSetLayoutBinding::default()
                .binding(1)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::ALL),
        ];
        if let Some(t) = first {
            bindings.push(
                vk::DescriptorSetLayoutBinding::default()
                    .binding(0)
                    .descriptor_type(t)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::ALL),
            );
        }
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::ALL)
            .size(32)];
        // SAFETY: valid create infos; destroyed in `destroy`.
        unsafe {
            let set = gpu
                .device
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                    None,
                )
                .map_err(|e| format!("cannot create a descriptor set layout: {e}"))?;
            let sets = [set];
            let layout = gpu
                .device
                .create_pipeline_layout(
                    &vk::PipelineLayoutCreateInfo::default()
                        .set_layouts(&sets)
                        .push_constant_ranges(&ranges),
                    None,
                )
                .map_err(|e| format!("cannot create a pipeline layout: {e}"))?;
            self.set_layouts.insert(binding, set);
            self.layouts.insert(binding, layout);
            Ok(layout)
        }
    }

    /// The pipeline of `kernel`, rendering to `format` for draws.
    pub fn pipeline(
        &mut self,
        gpu: &Gpu,
        kernel: Kernel,
        format: vk::Format,
    ) -> Result<(vk::Pipeline, vk::PipelineLayout), String> {
        let layout = self.layout(gpu, kernel.binding())?;
        if let Some(&p) = self.pipelines.get(&(kernel, format)) {
            return Ok((p, layout));
        }
        let words = crate::kernels::spirv(kernel)?;
        // SAFETY: SPIR-V naga validated and wrote; valid create infos.
        unsafe {
            let module = gpu
                .device
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
                .map_err(|e| format!("cannot create the shader of {kernel:?}: {e}"))?;
            self.modules.push(module);
            let pipeline = if kernel.is_compute() {
                let stage = vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::COMPUTE)
                    .module(module)
                    .name(c"main");
                let info = vk::ComputePipelineCreateInfo::default()
                    .stage(stage)
                    .layout(layout);
                gpu.device
                    .create_compute_pipelines(vk::PipelineCache::null(), &[info], None)
                    .map_err(|(_, e)| format!("cannot create the pipeline of {kernel:?}: {e}"))?[0]
            } else {
                let stages = [
                    vk::PipelineShaderStageCreateInfo::default()
                        .stage(vk::ShaderStageFlags::VERTEX)
                        .module(module)
                        .name(c"vs"),
                    vk::PipelineShaderStageCreateInfo::default()
                        .stage(vk::ShaderStageFlags::FRAGMENT)
                        .module(module)
                        .name(c"fs"),
                ];
                let colour = matches!(kernel, Kernel::ColorWrite(_));
                let render_pass = self.render_pass(gpu, kernel, format)?;
                let vertex = vk::PipelineVertexInputStateCreateInfo::default();
                let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
                    .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
                let viewport = vk::PipelineViewportStateCreateInfo::default()
                    .viewport_count(1)
                    .scissor_count(1);
                let raster = vk::PipelineRasterizationStateCreateInfo::default()
                    .polygon_mode(vk::PolygonMode::FILL)
                    .cull_mode(vk::CullModeFlags::NONE)
                    .line_width(1.0);
                let multisample = vk::PipelineMultisampleStateCreateInfo::default()
                    .rasterization_samples(vk::SampleCountFlags::TYPE_1);
                let depth = vk::PipelineDepthStencilStateCreateInfo::default()
                    .depth_test_enable(!colour)
                    .depth_write_enable(kernel == Kernel::DepthWrite)
                    .depth_compare_op(if kernel == Kernel::DepthRead {
                        vk::CompareOp::EQUAL
                    } else {
                        vk::CompareOp::ALWAYS
                    });
                let attachments = [vk::PipelineColorBlendAttachmentState::default()
                    .color_write_mask(vk::ColorComponentFlags::RGBA)];
                let blend = if colour {
                    vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments)
                } else {
                    vk::PipelineColorBlendStateCreateInfo::default()
                };
                let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
                let dynamic =
                    vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
                let info = vk::GraphicsPipelineCreateInfo::default()
                    .stages(&stages)
                    .vertex_input_state(&vertex)
                    .input_assembly_state(&assembly)
                    .viewport_state(&viewport)
                    .rasterization_state(&raster)
                    .multisample_state(&multisample)
                    .depth_stencil_state(&depth)
                    .color_blend_state(&blend)
                    .dynamic_state(&dynamic)
                    .layout(layout)
                    .render_pass(render_pass)
                    .subpass(0);
                gpu.device
                    .create_graphics_pipelines(vk::PipelineCache::null(), &[info], None)
                    .map_err(|(_, e)| format!("cannot create the pipeline of {kernel:?}: {e}"))?[0]
            };
            self.pipelines.insert((kernel, format), pipeline);
            Ok((pipeline, layout))
        }
    }

    /// The render pass of a draw kernel: one attachment whose layout is the usage's before,
    /// during and after (no implicit transition, no subpass dependency: the schedule's
    /// barriers are the only synchronisation). Classic render passes, not dynamic rendering:
    /// the installed layer's synchronization validation does not see dynamic-rendering
    /// attachment accesses.
    pub fn render_pass(
        &mut self,
        gpu: &Gpu,
        kernel: Kernel,
        format: vk::Format,
    ) -> Result<vk::RenderPass, String> {
        if let Some(&rp) = self.render_passes.get(&(kernel, format)) {
            return Ok(rp);
        }
        let (layout, load, store) = match kernel {
            Kernel::ColorWrite(_) => (
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                vk::AttachmentLoadOp::DONT_CARE,
                vk::AttachmentStoreOp::STORE,
            ),
            Kernel::DepthWrite => (
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
                vk::AttachmentLoadOp::DONT_CARE,
                vk::AttachmentStoreOp::STORE,
            ),
            // Only tested: loaded, never stored.
            _ => (
                vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL,
                vk::AttachmentLoadOp::LOAD,
                vk::AttachmentStoreOp::NONE,
            ),
        };
        let attachments = [vk::AttachmentDescription::default()
            .format(format)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(load)
            .store_op(store)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(layout)
            .final_layout(layout)];
        let reference = [vk::AttachmentReference {
            attachment: 0,
            layout,
        }];
        let subpass = if matches!(kernel, Kernel::ColorWrite(_)) {
            vk::SubpassDescription::default()
                .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
                .color_attachments(&reference)
        } else {
            vk::SubpassDescription::default()
                .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
                .depth_stencil_attachment(&reference[0])
        };
        let subpasses = [subpass];
        let info = vk::RenderPassCreateInfo::default()
            .attachments(&attachments)
            .subpasses(&subpasses);
        // SAFETY: a valid create info; destroyed in `destroy`.
        let rp = unsafe { gpu.device.create_render_pass(&info, None) }
            .map_err(|e| format!("cannot create the render pass of {kernel:?}: {e}"))?;
        self.render_passes.insert((kernel, format), rp);
        Ok(rp)
    }

    pub fn destroy(&self, gpu: &Gpu) {
        // SAFETY: the device is idle; these are this struct's own objects.
        unsafe {
            for &rp in self.render_passes.values() {
                gpu.device.destroy_render_pass(rp, None);
            }
            for &p in self.pipelines.values() {
                gpu.device.destroy_pipeline(p, None);
            }
            for &m in &self.modules {
                gpu.device.destroy_shader_module(m, None);
            }
            for &l in self.layouts.values() {
                gpu.device.destroy_pipeline_layout(l, None);
            }
            for &s in self.set_layouts.values() {
                gpu.device.destroy_descriptor_set_layout(s, None);
            }
        }
    }
}
