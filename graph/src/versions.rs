//! The reads whose version changed when reads began to see the writer declared before them.
//!
//! Until fgc-schedule/2, a read saw its sub-resource's final contents for the frame, wherever
//! it was declared. Now it sees the version its place in the file gives it (see
//! [`crate::graph`]): the last writer declared before it, or for a Persistent, Imported or
//! History resource read before every writer, last frame's contents. The two agree unless a
//! writer of the sub-resource is declared after the reader (and, for a transient, another
//! before it). `fgc check` prints a note for each read where they differ, so no existing file
//! changes meaning silently.

use crate::error::{ErrorKind, GraphError};
use crate::graph::{Graph, Name, PassId, ResourceId, TouchKind, per_subresource};

/// One note per (reading pass, resource) whose read of some sub-resource now sees another
/// version than its final contents, at that read; in declaration order of the readers.
pub fn changed_reads(graph: &Graph) -> Vec<GraphError> {
    // (reader, resource, the writer it sees now or None for last frame's, the last writer)
    let mut changed: Vec<(PassId, ResourceId, Option<PassId>, PassId)> = Vec::new();
    for run in per_subresource(&graph.touches) {
        let transient = graph.resource(run[0].resource).is_transient();
        let mut writer = None;
        for (i, t) in run.iter().enumerate() {
            match t.kind {
                TouchKind::Write => writer = Some(t.pass),
                TouchKind::Previous => {}
                TouchKind::Read => {
                    let later = run[i + 1..]
                        .iter()
                        .rev()
                        .find(|n| n.kind == TouchKind::Write);
                    // A transient read before every writer still sees the last one.
                    if let Some(later) = later
                        && (writer.is_some() || !transient)
                    {
                        changed.push((t.pass, t.resource, writer, later.pass));
                    }
                }
            }
        }
    }
    changed.sort_unstable_by_key(|&(reader, resource, _, _)| (reader, resource));
    changed.dedup_by_key(|&mut (reader, resource, _, _)| (reader, resource));
    changed
        .into_iter()
        .map(|(reader, resource, seen, next)| note(graph, reader, resource, seen, next))
        .collect()
}

fn note(
    graph: &Graph,
    reader: PassId,
    resource: ResourceId,
    seen: Option<PassId>,
    next: PassId,
) -> GraphError {
    let name = |p: PassId| -> &Name { &graph.pass(p).name };
    let r = graph.resource(resource);
    let span = graph
        .accesses_of(reader)
        .iter()
        .find(|a| a.resource == resource && !a.previous)
        .map_or(graph.pass(reader).span.clone(), |a| a.span.clone());
    let version = match seen {
        Some(w) => format!("the version '{}' writes", name(w)),
        None => "last frame's contents".to_string(),
    };
    GraphError::new(
        ErrorKind::VersionChanged,
        format!(
            "pass '{}' reads {version} of '{}', no longer the frame's final '{}'",
            name(reader),
            r.name,
            r.name
        ),
    )
    .at(span, "read here")
    .at(
        graph.pass(next).span.clone(),
        format!("declared later, writes '{}' after this read", r.name),
    )
    .help(format!(
        "a read sees the last writer declared before it; to read the final '{}', declare '{}' after '{}'",
        r.name,
        name(reader),
        name(next)
    ))
}
