//! `glass`: rough glass (shaders/glass.wgsl), drawn onto the lit L-buffer in place: its colour
//! attachment is the buffer the room was lit into, loaded, and the scene's glass panes,
//! depth-tested against pre-Z, are drawn over it. Each pane transmits the blur chain at the
//! level its roughness picks (the talk: "Top mip is half res, 4 mips total ... Blend mips based
//! on surface smoothness": roughness 0 the chain's top mip, 1 its last), tinted, with a small
//! refraction offset. The talk's limit of two refraction transfers per frame is not needed: the
//! chain is built once and every pane reads it.
//!
//! `blur: "reference"` replaces the chain by what it approximates: the L-buffer blurred
//! directly, with a Gaussian of the width the chain gives at the pane's roughness, every texel
//! within 4 sigma a tap. It reads the unblurred L-buffer as a second sampled texture (the
//! optional slot `source`, after the chain; the chain refuses it) and so writes a target of
//! its own, into which it first copies `source`. Each downsample adds 1.75 of its source's
//! texels^2 of variance per axis (the 13-tap weights, 1.5, plus their bilinear 2 x 2 boxes,
//! 0.25) and the bilinear fetch of mip k a tent (2^(k+1))^2 / 6; between two mips the
//! variances mix as the trilinear fetch mixes the images.
//! doom.ron's chain (half resolution, 4 mips) gives 1.55, 3.38, 6.89 and 13.8 L-buffer pixels at
//! roughness 0, 1/3, 2/3 and 1.
//!
//! Reads: view (uniform), the blur chain (sampled, all mips), with `blur: "reference"` the
//! source (sampled), depth (depth read); writes the L-buffer (colour attachment, in place), or
//! for the reference a target of its own.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use wgpu::util::DeviceExt;

use super::OwnGroup;
use crate::decl::{KindDecl, SettingsDecl, choices, optional, params, settings, slot};
use crate::passes::clustered::room::{self, Room};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Blur { Chain = "chain", Reference = "reference" }
}

params! {
    struct Params {
        /// Screen-space offset (uv units) per unit of the pane normal's view-space xy.
        refraction: f32 = 0.01, in [0.0, 0.5];
        /// The blur chain's mips, or the L-buffer blurred directly by the Gaussian the chain stands for (the reference; reads `source`).
        blur: Blur = Blur::Chain;
    }
}

/// The condition of the reference's extra read.
const REFERENCE: &str = "blur: \"reference\"";

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<GlassSettings>("GlassSettings")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("glass_chain", Usage::Sampled),
        optional("source", Usage::Sampled, REFERENCE),
        slot("depth", Usage::DepthRead),
        slot("target", Usage::ColorAttachment),
    ],
};

settings! {
    struct GlassSettings {
        /// x: refraction.
        refraction: [f32; 4],
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct PaneVertex {
    position: [f32; 3],
    normal: [f32; 3],
    tint_roughness: [f32; 4],
}

struct Glass {
    /// The reference's copy of its source into its own target; None in place.
    copy: Option<wgpu::RenderPipeline>,
    panes: wgpu::RenderPipeline,
    own: OwnGroup,
    vertices: Option<wgpu::Buffer>,
    vertex_count: u32,
    _room: Arc<Room>,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    let reference = params.blur == Blur::Reference;
    let required: &[&str] = if reference { &[REFERENCE] } else { &[] };
    let declared = ctx.check_signature_for(DECL.signature, required)?;
    if !reference && declared.has("source") {
        return Err(ctx.param_error(
            "blur",
            "glass reads one sampled texture, the blur chain, and draws onto the L-buffer in \
             place (a second sampled read, the unblurred source, is for blur \"reference\")",
        ));
    }
    if reference {
        check_reference_kernel(ctx)?;
    }
    let room = room::load(ctx)?;
    let mut vertices = Vec::new();
    for pane in &room.scene.glass_panes {
        let [a, b, c, d] = pane.corners();
        let tint_roughness = pane.tint.extend(pane.roughness).to_array();
        for p in [a, b, c, a, c, d] {
            vertices.push(PaneVertex {
                position: p.to_array(),
                normal: pane.normal().to_array(),
                tint_roughness,
            });
        }
    }
    let settings = GlassSettings {
        refraction: [params.refraction, 0.0, 0.0, 0.0],
    };
    let own = OwnGroup::new(ctx, bytemuck::bytes_of(&settings), None);
    let module = ctx.shader_module()?;
    let target = super::format_of(ctx, Usage::ColorAttachment, 0)?;
    let depth = super::format_of(ctx, Usage::DepthRead, 0)?;
    let layout = super::layout(ctx, &own);
    let pipeline = |label: &str,
                    vertex: &str,
                    fragment: &str,
                    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                    depth_test: bool| {
        let mut depth_stencil = crate::passes::depth_state(depth, false);
        if !depth_test {
            depth_stencil.depth_compare = Some(wgpu::CompareFunction::Always);
        }
        ctx.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(vertex),
                    compilation_options: Default::default(),
                    buffers,
                },
                // Panes are seen from both sides.
                primitive: Default::default(),
                depth_stencil: Some(depth_stencil),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fragment),
                    compilation_options: Default::default(),
                    targets: &[Some(target.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
    };
    // The reference's own target starts as a copy of what it blurs.
    let copy = reference.then(|| {
        pipeline(
            &format!("{} copy", ctx.name()),
            "vs_copy",
            "fs_copy_reference",
            &[],
            false,
        )
    });
    let pane_layout = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<PaneVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
    };
    let panes = pipeline(
        &format!("{} panes", ctx.name()),
        "vs_pane",
        if reference {
            "fs_pane_reference"
        } else {
            "fs_pane"
        },
        &[Some(pane_layout)],
        true,
    );
    let buffer = (!vertices.is_empty()).then(|| {
        ctx.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{} panes", ctx.name())),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            })
    });
    Ok(Box::new(Glass {
        copy,
        panes,
        own,
        vertices: buffer,
        vertex_count: vertices.len() as u32,
        _room: room,
    }))
}

/// The widest reference kernel (hdr pixels from the centre): (2 r + 1)^2 reads a pane pixel.
const MAX_REFERENCE_RADIUS: f64 = 128.0;

/// Refuses a chain whose roughest level would need a reference kernel past
/// [`MAX_REFERENCE_RADIUS`] (shaders/glass.wgsl's `level_variance` for the last level).
fn check_reference_kernel(ctx: &SetupContext<'_>) -> Result<(), SetupError> {
    let ((chain_width, _), chain) = super::texture_access(ctx, Usage::Sampled, 0)?;
    let ((hdr_width, _), _) = super::texture_access(ctx, Usage::Sampled, 1)?;
    let (mut variance, mut source) = (0.0f64, 1.0f64);
    for mip in 0..chain.mips {
        variance += 1.75 * source * source;
        source = f64::from(hdr_width) / f64::from((chain_width >> mip).max(1));
    }
    let radius = (4.0 * (variance + source * source / 6.0).sqrt()).ceil();
    if radius > MAX_REFERENCE_RADIUS {
        return Err(ctx.error(format!(
            "blur 'reference': the chain's last of {} mips needs a kernel of radius {radius} hdr \
             pixels, over the {MAX_REFERENCE_RADIUS} the reference reads (give glass_chain fewer mips)",
            chain.mips
        )));
    }
    Ok(())
}

impl Pass for Glass {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(depth) = inputs.nth(Usage::DepthRead, 0).and_then(|b| b.view()) else {
            return;
        };
        let Some(target) = inputs.nth(Usage::ColorAttachment, 0).and_then(|b| b.view()) else {
            return;
        };
        let offset = self.own.tick_at(inputs, 0.0);
        let mut pass = super::begin_render(encoder, inputs.label, target, false, Some(depth));
        inputs.set_viewport_of(&mut pass, Usage::DepthRead, 0);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.own.group, &[offset]);
        if let Some(copy) = &self.copy {
            pass.set_pipeline(copy);
            pass.draw(0..3, 0..1);
        }
        if let Some(vertices) = &self.vertices {
            pass.set_pipeline(&self.panes);
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.draw(0..self.vertex_count, 0..1);
        }
    }
}
