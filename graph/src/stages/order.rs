//! Order: a topological order of the live passes of one frame.
//!
//! Kahn's algorithm with a min-heap on declaration index, so the result is deterministic and
//! equals declaration order whenever declaration order is already valid (then it is returned
//! without the heap, O(E)). O((V + E) log V).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::error::{ErrorKind, GraphError};
use crate::flat_lists::FlatLists;
use crate::graph::{Dep, Graph, PassId};

/// Live passes in execution order. Validation has ruled out cycles.
pub fn order(graph: &Graph, live: &[bool]) -> Vec<PassId> {
    // Usually every pass is declared after the passes it depends on; Kahn's algorithm would
    // only confirm declaration order then, so skip its heap.
    if late_dependency(graph, live).is_none() {
        return live_in_declaration_order(live);
    }
    let n = graph.passes.len();
    let mut indegree = vec![0u32; n];
    let mut edges = Vec::with_capacity(graph.deps.len());
    for dep in graph
        .deps
        .iter()
        .filter(|d| !d.previous && live[d.to.index()] && live[d.from.index()])
    {
        indegree[dep.to.index()] += 1;
        edges.push((dep.from.0, dep.to));
    }
    let successors = FlatLists::from_pairs(n, &edges);
    let mut ready: BinaryHeap<Reverse<PassId>> = (0..n)
        .filter(|&p| live[p] && indegree[p] == 0)
        .map(|p| Reverse(PassId(p as u32)))
        .collect();
    let mut order = Vec::with_capacity(n);
    while let Some(Reverse(pass)) = ready.pop() {
        order.push(pass);
        for &next in successors.of(pass.index()) {
            indegree[next.index()] -= 1;
            if indegree[next.index()] == 0 {
                ready.push(Reverse(next));
            }
        }
    }
    order
}

/// Declaration order of the live passes, refused if a pass is declared before one it depends on.
/// The `--declaration-order` debug switch uses it to run passes exactly as written.
pub fn declaration_order(graph: &Graph, live: &[bool]) -> Result<Vec<PassId>, GraphError> {
    if let Some(dep) = late_dependency(graph, live) {
        let (first, then) = (graph.pass(dep.to), graph.pass(dep.from));
        return Err(GraphError::new(
            ErrorKind::DeclarationOrder,
            format!(
                "declaration order runs '{}' before '{}', which it depends on",
                first.name, then.name
            ),
        )
        .at(first.span.clone(), "declared first")
        .at(
            then.span.clone(),
            "but depends on this pass, declared later",
        )
        .help("reorder the passes in the file, or compile without --declaration-order"));
    }
    Ok(live_in_declaration_order(live))
}

/// A dependency of a live pass on one declared after it: what declaration order would break.
fn late_dependency<'g>(graph: &'g Graph, live: &[bool]) -> Option<&'g Dep> {
    graph
        .deps
        .iter()
        .find(|d| !d.previous && live[d.to.index()] && d.from > d.to)
}

fn live_in_declaration_order(live: &[bool]) -> Vec<PassId> {
    // Sized for every pass: a filtered collect would grow the list step by step.
    let mut order = Vec::with_capacity(live.len());
    order.extend(
        (0..live.len())
            .filter(|&p| live[p])
            .map(|p| PassId(p as u32)),
    );
    order
}
