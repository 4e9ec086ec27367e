//! The shader binding check: every pass's `@group(0)` against its declared reads and writes.
//!
//! The rule ([`binding_targets`]): a kind declared with a signature ([`crate::decl::Slot`]) binds
//! each bindable access (sampled, storage, uniform) to the `@group(0)` variable named as its
//! slot: the k-th access of a usage is the signature's k-th slot of that usage, whatever the
//! binding numbers and the order of the other usages. A kind without a declaration binds its
//! bindable accesses, in declaration order, at `@group(0) @binding(0..n)`. The check refuses a binding the description
//! does not declare, a declared access the shader does not bind, a binding whose type does not fit
//! the usage, and a declared storage write the shader only reads. It needs no GPU: `fgc check` runs it.
//! A binding only reference entry points use ([`crate::shader::REFERENCE_SUFFIX`]) may be left
//! undeclared; declared, it is checked like any other.
//!
//! A pass whose kind the registry does not have is not checked (a frame may describe passes before
//! the library implements them, as the teaching frames in frames/learn/ do); [`unknown_kinds`]
//! lists them, and the executor refuses to run one.

use fg_graph::desc::Usage;
use fg_graph::graph::{Access, Graph, ResourceKind, Span, usage_name};

use crate::decl::KindDecl;
use crate::registry::Registry;
use crate::shader::{BindingType, ShaderBinding};

/// A pass whose shader does not match what its description declares.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("pass '{pass}': {problem}")]
pub struct BindingError {
    pub pass: String,
    /// The access (or the pass) in the frame file the error is about.
    pub span: Span,
    pub problem: Problem,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Problem {
    #[error("the shader of kind '{kind}' does not compile:\n{message}")]
    Shader { kind: String, message: String },
    #[error(
        "its shader binds @group(0) @binding({binding}) `{name}` ({ty}), which the pass does not declare"
    )]
    Undeclared {
        binding: u32,
        name: String,
        ty: String,
    },
    #[error(
        "it declares '{resource}' as {usage}, bindable access {binding}, but its shader has no @group(0) @binding({binding})"
    )]
    Unbound {
        binding: u32,
        resource: String,
        usage: &'static str,
    },
    #[error(
        "it declares '{resource}' as {usage}, its slot `{slot}`, but its shader binds no `{slot}` in @group(0)"
    )]
    SlotUnbound {
        slot: String,
        resource: String,
        usage: &'static str,
    },
    #[error(
        "it declares '{resource}' as {usage}, but kind '{kind}' has no {usage} slot for it (its signature: {signature})"
    )]
    NoSlot {
        kind: String,
        resource: String,
        usage: &'static str,
        signature: String,
    },
    #[error(
        "its shader binds @group(0) @binding({binding}) `{name}` as {ty}, which does not fit '{resource}' declared as {usage}"
    )]
    Mismatch {
        binding: u32,
        name: String,
        ty: String,
        resource: String,
        usage: &'static str,
    },
    #[error(
        "it declares '{resource}' as {usage}, but its shader only reads `{name}` (@binding({binding}))"
    )]
    NeverWritten {
        binding: u32,
        name: String,
        resource: String,
        usage: &'static str,
    },
    #[error(
        "its shader binds @group(0) @binding({binding}) `{name}` as {ty}, but '{resource}' has {layers} layer(s), which bind as {expected}"
    )]
    ViewDimension {
        binding: u32,
        name: String,
        ty: String,
        resource: String,
        layers: u32,
        expected: &'static str,
    },
    #[error(
        "its shader's `{name}` (@binding({binding})) is {shader_format:?}, but '{resource}' is {format}"
    )]
    Format {
        binding: u32,
        name: String,
        shader_format: naga::StorageFormat,
        resource: String,
        format: String,
    },
}

impl Problem {
    pub fn help(&self) -> &'static str {
        match self {
            Problem::Shader { .. } => "fix the WGSL",
            Problem::Undeclared { .. } => {
                "declare the resource under the pass's reads or writes (bindable accesses bind @group(0) in the order listed)"
            }
            Problem::Unbound { .. } => "remove the access, or bind it in the shader",
            Problem::SlotUnbound { .. } => {
                "name the shader's @group(0) variable as the slot (the kind's signature), or rename the slot"
            }
            Problem::NoSlot { .. } => {
                "remove the access, or add a slot of its usage to the kind's signature (its declaration)"
            }
            Problem::Mismatch { .. } => {
                "make the usage and the WGSL binding agree (sampled: texture_2d; storage: var<storage> or texture_storage_2d; uniform: var<uniform>)"
            }
            Problem::NeverWritten { .. } => "declare it storage_read, or write it in the shader",
            Problem::Format { .. } => {
                "make the texture_storage_2d format match the resource's format"
            }
            Problem::ViewDimension { .. } => {
                "a texture with more than one layer binds as a _2d_array view, one with a single layer as _2d: change the WGSL type or the resource's layers"
            }
        }
    }
}

impl miette::Diagnostic for BindingError {
    fn help<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new(self.problem.help()))
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let span = miette::SourceSpan::from(self.span.clone());
        Some(Box::new(std::iter::once(
            miette::LabeledSpan::new_primary_with_span(Some("here".into()), span),
        )))
    }
}

/// Whether a usage is bound through `@group(0)` (the others are attachments and copy or draw operands).
pub fn bindable(usage: Usage) -> bool {
    matches!(
        usage,
        Usage::Sampled
            | Usage::StorageRead
            | Usage::StorageWrite
            | Usage::StorageReadWrite
            | Usage::Uniform
    )
}

/// Checks every pass of `graph` against the built-in pass library.
pub fn check_bindings(graph: &Graph) -> Vec<BindingError> {
    check_bindings_with(graph, &Registry::builtin())
}

/// A pass whose kind the pass library does not implement.
#[derive(Clone, Debug, PartialEq)]
pub struct UnknownKind {
    pub pass: String,
    pub kind: String,
    pub span: Span,
}

/// The passes of `graph` whose kinds `registry` does not have, in declaration order.
pub fn unknown_kinds(graph: &Graph, registry: &Registry) -> Vec<UnknownKind> {
    graph
        .passes
        .iter()
        .filter(|pass| registry.kind(&pass.kind).is_none())
        .map(|pass| UnknownKind {
            pass: pass.name.to_string(),
            kind: pass.kind.to_string(),
            span: pass.span.clone(),
        })
        .collect()
}

/// Checks every pass of `graph` whose kind `registry` has against that kind's shader.
pub fn check_bindings_with(graph: &Graph, registry: &Registry) -> Vec<BindingError> {
    let mut errors = Vec::new();
    for pass in &graph.passes {
        let error = |span: Span, problem| BindingError {
            pass: pass.name.to_string(),
            span,
            problem,
        };
        if registry.kind(&pass.kind).is_none() {
            continue; // see `unknown_kinds`
        }
        let bindings = match registry.shader(&pass.kind) {
            Ok(Some(shader)) => shader.bindings.clone(),
            Ok(None) => Vec::new(),
            Err(message) => {
                errors.push(error(
                    pass.span.clone(),
                    Problem::Shader {
                        kind: pass.kind.to_string(),
                        message,
                    },
                ));
                continue;
            }
        };
        let accesses: Vec<&Access> = graph.accesses[pass.access_range()]
            .iter()
            .filter(|a| bindable(a.usage))
            .collect();
        let decl = registry.kind(&pass.kind).and_then(|k| k.decl);
        let usages: Vec<Usage> = accesses.iter().map(|a| a.usage).collect();
        let targets = binding_targets(decl.as_ref(), &usages, &bindings);
        for (shader_binding, target) in bindings.iter().zip(&targets) {
            match target.map(|i| accesses[i]) {
                Some(access) => {
                    if let Some(problem) = check_one(graph, shader_binding, access) {
                        errors.push(error(access.span.clone(), problem));
                    }
                }
                // Bound only by a reference entry point: the pass checks it when selected.
                None if shader_binding.optional => {}
                None => errors.push(error(
                    pass.span.clone(),
                    Problem::Undeclared {
                        binding: shader_binding.binding,
                        name: shader_binding.name.clone(),
                        ty: shader_binding.ty.to_string(),
                    },
                )),
            }
        }
        let slots = decl.map(|d| access_slots(&d, &usages));
        for (index, access) in accesses.iter().enumerate() {
            if targets.contains(&Some(index)) {
                continue;
            }
            let resource = graph.resource(access.resource).name.to_string();
            let usage = usage_name(access.usage);
            let problem = match (&slots, decl) {
                (Some(slots), Some(decl)) => match slots[index] {
                    Some(slot) => Problem::SlotUnbound {
                        slot: slot.to_string(),
                        resource,
                        usage,
                    },
                    None => Problem::NoSlot {
                        kind: pass.kind.to_string(),
                        resource,
                        usage,
                        signature: decl.signature_text(),
                    },
                },
                _ => Problem::Unbound {
                    binding: index as u32,
                    resource,
                    usage,
                },
            };
            errors.push(error(access.span.clone(), problem));
        }
    }
    errors
}

/// Which bindable access each group-0 binding of a shader binds: for `bindings[i]`, an index
/// into the pass's bindable accesses (`usages`, in declaration order), `None` for none. A
/// declared kind matches names ([`access_slots`] against the WGSL variable's); a kind without
/// a declaration binds the n-th bindable access at `@binding(n)`.
pub fn binding_targets(
    decl: Option<&KindDecl>,
    usages: &[Usage],
    bindings: &[ShaderBinding],
) -> Vec<Option<usize>> {
    match decl {
        None => bindings
            .iter()
            .map(|b| Some(b.binding as usize).filter(|&i| i < usages.len()))
            .collect(),
        Some(decl) => {
            let slots = access_slots(decl, usages);
            bindings
                .iter()
                .map(|b| slots.iter().position(|s| *s == Some(b.name.as_str())))
                .collect()
        }
    }
}

/// Each bindable access's slot in the kind's signature: the k-th access of a usage is the k-th
/// slot of that usage the pass declares ([`crate::decl::assign_slots`]: its optional slots of
/// the usage count only when it declares more than the required ones); `None`: the signature
/// has fewer. A missing optional slot binds nothing, which a binding only reference entry
/// points use may be.
pub fn access_slots(decl: &KindDecl, usages: &[Usage]) -> Vec<Option<&'static str>> {
    crate::decl::assign_slots(decl.signature, usages)
        .into_iter()
        .map(|slot| slot.map(|s| s.name))
        .collect()
}

fn check_one(graph: &Graph, binding: &ShaderBinding, access: &Access) -> Option<Problem> {
    let resource = graph.resource(access.resource);
    let usage = usage_name(access.usage);
    let is_texture = matches!(resource.kind, ResourceKind::Texture(_));
    let fits = match (&binding.ty, access.usage) {
        (BindingType::SampledTexture { .. }, Usage::Sampled) => is_texture,
        (BindingType::UniformBuffer, Usage::Uniform) => !is_texture,
        (BindingType::StorageBuffer { read_only: true }, Usage::StorageRead) => !is_texture,
        (
            BindingType::StorageBuffer { read_only: false },
            Usage::StorageWrite | Usage::StorageReadWrite,
        ) => !is_texture,
        (
            BindingType::StorageTexture {
                read: true,
                write: false,
                ..
            },
            Usage::StorageRead,
        ) => is_texture,
        (
            BindingType::StorageTexture {
                read: false,
                write: true,
                ..
            },
            Usage::StorageWrite,
        ) => is_texture,
        (BindingType::StorageTexture { write: true, .. }, Usage::StorageReadWrite) => is_texture,
        _ => false,
    };
    let resource_name = resource.name.to_string();
    if !fits {
        return Some(Problem::Mismatch {
            binding: binding.binding,
            name: binding.name.clone(),
            ty: binding.ty.to_string(),
            resource: resource_name,
            usage,
        });
    }
    // The executor binds a texture of more than one layer as an array view (layout.rs).
    if let (
        BindingType::SampledTexture { arrayed, .. } | BindingType::StorageTexture { arrayed, .. },
        ResourceKind::Texture(texture),
    ) = (&binding.ty, &resource.kind)
        && *arrayed != (texture.layers > 1)
    {
        return Some(Problem::ViewDimension {
            binding: binding.binding,
            name: binding.name.clone(),
            ty: binding.ty.to_string(),
            resource: resource_name,
            layers: texture.layers,
            expected: if texture.layers > 1 {
                "an array view (_2d_array)"
            } else {
                "a single view (_2d)"
            },
        });
    }
    if let (BindingType::StorageTexture { format, .. }, ResourceKind::Texture(texture)) =
        (&binding.ty, &resource.kind)
        && crate::formats::storage_format(texture.format.name) != Some(*format)
    {
        return Some(Problem::Format {
            binding: binding.binding,
            name: binding.name.clone(),
            shader_format: *format,
            resource: resource_name,
            format: texture.format.name.to_string(),
        });
    }
    let declared_write = matches!(access.usage, Usage::StorageWrite | Usage::StorageReadWrite);
    if declared_write && !binding.written {
        return Some(Problem::NeverWritten {
            binding: binding.binding,
            name: binding.name.clone(),
            resource: resource_name,
            usage,
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::registry::{Kind, SetupContext, SetupError};

    fn graph(src: &str) -> Graph {
        let (desc, map) = fg_graph::parse::parse(src).unwrap();
        fg_graph::validate::validate(&desc, &map).unwrap()
    }

    fn no_pass(_: &SetupContext<'_>) -> Result<Box<dyn crate::Pass>, SetupError> {
        Err(SetupError::Pass {
            pass: String::new(),
            span: 0..0,
            message: "test kind".into(),
        })
    }

    /// A registry with one kind, "k", whose shader is `wgsl`.
    fn check(wgsl: &'static str, frame: &str) -> Vec<Problem> {
        let mut registry = Registry::empty();
        registry.register(Kind {
            name: "k",
            shader: vec![wgsl],
            create: no_pass,
            internal_usages: &[],
            decl: None,
        });
        check_bindings_with(&graph(frame), &registry)
            .into_iter()
            .map(|e| e.problem)
            .collect()
    }

    /// As [`check`], the kind declared with `signature`.
    fn check_declared(
        wgsl: &'static str,
        frame: &str,
        signature: &'static [crate::decl::Slot],
    ) -> Vec<Problem> {
        let mut registry = Registry::empty();
        registry.register(Kind {
            name: "k",
            shader: vec![wgsl],
            create: no_pass,
            internal_usages: &[],
            decl: Some(crate::decl::KindDecl {
                params: <crate::decl::NoParams as crate::decl::Params>::specs,
                settings: None,
                signature,
            }),
        });
        check_bindings_with(&graph(frame), &registry)
            .into_iter()
            .map(|e| e.problem)
            .collect()
    }

    #[test]
    fn a_declared_kind_binds_by_slot_name_not_by_order() {
        use crate::decl::slot;
        // The storage write at binding 0, the read at 1: the reverse of the frame's order.
        let wgsl = r#"@group(0) @binding(0) var dst: texture_storage_2d<rgba8unorm, write>;
            @group(0) @binding(1) var src: texture_2d<f32>;
            @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) id: vec3<u32>) {
                textureStore(dst, id.xy, textureLoad(src, id.xy, 0));
            }"#;
        const SIGNATURE: &[crate::decl::Slot] = &[
            slot("dst", Usage::StorageWrite),
            slot("src", Usage::Sampled),
        ];
        assert_eq!(check_declared(wgsl, FRAME, SIGNATURE), []);
        // By order, binding 0 would be `src` and refused.
        assert!(matches!(
            &check(wgsl, FRAME)[..],
            [Problem::Mismatch { .. }, ..]
        ));
        // A slot the shader does not name, and a variable no slot names.
        const RENAMED: &[crate::decl::Slot] = &[
            slot("dst", Usage::StorageWrite),
            slot("source", Usage::Sampled),
        ];
        let problems = check_declared(wgsl, FRAME, RENAMED);
        assert!(
            matches!(
                &problems[..],
                [Problem::Undeclared { binding: 1, name, .. }, Problem::SlotUnbound { slot, .. }]
                    if name == "src" && slot == "source"
            ),
            "{problems:?}"
        );
        // An access of a usage the signature has no slot for.
        const NO_SAMPLED: &[crate::decl::Slot] = &[slot("dst", Usage::StorageWrite)];
        let problems = check_declared(wgsl, FRAME, NO_SAMPLED);
        assert!(
            problems.iter().any(|p| matches!(
                p,
                Problem::NoSlot {
                    usage: "sampled",
                    ..
                }
            )),
            "{problems:?}"
        );
    }

    /// src (rgba16float) -> k -> dst (rgba8unorm, storage)
    const FRAME: &str = r#"Frame(name: "t", resolution: (8, 8), outputs: ["dst"],
        resources: [Texture(name: "src", format: "rgba16float", lifetime: Imported),
                    Texture(name: "dst", format: "rgba8unorm")],
        passes: [Pass(name: "p", kind: "k", reads: [(resource: "src", usage: Sampled)],
                      writes: [(resource: "dst", usage: StorageWrite)])])"#;

    #[test]
    fn a_matching_shader_passes() {
        let wgsl = r#"@group(0) @binding(0) var src: texture_2d<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba8unorm, write>;
            @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) id: vec3<u32>) {
                textureStore(dst, id.xy, textureLoad(src, id.xy, 0));
            }"#;
        assert_eq!(check(wgsl, FRAME), []);
    }

    #[test]
    fn a_bound_texture_the_pass_does_not_declare_is_refused() {
        let wgsl = r#"@group(0) @binding(0) var src: texture_2d<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba8unorm, write>;
            @group(0) @binding(2) var secret: texture_2d<f32>;
            @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) id: vec3<u32>) {
                textureStore(dst, id.xy, textureLoad(src, id.xy, 0) + textureLoad(secret, id.xy, 0));
            }"#;
        let problems = check(wgsl, FRAME);
        assert!(
            matches!(&problems[..], [Problem::Undeclared { binding: 2, name, .. }] if name == "secret"),
            "{problems:?}"
        );
    }

    #[test]
    fn a_declared_storage_write_the_shader_only_reads_is_refused() {
        let frame = r#"Frame(name: "t", resolution: (8, 8), outputs: ["b"],
            resources: [Buffer(name: "b", bytes: 256)],
            passes: [Pass(name: "p", kind: "k", writes: [(resource: "b", usage: StorageWrite)])])"#;
        let wgsl = r#"@group(0) @binding(0) var<storage, read_write> b: array<u32>;
            @compute @workgroup_size(1) fn main() { let x = b[0]; }"#;
        assert!(matches!(
            &check(wgsl, frame)[..],
            [Problem::NeverWritten { binding: 0, .. }]
        ));
    }

    #[test]
    fn wrong_types_formats_and_missing_bindings_are_refused() {
        let wgsl = r#"@group(0) @binding(0) var<storage, read> src: array<f32>;
            @compute @workgroup_size(1) fn main() { let x = src[0]; }"#;
        let problems = check(wgsl, FRAME);
        assert!(
            matches!(
                &problems[..],
                [
                    Problem::Mismatch { binding: 0, .. },
                    Problem::Unbound { binding: 1, .. }
                ]
            ),
            "{problems:?}"
        );
        let wgsl = r#"@group(0) @binding(0) var src: texture_2d<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba16float, write>;
            @compute @workgroup_size(1) fn main() { textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0)); }"#;
        assert!(matches!(
            &check(wgsl, FRAME)[..],
            [Problem::Format { binding: 1, .. }]
        ));
    }

    #[test]
    fn a_layered_texture_must_bind_as_an_array_view_and_a_single_layer_one_must_not() {
        let single = r#"@group(0) @binding(0) var src: texture_2d<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba8unorm, write>;
            @compute @workgroup_size(1) fn main() { textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0)); }"#;
        let layered = FRAME.replace(
            r#"format: "rgba16float", lifetime: Imported"#,
            r#"format: "rgba16float", layers: 2, lifetime: Imported"#,
        );
        assert!(
            matches!(
                &check(single, &layered)[..],
                [Problem::ViewDimension {
                    binding: 0,
                    layers: 2,
                    ..
                }]
            ),
            "{:?}",
            check(single, &layered)
        );
        let array = r#"@group(0) @binding(0) var src: texture_2d_array<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba8unorm, write>;
            @compute @workgroup_size(1) fn main() { textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0, 0)); }"#;
        assert_eq!(check(array, &layered), []);
        assert!(matches!(
            &check(array, FRAME)[..],
            [Problem::ViewDimension {
                binding: 0,
                layers: 1,
                ..
            }]
        ));
    }

    #[test]
    fn a_binding_only_a_reference_entry_point_uses_may_be_undeclared_but_must_fit_if_declared() {
        let wgsl = r#"@group(0) @binding(0) var src: texture_2d<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba8unorm, write>;
            @group(0) @binding(2) var<storage, read> extra: array<f32>;
            @compute @workgroup_size(1) fn main() {
                textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0));
            }
            @compute @workgroup_size(1) fn main_reference() {
                textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0) * extra[0]);
            }"#;
        assert_eq!(check(wgsl, FRAME), []);
        // Declared, as a storage write where the shader reads: refused like any binding.
        let declared = FRAME
            .replace(r#"outputs: ["dst"]"#, r#"outputs: ["dst", "b"]"#)
            .replace(
                r#"Texture(name: "dst", format: "rgba8unorm")"#,
                r#"Texture(name: "dst", format: "rgba8unorm"), Buffer(name: "b", bytes: 256)"#,
            )
            .replace(
                r#"writes: [(resource: "dst", usage: StorageWrite)]"#,
                r#"writes: [(resource: "dst", usage: StorageWrite), (resource: "b", usage: StorageWrite)]"#,
            );
        assert!(
            matches!(
                &check(wgsl, &declared)[..],
                [Problem::Mismatch { binding: 2, .. }]
            ),
            "{:?}",
            check(wgsl, &declared)
        );
        // Used by a production entry point too: no longer optional.
        let both = wgsl.replace(
            "textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0));",
            "textureStore(dst, vec2(0u), textureLoad(src, vec2(0u), 0) * extra[1]);",
        );
        let both: &'static str = Box::leak(both.into_boxed_str());
        assert!(matches!(
            &check(both, FRAME)[..],
            [Problem::Undeclared { binding: 2, .. }]
        ));
    }

    #[test]
    fn broken_shaders_are_errors_and_unknown_kinds_are_listed_not_checked() {
        assert!(matches!(
            &check("fn (", FRAME)[..],
            [Problem::Shader { .. }]
        ));
        let other = FRAME.replace("kind: \"k\"", "kind: \"nope\"");
        assert_eq!(check("", &other), []);
        let unknown = unknown_kinds(&graph(&other), &Registry::builtin());
        assert_eq!(unknown.len(), 1);
        assert_eq!((&*unknown[0].pass, &*unknown[0].kind), ("p", "nope"));
    }
}
