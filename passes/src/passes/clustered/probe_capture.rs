//! `probe_capture`: on the pass's first frame, renders the room from every environment probe into
//! its six faces of the Persistent cube-map array (layer `6 * probe + face`, faces looking along
//! +X -X +Y -Y +Z -Z as `cube_face_sample_coords` in shaders/cube_faces.wgsl reads them): the
//! static boxes only, as a game bakes its probes (the moving objects are not in them),
//! shaded by the same `shade_surface` as the opaque pass (every light and decal, no probes), then
//! filters the mip chain the opaque pass reads for rough reflections and diffuse light
//! ([`super::probe_filter`]).
//!
//! Draws the frame's scene (`inputs`). Params ([`Params`]): `once`, `ambient`; `filter`: `"ggx"`
//! (default: mip m is mip 0 GGX-prefiltered at roughness min(m / 3, 1), Karis' split sum with
//! N = V = R) or `"box"` (each mip a 2x2 box of the one above: cheaper, and far from GGX);
//! `ggx_samples`: Hammersley samples per texel of `ggx`, its reference at 16384. Capture runs
//! once, so the filter's cost is a one-off.

use std::sync::Arc;

use fg_graph::desc::Usage;
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::probe_filter::{Filter, ProbeFilter};
use super::room::{self, Room};
use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    /// How the roughness mips are made ([`Filter`]).
    enum FilterChoice { Ggx = "ggx", Box = "box" }
}

params! {
    struct Params {
        /// Capture on the first recorded frame only (the cubes are Persistent); `false` recaptures every frame.
        once: bool = true;
        /// Finite, >= 0 (linear colour): what a probe sees where other probes would light it.
        ambient: (f32, f32, f32) = (0.03, 0.03, 0.035);
        /// The GGX prefilter of mip 0 (docs/RESULTS.md: the box mips were the frame's largest error, FLIP 0.148 against GGX), or 2x2 boxes of the mip above.
        filter: FilterChoice = FilterChoice::Ggx;
        /// Hammersley samples per texel of `ggx` (1024: the knee of its chart; its reference is 16384). A one-off cost, but the bound keeps a typo from hanging the device.
        ggx_samples: u32 = 1024, in [1, 16384];
    }
}

settings! {
    /// One face's uniform (each at a 256-byte dynamic offset).
    struct CaptureFace {
        view_proj: [[f32; 4]; 4],
        position: [f32; 4],
        ambient: [f32; 4],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<CaptureFace>("CaptureFace")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("cluster_offsets", Usage::StorageRead),
        slot("cluster_items", Usage::StorageRead),
        slot("light_data", Usage::StorageRead),
        slot("decal_data", Usage::StorageRead),
        slot("probe_data", Usage::StorageRead),
        slot("decal_atlas", Usage::Sampled),
        slot("cubes", Usage::ColorAttachment),
    ],
};

/// Forward and up of cube face `face` (+X -X +Y -Y +Z -Z).
pub fn cube_face_basis(face: usize) -> (Vec3, Vec3) {
    match face {
        0 => (Vec3::X, Vec3::Y),
        1 => (Vec3::NEG_X, Vec3::Y),
        2 => (Vec3::Y, Vec3::NEG_Z),
        3 => (Vec3::NEG_Y, Vec3::Z),
        4 => (Vec3::Z, Vec3::Y),
        _ => (Vec3::NEG_Z, Vec3::Y),
    }
}

struct Capture {
    pipeline: wgpu::RenderPipeline,
    depth_only: wgpu::RenderPipeline,
    filter: ProbeFilter,
    faces: wgpu::BindGroup,
    depth: wgpu::TextureView,
    mesh: super::room::RoomMesh,
    room: Arc<Room>,
    device: wgpu::Device,
    mips: u32,
    once: bool,
    done: bool,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let room = room::load(ctx)?;
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (mips, layers) = super::texture_shape(ctx, Usage::ColorAttachment, 0)?;
    let probes = room.scene.probes.len();
    if (layers as usize) < 6 * probes {
        return Err(ctx.error(format!(
            "the cube-map array has {layers} layers, the scene's {probes} probes need {}",
            6 * probes
        )));
    }
    let access = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::ColorAttachment)
        .expect("checked above");
    let size = match &ctx.graph.resource(access.resource).kind {
        fg_graph::graph::ResourceKind::Texture(t) if t.width == t.height => t.width,
        _ => return Err(ctx.error("the probe cube maps are square textures")),
    };
    let projection =
        glam::camera::rh::proj::directx::perspective(std::f32::consts::FRAC_PI_2, 1.0, 0.05, 200.0);
    let ambient = crate::passes::check_colour(ctx, "ambient", params.ambient)?;
    let mut uniforms = vec![0u8; 256 * 6 * probes.max(1)];
    for (p, probe) in room.scene.probes.iter().enumerate() {
        for face in 0..6 {
            let (forward, up) = cube_face_basis(face);
            let view =
                glam::camera::rh::view::look_at_mat4(probe.position, probe.position + forward, up);
            let data = CaptureFace {
                view_proj: (projection * view).to_cols_array_2d(),
                position: probe.position.extend(1.0).to_array(),
                ambient,
            };
            let start = 256 * (6 * p + face);
            uniforms[start..start + std::mem::size_of::<CaptureFace>()]
                .copy_from_slice(bytemuck::bytes_of(&data));
        }
    }
    let buffer = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(ctx.name()),
            contents: &uniforms,
            usage: wgpu::BufferUsages::UNIFORM,
        });
    let group_layout = super::uniform_sampler_layout(ctx.device, ctx.name(), true, true);
    let sampler = super::linear_sampler(ctx.device, ctx.name());
    let faces = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(ctx.name()),
        layout: &group_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<CaptureFace>() as u64),
                }),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    });
    let depth = ctx
        .device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(&format!("{} depth", ctx.name())),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default());
    let pipeline = super::pipeline::room_pipeline(
        ctx,
        ctx.name(),
        &[&group_layout],
        wgpu::TextureFormat::Depth32Float,
        false,
        Some(&[Some(format.into())]),
    )?;
    // Depth first, so the shading pass lights each texel once (less-equal test, no overdraw).
    let depth_only = super::pipeline::room_pipeline(
        ctx,
        &format!("{} depth", ctx.name()),
        &[&group_layout],
        wgpu::TextureFormat::Depth32Float,
        true,
        None,
    )?;
    let kind = match params.filter {
        FilterChoice::Ggx => Filter::Ggx,
        FilterChoice::Box => Filter::Box,
    };
    let filter =
        ProbeFilter::new(ctx.device, format, kind, params.ggx_samples).map_err(|e| ctx.error(e))?;
    Ok(Box::new(Capture {
        pipeline,
        depth_only,
        filter,
        faces,
        depth,
        mesh: room.gpu_mesh(ctx, ctx.name()),
        room,
        device: ctx.device.clone(),
        mips,
        once: params.once,
        done: false,
    }))
}

fn colour_attachment(view: &wgpu::TextureView) -> Option<wgpu::RenderPassColorAttachment<'_>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
            store: wgpu::StoreOp::Store,
        },
    })
}

impl Pass for Capture {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        if self.once && self.done {
            return;
        }
        let Some(texture) = inputs
            .nth(Usage::ColorAttachment, 0)
            .and_then(|b| b.texture())
        else {
            return;
        };
        let layers = 6 * self.room.scene.probes.len() as u32;
        let instances = self.mesh.prepare(inputs);
        for layer in 0..layers {
            let target = super::layer_view(texture, 0, layer);
            for shading in [false, true] {
                let colour = [colour_attachment(&target)];
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some(inputs.name),
                    color_attachments: if shading { &colour } else { &[] },
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &self.depth,
                        depth_ops: Some(wgpu::Operations {
                            load: if shading {
                                wgpu::LoadOp::Load
                            } else {
                                wgpu::LoadOp::Clear(1.0)
                            },
                            store: wgpu::StoreOp::Store,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(if shading {
                    &self.pipeline
                } else {
                    &self.depth_only
                });
                pass.set_bind_group(0, inputs.bind_group, &[]);
                pass.set_bind_group(1, &self.faces, &[256 * layer]);
                // The talk's probes are baked: the static level, no moving object.
                self.mesh.draw_static(&mut pass, instances);
            }
        }
        self.filter
            .record(&self.device, encoder, texture, self.mips, layers);
        self.done = true;
    }
}
