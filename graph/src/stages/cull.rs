//! Cull: keep the passes that reach an output or have a side effect, drop the rest.
//!
//! A sub-resource is *needed* when it belongs to an output or a live pass reads it (this
//! frame's copy or, through History, last frame's). Every pass that writes a needed
//! sub-resource is live (a later writer may only blend over an earlier one, so all writers
//! count), and so is every pass with `side_effect`. A writer whose result is overwritten
//! before anyone reads it is culled.

use crate::graph::{Graph, PassId, ResourceId, TouchKind};

pub const NO_PATH_TO_OUTPUT: &str = "no path to an output";

/// `live[p]` for every pass. O(touches log touches).
pub fn cull(graph: &Graph) -> Vec<bool> {
    let mut live = vec![false; graph.passes.len()];
    let mut stack: Vec<usize> = Vec::with_capacity(graph.passes.len());
    let need =
        |(resource, sub): (ResourceId, usize), live: &mut Vec<bool>, stack: &mut Vec<usize>| {
            let touches = graph.touches_of(resource);
            // Most resources have one sub-resource: all their touches are of it.
            let start = if sub == 0 {
                0
            } else {
                touches.partition_point(|t| (t.sub as usize) < sub)
            };
            for t in touches[start..]
                .iter()
                .take_while(|t| t.sub as usize == sub)
            {
                let w = t.pass.index();
                if t.kind == TouchKind::Write && !live[w] {
                    live[w] = true;
                    stack.push(w);
                }
            }
        };
    for &out in &graph.outputs {
        for sub in 0..graph.resource(out).subresource_count() {
            need((out, sub), &mut live, &mut stack);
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
            .filter(|a| !a.is_write())
        {
            for sub in a.subresources(graph.resource(a.resource).layers()) {
                need((a.resource, sub), &mut live, &mut stack);
            }
        }
    }
    live
}
