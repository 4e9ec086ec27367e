//! Dependencies between passes, per sub-resource (the IR's rules, see [`crate::graph`]), and the
//! check that they form no cycle: a cycle is named pass by pass with the version that links
//! each pair.

use crate::error::{ErrorKind as K, GraphError};
use crate::graph::{Access, Dep, Pass, PassId, Resource, Touch, TouchKind, per_subresource};

/// The dependency rules of the IR (see [`crate::graph`]), per sub-resource: a read after the
/// writer whose version it sees, every later writer after the read. A run of touches is
/// sorted by pass, so it is walked in declaration order. A file whose reads all follow their
/// writers has no write-after-read dependency.
pub(super) fn derive_deps(resources: &[Resource], touches: &[Touch]) -> Vec<Dep> {
    // Each dependency packed as `to, from, previous` in one u64, whose integer order is
    // `Dep`'s derived order: sorting integers is several times cheaper than sorting structs.
    let pack = |to: PassId, from: PassId, previous: bool| {
        ((to.0 as u64) << 33) | ((from.0 as u64) << 1) | previous as u64
    };
    // A touch adds one dependency, and a read one more for each writer after it.
    let mut packed = Vec::with_capacity(touches.len());
    // Reads of earlier versions (every later writer runs after them: culling may drop the
    // writer right after a read and keep a later one), and the reads that see the frame's
    // last writer: a transient's reads declared before every writer, and `previous`.
    let (mut current, mut last_version) = (Vec::new(), Vec::new());
    for run in per_subresource(touches) {
        let transient = resources[run[0].resource.index()].is_transient();
        let mut writer: Option<PassId> = None;
        current.clear();
        last_version.clear();
        for t in run {
            match (t.kind, writer) {
                (TouchKind::Write, _) => {
                    packed.extend(writer.map(|w| pack(t.pass, w, false)));
                    packed.extend(current.iter().map(|&r| pack(t.pass, r, false)));
                    writer = Some(t.pass);
                }
                (TouchKind::Read, Some(w)) => {
                    packed.push(pack(t.pass, w, false));
                    current.push(t.pass);
                }
                (TouchKind::Read, None) if transient => last_version.push((t.pass, false)),
                // Last frame's contents: the first writer overwrites them after this read.
                (TouchKind::Read, None) => current.push(t.pass),
                (TouchKind::Previous, _) => last_version.push((t.pass, true)),
            }
        }
        if let Some(last) = writer {
            packed.extend(
                last_version
                    .iter()
                    .map(|&(r, previous)| pack(r, last, previous)),
            );
        }
    }
    packed.sort_unstable();
    packed.dedup();
    packed
        .into_iter()
        .map(|p| Dep {
            to: PassId((p >> 33) as u32),
            from: PassId((p >> 1) as u32),
            previous: p & 1 == 1,
        })
        .collect()
}

/// Kahn's algorithm decides; only a cyclic graph pays for petgraph's SCCs to name the cycle.
fn is_acyclic(n: usize, deps: &[Dep]) -> bool {
    // The usual graph is declared in an order it can run in: every dependency points forward.
    if deps.iter().all(|d| d.previous || d.from < d.to) {
        return true;
    }
    let mut indegree = vec![0u32; n];
    let edges: Vec<(u32, u32)> = deps
        .iter()
        .filter(|d| !d.previous)
        .map(|d| (d.from.0, d.to.0))
        .collect();
    for &(_, to) in &edges {
        indegree[to as usize] += 1;
    }
    let successors = crate::flat_lists::FlatLists::from_pairs(n, &edges);
    let mut ready: Vec<usize> = (0..n).filter(|&p| indegree[p] == 0).collect();
    let mut seen = 0;
    while let Some(p) = ready.pop() {
        seen += 1;
        for &next in successors.of(p) {
            indegree[next as usize] -= 1;
            if indegree[next as usize] == 0 {
                ready.push(next as usize);
            }
        }
    }
    seen == n
}

pub(super) fn check_acyclic(
    resources: &[Resource],
    (passes, accesses): (&[Pass], &[Access]),
    deps: &[Dep],
    errors: &mut Vec<GraphError>,
) {
    use petgraph::graph::DiGraph;
    if is_acyclic(passes.len(), deps) {
        return;
    }
    let mut g = DiGraph::<(), ()>::with_capacity(passes.len(), deps.len());
    for _ in passes {
        g.add_node(());
    }
    for d in deps.iter().filter(|d| !d.previous) {
        g.add_edge((d.from.0).into(), (d.to.0).into(), ());
    }
    for scc in petgraph::algo::tarjan_scc(&g) {
        if scc.len() < 2 {
            continue;
        }
        let members: Vec<usize> = scc.iter().map(|n| n.index()).collect();
        let cycle = simple_cycle(&members, deps);
        let mut names: Vec<String> = cycle
            .iter()
            .map(|&p| format!("'{}'", passes[p].name))
            .collect();
        names.push(names[0].clone());
        let mut err = GraphError::new(
            K::Cycle,
            format!("dependency cycle: {}", names.join(" -> ")),
        );
        for (i, &p) in cycle.iter().enumerate() {
            let next = cycle[(i + 1) % cycle.len()];
            let via = shared_resource(
                resources,
                &accesses[passes[p].access_range()],
                &accesses[passes[next].access_range()],
            );
            err = err.at(
                passes[p].span.clone(),
                format!(
                    "'{}' runs before '{}'{via}",
                    passes[p].name, passes[next].name
                ),
            );
        }
        let others: Vec<&str> = members
            .iter()
            .filter(|m| !cycle.contains(m))
            .map(|&m| passes[m].name.as_str())
            .collect();
        let mut help = "a read sees the last writer declared before it (a transient read declared before every writer sees the last); declare a pass before the writer whose version it must not see, or write a new resource to break the loop".to_string();
        if !others.is_empty() {
            help.push_str(&format!(" (also tangled in it: {})", others.join(", ")));
        }
        errors.push(err.help(help));
    }
}

/// One simple cycle through the strongly connected `members`, in dependency order.
fn simple_cycle(members: &[usize], deps: &[Dep]) -> Vec<usize> {
    let inside = |p: usize| members.contains(&p);
    let succ = |p: usize| {
        deps.iter()
            .filter(move |d| !d.previous && d.from.index() == p && inside(d.to.index()))
            .map(|d| d.to.index())
    };
    let start = *members.iter().min().unwrap_or(&0);
    let mut path = vec![start];
    let mut on_path = vec![start];
    // Walk successors until a node repeats: in an SCC every node has a successor inside it.
    loop {
        let last = *path.last().unwrap_or(&start);
        let Some(next) = succ(last).min() else {
            return path;
        };
        if let Some(pos) = on_path.iter().position(|&p| p == next) {
            return path[pos..].to_vec();
        }
        path.push(next);
        on_path.push(next);
    }
}

/// Why `from` runs before `to` (two passes' accesses), naming the version of the resource
/// they share: the one `from` writes and `to` reads or overwrites, or the one `from` reads
/// before `to` overwrites it.
fn shared_resource(resources: &[Resource], from: &[Access], to: &[Access]) -> String {
    let name = |a: &Access| &resources[a.resource.index()].name;
    let shared = |a: &Access, write: Option<bool>| {
        to.iter().any(|b| {
            b.resource == a.resource && !b.previous && write.is_none_or(|w| b.is_write() == w)
        })
    };
    if let Some(w) = from.iter().find(|a| a.is_write() && shared(a, Some(false))) {
        return format!(" (it writes the version of '{}' that it reads)", name(w));
    }
    if let Some(w) = from.iter().find(|a| a.is_write() && shared(a, None)) {
        return format!(" (it writes '{}' first)", name(w));
    }
    from.iter()
        .find(|a| !a.is_write() && !a.previous && shared(a, Some(true)))
        .map(|r| {
            format!(
                " (it reads the version of '{}' that it overwrites)",
                name(r)
            )
        })
        .unwrap_or_default()
}
