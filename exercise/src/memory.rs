//! Memory as compiled: one `VkDeviceMemory` per compiler heap, of the heap's size, every
//! transient image and buffer bound at the compiler's offset; History, Persistent and
//! Imported instances get memory of their own. The driver's requirements
//! (`vkGet*MemoryRequirements`) are set beside the compiler's bytes and offsets, and an
//! instance the plan does not fit is a memory error: the run refuses to bind it rather than
//! pad.
//!
//! [`query_model`] asks the driver the same questions before anything is created
//! (`vkGetDeviceImageMemoryRequirements` / `vkGetDeviceBufferMemoryRequirements`, core in
//! Vulkan 1.3, with the create infos the run will use), so the compiler can plan with the
//! driver's sizes and alignments: the frame's [`fg_graph::memory_model::MemoryModel`].

use ash::vk;
use fg_graph::desc::Lifetime;
use fg_graph::memory_model::{Descriptor, MemoryModel, Need};
use serde::Serialize;

use crate::gpu::Gpu;
use crate::plan::{Plan, Shape};
use crate::usage;

/// One instance's memory, compiler beside driver.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Requirement {
    pub id: String,
    pub kind: &'static str,
    pub heap: Option<u32>,
    pub offset: Option<u64>,
    pub compiler_bytes: u64,
    pub driver_bytes: u64,
    pub driver_alignment: u64,
    /// The driver's size and alignment fit the compiler's bytes and offset.
    pub fits: bool,
}

/// A requirement's fault, or None: more bytes than planned, or an offset off the alignment.
pub fn misfit(r: &Requirement) -> Option<String> {
    let offset = r.offset?;
    let mut faults = Vec::new();
    if r.driver_bytes > r.compiler_bytes {
        faults.push(format!(
            "the driver needs {} bytes, the compiler planned {} (+{})",
            r.driver_bytes,
            r.compiler_bytes,
            r.driver_bytes - r.compiler_bytes
        ));
    }
    if offset % r.driver_alignment != 0 {
        faults.push(format!(
            "offset {offset} is not a multiple of the driver's alignment {}",
            r.driver_alignment
        ));
    }
    (!faults.is_empty()).then(|| format!("{} (heap {:?}): {}", r.id, r.heap, faults.join("; ")))
}

/// The created resources, index by plan instance.
pub struct Resources {
    pub images: Vec<vk::Image>,
    pub buffers: Vec<vk::Buffer>,
    pub memories: Vec<vk::DeviceMemory>,
    pub requirements: Vec<Requirement>,
    /// Empty when every instance is bound as planned.
    pub errors: Vec<String>,
}

impl Resources {
    /// Creates every instance of `plan`, and binds them when the plan fits the driver.
    pub fn new(gpu: &Gpu, plan: &Plan) -> Result<Resources, String> {
        let d = &gpu.device;
        let mut out = Resources {
            images: vec![vk::Image::null(); plan.instances.len()],
            buffers: vec![vk::Buffer::null(); plan.instances.len()],
            memories: Vec::new(),
            requirements: Vec::new(),
            errors: Vec::new(),
        };
        let mut needs = Vec::with_capacity(plan.instances.len());
        // SAFETY: valid create infos; every object is destroyed in `destroy`.
        unsafe {
            for (i, inst) in plan.instances.iter().enumerate() {
                let req = match &inst.shape {
                    Shape::Texture {
                        format,
                        width,
                        height,
                        mips,
                        layers,
                    } => {
                        let info = image_info(
                            format.vk,
                            (*width, *height),
                            (*mips, *layers),
                            inst.usages.iter().copied(),
                        );
                        let image = d
                            .create_image(&info, None)
                            .map_err(|e| format!("cannot create image {}: {e}", inst.id))?;
                        gpu.name(image, &inst.id);
                        out.images[i] = image;
                        d.get_image_memory_requirements(image)
                    }
                    Shape::Buffer { bytes } => {
                        let info = buffer_info(*bytes, inst.usages.iter().copied());
                        let buffer = d
                            .create_buffer(&info, None)
                            .map_err(|e| format!("cannot create buffer {}: {e}", inst.id))?;
                        gpu.name(buffer, &inst.id);
                        out.buffers[i] = buffer;
                        d.get_buffer_memory_requirements(buffer)
                    }
                };
                let transient = inst.lifetime == Lifetime::Transient;
                let requirement = Requirement {
                    id: inst.id.clone(),
                    kind: if out.images[i] != vk::Image::null() {
                        "texture"
                    } else {
                        "buffer"
                    },
                    heap: inst.placement.filter(|_| transient).map(|p| p.0),
                    offset: inst.placement.filter(|_| transient).map(|p| p.1),
                    compiler_bytes: inst.bytes,
                    driver_bytes: req.size,
                    driver_alignment: req.alignment,
                    fits: true,
                };
                let fault = misfit(&requirement);
                out.requirements.push(Requirement {
                    fits: fault.is_none(),
                    ..requirement
                });
                out.errors.extend(fault);
                needs.push(req);
            }
            for (h, heap) in plan.heaps.iter().enumerate() {
                let members: Vec<usize> = (0..plan.instances.len())
                    .filter(|&i| out.requirements[i].heap == Some(h as u32))
                    .collect();
                if members.is_empty() || heap.bytes == 0 {
                    continue;
                }
                let bits = members
                    .iter()
                    .fold(!0u32, |b, &i| b & needs[i].memory_type_bits);
                let memory = out.allocate(gpu, heap.bytes, bits, &format!("heap {h}"))?;
                for &i in &members {
                    let r = &out.requirements[i];
                    let offset = r.offset.unwrap_or(0);
                    if !r.fits || offset + r.driver_bytes > heap.bytes {
                        if r.fits {
                            out.errors.push(format!(
                                "{}: offset {offset} + {} driver bytes runs past heap {h}'s {} bytes",
                                r.id, r.driver_bytes, heap.bytes
                            ));
                        }
                        continue;
                    }
                    out.bind(gpu, i, memory, offset)?;
                }
            }
            for (i, inst) in plan.instances.iter().enumerate() {
                if out.requirements[i].heap.is_none() {
                    let memory =
                        out.allocate(gpu, needs[i].size, needs[i].memory_type_bits, &inst.id)?;
                    out.bind(gpu, i, memory, 0)?;
                }
            }
        }
        Ok(out)
    }

    fn allocate(
        &mut self,
        gpu: &Gpu,
        bytes: u64,
        bits: u32,
        name: &str,
    ) -> Result<vk::DeviceMemory, String> {
        let kind = gpu
            .memory_type(bits, vk::MemoryPropertyFlags::DEVICE_LOCAL)
            .ok_or_else(|| format!("{name}: no device-local memory type suits all its members"))?;
        let info = vk::MemoryAllocateInfo::default()
            .allocation_size(bytes)
            .memory_type_index(kind);
        // SAFETY: a valid allocate info; freed in `destroy`.
        let memory = unsafe { gpu.device.allocate_memory(&info, None) }
            .map_err(|e| format!("cannot allocate {bytes} bytes for {name}: {e}"))?;
        gpu.name(memory, name);
        self.memories.push(memory);
        Ok(memory)
    }

    fn bind(
        &self,
        gpu: &Gpu,
        i: usize,
        memory: vk::DeviceMemory,
        offset: u64,
    ) -> Result<(), String> {
        // SAFETY: an unbound resource, memory of a suitable type, an offset checked against
        // the driver's alignment and the allocation's size.
        unsafe {
            if self.images[i] != vk::Image::null() {
                gpu.device.bind_image_memory(self.images[i], memory, offset)
            } else {
                gpu.device
                    .bind_buffer_memory(self.buffers[i], memory, offset)
            }
        }
        .map_err(|e| format!("cannot bind {}: {e}", self.requirements[i].id))
    }

    pub fn destroy(&self, gpu: &Gpu) {
        // SAFETY: the device is idle; these are this struct's own objects.
        unsafe {
            for &image in &self.images {
                gpu.device.destroy_image(image, None);
            }
            for &buffer in &self.buffers {
                gpu.device.destroy_buffer(buffer, None);
            }
            for &memory in &self.memories {
                gpu.device.free_memory(memory, None);
            }
        }
    }
}

/// How the run creates an image: one create info for the query and the image itself, so
/// the model's answer is the one the image gets.
fn image_info(
    format: vk::Format,
    (width, height): (u32, u32),
    (mips, layers): (u32, u32),
    usages: impl Iterator<Item = fg_graph::desc::Usage>,
) -> vk::ImageCreateInfo<'static> {
    let flags = usages.fold(vk::ImageUsageFlags::empty(), |f, u| {
        f | usage::image_usage(u)
    });
    vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(format)
        .extent(vk::Extent3D {
            width,
            height,
            depth: 1,
        })
        .mip_levels(mips)
        .array_layers(layers)
        .samples(vk::SampleCountFlags::TYPE_1)
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(flags)
        .sharing_mode(vk::SharingMode::EXCLUSIVE)
        .initial_layout(vk::ImageLayout::UNDEFINED)
}

fn buffer_info(
    bytes: u64,
    usages: impl Iterator<Item = fg_graph::desc::Usage>,
) -> vk::BufferCreateInfo<'static> {
    let flags = usages.fold(vk::BufferUsageFlags::empty(), |f, u| {
        f | usage::buffer_usage(u)
    });
    vk::BufferCreateInfo::default()
        .size(bytes)
        .usage(flags)
        .sharing_mode(vk::SharingMode::EXCLUSIVE)
}

/// The driver's memory model for `graph`: per descriptor of its scheduled resources, the
/// size and alignment the driver needs, asked without creating anything.
pub fn query_model(gpu: &Gpu, graph: &fg_graph::Graph) -> Result<MemoryModel, String> {
    let mut model = MemoryModel::new(gpu.device_name.clone());
    for descriptor in fg_graph::memory_model::frame_descriptors(graph) {
        let mut out = vk::MemoryRequirements2::default();
        match &descriptor {
            Descriptor::Texture {
                format,
                width,
                height,
                mips,
                layers,
                usages,
            } => {
                let format = crate::plan::format(format).ok_or_else(|| {
                    format!("{descriptor}: the format is not modelled by the exercise")
                })?;
                let info = image_info(
                    format.vk,
                    (*width, *height),
                    (*mips, *layers),
                    usages.iter(),
                );
                let query = vk::DeviceImageMemoryRequirements::default().create_info(&info);
                // SAFETY: a valid create info; nothing is created.
                unsafe {
                    gpu.device
                        .get_device_image_memory_requirements(&query, &mut out)
                };
            }
            Descriptor::Buffer { size, usages } => {
                let info = buffer_info(*size, usages.iter());
                let query = vk::DeviceBufferMemoryRequirements::default().create_info(&info);
                // SAFETY: as above.
                unsafe {
                    gpu.device
                        .get_device_buffer_memory_requirements(&query, &mut out)
                };
            }
        }
        let r = out.memory_requirements;
        model.insert(
            descriptor,
            Need {
                bytes: r.size,
                alignment: r.alignment,
            },
        )?;
    }
    Ok(model)
}

/// A mapped host-visible buffer: the checksum slots, readbacks and staging.
pub struct HostBuffer {
    pub buffer: vk::Buffer,
    memory: vk::DeviceMemory,
    ptr: *mut u8,
    pub bytes: u64,
}

impl HostBuffer {
    pub fn new(
        gpu: &Gpu,
        bytes: u64,
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<HostBuffer, String> {
        let bytes = bytes.max(16);
        // SAFETY: valid create/allocate infos; the mapping lives as long as the memory.
        unsafe {
            let info = vk::BufferCreateInfo::default().size(bytes).usage(usage);
            let buffer = gpu
                .device
                .create_buffer(&info, None)
                .map_err(|e| format!("cannot create {name}: {e}"))?;
            gpu.name(buffer, name);
            let req = gpu.device.get_buffer_memory_requirements(buffer);
            let kind = gpu
                .memory_type(
                    req.memory_type_bits,
                    vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
                )
                .ok_or_else(|| format!("{name}: no host-visible coherent memory"))?;
            let memory = gpu
                .device
                .allocate_memory(
                    &vk::MemoryAllocateInfo::default()
                        .allocation_size(req.size)
                        .memory_type_index(kind),
                    None,
                )
                .map_err(|e| format!("cannot allocate {name}: {e}"))?;
            gpu.device
                .bind_buffer_memory(buffer, memory, 0)
                .map_err(|e| format!("cannot bind {name}: {e}"))?;
            let ptr = gpu
                .device
                .map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty())
                .map_err(|e| format!("cannot map {name}: {e}"))? as *mut u8;
            Ok(HostBuffer {
                buffer,
                memory,
                ptr,
                bytes,
            })
        }
    }

    pub fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: the mapping covers `bytes` bytes and the GPU is not using it while the
        // CPU holds this borrow (writes before submission, reads after the wait).
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.bytes as usize) }
    }

    pub fn bytes(&self) -> &[u8] {
        // SAFETY: as `bytes_mut`; read after the GPU's work was waited for.
        unsafe { std::slice::from_raw_parts(self.ptr, self.bytes as usize) }
    }

    pub fn destroy(&self, gpu: &Gpu) {
        // SAFETY: the device is idle.
        unsafe {
            gpu.device.destroy_buffer(self.buffer, None);
            gpu.device.free_memory(self.memory, None);
        }
    }
}
