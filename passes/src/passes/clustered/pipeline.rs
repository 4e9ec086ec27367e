//! The render pipeline every room pass builds: the room's vertices and instances (room.rs), back faces culled,
//! `vs_main`/`fs_main` of the kind's shader, group 0 the graph's resources.

use crate::registry::{SetupContext, SetupError};

/// A room pipeline labelled `label` (its layout is labelled with the pass's name), depth-testing
/// against `depth` as [`super::super::depth_state`] does; `targets: None` is a depth-only
/// pipeline (no fragment stage).
pub(super) fn room_pipeline(
    ctx: &SetupContext<'_>,
    label: &str,
    own: &[&wgpu::BindGroupLayout],
    depth: wgpu::TextureFormat,
    depth_write: bool,
    targets: Option<&[Option<wgpu::ColorTargetState>]>,
) -> Result<wgpu::RenderPipeline, SetupError> {
    let module = ctx.shader_module()?;
    // Only the instance attributes `vs_main` declares: the validation layer warns of a bound
    // attribute the shader does not consume (`previous` is pre-Z's alone).
    let inputs = ctx
        .shader
        .map(|(_, checked)| vertex_inputs(&checked.module, "vs_main"))
        .unwrap_or_default();
    let instance: Vec<wgpu::VertexAttribute> = super::room::RoomInstance::ATTRIBUTES
        .into_iter()
        .filter(|a| inputs.contains(&a.shader_location))
        .collect();
    Ok(ctx
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&super::layout(ctx, own)),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(super::room::RoomVertex::LAYOUT),
                    Some(super::room::RoomInstance::layout(&instance)),
                ],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: Some(wgpu::Face::Back),
                ..Default::default()
            },
            depth_stencil: Some(super::super::depth_state(depth, depth_write)),
            multisample: Default::default(),
            fragment: targets.map(|targets| wgpu::FragmentState {
                module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        }))
}

/// The locations of the vertex inputs of entry point `entry` (its arguments and the members of
/// its struct arguments).
fn vertex_inputs(module: &naga::Module, entry: &str) -> Vec<u32> {
    let location = |binding: &Option<naga::Binding>| match binding {
        Some(naga::Binding::Location { location, .. }) => Some(*location),
        _ => None,
    };
    let Some(point) = module.entry_points.iter().find(|e| e.name == entry) else {
        return Vec::new();
    };
    point
        .function
        .arguments
        .iter()
        .flat_map(|argument| match &module.types[argument.ty].inner {
            naga::TypeInner::Struct { members, .. } => members
                .iter()
                .filter_map(|m| location(&m.binding))
                .collect::<Vec<_>>(),
            _ => location(&argument.binding).into_iter().collect::<Vec<_>>(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn vertex_inputs_are_the_locations_of_arguments_and_their_struct_members() {
        let module = naga::front::wgsl::parse_str(
            "struct V { @location(0) p: vec3<f32>, @location(3) o: vec3<f32> };
             @vertex fn vs_main(v: V, @location(4) q: vec3<f32>, @builtin(vertex_index) i: u32)
                 -> @builtin(position) vec4<f32> { return vec4<f32>(v.p + v.o + q, f32(i)); }",
        )
        .unwrap();
        assert_eq!(super::vertex_inputs(&module, "vs_main"), vec![0, 3, 4]);
        assert_eq!(super::vertex_inputs(&module, "absent"), Vec::<u32>::new());
    }
}
