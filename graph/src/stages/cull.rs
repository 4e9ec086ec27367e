//! Cull: keep the passes that reach an output or have a side effect, drop the rest.
//!
//! A version of a sub-resource is *needed* when it belongs to an output (the frame's last
//! version) or a live pass reads it (the version its place in the file gives it; see
//! [`crate::graph`]). Every pass that writes a needed version or an earlier one of that
//! sub-resource is live (a later writer may only blend over an earlier one, so all earlier
//! writers count), and so is every pass with `side_effect`. So a writer is culled when no
//! needed version builds on it: one whose sub-resource nothing reads, or one declared after
//! every read of a sub-resource that is no output. A `storage_read_write` is a read as well as
//! a write: a live pass that reads and writes a buffer in place keeps the writers before it
//! alive even when nothing reads the version it leaves.

use crate::desc::Usage;
use crate::graph::{Graph, PassId, ResourceId, TouchKind};

pub const NO_PATH_TO_OUTPUT: &str = "no path to an output";

/// `live[p]` for every pass. O(touches log touches).
pub fn cull(graph: &Graph) -> Vec<bool> {
    let mut live = vec![false; graph.passes.len()];
    let mut stack: Vec<usize> = Vec::with_capacity(graph.passes.len());
    // `reader`: the live pass reading the sub-resource, or None for its last version (an
    // output, a `previous` read).
    let need = |(resource, sub): (ResourceId, usize),
                reader: Option<PassId>,
                live: &mut Vec<bool>,
                stack: &mut Vec<usize>| {
        let touches = graph.touches_of(resource);
        // Most resources have one sub-resource: all their touches are of it.
        let start = if sub == 0 {
            0
        } else {
            touches.partition_point(|t| (t.sub as usize) < sub)
        };
        let run = &touches[start..];
        let run = &run[..run.partition_point(|t| t.sub as usize == sub)];
        // The read sees the writers declared before it; where there are none it sees the
        // last version (a transient's) or last frame's (the others'), made by every writer.
        let before = reader.map_or(run.len(), |r| run.partition_point(|t| t.pass < r));
        let writers = if run[..before].iter().any(|t| t.kind == TouchKind::Write) {
            &run[..before]
        } else {
            run
        };
        for t in writers {
            let w = t.pass.index();
            if t.kind == TouchKind::Write && !live[w] {
                live[w] = true;
                stack.push(w);
            }
        }
    };
    for &out in &graph.outputs {
        for sub in 0..graph.resource(out).subresource_count() {
            need((out, sub), None, &mut live, &mut stack);
        }
    }
    for (p, pass) in graph.passes.iter().enumerate() {
        if pass.side_effect && !live[p] {
            live[p] = true;
            stack.push(p);
        }
    }
    while let Some(p) = stack.pop() {
        for a in graph
            .accesses_of(PassId(p as u32))
            .iter()
            .filter(|a| !a.is_write() || a.usage == Usage::StorageReadWrite)
        {
            let reader = (!a.previous).then_some(PassId(p as u32));
            for sub in a.subresources(graph.resource(a.resource).layers()) {
                need((a.resource, sub), reader, &mut live, &mut stack);
            }
        }
    }
    live
}
