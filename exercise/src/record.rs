//! Recording: each planned submission's barriers as one `vkCmdPipelineBarrier2`, then each
//! declared access by its kernel (`kernels.rs`): compute dispatches, draws, copies. Nothing
//! else touches a schedule resource; the only barrier added is the final one that makes the
//! checksum and readback buffers (the exercise's own) visible to the host.

use ash::vk;
use fg_graph::desc::Usage;

use crate::gpu::Gpu;
use crate::kernels::{Binding, Kernel, Params};
use crate::memory::{HostBuffer, Resources};
use crate::pattern;
pub use crate::pipelines::Kernels;
use crate::plan::{Class, Op, Plan, Shape};

/// A copy read back to the CPU: folded into its slot after the run.
pub struct Readback {
    pub slot: usize,
    pub offset: usize,
    pub bytes: usize,
    pub texel: Option<(pattern::Codec, usize, (u32, u32), u32)>,
}

/// Everything recording needs besides the command buffer.
pub struct Recorder<'a> {
    pub gpu: &'a Gpu,
    pub plan: &'a Plan,
    pub resources: &'a Resources,
    pub kernels: &'a mut Kernels,
    pub sums: &'a HostBuffer,
    pub readback: &'a HostBuffer,
    pub staging: &'a mut HostBuffer,
    pub readbacks: Vec<Readback>,
    pub views: Vec<vk::ImageView>,
    pub pools: Vec<vk::DescriptorPool>,
    pub framebuffers: Vec<vk::Framebuffer>,
    readback_cursor: usize,
    staging_cursor: usize,
}

fn align(x: usize) -> usize {
    x.div_ceil(16) * 16
}

/// Bytes of readback and staging space a plan needs (copies out and copies in).
pub fn host_bytes(plan: &Plan) -> (u64, u64) {
    let (mut out, mut into) = (0usize, 0usize);
    for s in &plan.submissions {
        for op in &s.ops {
            let inst = &plan.instances[op.instance];
            let bytes: usize = subresources(op)
                .map(|(m, _)| match &inst.shape {
                    Shape::Texture { format, .. } => {
                        let (w, h) = inst.shape.extent(m);
                        align((w * h * format.texel_bytes) as usize)
                    }
                    Shape::Buffer { bytes } => align(*bytes as usize),
                })
                .sum();
            match op.usage {
                Usage::CopySrc | Usage::Present => out += bytes,
                Usage::CopyDst => into += bytes,
                _ => {}
            }
        }
    }
    (out as u64, into as u64)
}

fn subresources(op: &Op) -> impl Iterator<Item = (u32, u32)> + Clone + use<> {
    let (mips, layers) = (op.mips, op.layers);
    (mips.0..mips.0 + mips.1)
        .flat_map(move |m| (layers.0..layers.0 + layers.1).map(move |l| (m, l)))
}

impl<'a> Recorder<'a> {
    pub fn new(
        gpu: &'a Gpu,
        plan: &'a Plan,
        resources: &'a Resources,
        kernels: &'a mut Kernels,
        sums: &'a HostBuffer,
        readback: &'a HostBuffer,
        staging: &'a mut HostBuffer,
    ) -> Recorder<'a> {
        Recorder {
            gpu,
            plan,
            resources,
            kernels,
            sums,
            readback,
            staging,
            readbacks: Vec::new(),
            views: Vec::new(),
            pools: Vec::new(),
            framebuffers: Vec::new(),
            readback_cursor: 0,
            staging_cursor: 0,
        }
    }

    /// Records submission `s`: its barriers, then its accesses, inside a debug label.
    pub fn submission(&mut self, cb: vk::CommandBuffer, s: usize) -> Result<(), String> {
        let sub = &self.plan.submissions[s];
        let d = &self.gpu.device;
        let label = std::ffi::CString::new(format!("{}@{} (submission {s})", sub.pass, sub.frame))
            .unwrap_or_default();
        let mut images = Vec::new();
        let mut buffers = Vec::new();
        for b in &sub.barriers {
            let inst = &self.plan.instances[b.instance];
            match &inst.shape {
                Shape::Texture { format, .. } => images.push(
                    vk::ImageMemoryBarrier2::default()
                        .src_stage_mask(b.src.stages)
                        .src_access_mask(b.src.access)
                        .dst_stage_mask(b.dst.stages)
                        .dst_access_mask(b.dst.access)
                        .old_layout(b.src.layout)
                        .new_layout(b.dst.layout)
                        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                        .image(self.resources.images[b.instance])
                        .subresource_range(range(format.class, b.mips, b.layers)),
                ),
                Shape::Buffer { .. } => buffers.push(
                    vk::BufferMemoryBarrier2::default()
                        .src_stage_mask(b.src.stages)
                        .src_access_mask(b.src.access)
                        .dst_stage_mask(b.dst.stages)
                        .dst_access_mask(b.dst.access)
                        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                        .buffer(self.resources.buffers[b.instance])
                        .size(vk::WHOLE_SIZE),
                ),
            }
        }
        // SAFETY: a command buffer in the recording state; live objects of this device.
        unsafe {
            self.gpu.names.cmd_begin_debug_utils_label(
                cb,
                &vk::DebugUtilsLabelEXT::default().label_name(&label),
            );
            if !images.is_empty() || !buffers.is_empty() {
                let dep = vk::DependencyInfo::default()
                    .image_memory_barriers(&images)
                    .buffer_memory_barriers(&buffers);
                d.cmd_pipeline_barrier2(cb, &dep);
            }
        }
        for op in sub.ops.clone() {
            self.op(cb, s, &op)?;
        }
        // SAFETY: as above.
        unsafe { self.gpu.names.cmd_end_debug_utils_label(cb) };
        Ok(())
    }

    fn view(
        &mut self,
        s: usize,
        op: &Op,
        (mip, layer): (u32, u32),
    ) -> Result<vk::ImageView, String> {
        let inst = &self.plan.instances[op.instance];
        let Shape::Texture { format, .. } = &inst.shape else {
            return Err("a view of a buffer".into());
        };
        let info = vk::ImageViewCreateInfo::default()
            .image(self.resources.images[op.instance])
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format.vk)
            .subresource_range(range(format.class, (mip, 1), (layer, 1)));
        // SAFETY: a view of a live image within its sub-resources; destroyed with the run.
        let view = unsafe { self.gpu.device.create_image_view(&info, None) }
            .map_err(|e| format!("cannot create a view of {}: {e}", inst.id))?;
        let sub = &self.plan.submissions[s];
        let usage = fg_graph::graph::usage_name(op.usage);
        self.gpu.name(
            view,
            &format!(
                "{} mip {mip} layer {layer}, {usage} by {}@{}",
                inst.id, sub.pass, sub.frame
            ),
        );
        self.views.push(view);
        Ok(view)
    }

    fn op(&mut self, cb: vk::CommandBuffer, s: usize, op: &Op) -> Result<(), String> {
        let inst = self.plan.instances[op.instance].clone();
        let sub_seed = self.plan.submissions[s].seed;
        let slot = op.read.unwrap_or(0) as u32;
        let d = self.gpu.device.clone();
        let scope = crate::usage::scope(op.usage);
        match (&inst.shape, op.usage) {
            (Shape::Texture { format, .. }, Usage::CopySrc | Usage::Present) => {
                for (m, l) in subresources(op) {
                    let (w, h) = inst.shape.extent(m);
                    let bytes = (w * h * format.texel_bytes) as usize;
                    let region = copy_region(format.class, self.readback_cursor, (m, l), (w, h));
                    // SAFETY: recording state; the region lies in the readback buffer.
                    unsafe {
                        d.cmd_copy_image_to_buffer(
                            cb,
                            self.resources.images[op.instance],
                            scope.layout,
                            self.readback.buffer,
                            &[region],
                        );
                    }
                    self.readbacks.push(Readback {
                        slot: slot as usize,
                        offset: self.readback_cursor,
                        bytes,
                        texel: Some((format.codec, format.texel_bytes as usize, (m, l), w)),
                    });
                    self.readback_cursor += align(bytes);
                }
            }
            (Shape::Texture { format, .. }, Usage::CopyDst) => {
                for (m, l) in subresources(op) {
                    let (w, h) = inst.shape.extent(m);
                    let data = pattern::encode_texels(
                        format.codec,
                        format.texel_bytes as usize,
                        sub_seed,
                        (m, l),
                        (w, h),
                    );
                    let at = self.staging_cursor;
                    self.staging.bytes_mut()[at..at + data.len()].copy_from_slice(&data);
                    let region = copy_region(format.class, at, (m, l), (w, h));
                    // SAFETY: as above, from the staging buffer.
                    unsafe {
                        d.cmd_copy_buffer_to_image(
                            cb,
                            self.staging.buffer,
                            self.resources.images[op.instance],
                            scope.layout,
                            &[region],
                        );
                    }
                    self.staging_cursor += align(data.len());
                }
            }
            (Shape::Buffer { bytes }, Usage::CopySrc | Usage::Present) => {
                let region = vk::BufferCopy {
                    src_offset: 0,
                    dst_offset: self.readback_cursor as u64,
                    size: *bytes,
                };
                // SAFETY: as above.
                unsafe {
                    d.cmd_copy_buffer(
                        cb,
                        self.resources.buffers[op.instance],
                        self.readback.buffer,
                        &[region],
                    )
                };
                self.readbacks.push(Readback {
                    slot: slot as usize,
                    offset: self.readback_cursor,
                    bytes: *bytes as usize,
                    texel: None,
                });
                self.readback_cursor += align(*bytes as usize);
            }
            (Shape::Buffer { bytes }, Usage::CopyDst) => {
                let at = self.staging_cursor;
                let words = (*bytes / 4) as u32;
                for (i, chunk) in self.staging.bytes_mut()[at..at + *bytes as usize]
                    .chunks_exact_mut(4)
                    .enumerate()
                {
                    chunk.copy_from_slice(&pattern::buffer_word(sub_seed, i as u32).to_le_bytes());
                }
                debug_assert_eq!(words as usize * 4, *bytes as usize);
                let region = vk::BufferCopy {
                    src_offset: at as u64,
                    dst_offset: 0,
                    size: *bytes,
                };
                // SAFETY: as above.
                unsafe {
                    d.cmd_copy_buffer(
                        cb,
                        self.staging.buffer,
                        self.resources.buffers[op.instance],
                        &[region],
                    )
                };
                self.staging_cursor += align(*bytes as usize);
            }
            (Shape::Buffer { bytes }, usage) => {
                let words = (*bytes / 4) as u32;
                let buffer = self.resources.buffers[op.instance];
                let kernel = match usage {
                    Usage::StorageRead => Kernel::BufferRead,
                    Usage::StorageWrite => Kernel::BufferWrite,
                    Usage::StorageReadWrite => Kernel::BufferReadWrite,
                    Usage::Uniform => Kernel::UniformRead(0),
                    other => return Err(format!("{}: no buffer kernel for {other:?}", inst.id)),
                };
                // Uniform blocks are read in chunks the device can bind.
                let chunk = if usage == Usage::Uniform {
                    (self.gpu.limits.max_uniform_buffer_range.min(65536) / 16 * 4).max(4)
                } else {
                    words.max(1)
                };
                let mut base = 0;
                while base < words {
                    let n = chunk.min(words - base);
                    let kernel = if usage == Usage::Uniform {
                        Kernel::UniformRead(n / 4)
                    } else {
                        kernel
                    };
                    let params = Params {
                        seed: sub_seed,
                        width: base + n,
                        slot,
                        base,
                        ..Params::default()
                    };
                    let info = [vk::DescriptorBufferInfo {
                        buffer,
                        offset: base as u64 * 4,
                        range: n as u64 * 4,
                    }];
                    self.dispatch_buffer(cb, kernel, &info, params, n)?;
                    base += n;
                }
            }
            (Shape::Texture { format, .. }, usage) => {
                let kernel = texture_kernel(usage, format.class, format.name).ok_or_else(|| {
                    format!(
                        "{}: no texture kernel for {usage:?} on {}",
                        inst.id, format.name
                    )
                })?;
                for (m, l) in subresources(op) {
                    let (w, h) = inst.shape.extent(m);
                    let view = self.view(s, op, (m, l))?;
                    let params = Params {
                        seed: sub_seed,
                        mip: m,
                        layer: l,
                        width: w,
                        height: h,
                        slot,
                        ..Params::default()
                    };
                    let image = [vk::DescriptorImageInfo {
                        sampler: vk::Sampler::null(),
                        image_view: view,
                        image_layout: scope.layout,
                    }];
                    if kernel.is_compute() {
                        let (_, layout) =
                            self.bind(cb, kernel, vk::Format::UNDEFINED, None, Some(&image))?;
                        // SAFETY: as above.
                        unsafe {
                            d.cmd_push_constants(
                                cb,
                                layout,
                                vk::ShaderStageFlags::ALL,
                                0,
                                &params.bytes(),
                            );
                            d.cmd_dispatch(cb, w.div_ceil(8), h.div_ceil(8), 1);
                        }
                    } else {
                        self.draw(cb, kernel, format.vk, view, (w, h), params, scope.layout)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Dispatches a buffer kernel over `n` words (rows of at most 65535 workgroups).
    pub fn dispatch_buffer(
        &mut self,
        cb: vk::CommandBuffer,
        kernel: Kernel,
        info: &[vk::DescriptorBufferInfo],
        params: Params,
        n: u32,
    ) -> Result<(), String> {
        let (_, layout) = self.bind(cb, kernel, vk::Format::UNDEFINED, Some(info), None)?;
        let groups = n.div_ceil(64).max(1);
        let x = groups.min(65535);
        // SAFETY: recording state, pipeline and descriptors bound.
        unsafe {
            let d = &self.gpu.device;
            d.cmd_push_constants(cb, layout, vk::ShaderStageFlags::ALL, 0, &params.bytes());
            d.cmd_dispatch(cb, x, groups.div_ceil(x), 1);
        }
        Ok(())
    }

    /// A descriptor set of `binding`'s layout, from the run's pools (a new pool when one is
    /// full). Plain sets, not push descriptors: the installed layer's synchronization
    /// validation does not see accesses through push descriptors.
    fn descriptor_set(&mut self, binding: Binding) -> Result<vk::DescriptorSet, String> {
        let set_layout = [self.kernels.set_layouts[&binding]];
        let d = &self.gpu.device;
        for attempt in 0..2 {
            if let Some(&pool) = self.pools.last() {
                let info = vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&set_layout);
                // SAFETY: a live pool and layout.
                match unsafe { d.allocate_descriptor_sets(&info) } {
                    Ok(sets) => return Ok(sets[0]),
                    Err(e) if attempt == 1 => {
                        return Err(format!("cannot allocate a descriptor set: {e}"));
                    }
                    Err(_) => {}
                }
            }
            let sizes = [
                vk::DescriptorType::SAMPLED_IMAGE,
                vk::DescriptorType::STORAGE_IMAGE,
                vk::DescriptorType::UNIFORM_BUFFER,
                vk::DescriptorType::STORAGE_BUFFER,
            ]
            .map(|ty| vk::DescriptorPoolSize {
                ty,
                descriptor_count: 512,
            });
            let info = vk::DescriptorPoolCreateInfo::default()
                .max_sets(256)
                .pool_sizes(&sizes);
            // SAFETY: a valid create info; destroyed with the run.
            let pool = unsafe { d.create_descriptor_pool(&info, None) }
                .map_err(|e| format!("cannot create a descriptor pool: {e}"))?;
            self.pools.push(pool);
        }
        Err("cannot allocate a descriptor set".into())
    }

    /// Binds `kernel`'s pipeline and its descriptors (binding 0, and the checksums).
    fn bind(
        &mut self,
        cb: vk::CommandBuffer,
        kernel: Kernel,
        format: vk::Format,
        buffer: Option<&[vk::DescriptorBufferInfo]>,
        image: Option<&[vk::DescriptorImageInfo]>,
    ) -> Result<(vk::Pipeline, vk::PipelineLayout), String> {
        let (pipeline, layout) = self.kernels.pipeline(self.gpu, kernel, format)?;
        let set = self.descriptor_set(kernel.binding())?;
        let point = if kernel.is_compute() {
            vk::PipelineBindPoint::COMPUTE
        } else {
            vk::PipelineBindPoint::GRAPHICS
        };
        let sums = [vk::DescriptorBufferInfo {
            buffer: self.sums.buffer,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }];
        let mut writes = vec![
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(1)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .buffer_info(&sums),
        ];
        let kind = match kernel.binding() {
            Binding::SampledImage => vk::DescriptorType::SAMPLED_IMAGE,
            Binding::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
            Binding::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
            Binding::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
            Binding::None => vk::DescriptorType::STORAGE_BUFFER,
        };
        if let Some(info) = buffer {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(0)
                    .descriptor_type(kind)
                    .buffer_info(info),
            );
        }
        if let Some(info) = image {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(0)
                    .descriptor_type(kind)
                    .image_info(info),
            );
        }
        // SAFETY: recording state; descriptors of live objects.
        unsafe {
            self.gpu.device.cmd_bind_pipeline(cb, point, pipeline);
            self.gpu.device.update_descriptor_sets(&writes, &[]);
            self.gpu
                .device
                .cmd_bind_descriptor_sets(cb, point, layout, 0, &[set], &[]);
        }
        Ok((pipeline, layout))
    }

    #[allow(clippy::too_many_arguments)]
    fn draw(
        &mut self,
        cb: vk::CommandBuffer,
        kernel: Kernel,
        format: vk::Format,
        view: vk::ImageView,
        (w, h): (u32, u32),
        params: Params,
        layout_of_view: vk::ImageLayout,
    ) -> Result<(), String> {
        let (_, layout) = self.bind(cb, kernel, format, None, None)?;
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: vk::Extent2D {
                width: w,
                height: h,
            },
        };
        let reading = kernel == Kernel::DepthRead;
        let render_pass = self.kernels.render_pass(self.gpu, kernel, format)?;
        let views = [view];
        let fb_info = vk::FramebufferCreateInfo::default()
            .render_pass(render_pass)
            .attachments(&views)
            .width(w)
            .height(h)
            .layers(1);
        // SAFETY: a view of this format and extent; destroyed with the run.
        let framebuffer = unsafe { self.gpu.device.create_framebuffer(&fb_info, None) }
            .map_err(|e| format!("cannot create a framebuffer: {e}"))?;
        self.framebuffers.push(framebuffer);
        let _ = layout_of_view;
        let info = vk::RenderPassBeginInfo::default()
            .render_pass(render_pass)
            .framebuffer(framebuffer)
            .render_area(area);
        let d = &self.gpu.device;
        // SAFETY: recording state; the pipeline renders to this attachment's format.
        unsafe {
            d.cmd_begin_render_pass(cb, &info, vk::SubpassContents::INLINE);
            d.cmd_set_viewport(
                cb,
                0,
                &[vk::Viewport {
                    x: 0.0,
                    y: 0.0,
                    width: w as f32,
                    height: h as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                }],
            );
            d.cmd_set_scissor(cb, 0, &[area]);
            let levels = if reading { 0..16 } else { 0..1 };
            for level in levels {
                let p = Params { level, ..params };
                d.cmd_push_constants(cb, layout, vk::ShaderStageFlags::ALL, 0, &p.bytes());
                d.cmd_draw(cb, 3, 1, 0, 0);
            }
            d.cmd_end_render_pass(cb);
        }
        Ok(())
    }

    /// The checksum slots after the run: GPU sums, plus the CPU's folds of copies.
    pub fn checksums(&self, sums: &[u8]) -> Vec<u32> {
        let mut out: Vec<u32> = sums
            .chunks_exact(4)
            .take(self.plan.reads.len())
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let data = self.readback.bytes();
        for r in &self.readbacks {
            let bytes = &data[r.offset..r.offset + r.bytes];
            let sum = match r.texel {
                Some((codec, texel, sub, width)) => {
                    pattern::fold_texels(codec, texel, bytes, sub, width)
                }
                None => pattern::fold_words(
                    bytes
                        .chunks_exact(4)
                        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                ),
            };
            out[r.slot] = out[r.slot].wrapping_add(sum);
        }
        out
    }
}

/// The sub-resource range of mips and layers, in the format's aspect.
fn range(class: Class, mips: (u32, u32), layers: (u32, u32)) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: aspect(class),
        base_mip_level: mips.0,
        level_count: mips.1,
        base_array_layer: layers.0,
        layer_count: layers.1,
    }
}

fn aspect(class: Class) -> vk::ImageAspectFlags {
    if class == Class::Depth {
        vk::ImageAspectFlags::DEPTH
    } else {
        vk::ImageAspectFlags::COLOR
    }
}

fn copy_region(
    class: Class,
    offset: usize,
    (mip, layer): (u32, u32),
    (w, h): (u32, u32),
) -> vk::BufferImageCopy {
    vk::BufferImageCopy {
        buffer_offset: offset as u64,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: aspect(class),
            mip_level: mip,
            base_array_layer: layer,
            layer_count: 1,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D {
            width: w,
            height: h,
            depth: 1,
        },
    }
}

/// The kernel of a texture usage.
pub fn texture_kernel(usage: Usage, class: Class, format: &'static str) -> Option<Kernel> {
    Some(match usage {
        Usage::Sampled => Kernel::SampledRead(class),
        Usage::StorageRead if class != Class::Depth => Kernel::StorageRead(format, class),
        Usage::StorageWrite if class != Class::Depth => Kernel::StorageWrite(format, class),
        Usage::StorageReadWrite if class != Class::Depth => Kernel::StorageReadWrite(format, class),
        Usage::ColorAttachment if class != Class::Depth => Kernel::ColorWrite(class),
        Usage::DepthWrite if class == Class::Depth => Kernel::DepthWrite,
        Usage::DepthRead if class == Class::Depth => Kernel::DepthRead,
        _ => return None,
    })
}
