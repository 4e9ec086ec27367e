//! The end of the DOOM frame (frames/doom.ron after the composite): particle lighting atlas,
//! particles, the rough-glass blur chain and glass on the graphics queue; TAA, bloom, tonemap with
//! bloom, and UI compose on the async compute queue.
//!
//! - `particle_light_atlas` ([`particle_light_atlas`]): a tile per smoke particle, sized from
//!   its screen size ([`particle_tiles`]), lit through the clusters by the shared light walk
//!   (shaders/cluster_lights.wgsl).
//! - `particles` ([`particles`]): billboards blended into hdr, lit from the atlas.
//! - `downsample` ([`downsample`]): one level of the glass blur chain.
//! - `glass` ([`glass`]): hdr plus the scene's glass panes into `scene`.
//! - `taa` ([`taa`]), `tonemap_upsample` ([`tonemap_upsample`]), `ui_compose` ([`ui_compose`]):
//!   compute, each one dispatch.
//! - `bloom` ([`bloom`]): compute, a bright-pass pyramid of dispatches over its own levels.
//!
//! Every kind here has the same `@group(1)` (shaders/post_common.wgsl): its settings, the frame
//! clock, a linear clamp sampler and, for some, a read-only storage buffer ([`OwnGroup`]).

pub mod bloom;
mod downsample;
mod glass;
pub mod particle_light_atlas;
pub mod particle_tiles;
pub mod particles;
mod taa;
mod tonemap_upsample;
pub mod ui_compose;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;

use super::clustered::{CLUSTER_LIGHTS, CUBE_FACES, LIGHTING as CLUSTERED_LIGHTING, SHADOWS, VIEW};
use crate::registry::{Kind, Pass, PassInputs, SetupContext, SetupError};

const POST: &str = include_str!("../../../../shaders/post_common.wgsl");
const PARTICLE: &str = include_str!("../../../../shaders/particle_common.wgsl");
const PARTICLE_LIGHTING: &str = include_str!("../../../../shaders/particle_lighting.wgsl");

pub fn kinds() -> Vec<Kind> {
    vec![
        Kind {
            name: "particle_light_atlas",
            shader: vec![
                VIEW,
                CLUSTERED_LIGHTING,
                CUBE_FACES,
                SHADOWS,
                CLUSTER_LIGHTS,
                POST,
                PARTICLE,
                PARTICLE_LIGHTING,
                include_str!("../../../../shaders/particle_light_atlas.wgsl"),
            ],
            create: particle_light_atlas::create,
            internal_usages: &[],
            decl: Some(particle_light_atlas::DECL),
        },
        Kind {
            name: "particles",
            shader: vec![
                VIEW,
                CLUSTERED_LIGHTING,
                CUBE_FACES,
                SHADOWS,
                CLUSTER_LIGHTS,
                POST,
                PARTICLE,
                PARTICLE_LIGHTING,
                include_str!("../../../../shaders/particles.wgsl"),
            ],
            create: particles::create,
            internal_usages: &[],
            decl: Some(particles::DECL),
        },
        Kind {
            name: "downsample",
            shader: vec![POST, include_str!("../../../../shaders/downsample.wgsl")],
            create: downsample::create,
            internal_usages: &[],
            decl: Some(downsample::DECL),
        },
        Kind {
            name: "glass",
            shader: vec![VIEW, POST, include_str!("../../../../shaders/glass.wgsl")],
            create: glass::create,
            internal_usages: &[],
            decl: Some(glass::DECL),
        },
        Kind {
            name: "taa",
            shader: vec![POST, include_str!("../../../../shaders/taa.wgsl")],
            create: taa::create,
            internal_usages: &[],
            decl: Some(taa::DECL),
        },
        Kind {
            name: "bloom",
            shader: vec![POST, include_str!("../../../../shaders/bloom.wgsl")],
            create: bloom::create,
            internal_usages: &[],
            decl: Some(bloom::DECL),
        },
        Kind {
            name: "tonemap_upsample",
            shader: vec![
                POST,
                super::TONEMAP_OPERATOR,
                include_str!("../../../../shaders/tonemap_upsample.wgsl"),
            ],
            create: tonemap_upsample::create,
            internal_usages: &[],
            decl: Some(tonemap_upsample::DECL),
        },
        Kind {
            name: "ui_compose",
            shader: vec![POST, include_str!("../../../../shaders/ui_compose.wgsl")],
            create: ui_compose::create,
            internal_usages: &[],
            decl: Some(ui_compose::DECL),
        },
    ]
}

/// The WGSL `FrameClock` (shaders/post_common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameClock {
    frame: u32,
    history_valid: u32,
    seconds: f32,
    pad: u32,
    /// `PassInputs::render_scale`.
    render_scale: [f32; 2],
    pad2: [u32; 2],
}

/// Uniform slots are 256 bytes apart (wgpu's minimum dynamic-offset alignment).
const SLOT: u64 = 256;

/// Frames a per-frame ring holds: the schedule's unrolled frames, and one more.
fn ring_slots(ctx: &SetupContext<'_>) -> u64 {
    u64::from(ctx.schedule.frames.max(1)) + 1
}

/// A post kind's `@group(1)`: settings (binding 0), frame clock (1, dynamic offset), linear
/// clamp sampler (2), optional read-only storage (3).
///
/// The executor records a whole repetition into one encoder and submits once, so one clock
/// buffer rewritten per frame would let the last frame's value win: each frame of a repetition
/// writes its own slot of a ring as long as the schedule's unrolled frames (as `cluster_upload`
/// does with its staging ring).
struct OwnGroup {
    layout: wgpu::BindGroupLayout,
    group: wgpu::BindGroup,
    clock: wgpu::Buffer,
    storage: Option<wgpu::Buffer>,
    slots: u64,
    queue: wgpu::Queue,
}

impl OwnGroup {
    fn new(ctx: &SetupContext<'_>, settings: &[u8], storage: Option<&[u8]>) -> OwnGroup {
        OwnGroup::build(ctx, settings, storage, false)
    }

    /// With the shadow lookup's comparison sampler at binding 4 (shaders/shadows.wgsl).
    fn with_shadow_sampler(
        ctx: &SetupContext<'_>,
        settings: &[u8],
        storage: Option<&[u8]>,
    ) -> OwnGroup {
        OwnGroup::build(ctx, settings, storage, true)
    }

    fn build(
        ctx: &SetupContext<'_>,
        settings: &[u8],
        storage: Option<&[u8]>,
        shadow_sampler: bool,
    ) -> OwnGroup {
        use wgpu::util::DeviceExt;
        let device = ctx.device;
        let label = format!("{} own", ctx.name());
        let stages = wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE;
        let uniform = |binding, dynamic| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: stages,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: None,
            },
            count: None,
        };
        let mut entries = vec![
            uniform(0, false),
            uniform(1, true),
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: stages,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ];
        if storage.is_some() {
            entries.push(wgpu::BindGroupLayoutEntry {
                binding: 3,
                visibility: stages,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            });
        }
        if shadow_sampler {
            entries.push(wgpu::BindGroupLayoutEntry {
                binding: 4,
                visibility: stages,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                count: None,
            });
        }
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&label),
            entries: &entries,
        });
        let settings = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} settings")),
            contents: settings,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let slots = ring_slots(ctx);
        let clock = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("{label} clock")),
            size: SLOT * slots,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // A storage binding may not be empty: an emitter-less scene binds one zeroed element.
        let storage = storage.map(|bytes| {
            let mut contents = bytes.to_vec();
            if contents.is_empty() {
                contents.resize(16, 0);
            }
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} storage")),
                contents: &contents,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            })
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some(&label),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let mut group_entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: settings.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &clock,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<FrameClock>() as u64),
                }),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ];
        if let Some(storage) = &storage {
            group_entries.push(wgpu::BindGroupEntry {
                binding: 3,
                resource: storage.as_entire_binding(),
            });
        }
        let comparison = shadow_sampler
            .then(|| crate::passes::clustered::shadow_atlas::comparison_sampler(device));
        if let Some(comparison) = &comparison {
            group_entries.push(wgpu::BindGroupEntry {
                binding: 4,
                resource: wgpu::BindingResource::Sampler(comparison),
            });
        }
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label),
            layout: &layout,
            entries: &group_entries,
        });
        OwnGroup {
            layout,
            group,
            clock,
            storage,
            slots,
            queue: ctx.queue.clone(),
        }
    }

    /// Writes `bytes` into the storage buffer at byte `offset` (a pass whose storage changes
    /// per frame keeps a ring of [`OwnGroup::slots`] copies in it).
    fn write_storage(&self, offset: u64, bytes: &[u8]) {
        if let Some(storage) = &self.storage {
            self.queue.write_buffer(storage, offset, bytes);
        }
    }

    /// Writes frame `frame`'s clock (its scene time `seconds`) into its slot; returns the
    /// dynamic offset to bind with.
    /// Its `render_scale` is 1 (the particle kinds, which do not read it).
    fn tick(&self, frame: u64, seconds: f64) -> u32 {
        self.tick_scaled(frame, seconds, [1.0, 1.0])
    }

    /// [`OwnGroup::tick`] with the frame's dynamic-resolution scale (`PassInputs::render_scale`).
    fn tick_at(&self, inputs: &PassInputs<'_>, seconds: f64) -> u32 {
        self.tick_scaled(inputs.frame, seconds, inputs.render_scale)
    }

    fn tick_scaled(&self, frame: u64, seconds: f64, render_scale: [f32; 2]) -> u32 {
        let slot = frame % self.slots;
        let clock = FrameClock {
            frame: frame as u32,
            history_valid: u32::from(frame > 0),
            seconds: seconds as f32,
            pad: 0,
            render_scale,
            pad2: [0; 2],
        };
        self.queue
            .write_buffer(&self.clock, slot * SLOT, bytemuck::bytes_of(&clock));
        (slot * SLOT) as u32
    }
}

/// A pipeline layout of `@group(0)` (the graph's resources) and the kind's [`OwnGroup`].
fn layout(ctx: &SetupContext<'_>, own: &OwnGroup) -> wgpu::PipelineLayout {
    super::pipeline_layout(ctx.device, ctx.name(), ctx.resource_layout, &[&own.layout])
}

/// A compute pipeline of the kind's `main`.
fn compute_pipeline(
    ctx: &SetupContext<'_>,
    own: &OwnGroup,
) -> Result<wgpu::ComputePipeline, SetupError> {
    Ok(ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(ctx.name()),
            layout: Some(&layout(ctx, own)),
            module: ctx.shader_module()?,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        }))
}

/// A compute pass with one 8x8 workgroup per tile of the texture it writes (its one storage
/// write): TAA, tonemap_upsample and ui_compose differ only in shader and settings.
struct TargetCompute {
    pipeline: wgpu::ComputePipeline,
    own: OwnGroup,
}

impl TargetCompute {
    /// The kind's `main` with `settings` as its own group's uniform.
    fn create(ctx: &SetupContext<'_>, settings: &[u8]) -> Result<Box<dyn Pass>, SetupError> {
        let own = OwnGroup::new(ctx, settings, None);
        let pipeline = compute_pipeline(ctx, &own)?;
        Ok(Box::new(TargetCompute { pipeline, own }))
    }
}

impl Pass for TargetCompute {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(target) = inputs.nth(Usage::StorageWrite, 0).and_then(|b| b.texture()) else {
            return;
        };
        let offset = self.own.tick_at(inputs, 0.0);
        let groups = (target.width().div_ceil(8), target.height().div_ceil(8), 1);
        dispatch(encoder, inputs, &self.pipeline, &self.own, offset, groups);
    }
}

/// Records one compute dispatch of `pipeline` over `groups` workgroups.
fn dispatch(
    encoder: &mut wgpu::CommandEncoder,
    inputs: &PassInputs<'_>,
    pipeline: &wgpu::ComputePipeline,
    own: &OwnGroup,
    clock_offset: u32,
    groups: (u32, u32, u32),
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(inputs.label),
        timestamp_writes: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, inputs.bind_group, &[]);
    pass.set_bind_group(1, &own.group, &[clock_offset]);
    pass.dispatch_workgroups(groups.0, groups.1, groups.2);
}

/// The declared texture of the pass's `n`-th access with `usage`: (width, height) of its first
/// accessed mip, and the graph texture.
fn texture_access(
    ctx: &SetupContext<'_>,
    usage: Usage,
    n: usize,
) -> Result<((u32, u32), fg_graph::graph::Texture), SetupError> {
    let access = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .filter(|a| a.usage == usage)
        .nth(n)
        .ok_or_else(|| ctx.error(format!("needs a texture as its access {n} of that usage")))?;
    match &ctx.graph.resource(access.resource).kind {
        ResourceKind::Texture(t) => {
            let mip = access.mips.0;
            Ok((
                ((t.width >> mip).max(1), (t.height >> mip).max(1)),
                t.clone(),
            ))
        }
        ResourceKind::Buffer { .. } => Err(ctx.error(format!(
            "its access {n} of that usage must be a texture, not a buffer"
        ))),
    }
}

/// The wgpu format of a pass's `n`-th texture access with `usage`.
fn format_of(
    ctx: &SetupContext<'_>,
    usage: Usage,
    n: usize,
) -> Result<wgpu::TextureFormat, SetupError> {
    let (_, texture) = texture_access(ctx, usage, n)?;
    crate::formats::texture_format(texture.format.name)
        .ok_or_else(|| ctx.error(format!("format {} is not supported", texture.format.name)))
}

/// A render pass over one colour target (cleared or loaded) and, when given, a read-only depth.
fn begin_render<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
    clear: bool,
    depth: Option<&wgpu::TextureView>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: if clear {
                    wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                } else {
                    wgpu::LoadOp::Load
                },
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: depth.map(|view| wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: None,
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}
