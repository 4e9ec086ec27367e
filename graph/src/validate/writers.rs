//! Writers: every read (a transient's, a persistent's, last frame's history) and every output
//! has a pass that writes it; outputs are resolved to resources.

use crate::desc::{FrameDesc, Lifetime};
use crate::error::{ErrorKind as K, GraphError};
use crate::graph::{Access, Pass, Resource, ResourceId, Touch, TouchKind, per_subresource};
use crate::parse::SourceMap;

use super::names::{NameIndex, closest};

pub(super) fn check_reads_have_writers(
    resources: &[Resource],
    (passes, accesses): (&[Pass], &[Access]),
    touches: &[Touch],
    errors: &mut Vec<GraphError>,
) {
    // One report per resource: its runs are consecutive (touches are sorted by resource), so
    // the last resource reported is the only one to remember.
    let mut reported: Option<usize> = None;
    for run in per_subresource(touches) {
        let (r, sub) = (run[0].resource.index(), run[0].sub as usize);
        let resource = &resources[r];
        let written = run.iter().any(|t| t.kind == TouchKind::Write);
        let unfed = matches!(
            resource.lifetime,
            Lifetime::Transient | Lifetime::Persistent
        );
        if written || reported == Some(r) || !unfed {
            continue;
        }
        if let Some(read) = run.iter().find(|t| t.kind == TouchKind::Read) {
            reported = Some(r);
            let pass = &passes[read.pass.index()];
            let what = subresource_name(resource, sub);
            let read_here = access_span(pass, accesses, ResourceId(r as u32));
            let message = format!("pass '{}' reads {what}, which no pass writes", pass.name);
            errors.push(if resource.lifetime == Lifetime::Transient {
                GraphError::new(K::ReadBeforeWrite, message)
                    .at(read_here, "read here")
                    .at(resource.span.clone(), "transient: undefined at the start of every frame")
                    .help("add a pass that writes it, or declare it Persistent or Imported if its contents come from elsewhere")
            } else {
                // A Persistent resource's contents come from the graph's own earlier frames.
                GraphError::new(K::PersistentNeverWritten, message)
                    .at(read_here, "read here")
                    .at(resource.span.clone(), "persistent: holds only what passes of this graph wrote")
                    .help("add a pass that writes it (a cached or first-frame bake), or declare it Imported if its contents come from outside the graph")
            });
        }
    }
    for (r, resource) in resources.iter().enumerate() {
        if resource.lifetime != Lifetime::History {
            continue;
        }
        let mine = &touches[touches.partition_point(|t| t.resource.index() < r)
            ..touches.partition_point(|t| t.resource.index() <= r)];
        if !mine.iter().any(|t| t.kind == TouchKind::Write)
            && let Some(reader) = mine
                .iter()
                .find(|t| t.kind == TouchKind::Previous)
                .map(|t| t.pass)
        {
            let pass = &passes[reader.index()];
            errors.push(
                GraphError::new(
                    K::HistoryNeverWritten,
                    format!(
                        "pass '{}' reads last frame's '{}', which no pass writes",
                        pass.name, resource.name
                    ),
                )
                .at(
                    access_span(pass, accesses, ResourceId(r as u32)),
                    "read here",
                )
                .help("a History resource needs a pass that writes this frame's copy"),
            );
        }
    }
}

fn subresource_name(resource: &Resource, sub: usize) -> String {
    if resource.subresource_count() == 1 {
        return format!("'{}'", resource.name);
    }
    let layers = resource.layers() as usize;
    format!(
        "'{}' mip {} layer {}",
        resource.name,
        sub / layers,
        sub % layers
    )
}

fn access_span(pass: &Pass, accesses: &[Access], resource: ResourceId) -> std::ops::Range<usize> {
    accesses[pass.access_range()]
        .iter()
        .find(|a| a.resource == resource)
        .map_or(pass.span.clone(), |a| a.span.clone())
}

pub(super) fn resolve_outputs(
    desc: &FrameDesc,
    map: &SourceMap,
    by_name: &NameIndex,
    errors: &mut Vec<GraphError>,
) -> Vec<ResourceId> {
    let mut outputs = Vec::new();
    for (i, name) in desc.outputs.iter().enumerate() {
        match by_name.get(name.as_str()) {
            Some(id) => outputs.push(id),
            None => errors.push(
                GraphError::new(
                    K::UnknownResource,
                    format!("output '{name}' is not a resource"),
                )
                .at(map.output(i), "no resource has this name")
                .help(match closest(name, by_name.names()) {
                    Some(near) => format!("did you mean '{near}'?"),
                    None => "outputs name resources declared under `resources`".to_string(),
                }),
            ),
        }
    }
    outputs
}

/// An output needs a writer: one of its touches (the index, not a walk over every pass).
pub(super) fn check_outputs_written(
    desc: &FrameDesc,
    map: &SourceMap,
    resources: &[Resource],
    (touches, touch_start): (&[Touch], &[u32]),
    outputs: &[ResourceId],
    errors: &mut Vec<GraphError>,
) {
    for (i, &out) in outputs.iter().enumerate() {
        let r = out.index();
        let written = touches[touch_start[r] as usize..touch_start[r + 1] as usize]
            .iter()
            .any(|t| t.kind == TouchKind::Write);
        if !written {
            let name = &resources[out.index()].name;
            errors.push(
                GraphError::new(
                    K::OutputNeverWritten,
                    format!("output '{name}' is never written"),
                )
                .at(map.output(i), "nothing writes this")
                .at(resources[out.index()].span.clone(), "declared here")
                .help(format!(
                    "add a pass that writes '{name}', or remove it from `outputs` (frame '{}')",
                    desc.name
                )),
            );
        }
    }
}
