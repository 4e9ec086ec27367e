//! Physical resources: the pooled textures and the buffer arena, created once per schedule, and
//! the lookup from a submission's access to what it binds.
//!
//! History pairs ping-pong: the schedule names copies `[0]` and `[1]` for its unrolled frames; a
//! repetition that starts at an odd frame of the run (after an odd-length schedule, or after a
//! partial repetition) uses the pair swapped (`parity`), so frame f always writes the copy frame
//! f-1 did not, and reads the one it wrote.

use fg_graph::desc::{Lifetime, Usage};
use fg_graph::graph::{Graph, PassId, ResourceKind};
use fg_graph::schedule::{InstanceAccess, InstanceCopy, InstanceId, Schedule};

use crate::arena::{ArenaPlan, plan_arena};
use crate::formats::texture_format;
use crate::pool::{TexturePlan, plan_textures};

/// The physical resource of one access, as a pass sees it.
#[derive(Clone, Debug)]
pub enum Bound {
    /// `view` covers exactly the accessed mips and layers; `None` for a texture only copied
    /// (Vulkan allows no view of it).
    Texture {
        texture: wgpu::Texture,
        view: Option<wgpu::TextureView>,
    },
    /// A range of the arena.
    Buffer {
        buffer: wgpu::Buffer,
        offset: u64,
        size: u64,
    },
}

impl Bound {
    pub fn texture(&self) -> Option<&wgpu::Texture> {
        match self {
            Bound::Texture { texture, .. } => Some(texture),
            Bound::Buffer { .. } => None,
        }
    }

    pub fn view(&self) -> Option<&wgpu::TextureView> {
        match self {
            Bound::Texture { view, .. } => view.as_ref(),
            Bound::Buffer { .. } => None,
        }
    }

    pub fn buffer(&self) -> Option<(&wgpu::Buffer, u64, u64)> {
        match self {
            Bound::Buffer {
                buffer,
                offset,
                size,
            } => Some((buffer, *offset, *size)),
            Bound::Texture { .. } => None,
        }
    }

    pub fn binding_resource(&self) -> Option<wgpu::BindingResource<'_>> {
        match self {
            Bound::Texture { view, .. } => view.as_ref().map(wgpu::BindingResource::TextureView),
            Bound::Buffer {
                buffer,
                offset,
                size,
            } => Some(wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer,
                offset: *offset,
                size: wgpu::BufferSize::new(*size),
            })),
        }
    }
}

pub struct Resources {
    pub plan: TexturePlan,
    pub arena_plan: ArenaPlan,
    pub textures: Vec<wgpu::Texture>,
    pub arena: Option<wgpu::Buffer>,
    /// The other copy of a History instance.
    sibling: Vec<Option<InstanceId>>,
}

/// Whether wgpu's GL backend makes a texture of this shape a cube map (array): it picks the GL
/// target from the shape alone, and a square 2D texture of 6n layers becomes
/// `GL_TEXTURE_CUBE_MAP(_ARRAY)`, which a `texture_2d_array` binding then samples as black
/// (issue 16: the DOOM frame's 32 x 32 x 48 probe cubes lit nothing on GL). No kind binds a cube
/// view, so such a texture gets one spare layer on GL, which keeps it a 2D array; every view
/// covers the declared layers only.
pub(crate) fn gl_makes_it_a_cube(width: u32, height: u32, layers: u32) -> bool {
    width == height && layers.is_multiple_of(6)
}

impl Resources {
    /// `gl`: the device is wgpu's GL backend (see [`gl_makes_it_a_cube`]). `internal_usage`:
    /// what a pass needs on a texture it declares with a usage beyond that usage's own
    /// ([`crate::registry::Kind::internal_usages`]).
    pub fn new(
        device: &wgpu::Device,
        graph: &Graph,
        schedule: &Schedule,
        no_alias: bool,
        clobber: bool,
        gl: bool,
        internal_usage: &dyn Fn(PassId, Usage) -> wgpu::TextureUsages,
    ) -> Resources {
        let plan = plan_textures(graph, schedule, no_alias);
        let arena_plan = plan_arena(graph, schedule);
        let mut internal = vec![wgpu::TextureUsages::empty(); plan.textures.len()];
        for (submission, accesses) in schedule.submissions.iter().zip(schedule.accesses.iter()) {
            for access in accesses {
                if let Some(texture) = plan.texture_of[access.instance.index()] {
                    internal[texture] |= internal_usage(submission.pass, access.usage);
                }
            }
        }
        let textures = plan
            .textures
            .iter()
            .enumerate()
            .map(|(index, planned)| {
                let format =
                    texture_format(planned.key.format).unwrap_or(wgpu::TextureFormat::Rgba8Unorm);
                let mut usage = planned
                    .usages
                    .iter()
                    .fold(internal[index], |u, usage| u | texture_usage(*usage));
                // Imported: read back at the end of a run; History: its last copy can be too
                // (a test reads TAA's history in HDR).
                let read_back = planned.instances.iter().any(|i| {
                    matches!(
                        graph.resource(schedule.instance(*i).resource).lifetime,
                        Lifetime::Imported | Lifetime::History
                    )
                });
                if read_back {
                    usage |= wgpu::TextureUsages::COPY_SRC;
                }
                if clobber && planned.transient {
                    usage |= clobber_usage(device, format);
                }
                let names: Vec<String> = planned
                    .instances
                    .iter()
                    .map(|i| schedule.instance_name(graph, *i))
                    .collect();
                let key = &planned.key;
                let spare = gl && gl_makes_it_a_cube(key.width, key.height, key.layers);
                device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(&format!("pool {index}: {}", names.join(" "))),
                    size: wgpu::Extent3d {
                        width: key.width,
                        height: key.height,
                        depth_or_array_layers: key.layers + u32::from(spare),
                    },
                    mip_level_count: planned.key.mips,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            })
            .collect();
        let arena = (arena_plan.total_bytes > 0).then(|| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("arena of {}", graph.name)),
                size: arena_plan.total_bytes,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::UNIFORM
                    | wgpu::BufferUsages::VERTEX
                    | wgpu::BufferUsages::INDEX
                    | wgpu::BufferUsages::INDIRECT
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        let sibling = schedule
            .instances
            .iter()
            .map(|instance| match instance.copy {
                InstanceCopy::History(k) => schedule
                    .instances
                    .iter()
                    .position(|other| {
                        other.resource == instance.resource
                            && other.copy == InstanceCopy::History(1 - k)
                    })
                    .map(|i| InstanceId(i as u32)),
                _ => None,
            })
            .collect();
        Resources {
            plan,
            arena_plan,
            textures,
            arena,
            sibling,
        }
    }

    /// The instance whose memory `instance` uses in a repetition of the schedule with `parity`.
    pub fn physical_instance(&self, instance: InstanceId, parity: u32) -> InstanceId {
        match self.sibling[instance.index()] {
            Some(other) if parity % 2 == 1 => other,
            _ => instance,
        }
    }

    /// What `access` binds, labelled with the instance's graph name.
    pub fn bind(
        &self,
        graph: &Graph,
        schedule: &Schedule,
        access: &InstanceAccess,
        parity: u32,
    ) -> Option<Bound> {
        let physical = self.physical_instance(access.instance, parity);
        if let Some(texture_index) = self.plan.texture_of[physical.index()] {
            let texture = self.textures[texture_index].clone();
            let instance = schedule.instance(access.instance);
            let ResourceKind::Texture(desc) = &graph.resource(instance.resource).kind else {
                return None;
            };
            let (mip_base, mip_count) = access.mips;
            let (layer_base, layer_count) = access.layers;
            let viewable = wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::RENDER_ATTACHMENT;
            let view = texture.usage().intersects(viewable).then(|| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some(&schedule.instance_name(graph, access.instance)),
                    dimension: Some(if desc.layers > 1 {
                        wgpu::TextureViewDimension::D2Array
                    } else {
                        wgpu::TextureViewDimension::D2
                    }),
                    base_mip_level: mip_base,
                    mip_level_count: Some(mip_count),
                    base_array_layer: layer_base,
                    array_layer_count: Some(layer_count),
                    ..Default::default()
                })
            });
            return Some(Bound::Texture { texture, view });
        }
        let (offset, size) = self.arena_plan.range_of[physical.index()]?;
        Some(Bound::Buffer {
            buffer: self.arena.clone()?,
            offset,
            size,
        })
    }
}

pub fn texture_usage(usage: Usage) -> wgpu::TextureUsages {
    use wgpu::TextureUsages as T;
    match usage {
        Usage::Sampled => T::TEXTURE_BINDING,
        Usage::StorageRead | Usage::StorageWrite | Usage::StorageReadWrite => T::STORAGE_BINDING,
        Usage::ColorAttachment | Usage::DepthWrite | Usage::DepthRead => T::RENDER_ATTACHMENT,
        Usage::CopySrc | Usage::Present => T::COPY_SRC,
        Usage::CopyDst => T::COPY_DST,
        Usage::Uniform | Usage::Vertex | Usage::Index | Usage::Indirect => T::empty(),
    }
}

/// How `--clobber` fills a texture: a clear in a render pass where the format renders, else a copy.
fn clobber_usage(device: &wgpu::Device, format: wgpu::TextureFormat) -> wgpu::TextureUsages {
    let renderable = format
        .guaranteed_format_features(device.features())
        .allowed_usages
        .contains(wgpu::TextureUsages::RENDER_ATTACHMENT);
    if renderable {
        wgpu::TextureUsages::RENDER_ATTACHMENT
    } else {
        wgpu::TextureUsages::COPY_DST
    }
}
