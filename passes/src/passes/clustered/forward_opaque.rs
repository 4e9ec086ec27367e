//! `forward_opaque`: the room's forward opaque pass. One shader (shaders/forward_opaque.wgsl around
//! the one lighting function `shade_surface`), depth-tested (less-equal, no writes) against prez; three targets:
//! HDR L-buffer, normals, specular + smoothness. `mode` is a uniform switch of that shader:
//! `clustered` (the cell's lists), `brute_force` (the reference: every light, decal and probe for
//! every pixel) or `count` (debug: lights evaluated / found / truly reaching, into the L-buffer).
//! `iteration` ("per_lane" | "scalarised") and `fast_path` are uniform switches of the same shader
//! too: how the cell lists are walked (subgroup operations), never what a pixel sums.
//! Lights holding a tile of the shadow atlas (the `shadow_atlas` pass) are attenuated by a PCF
//! lookup; `shadows` is a uniform switch of how: `"pcf"` (the default), `"none"` (every light
//! unshadowed) or `"ray_traced"`, the reference: one ray from the shaded point to the light
//! against every box of the scene (exact hard shadows, shaders/box_raycast.wgsl; the boxes are
//! bound in group 1 beside the settings), for the same lights (those holding a tile), or
//! `"ray_traced_all"`: the same ray for every light, whether it holds a tile or not (the
//! reference of the atlas's choice of lights too: it does not change with `tile`). `pcf_taps`
//! and `pcf_spacing` shape the PCF kernel (their ranges are in [`Params`]). The frame's
//! `inputs: (reflections: Deferred)` leaves the probes' reflections to `deferred_composite`,
//! which blends them with SSR (`Forward`, the default: this pass adds them).

use fg_graph::desc::Usage;
use wgpu::util::DeviceExt;

use super::room::{self, RoomMesh};
use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Mode {
        Clustered = "clustered",
        BruteForce = "brute_force",
        Count = "count",
    }
}

choices! {
    enum Iteration { PerLane = "per_lane", Scalarised = "scalarised" }
}

choices! {
    /// shaders/forward_opaque.wgsl's SHADOWS_* values, in order.
    enum Shadows {
        Pcf = "pcf",
        None = "none",
        RayTraced = "ray_traced",
        RayTracedAll = "ray_traced_all",
    }
}

params! {
    struct Params {
        /// The cell's lists; the reference (every light, decal and probe for every pixel); or debug counts into the L-buffer (below).
        mode: Mode = Mode::Clustered;
        /// How the cell lists are walked: each lane its own list, or each step the subgroup's smallest item, shaded by the lanes holding it, which advance (needs subgroups: without them `per_lane` runs, and the run's warnings say so).
        iteration: Iteration = Iteration::PerLane;
        /// A subgroup whose lanes all share one cell walks that cell's list with uniform indices.
        fast_path: bool = false;
        /// Probe reflections and diffuse light; `false` uses `ambient`.
        probes: bool = true;
        /// Finite, >= 0 (linear colour): the light a surface gets where the probes are off.
        ambient: (f32, f32, f32) = (0.03, 0.03, 0.035);
        /// The lights holding a shadow tile: the atlas's PCF lookup; unshadowed; the reference, a ray to the light against the scene's boxes; or that ray for every light.
        shadows: Shadows = Shadows::Pcf;
        /// The PCF kernel is `pcf_taps` x `pcf_taps` bilinear comparisons.
        pcf_taps: u32 = 3, in [1, 7];
        /// Atlas texels between the kernel's taps.
        pcf_spacing: f32 = 1.0, in [0.0, 8.0];
    }
}

settings! {
    struct OpaqueSettings {
        mode: u32,
        use_probes: u32,
        iteration: u32,
        fast_path: u32,
        ambient: [f32; 4],
        shadows: u32,
        deferred_reflections: u32,
        pcf_taps: u32,
        pcf_spacing: f32,
        box_count: u32,
        pad: u32,
        pad2: [u32; 2],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<OpaqueSettings>("OpaqueSettings")),
    signature: &[
        slot("depth", Usage::DepthRead),
        slot("view", Usage::Uniform),
        slot("cluster_offsets", Usage::StorageRead),
        slot("cluster_items", Usage::StorageRead),
        slot("light_data", Usage::StorageRead),
        slot("decal_data", Usage::StorageRead),
        slot("probe_data", Usage::StorageRead),
        slot("decal_atlas", Usage::Sampled),
        slot("probe_cubes", Usage::Sampled),
        slot("shadow_atlas", Usage::Sampled),
        slot("shadow_casters", Usage::StorageRead),
        slot("lbuffer", Usage::ColorAttachment),
        slot("normals", Usage::ColorAttachment),
        slot("specular", Usage::ColorAttachment),
    ],
};

struct Opaque {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
    mesh: RoomMesh,
    /// The ray-traced reference's boxes, moving with the frame.
    boxes: super::raycast::FrameBoxes,
    /// Why the subgroup path asked for does not run, on an adapter without subgroups.
    fallback: Option<String>,
}

/// Whether the `forward_opaque` pass `pass` adds the probes' reflections itself (its
/// frame's `inputs.reflections` is `Forward`), which a deferred composite must then not add again.
pub(super) fn adds_probe_reflections(
    ctx: &SetupContext<'_>,
    pass: fg_graph::graph::PassId,
) -> Result<bool, SetupError> {
    let params: Params = ctx.params_of(pass)?;
    Ok(params.probes && !reflections_deferred(ctx))
}

/// Whether the frame leaves the probes' reflections to the deferred composite.
fn reflections_deferred(ctx: &SetupContext<'_>) -> bool {
    ctx.graph.inputs.values.reflections == fg_graph::desc::Reflections::Deferred
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let iteration = params.iteration.code();
    // Without subgroup operations the plain iteration runs (said in the run's warnings); the
    // module then has subgroups of one lane (shaders/single_lane.wgsl), exact either way.
    let subgroups = ctx.device.features().contains(wgpu::Features::SUBGROUP);
    let wants_subgroups = params.iteration == Iteration::Scalarised || params.fast_path;
    let fallback = (wants_subgroups && !subgroups).then(|| {
        format!(
            "iteration '{}'{} needs subgroup operations, which this adapter does not offer: \
             each lane walks its own list (per_lane) instead",
            params.iteration.name(),
            if params.fast_path {
                " with fast_path"
            } else {
                ""
            }
        )
    });
    let (iteration, fast_path) = if subgroups {
        (iteration, params.fast_path)
    } else {
        (Iteration::PerLane.code(), false)
    };
    let room = room::load(ctx)?;
    let boxes = super::raycast::FrameBoxes::new(ctx, Some(room.clone()));
    let box_count = boxes.count;
    let depth = super::attachment_format(ctx, Usage::DepthRead, 0)?;
    let targets: Vec<Option<wgpu::ColorTargetState>> = (0..3)
        .map(|n| super::attachment_format(ctx, Usage::ColorAttachment, n).map(|f| Some(f.into())))
        .collect::<Result<_, _>>()?;
    let settings = OpaqueSettings {
        mode: params.mode.code(),
        use_probes: params.probes as u32,
        iteration,
        fast_path: fast_path as u32,
        ambient: crate::passes::check_colour(ctx, "ambient", params.ambient)?,
        shadows: params.shadows.code(),
        deferred_reflections: reflections_deferred(ctx) as u32,
        pcf_taps: params.pcf_taps,
        pcf_spacing: params.pcf_spacing,
        box_count,
        pad: 0,
        pad2: [0; 2],
    };
    let buffer = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(ctx.name()),
            contents: bytemuck::bytes_of(&settings),
            usage: wgpu::BufferUsages::UNIFORM,
        });
    let layout = settings_layout(ctx.device, ctx.name());
    let sampler = super::linear_sampler(ctx.device, ctx.name());
    let shadow_sampler = super::shadow_atlas::comparison_sampler(ctx.device);
    let settings = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(ctx.name()),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&shadow_sampler),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: boxes.buffer.as_entire_binding(),
            },
        ],
    });
    let pipeline =
        super::pipeline::room_pipeline(ctx, ctx.name(), &[&layout], depth, false, Some(&targets))?;
    Ok(Box::new(Opaque {
        pipeline,
        settings,
        mesh: room.gpu_mesh(ctx, ctx.name()),
        boxes,
        fallback,
    }))
}

/// Group 1: the settings, the decal and probe sampler, the shadow comparison sampler, the boxes.
fn settings_layout(device: &wgpu::Device, label: &str) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                count: None,
            },
            super::raycast::storage_entry(3),
        ],
    })
}

impl Pass for Opaque {
    fn warnings(&self) -> Vec<String> {
        self.fallback.iter().cloned().collect()
    }

    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(depth) = inputs.nth(Usage::DepthRead, 0).and_then(|b| b.view()) else {
            return;
        };
        let views: Vec<&wgpu::TextureView> = (0..3)
            .filter_map(|n| inputs.nth(Usage::ColorAttachment, n).and_then(|b| b.view()))
            .collect();
        if views.len() != 3 {
            return;
        }
        let clear = [
            wgpu::Color {
                r: 0.0,
                g: 0.0,
                b: 0.0,
                a: 1.0,
            },
            wgpu::Color::TRANSPARENT,
            wgpu::Color::TRANSPARENT,
        ];
        let attachments: Vec<_> = views
            .iter()
            .zip(clear)
            .map(|(view, colour)| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(colour),
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        self.boxes.update(encoder, inputs);
        let instances = self.mesh.prepare(inputs);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(inputs.name),
            color_attachments: &attachments,
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: None,
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        inputs.set_viewport_of(&mut pass, Usage::DepthRead, 0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.settings, &[]);
        self.mesh.draw(&mut pass, instances);
    }
}
