//! Passes and their accesses: each access's resource found, its usage checked against its
//! resource and list, its mip and layer ranges resolved, and no sub-resource touched twice.

use crate::desc::{AccessDesc, FrameDesc, Lifetime, Queue, Usage};
use crate::error::{ErrorKind as K, GraphError};
use crate::graph::{
    Access, Name, Params, Pass, Resource, ResourceId, ResourceKind, queue_name, usage_name,
    usage_writes,
};
use crate::parse::SourceMap;

use super::names::{NameIndex, closest, duplicate, duplicate_names};

pub(super) fn resolve_passes(
    desc: &FrameDesc,
    map: &SourceMap,
    resources: &[Resource],
    by_name: &NameIndex,
    (mut passes, mut accesses): (Vec<Pass>, Vec<Access>),
    errors: &mut Vec<GraphError>,
) -> (Vec<Pass>, Vec<Access>) {
    for (first, again) in duplicate_names(&desc.passes, |p| p.name.as_str()) {
        let name = &desc.passes[again].name;
        errors.push(duplicate(
            "pass",
            name,
            map.pass(first).spans.field("name"),
            map.pass(again).spans.field("name"),
        ));
    }
    for (index, pass) in desc.passes.iter().enumerate() {
        let spans = map.pass(index);
        let start = accesses.len();
        let listed = pass
            .reads
            .iter()
            .enumerate()
            .map(|(i, a)| (a, false, spans.access(false, i)));
        let listed = listed.chain(
            pass.writes
                .iter()
                .enumerate()
                .map(|(i, a)| (a, true, spans.access(true, i))),
        );
        for (access, in_writes, access_spans) in listed {
            let Some(id) = by_name.get(access.resource.as_str()) else {
                let mut err = GraphError::new(
                    K::UnknownResource,
                    format!(
                        "pass '{}' uses unknown resource '{}'",
                        pass.name, access.resource
                    ),
                )
                .at(access_spans.field("resource"), "no resource has this name");
                err = match closest(&access.resource, resources.iter().map(|r| r.name.as_str())) {
                    Some(near) => err.help(format!("did you mean '{near}'?")),
                    None => err.help("declare it under `resources`"),
                };
                errors.push(err);
                continue;
            };
            if let Some(resolved) = check_access(
                &pass.name,
                pass.queue,
                access,
                in_writes,
                &resources[id.index()],
                access_spans,
                errors,
            ) {
                accesses.push(Access {
                    resource: id,
                    span: access_spans.item.clone(),
                    ..resolved
                });
            }
        }
        check_overlaps(&pass.name, resources, &accesses[start..], errors);
        if let Some((text, offset)) = &spans.params {
            moved_params(&pass.name, text, *offset, errors);
        }
        let params = spans
            .params
            .clone()
            .map(|(text, offset)| Params { text, offset })
            .or_else(|| {
                pass.params.as_ref().map(|v| Params {
                    text: ron::to_string(v).unwrap_or_default(),
                    offset: 0,
                })
            })
            .map(Box::new);
        passes.push(Pass {
            name: Name::new(&pass.name),
            kind: Name::new(&pass.kind),
            queue: pass.queue,
            access_bounds: (start as u32, accesses.len() as u32),
            params,
            side_effect: pass.side_effect,
            span: spans.spans.field("name"),
        });
    }
    (passes, accesses)
}

/// Checks one access against its resource; returns it with ranges resolved (resource id unset).
fn check_access(
    pass: &str,
    queue: Queue,
    access: &AccessDesc,
    in_writes: bool,
    resource: &Resource,
    spans: &crate::parse::ItemSpans,
    errors: &mut Vec<GraphError>,
) -> Option<Access> {
    let usage = access.usage;
    let name = &resource.name;
    let before = errors.len();
    if usage_writes(usage) != in_writes {
        let (listed, belongs) = if in_writes {
            ("writes", "reads")
        } else {
            ("reads", "writes")
        };
        errors.push(
            GraphError::new(
                K::WrongDirection,
                format!(
                    "pass '{pass}' lists '{name}' as {} under `{listed}`",
                    usage_name(usage)
                ),
            )
            .at(
                spans.field("usage"),
                format!(
                    "{} {}",
                    usage_name(usage),
                    if in_writes { "only reads" } else { "writes" }
                ),
            )
            .help(format!("move this access to `{belongs}`")),
        );
    }
    let fits = match (&resource.kind, usage) {
        (ResourceKind::Texture(t), Usage::DepthWrite | Usage::DepthRead) if !t.format.depth => {
            Err(format!(
                "{} needs a depth format, and '{name}' is {}",
                usage_name(usage),
                t.format.name
            ))
        }
        (
            ResourceKind::Texture(t),
            Usage::ColorAttachment
            | Usage::StorageRead
            | Usage::StorageWrite
            | Usage::StorageReadWrite
            | Usage::Present,
        ) if t.format.depth => Err(format!(
            "{} needs a colour format, and '{name}' is {}",
            usage_name(usage),
            t.format.name
        )),
        (
            ResourceKind::Texture(_),
            Usage::Uniform | Usage::Vertex | Usage::Index | Usage::Indirect,
        ) => Err(format!(
            "{} is a buffer usage, and '{name}' is a texture",
            usage_name(usage)
        )),
        (
            ResourceKind::Buffer { .. },
            Usage::Sampled
            | Usage::ColorAttachment
            | Usage::DepthWrite
            | Usage::DepthRead
            | Usage::Present,
        ) => Err(format!(
            "{} is a texture usage, and '{name}' is a buffer",
            usage_name(usage)
        )),
        _ => Ok(()),
    };
    if let Err(why) = fits {
        errors.push(
            GraphError::new(
                K::UsageMismatch,
                format!(
                    "pass '{pass}' uses '{name}' as {}: {why}",
                    usage_name(usage)
                ),
            )
            .at(spans.field("usage"), "does not fit the resource")
            .at(resource.span.clone(), "declared here")
            .help("pick a usage that fits the resource, or a resource that fits the usage"),
        );
    }
    // Present stays allowed on async compute: presenting from a compute queue family is how
    // async post avoids stalling the next frame's graphics work behind this frame's present.
    let graphics_only = matches!(
        usage,
        Usage::ColorAttachment
            | Usage::DepthWrite
            | Usage::DepthRead
            | Usage::Vertex
            | Usage::Index
    );
    if queue == Queue::AsyncCompute && graphics_only {
        errors.push(
            GraphError::new(
                K::QueueMismatch,
                format!(
                    "pass '{pass}' runs on the {} queue but uses '{name}' as {}",
                    queue_name(queue),
                    usage_name(usage)
                ),
            )
            .at(spans.field("usage"), "needs the graphics queue")
            .help("use a storage usage on async compute, or move the pass to `queue: Graphics`"),
        );
    }
    if access.previous && resource.lifetime != Lifetime::History {
        errors.push(
            GraphError::new(K::PreviousOfNonHistory, format!("pass '{pass}' reads last frame's copy of '{name}', which is not a History resource"))
                .at(spans.field("previous"), "previous: true")
                .at(resource.span.clone(), "declared here")
                .help("declare the resource with `lifetime: History` to keep last frame's copy"),
        );
    }
    if access.previous && in_writes {
        errors.push(
            GraphError::new(
                K::PreviousOfNonHistory,
                format!("pass '{pass}' writes last frame's copy of '{name}'"),
            )
            .at(spans.field("previous"), "previous: true")
            .help("last frame's copy is read-only; write the current copy (drop `previous`)"),
        );
    }
    let mips = resolve_range(
        pass,
        name,
        "mips",
        access.mips,
        resource.mips(),
        spans,
        errors,
    );
    let layers = resolve_range(
        pass,
        name,
        "layers",
        access.layers,
        resource.layers(),
        spans,
        errors,
    );
    (errors.len() == before).then(|| Access {
        resource: ResourceId(0),
        usage,
        mips,
        layers,
        previous: access.previous,
        span: spans.item.clone(),
    })
}

/// A `(base, count)` range checked against `total`; absent means all of it. Inlined: the
/// usual access names no range, and only a bad one pays for building the error.
#[inline]
fn resolve_range(
    pass: &str,
    name: &Name,
    what: &str,
    range: Option<(u32, u32)>,
    total: u32,
    spans: &crate::parse::ItemSpans,
    errors: &mut Vec<GraphError>,
) -> (u32, u32) {
    let Some((base, count)) = range else {
        return (0, total);
    };
    if count == 0 || base.checked_add(count).is_none_or(|end| end > total) {
        errors.push(bad_range(pass, name, what, (base, count), total, spans));
        return (0, total);
    }
    (base, count)
}

#[cold]
fn bad_range(
    pass: &str,
    name: &Name,
    what: &str,
    (base, count): (u32, u32),
    total: u32,
    spans: &crate::parse::ItemSpans,
) -> GraphError {
    GraphError::new(
        K::BadRange,
        format!("pass '{pass}' accesses {what} ({base}, {count}) of '{name}', which has {total}"),
    )
    .at(spans.field(what), "out of range")
    .help(format!(
        "a range is (base, count) with count >= 1 and base + count <= {total}"
    ))
}

fn check_overlaps(
    pass: &str,
    resources: &[Resource],
    accesses: &[Access],
    errors: &mut Vec<GraphError>,
) {
    for (i, a) in accesses.iter().enumerate() {
        for b in &accesses[..i] {
            if a.resource != b.resource || a.previous != b.previous {
                continue;
            }
            let mip_overlap = a.mips.0 < b.mips.0 + b.mips.1 && b.mips.0 < a.mips.0 + a.mips.1;
            let layer_overlap =
                a.layers.0 < b.layers.0 + b.layers.1 && b.layers.0 < a.layers.0 + a.layers.1;
            if mip_overlap && layer_overlap {
                let name = &resources[a.resource.index()].name;
                errors.push(
                    GraphError::new(K::OverlappingAccess, format!("pass '{pass}' accesses '{name}' twice ({} and {})", usage_name(b.usage), usage_name(a.usage)))
                        .at(a.span.clone(), "second access")
                        .at(b.span.clone(), "first access")
                        .help("a pass touches each sub-resource once: use one read-write usage (storage_read_write), or disjoint mips/layers"),
                );
            }
        }
    }
}

/// Refuses the params an older format gave each pass and the frame now names once under
/// `inputs`, saying what to write there instead.
fn moved_params(pass: &str, text: &str, offset: usize, errors: &mut Vec<GraphError>) {
    let Some(params) = crate::parse::struct_fields(text) else {
        return;
    };
    for (name, span) in &params.fields {
        let value = &text[span.clone()];
        let instead = match name.as_str() {
            "scene" => scene_inputs(value),
            "deferred_reflections" if value.trim() == "true" => "reflections: Deferred".into(),
            "deferred_reflections" => "reflections: Forward".into(),
            _ => continue,
        };
        errors.push(
            GraphError::new(
                K::MovedToInputs,
                format!("pass '{pass}' names `{name}` in its params, which the frame's `inputs` now holds"),
            )
            .at(offset + span.start..offset + span.end, "moved to `inputs`")
            .help(format!(
                "remove `{name}` from every pass's params and write it once at the top level of the frame: `inputs: ({instead})`"
            )),
        );
    }
}

/// What an old `scene: (file: "..", lights: .., seconds_per_frame: ..)` param becomes under
/// `inputs`: `scene: ".."` and its other fields beside it.
fn scene_inputs(value: &str) -> String {
    let Some(scene) = crate::parse::struct_fields(value) else {
        return "scene: \"scene/scenes/doom_room.ron\"".into();
    };
    let fields: Vec<String> = scene
        .fields
        .iter()
        .map(|(name, span)| {
            let name = if name == "file" { "scene" } else { name };
            format!("{name}: {}", value[span.clone()].trim())
        })
        .collect();
    fields.join(", ")
}
