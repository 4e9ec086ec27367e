//! The clustered forward lighting of DOOM 2016 ("The Devil is in the Details"): the room frame's
//! pass kinds. `frames/doom_room.ron` wires them:
//!
//! - `cluster_upload` ([`cluster_upload`]): CPU cluster build (fg-scene) per frame, uploads view, offset
//!   list, item list, lights, decals, probes.
//! - `depth_velocity` ([`depth_velocity`]): pre-Z with velocity.
//! - `decal_atlas` ([`decal_atlas`]): the procedural decal atlas (Persistent), first frame only.
//! - `probe_capture` ([`probe_capture`]): the probes' cube maps (Persistent), first frame only.
//! - `shadow_atlas` ([`shadow_atlas`]): the cached shadow atlas (Persistent) and its records.
//! - `forward_opaque` ([`forward_opaque`]): one shader, one lighting function (shaders/clustered_lighting.wgsl),
//!   `mode` clustered | brute_force | count (uniform switch, same shader).
//! - The deferred passes, fullscreen triangles over the thin G-buffer ([`fullscreen`]): `ssao`
//!   ([`ssao`]), `ssr` ([`ssr`]), `deferred_composite` ([`deferred_composite`]: probes + SSR, specular
//!   occlusion, fog, blended onto the L-buffer) and `debug_view` ([`debug_view`]: normals, or one channel).

pub mod cluster_upload;
mod debug_view;
mod decal_atlas;
mod deferred_composite;
mod depth_velocity;
mod forward_opaque;
mod fullscreen;
pub mod gpu;
mod pipeline;
mod probe_capture;
pub mod probe_filter;
pub mod raycast;
pub mod readback;
pub mod room;
pub mod shadow_atlas;
pub mod shadow_pack;
mod shadow_pipelines;
mod shadow_tiles;
mod ssao;
mod ssr;

use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;

use crate::formats::texture_format;
use crate::registry::{Kind, SetupContext, SetupError};

pub(super) const VIEW: &str = include_str!("../../../../shaders/doom_view.wgsl");
pub(super) const LIGHTING: &str = include_str!("../../../../shaders/lighting.wgsl");
pub(super) const CLUSTER_LIGHTS: &str = include_str!("../../../../shaders/cluster_lights.wgsl");
const CLUSTERED: &str = include_str!("../../../../shaders/clustered_lighting.wgsl");
/// Cube-face addressing, needed by PROBES and SHADOWS.
pub(super) const CUBE_FACES: &str = include_str!("../../../../shaders/cube_faces.wgsl");
pub(super) const PROBES: &str = include_str!("../../../../shaders/probes.wgsl");
const FULLSCREEN: &str = include_str!("../../../../shaders/fullscreen.wgsl");
pub(super) const SHADOWS: &str = include_str!("../../../../shaders/shadows.wgsl");
/// The references' ray cast against the scene's boxes ([`raycast`] is its CPU mirror).
const BOX_RAYCAST: &str = include_str!("../../../../shaders/box_raycast.wgsl");

pub fn kinds() -> Vec<Kind> {
    vec![
        Kind {
            name: "cluster_upload",
            shader: vec![],
            create: cluster_upload::create,
            internal_usages: &[],
            decl: Some(cluster_upload::DECL),
        },
        Kind {
            name: "depth_velocity",
            shader: vec![
                VIEW,
                include_str!("../../../../shaders/depth_velocity.wgsl"),
            ],
            create: depth_velocity::create,
            internal_usages: &[],
            decl: Some(depth_velocity::DECL),
        },
        Kind {
            name: "decal_atlas",
            shader: vec![include_str!("../../../../shaders/decal_atlas.wgsl")],
            create: decal_atlas::create,
            internal_usages: &[],
            decl: Some(decal_atlas::DECL),
        },
        Kind {
            name: "shadow_atlas",
            shader: vec![include_str!("../../../../shaders/shadow_atlas.wgsl")],
            create: shadow_atlas::create,
            internal_usages: &[],
            decl: Some(shadow_atlas::DECL),
        },
        Kind {
            name: "probe_capture",
            shader: vec![
                VIEW,
                LIGHTING,
                CUBE_FACES,
                PROBES,
                CLUSTER_LIGHTS,
                CLUSTERED,
                include_str!("../../../../shaders/probe_capture.wgsl"),
            ],
            create: probe_capture::create,
            // The filter samples each mip of the cubes it renders to make the next.
            internal_usages: &[(Usage::ColorAttachment, wgpu::TextureUsages::TEXTURE_BINDING)],
            decl: Some(probe_capture::DECL),
        },
        Kind {
            name: "forward_opaque",
            shader: vec![
                VIEW,
                LIGHTING,
                CUBE_FACES,
                PROBES,
                SHADOWS,
                BOX_RAYCAST,
                CLUSTER_LIGHTS,
                CLUSTERED,
                include_str!("../../../../shaders/forward_opaque.wgsl"),
            ],
            create: forward_opaque::create,
            internal_usages: &[],
            decl: Some(forward_opaque::DECL),
        },
        Kind {
            name: "ssao",
            shader: vec![
                VIEW,
                FULLSCREEN,
                BOX_RAYCAST,
                include_str!("../../../../shaders/ssao.wgsl"),
            ],
            create: ssao::create,
            internal_usages: &[],
            decl: Some(ssao::DECL),
        },
        Kind {
            name: "ssr",
            shader: vec![
                VIEW,
                FULLSCREEN,
                BOX_RAYCAST,
                include_str!("../../../../shaders/ssr.wgsl"),
            ],
            create: ssr::create,
            internal_usages: &[],
            decl: Some(ssr::DECL),
        },
        Kind {
            name: "deferred_composite",
            shader: vec![
                VIEW,
                FULLSCREEN,
                CUBE_FACES,
                PROBES,
                include_str!("../../../../shaders/deferred_composite.wgsl"),
            ],
            create: deferred_composite::create,
            internal_usages: &[],
            decl: Some(deferred_composite::DECL),
        },
        Kind {
            name: "debug_view",
            shader: vec![
                FULLSCREEN,
                include_str!("../../../../shaders/debug_view.wgsl"),
            ],
            create: debug_view::create,
            internal_usages: &[],
            decl: Some(debug_view::DECL),
        },
    ]
}

/// The wgpu format of the pass's `n`-th texture access with `usage`.
fn attachment_format(
    ctx: &SetupContext<'_>,
    usage: Usage,
    n: usize,
) -> Result<wgpu::TextureFormat, SetupError> {
    let access = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .filter(|a| a.usage == usage)
        .nth(n);
    match access.map(|a| &ctx.graph.resource(a.resource).kind) {
        Some(ResourceKind::Texture(t)) => texture_format(t.format.name)
            .ok_or_else(|| ctx.error(format!("format {} is not supported", t.format.name))),
        _ => Err(ctx.error(format!("needs a texture as its access {n} of that usage"))),
    }
}

/// The `n`-th texture access with `usage`: its (mips, layers) as declared.
fn texture_shape(ctx: &SetupContext<'_>, usage: Usage, n: usize) -> Result<(u32, u32), SetupError> {
    let access = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .filter(|a| a.usage == usage)
        .nth(n);
    match access.map(|a| &ctx.graph.resource(a.resource).kind) {
        Some(ResourceKind::Texture(t)) => Ok((t.mips, t.layers)),
        _ => Err(ctx.error(format!("needs a texture as its access {n} of that usage"))),
    }
}

fn layout(ctx: &SetupContext<'_>, own: &[&wgpu::BindGroupLayout]) -> wgpu::PipelineLayout {
    super::pipeline_layout(ctx.device, ctx.name(), ctx.resource_layout, own)
}

/// Views of one mip of one layer (what render passes into a mip chain or a cube face need).
fn layer_view(texture: &wgpu::Texture, mip: u32, layer: u32) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("layer view"),
        dimension: Some(wgpu::TextureViewDimension::D2),
        base_mip_level: mip,
        mip_level_count: Some(1),
        base_array_layer: layer,
        array_layer_count: Some(1),
        ..Default::default()
    })
}

fn linear_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        address_mode_w: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    })
}

/// A layout of a uniform (binding 0, dynamic offset when `dynamic`) and a filtering sampler (binding 1).
fn uniform_sampler_layout(
    device: &wgpu::Device,
    label: &str,
    dynamic: bool,
    with_sampler: bool,
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &uniform_sampler_entries(dynamic, with_sampler),
    })
}

/// [`uniform_sampler_layout`]'s entries (a pass adds its own after them).
fn uniform_sampler_entries(dynamic: bool, with_sampler: bool) -> Vec<wgpu::BindGroupLayoutEntry> {
    let mut entries = vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }];
    if with_sampler {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: 1,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        });
    }
    entries
}
