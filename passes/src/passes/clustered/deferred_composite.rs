//! `deferred_composite`: the talk's final composite (shaders/deferred_composite.wgsl). Reads the
//! view, depth, normals, specular, SSAO, SSR, the probe cubes and records, and the cluster lists
//! (each pixel walks its cell's probes; `mode: "brute_force"` every probe); blends onto the
//! L-buffer, its second writer (`src + dst * src.a`: reflections and fog in, the fog's
//! transmittance in alpha), so the pass needs no copy of the L-buffer. The forward pass must
//! leave the probes' reflections out (the frame's `inputs: (reflections: Deferred)`, which both
//! read), or they count twice: `reflections: true` here in a frame whose `inputs.reflections` is
//! `Forward` is refused when a forward opaque pass with probes writes the L-buffer.
//!
//! Params ([`Params`]): `fog` (on), `fog_colour` (radiance), `fog_density` (per metre at
//! `fog_height`), `fog_height` (metres), `fog_falloff` (per metre above it), `reflections`, `ssr`,
//! `ambient_occlusion` (specular occlusion from the SSAO), `mode` ("clustered" or "brute_force").

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Mode { Clustered = "clustered", BruteForce = "brute_force" }
}

params! {
    struct Params {
        /// Height and distance fog.
        fog: bool = true;
        /// Finite, >= 0 (radiance): the fog's colour.
        fog_colour: (f32, f32, f32) = (0.05, 0.045, 0.04);
        /// Per metre at `fog_height`.
        fog_density: f32 = 0.03, in [0.0, 1e4];
        /// Metres.
        fog_height: f32 = 0.0, in [-1e4, 1e4];
        /// Per metre above `fog_height` (the shader uses at least 1e-4).
        fog_falloff: f32 = 0.5, in [-1e4, 1e4];
        /// Add reflections at all.
        reflections: bool = true;
        /// Use SSR where it is confident (else the probes only).
        ssr: bool = true;
        /// Specular occlusion from the SSAO.
        ambient_occlusion: bool = true;
        /// The probes of the pixel's cell, or every probe for every pixel (the reference).
        mode: Mode = Mode::Clustered;
    }
}

settings! {
    struct CompositeSettings {
        fog: [f32; 4],
        fog_shape: [f32; 4],
        switches: [u32; 4],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<CompositeSettings>("CompositeSettings")),
    signature: &[
        slot("view", Usage::Uniform),
        slot("depth", Usage::Sampled),
        slot("normals", Usage::Sampled),
        slot("specular", Usage::Sampled),
        slot("ssao", Usage::Sampled),
        slot("ssr", Usage::Sampled),
        slot("probe_cubes", Usage::Sampled),
        slot("probe_data", Usage::StorageRead),
        slot("cluster_offsets", Usage::StorageRead),
        slot("cluster_items", Usage::StorageRead),
        slot("lbuffer", Usage::ColorAttachment),
    ],
};

struct Composite {
    pipeline: wgpu::RenderPipeline,
    settings: wgpu::BindGroup,
}

/// The composite adds the probes' (or SSR's) reflections to the L-buffer it blends into: an
/// opaque pass that wrote that L-buffer with its own probe reflections would have them counted
/// twice.
fn refuse_reflections_added_twice(ctx: &SetupContext<'_>) -> Result<(), SetupError> {
    let graph = ctx.graph;
    let Some(lbuffer) = graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::ColorAttachment)
        .map(|a| a.resource)
    else {
        return Ok(());
    };
    for (index, pass) in graph.passes.iter().enumerate() {
        let id = fg_graph::graph::PassId(index as u32);
        let writes_lbuffer = graph
            .accesses_of(id)
            .iter()
            .any(|a| a.resource == lbuffer && a.usage == Usage::ColorAttachment);
        if pass.kind.as_str() == "forward_opaque"
            && writes_lbuffer
            && super::forward_opaque::adds_probe_reflections(ctx, id)?
        {
            return Err(ctx.error(format!(
                "reflections: true would count the probes' reflections twice: the opaque pass \
                 '{}' already adds them to '{}' (the frame's inputs.reflections is Forward); \
                 declare `inputs: (reflections: Deferred)` at the top level of the frame, or set \
                 reflections: false here",
                pass.name,
                graph.resource(lbuffer).name
            )));
        }
    }
    Ok(())
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    if params.reflections {
        refuse_reflections_added_twice(ctx)?;
    }
    let [r, g, b, _] = crate::passes::check_colour(ctx, "fog_colour", params.fog_colour)?;
    let settings = CompositeSettings {
        fog: [r, g, b, params.fog_density],
        fog_shape: [
            params.fog_height,
            params.fog_falloff,
            if params.fog { 1.0 } else { 0.0 },
            0.0,
        ],
        switches: [
            params.reflections as u32,
            params.ssr as u32,
            params.ambient_occlusion as u32,
            params.mode.code(),
        ],
    };
    let format = super::attachment_format(ctx, Usage::ColorAttachment, 0)?;
    let (layout, mut groups) =
        super::fullscreen::settings_groups(ctx, &[bytemuck::bytes_of(&settings)], None);
    // src + dst * src.a on colour; the L-buffer's alpha is kept.
    let blend = wgpu::BlendState {
        color: wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::SrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
        alpha: wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::Zero,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        },
    };
    let target = wgpu::ColorTargetState {
        format,
        blend: Some(blend),
        write_mask: wgpu::ColorWrites::ALL,
    };
    let pipeline = super::fullscreen::pipeline(ctx, Some(&layout), target)?;
    Ok(Box::new(Composite {
        pipeline,
        settings: groups.remove(0),
    }))
}

impl Pass for Composite {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        super::fullscreen::draw(
            encoder,
            inputs,
            &self.pipeline,
            Some(&self.settings),
            wgpu::LoadOp::Load,
        );
    }
}
