//! `deferred_composite`: the talk's final composite (shaders/deferred_composite.wgsl). Reads the
//! view, depth, normals, specular, SSAO, SSR, the probe cubes and records, and the cluster lists
//! (each pixel walks its cell's probes; `mode: "brute_force"` every probe); blends onto the
//! L-buffer, its second writer (`src + dst * src.a`: reflections and fog in, the fog's
//! transmittance in alpha), so the pass needs no copy of the L-buffer. The forward pass must
//! leave the probes' reflections out (the frame's `inputs: (reflections: Deferred)`, which both
//! read), or they count twice: `reflections: true` here in a frame whose `inputs.reflections` is
//! `Forward` is refused when a forward opaque pass with probes writes the L-buffer.
//!
//! Params: `fog` (on), `fog_colour` (radiance), `fog_density` (per metre at `fog_height`),
//! `fog_height` (metres), `fog_falloff` (per metre above it), `reflections`, `ssr`,
//! `ambient_occlusion` (specular occlusion from the SSAO), `mode` ("clustered" or "brute_force").

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    fog: bool,
    fog_colour: (f32, f32, f32),
    fog_density: f32,
    fog_height: f32,
    fog_falloff: f32,
    reflections: bool,
    ssr: bool,
    ambient_occlusion: bool,
    /// "clustered" (the probes of the pixel's cell) or "brute_force" (every probe: the reference).
    mode: String,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            fog: true,
            fog_colour: (0.05, 0.045, 0.04),
            fog_density: 0.03,
            fog_height: 0.0,
            fog_falloff: 0.5,
            reflections: true,
            ssr: true,
            ambient_occlusion: true,
            mode: "clustered".into(),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    fog: [f32; 4],
    fog_shape: [f32; 4],
    switches: [u32; 4],
}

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
    let params: Params = ctx.params()?;
    ctx.expect(Usage::ColorAttachment, 1)?;
    if params.reflections {
        refuse_reflections_added_twice(ctx)?;
    }
    let (r, g, b) = params.fog_colour;
    let numbers = [
        r,
        g,
        b,
        params.fog_density,
        params.fog_height,
        params.fog_falloff,
    ];
    if numbers.iter().any(|x| !x.is_finite()) || params.fog_density < 0.0 {
        return Err(ctx.error("fog numbers must be finite, fog_density >= 0"));
    }
    let every_probe = match params.mode.as_str() {
        "clustered" => 0,
        "brute_force" => 1,
        other => {
            return Err(ctx.error(format!(
                "mode '{other}': expected \"clustered\" or \"brute_force\""
            )));
        }
    };
    let settings = Settings {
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
            every_probe,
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
