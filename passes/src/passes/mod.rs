//! The pass library: one file per kind.

pub mod clustered;
mod depth_prepass;
mod forward;
mod lights;
pub mod post;
mod present;
mod tonemap;

use crate::registry::Kind;

const SCENE: &str = include_str!("../../../shaders/scene.wgsl");
const TERRAIN: &str = include_str!("../../../shaders/terrain.wgsl");
const LIGHTING: &str = include_str!("../../../shaders/lighting.wgsl");
/// The display transform `tonemap` and `tonemap_upsample` share.
const TONEMAP_OPERATOR: &str = include_str!("../../../shaders/tonemap_operator.wgsl");

/// Every kind that ships with fgc.
pub fn kinds() -> Vec<Kind> {
    vec![
        Kind {
            name: "lights",
            shader: vec![
                TERRAIN,
                LIGHTING,
                include_str!("../../../shaders/lights.wgsl"),
            ],
            create: lights::create,
            internal_usages: &[],
            decl: Some(lights::DECL),
        },
        Kind {
            name: "depth_prepass",
            shader: vec![SCENE, include_str!("../../../shaders/depth_prepass.wgsl")],
            create: depth_prepass::create,
            internal_usages: &[],
            decl: Some(depth_prepass::DECL),
        },
        Kind {
            name: "forward",
            shader: vec![
                SCENE,
                LIGHTING,
                include_str!("../../../shaders/forward.wgsl"),
            ],
            create: forward::create,
            internal_usages: &[],
            decl: Some(forward::DECL),
        },
        Kind {
            name: "tonemap",
            shader: vec![
                TONEMAP_OPERATOR,
                include_str!("../../../shaders/tonemap.wgsl"),
            ],
            create: tonemap::create,
            internal_usages: &[],
            decl: Some(tonemap::DECL),
        },
        Kind {
            name: "present",
            shader: vec![],
            create: present::create,
            internal_usages: &[],
            decl: Some(present::DECL),
        },
    ]
    .into_iter()
    .chain(clustered::kinds())
    .chain(post::kinds())
    .collect()
}

/// A pipeline layout of `@group(0)` (graph resources, maybe none) then the pass's own groups.
fn pipeline_layout(
    device: &wgpu::Device,
    label: &str,
    resources: Option<&wgpu::BindGroupLayout>,
    own: &[&wgpu::BindGroupLayout],
) -> wgpu::PipelineLayout {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = std::iter::once(resources)
        .chain(own.iter().map(|l| Some(*l)))
        .collect();
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &groups,
        immediate_size: 0,
    })
}

/// A pipeline that draws a vertex-buffer-less triangle or quad (`vertex_entry`) and shades it
/// with `fs_main` into `targets`, without depth: the fullscreen and atlas passes.
fn fullscreen_pipeline(
    ctx: &crate::registry::SetupContext<'_>,
    layout: &wgpu::PipelineLayout,
    vertex_entry: &str,
    targets: &[Option<wgpu::ColorTargetState>],
) -> Result<wgpu::RenderPipeline, crate::registry::SetupError> {
    let module = ctx.shader_module()?;
    Ok(ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(ctx.name()),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some(vertex_entry),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        }))
}

/// The depth test every depth pass uses: writing passes test `Less` (pre-Z), reading passes
/// test `LessEqual` without writing (shading against a laid-down depth).
fn depth_state(format: wgpu::TextureFormat, write: bool) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format,
        depth_write_enabled: Some(write),
        depth_compare: Some(if write {
            wgpu::CompareFunction::Less
        } else {
            wgpu::CompareFunction::LessEqual
        }),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// A compute pass of one 8x8 workgroup per tile of the texture it writes (its one storage
/// write), with [`settings_compute`]'s pipeline and settings: `tonemap`, and kinds registered from
/// outside the library that need nothing else.
pub fn storage_target_compute(
    ctx: &crate::registry::SetupContext<'_>,
    settings: &[u8],
) -> Result<Box<dyn crate::registry::Pass>, crate::registry::SetupError> {
    let (pipeline, settings) = settings_compute(ctx, settings)?;
    Ok(Box::new(StorageTargetCompute { pipeline, settings }))
}

struct StorageTargetCompute {
    pipeline: wgpu::ComputePipeline,
    settings: wgpu::BindGroup,
}

impl crate::registry::Pass for StorageTargetCompute {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &crate::registry::PassInputs<'_>,
    ) {
        let Some(target) = inputs
            .nth(fg_graph::desc::Usage::StorageWrite, 0)
            .and_then(|b| b.texture())
        else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(inputs.label),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.settings, &[]);
        pass.dispatch_workgroups(target.width().div_ceil(8), target.height().div_ceil(8), 1);
    }
}

/// A compute kind's pipeline and its `@group(1)` uniform of `settings`: group 0 is the graph's
/// resources, the entry point `main`, pipeline and layout labelled with the pass's name.
/// Public for kinds registered from outside the library.
pub fn settings_compute(
    ctx: &crate::registry::SetupContext<'_>,
    settings: &[u8],
) -> Result<(wgpu::ComputePipeline, wgpu::BindGroup), crate::registry::SetupError> {
    let (layout, group) = crate::scene::settings_group(
        ctx.device,
        &format!("{} settings", ctx.name()),
        wgpu::ShaderStages::COMPUTE,
        settings,
    );
    let pipeline = ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(ctx.name()),
            layout: Some(&pipeline_layout(
                ctx.device,
                ctx.name(),
                ctx.resource_layout,
                &[&layout],
            )),
            module: ctx.shader_module()?,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
    Ok((pipeline, group))
}

/// A linear colour param: three finite, non-negative channels; refused at the param's line.
pub(crate) fn check_colour(
    ctx: &crate::registry::SetupContext<'_>,
    name: &str,
    (r, g, b): (f32, f32, f32),
) -> Result<[f32; 4], crate::registry::SetupError> {
    if [r, g, b].iter().all(|c| c.is_finite() && *c >= 0.0) {
        Ok([r, g, b, 0.0])
    } else {
        Err(ctx.param_error(
            name,
            format!(
                "{name} must be three finite numbers >= 0 (a linear colour), got ({r}, {g}, {b})"
            ),
        ))
    }
}
