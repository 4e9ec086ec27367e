//! Graphviz: passes in one lane (cluster) per frame and queue, in submission order; edges from
//! the pass that last wrote an instance to each later reader or writer, labelled with the
//! resource (orange when it crosses queues); dashed edges for cross-queue waits; culled passes
//! greyed out beside the lanes, with their declared reads.

use std::collections::HashMap;
use std::fmt::Write;

use crate::graph::{Graph, queue_name};
use crate::schedule::{InstanceId, Schedule};

pub fn to_dot(graph: &Graph, schedule: &Schedule) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", escape(&graph.name));
    let _ = writeln!(
        out,
        "  rankdir=LR; node [shape=box, style=\"rounded,filled\", fillcolor=white, fontname=Helvetica];"
    );
    let _ = writeln!(out, "  edge [fontname=Helvetica, fontsize=9];");
    let node = |s: usize| format!("s{s}");
    for frame in 0..schedule.frames {
        for queue in [
            crate::desc::Queue::Graphics,
            crate::desc::Queue::AsyncCompute,
        ] {
            let members: Vec<usize> = (0..schedule.submissions.len())
                .filter(|&s| {
                    schedule.submissions[s].frame == frame && schedule.submissions[s].queue == queue
                })
                .collect();
            if members.is_empty() {
                continue;
            }
            let q = queue_name(queue);
            let _ = writeln!(out, "  subgraph cluster_f{frame}_{q} {{");
            let _ = writeln!(
                out,
                "    label=\"frame {frame} / {q}\"; style=filled; fillcolor=\"{}\";",
                if q == "graphics" {
                    "#eef3ff"
                } else {
                    "#fff3e6"
                }
            );
            for &s in &members {
                let pass = graph.pass(schedule.submissions[s].pass);
                let _ = writeln!(
                    out,
                    "    {} [label=\"{}\\n#{s} {}\"];",
                    node(s),
                    escape(&pass.name),
                    escape(&pass.kind)
                );
            }
            let _ = writeln!(out, "  }}");
        }
    }
    // Edges: last writer of each instance to each later accessor.
    let mut last_writer: HashMap<InstanceId, usize> = HashMap::new();
    for (s, sub) in schedule.submissions.iter().enumerate() {
        let mut drawn = Vec::new();
        for a in schedule.accesses.of(s) {
            if let Some(&w) = last_writer.get(&a.instance)
                && w != s
                && !drawn.contains(&(w, a.instance))
            {
                drawn.push((w, a.instance));
                let name = schedule.instance_name(graph, a.instance);
                let style = if schedule.submissions[w].queue != sub.queue {
                    ", color=\"#d2691e\", penwidth=1.6"
                } else {
                    ""
                };
                let _ = writeln!(
                    out,
                    "  {} -> {} [label=\"{}\"{style}];",
                    node(w),
                    node(s),
                    escape(&name)
                );
            }
        }
        for a in schedule.accesses.of(s).iter().filter(|a| a.write) {
            last_writer.insert(a.instance, s);
        }
    }
    // Cross-queue waits, as the queues would see them: signal -> waiting submission.
    let mut signallers: HashMap<(crate::desc::Queue, u32), usize> = HashMap::new();
    for (s, sub) in schedule.submissions.iter().enumerate() {
        if let Some(n) = sub.signal {
            signallers.insert((sub.queue, n), s);
        }
    }
    for (s, sub) in schedule.submissions.iter().enumerate() {
        for w in &sub.waits {
            if let Some(&from) = signallers.get(&(w.queue, w.signal)) {
                let _ = writeln!(
                    out,
                    "  {} -> {} [style=dashed, color=\"#888888\", label=\"wait {} #{}\", constraint=false];",
                    node(from),
                    node(s),
                    queue_name(w.queue),
                    w.signal
                );
            }
        }
    }
    for c in &schedule.culled {
        let pass = graph.pass(c.pass);
        let id = format!("culled_{}", c.pass.0);
        let _ = writeln!(
            out,
            "  {id} [label=\"{}\\n(culled: {})\", fillcolor=\"#dddddd\", fontcolor=\"#777777\", color=\"#aaaaaa\", style=\"rounded,filled,dashed\"];",
            escape(&pass.name),
            c.reason
        );
        for a in graph.accesses_of(c.pass).iter().filter(|a| !a.is_write()) {
            let r = &graph.resource(a.resource).name;
            let _ = writeln!(
                out,
                "  culled_res_{}_{} [label=\"{}\", shape=note, fillcolor=\"#eeeeee\", fontcolor=\"#777777\", color=\"#aaaaaa\"];",
                c.pass.0,
                a.resource.0,
                escape(r)
            );
            let _ = writeln!(
                out,
                "  culled_res_{}_{} -> {id} [color=\"#aaaaaa\", style=dashed];",
                c.pass.0, a.resource.0
            );
        }
    }
    out.push_str("}\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}
