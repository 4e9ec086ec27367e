//! Order: a topological order of the live passes of one frame.
//!
//! Kahn's algorithm with a min-heap on declaration index, so the result is deterministic and
//! equals declaration order whenever declaration order is already valid. O((V + E) log V).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::error::{ErrorKind, GraphError};
use crate::flat_lists::FlatLists;
use crate::graph::{Graph, PassId};

/// Live passes in execution order. Validation has ruled out cycles.
pub fn order(graph: &Graph, live: &[bool]) -> Vec<PassId> {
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
    let late = graph
        .deps
        .iter()
        .find(|d| !d.previous && live[d.to.index()] && d.from > d.to);
    if let Some(dep) = late {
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
    Ok((0..graph.passes.len())
        .filter(|&p| live[p])
        .map(|p| PassId(p as u32))
        .collect())
}
