//! WGSL in, a validated naga module and its group-0 interface out.
//!
//! A pass kind's shader binds the resources of its declared accesses in `@group(0)`, one binding
//! per bindable access (by slot name for a declared kind, else in declaration order: see
//! [`crate::binding_check::binding_targets`]); `@group(1)` and up are the
//! pass's own (camera, parameters). [`reflect`] lists what group 0 binds and whether the shader
//! ever writes each binding, which is all the binding check and the executor need.

use naga::{AddressSpace, Expression, Handle, ImageClass, Statement, StorageAccess, TypeInner};

/// A parsed and validated shader with its group-0 bindings.
#[derive(Debug)]
pub struct CheckedShader {
    pub module: naga::Module,
    pub info: naga::valid::ModuleInfo,
    /// Group-0 bindings, sorted by binding number.
    pub bindings: Vec<ShaderBinding>,
    /// The stages of the module's entry points.
    pub stages: wgpu::ShaderStages,
    /// The module uses subgroup operations: it needs wgpu::Features::SUBGROUP on the device.
    pub needs_subgroups: bool,
    /// Where it does, the same source with subgroups of one lane (shaders/single_lane.wgsl), for
    /// a device without them: validated without the subgroup capabilities.
    pub single_lane: Option<naga::Module>,
}

/// Stand-ins for the subgroup built-ins, each lane its own subgroup.
const SINGLE_LANE: &str = include_str!("../../shaders/single_lane.wgsl");

/// Validation capabilities of a device without subgroup operations.
fn without_subgroups() -> naga::valid::Capabilities {
    naga::valid::Capabilities::all()
        - naga::valid::Capabilities::SUBGROUP
        - naga::valid::Capabilities::SUBGROUP_BARRIER
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShaderBinding {
    pub binding: u32,
    /// The WGSL variable's name.
    pub name: String,
    pub ty: BindingType,
    /// Some function stores to it (image store, store through a pointer into it, or an atomic).
    pub written: bool,
    /// Only reference entry points (named `*_reference`) use it: a pass that runs none of them
    /// may leave it undeclared (see [`REFERENCE_SUFFIX`]).
    pub optional: bool,
}

/// Entry points whose name ends so are a kind's reference mode (e.g. `particles`' per-pixel
/// lighting): they may bind group-0 resources the production entry points do not, which a
/// frame declares only where the pass selects that mode. The binding check lets such a binding
/// go undeclared; the pass refuses its reference mode unless the frame declares it.
pub const REFERENCE_SUFFIX: &str = "_reference";

#[derive(Clone, Debug, PartialEq)]
pub enum BindingType {
    /// `arrayed`: a `_array` view (what a texture with more than one layer binds as).
    SampledTexture {
        depth: bool,
        arrayed: bool,
    },
    StorageTexture {
        format: naga::StorageFormat,
        read: bool,
        write: bool,
        arrayed: bool,
    },
    UniformBuffer,
    StorageBuffer {
        read_only: bool,
    },
    /// Samplers and anything else: never a graph resource.
    Other(String),
}

impl std::fmt::Display for BindingType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BindingType::SampledTexture { depth, arrayed } => write!(
                f,
                "texture{}_2d{}",
                if *depth { "_depth" } else { "" },
                if *arrayed { "_array" } else { "" }
            ),
            BindingType::StorageTexture {
                format,
                read,
                write,
                arrayed,
            } => {
                let access = match (read, write) {
                    (true, true) => "read_write",
                    (true, false) => "read",
                    _ => "write",
                };
                let array = if *arrayed { "_array" } else { "" };
                write!(f, "texture_storage_2d{array}<{format:?}, {access}>")
            }
            BindingType::UniformBuffer => f.write_str("var<uniform>"),
            BindingType::StorageBuffer { read_only: true } => f.write_str("var<storage, read>"),
            BindingType::StorageBuffer { read_only: false } => {
                f.write_str("var<storage, read_write>")
            }
            BindingType::Other(what) => f.write_str(what),
        }
    }
}

/// Parses and validates `source`; the error is naga's rendered message.
pub fn check_shader(label: &str, source: &str) -> Result<CheckedShader, String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| e.emit_to_string_with_path(source, label))?;
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    let info = validator
        .validate(&module)
        .map_err(|e| e.emit_to_string_with_path(source, label))?;
    let mut bindings = reflect(&module);
    let optional = reference_only_globals(&module, &info);
    for binding in &mut bindings {
        binding.optional = optional.contains(&binding.binding);
    }
    // Whatever fails to validate without the subgroup capabilities uses subgroup operations.
    let needs_subgroups =
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), without_subgroups())
            .validate(&module)
            .is_err();
    let single_lane = needs_subgroups
        .then(|| single_lane_module(label, source))
        .transpose()?;
    let stages = module
        .entry_points
        .iter()
        .fold(wgpu::ShaderStages::NONE, |stages, ep| {
            stages
                | match ep.stage {
                    naga::ShaderStage::Vertex => wgpu::ShaderStages::VERTEX,
                    naga::ShaderStage::Fragment => wgpu::ShaderStages::FRAGMENT,
                    naga::ShaderStage::Compute => wgpu::ShaderStages::COMPUTE,
                    _ => wgpu::ShaderStages::NONE,
                }
        });
    Ok(CheckedShader {
        module,
        info,
        bindings,
        stages,
        needs_subgroups,
        single_lane,
    })
}

/// `source` with the single-lane stand-ins before it, validated as a device without subgroups
/// would; an error names the subgroup operation the stand-ins lack.
fn single_lane_module(label: &str, source: &str) -> Result<naga::Module, String> {
    let source = format!("{SINGLE_LANE}\n{source}");
    let module = naga::front::wgsl::parse_str(&source)
        .map_err(|e| e.emit_to_string_with_path(&source, label))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), without_subgroups())
        .validate(&module)
        .map_err(|e| {
            format!(
                "{label} without subgroups (shaders/single_lane.wgsl has no stand-in for a \
                 subgroup operation it uses):\n{}",
                e.emit_to_string_with_path(&source, label)
            )
        })?;
    Ok(module)
}

/// The group-0 bindings of a module.
pub fn reflect(module: &naga::Module) -> Vec<ShaderBinding> {
    let written = written_globals(module);
    let mut bindings: Vec<ShaderBinding> = module
        .global_variables
        .iter()
        .filter_map(|(handle, var)| {
            let binding = var.binding.as_ref().filter(|b| b.group == 0)?;
            let inner = &module.types[var.ty].inner;
            let ty = match (var.space, inner) {
                (AddressSpace::Uniform, _) => BindingType::UniformBuffer,
                (AddressSpace::Storage { access }, _) => BindingType::StorageBuffer {
                    read_only: !access.contains(StorageAccess::STORE),
                },
                (
                    AddressSpace::Handle,
                    TypeInner::Image {
                        class: ImageClass::Sampled { .. },
                        arrayed,
                        ..
                    },
                ) => BindingType::SampledTexture {
                    depth: false,
                    arrayed: *arrayed,
                },
                (
                    AddressSpace::Handle,
                    TypeInner::Image {
                        class: ImageClass::Depth { .. },
                        arrayed,
                        ..
                    },
                ) => BindingType::SampledTexture {
                    depth: true,
                    arrayed: *arrayed,
                },
                (
                    AddressSpace::Handle,
                    TypeInner::Image {
                        class: ImageClass::Storage { format, access },
                        arrayed,
                        ..
                    },
                ) => BindingType::StorageTexture {
                    format: *format,
                    read: access.contains(StorageAccess::LOAD),
                    write: access.contains(StorageAccess::STORE),
                    arrayed: *arrayed,
                },
                (_, TypeInner::Sampler { .. }) => BindingType::Other("sampler".into()),
                _ => BindingType::Other("an unsupported binding".into()),
            };
            Some(ShaderBinding {
                binding: binding.binding,
                name: var
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("binding {}", binding.binding)),
                ty,
                written: written.contains(&handle),
                optional: false,
            })
        })
        .collect();
    bindings.sort_by_key(|b| b.binding);
    bindings
}

/// The group-0 binding numbers used by some reference entry point and by no other.
fn reference_only_globals(module: &naga::Module, info: &naga::valid::ModuleInfo) -> Vec<u32> {
    let used = |reference: bool| -> Vec<u32> {
        module
            .entry_points
            .iter()
            .enumerate()
            .filter(|(_, ep)| ep.name.ends_with(REFERENCE_SUFFIX) == reference)
            .flat_map(|(i, _)| {
                let ep = info.get_entry_point(i);
                module
                    .global_variables
                    .iter()
                    .filter(move |(handle, _)| !ep[*handle].is_empty())
                    .filter_map(|(_, var)| var.binding.as_ref().filter(|b| b.group == 0))
                    .map(|b| b.binding)
            })
            .collect()
    };
    let production = used(false);
    let mut only = used(true);
    only.retain(|b| !production.contains(b));
    only
}

/// Globals that some function or entry point stores to.
fn written_globals(module: &naga::Module) -> Vec<Handle<naga::GlobalVariable>> {
    let mut written = Vec::new();
    let functions = module
        .functions
        .iter()
        .map(|(_, f)| f)
        .chain(module.entry_points.iter().map(|ep| &ep.function));
    for function in functions {
        visit_block(&function.body, &mut |target| {
            if let Some(global) = root_global(function, target) {
                written.push(global);
            }
        });
    }
    written
}

fn visit_block(block: &naga::Block, on_store: &mut impl FnMut(Handle<Expression>)) {
    for statement in block.iter() {
        match statement {
            Statement::Store { pointer, .. } | Statement::Atomic { pointer, .. } => {
                on_store(*pointer)
            }
            Statement::ImageStore { image, .. } | Statement::ImageAtomic { image, .. } => {
                on_store(*image)
            }
            Statement::Block(inner) => visit_block(inner, on_store),
            Statement::If { accept, reject, .. } => {
                visit_block(accept, on_store);
                visit_block(reject, on_store);
            }
            Statement::Switch { cases, .. } => {
                cases.iter().for_each(|c| visit_block(&c.body, on_store))
            }
            Statement::Loop {
                body, continuing, ..
            } => {
                visit_block(body, on_store);
                visit_block(continuing, on_store);
            }
            _ => {}
        }
    }
}

/// The global an access chain starts from, if it starts from one.
fn root_global(
    function: &naga::Function,
    mut expr: Handle<Expression>,
) -> Option<Handle<naga::GlobalVariable>> {
    loop {
        match function.expressions[expr] {
            Expression::GlobalVariable(global) => return Some(global),
            Expression::Access { base, .. } | Expression::AccessIndex { base, .. } => expr = base,
            _ => return None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_sees_bindings_and_stores() {
        let shader = check_shader(
            "t.wgsl",
            r#"
            @group(0) @binding(0) var src: texture_2d<f32>;
            @group(0) @binding(1) var dst: texture_storage_2d<rgba8unorm, write>;
            @group(0) @binding(2) var<storage, read_write> counts: array<u32>;
            @group(0) @binding(3) var<storage, read_write> unused: array<u32>;
            @group(1) @binding(0) var<uniform> own: vec4<f32>;
            @compute @workgroup_size(1) fn main() {
                textureStore(dst, vec2(0), textureLoad(src, vec2(0), 0) * own);
                counts[1] = 2u;
                let x = unused[0];
            }"#,
        )
        .unwrap();
        let summary: Vec<(u32, &str, bool)> = shader
            .bindings
            .iter()
            .map(|b| (b.binding, b.name.as_str(), b.written))
            .collect();
        assert_eq!(
            summary,
            [
                (0, "src", false),
                (1, "dst", true),
                (2, "counts", true),
                (3, "unused", false)
            ]
        );
        assert_eq!(
            shader.bindings[3].ty,
            BindingType::StorageBuffer { read_only: false }
        );
        assert_eq!(shader.stages, wgpu::ShaderStages::COMPUTE);
    }

    #[test]
    fn subgroup_operations_are_found_and_their_absence_too() {
        let with = "@compute @workgroup_size(8) fn main(@builtin(local_invocation_index) i: u32) {
                let smallest = subgroupMin(i);
            }";
        let without =
            "@compute @workgroup_size(8) fn main(@builtin(local_invocation_index) i: u32) {
                let smallest = min(i, 3u);
            }";
        assert!(check_shader("with", with).unwrap().needs_subgroups);
        assert!(!check_shader("without", without).unwrap().needs_subgroups);
        let registry = crate::Registry::builtin();
        let needs = |kind: &str| registry.shader(kind).unwrap().unwrap().needs_subgroups;
        assert!(needs("forward_opaque") && needs("probe_capture") && needs("particle_light_atlas"));
        assert!(!needs("tonemap") && !needs("ssao"));
    }

    #[test]
    fn every_kind_with_subgroup_operations_validates_with_subgroups_of_one_lane() {
        let registry = crate::Registry::builtin();
        for kind in registry.names() {
            let Some(shader) = registry.shader(kind).unwrap() else {
                continue;
            };
            assert_eq!(
                shader.single_lane.is_some(),
                shader.needs_subgroups,
                "{kind}"
            );
        }
        let unknown =
            "@compute @workgroup_size(8) fn main(@builtin(local_invocation_index) i: u32) {
                let total = subgroupAdd(i);
            }";
        let error = check_shader("add", unknown).unwrap_err();
        assert!(
            error.contains("single_lane.wgsl has no stand-in"),
            "{error}"
        );
    }

    #[test]
    fn a_broken_shader_reports_naga_error_text() {
        let err = check_shader("bad.wgsl", "fn main( {").unwrap_err();
        assert!(err.contains("bad.wgsl"), "{err}");
    }
}
