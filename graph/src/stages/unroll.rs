//! Unroll: lay consecutive frames out in one submission order.
//!
//! With `frames_in_flight = k`, frame f may start once frame f-k has finished, so frame N's
//! async-compute tail can run beside frame N+1's first graphics passes. The submission order
//! comes from a unit-cost timeline of two in-order queues: each queue runs its passes in
//! (frame, per-frame order); a pass starts when its queue is free, its dependencies (within the
//! frame and across frames) are done, and its frame may start. Sorting by start time gives an
//! order that is topological and reads like the timeline: frame N's post beside frame N+1's
//! shadows.
//!
//! Cross-frame dependencies come from resources that outlive a frame, per sub-resource:
//! - Persistent and Imported: frame f+1's first writer runs after frame f's last writer and
//!   readers, and frame f+1's readers declared before every writer (they read last frame's
//!   contents) after frame f's last writer;
//! - History: frame f's last writer runs before frame f+1's `previous` readers, and frame f+2's
//!   first writer (same copy) runs after frame f's accesses and frame f+1's `previous` readers;
//!   frame f+2's readers of its own copy declared before every writer run after frame f's last
//!   writer.

use crate::desc::{Lifetime, Queue};
use smallvec::SmallVec;

use crate::flat_lists::FlatLists;
use crate::graph::{Graph, PassId, TouchKind, per_subresource, queue_index};

/// One pass of one frame, in submission order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    pub pass: PassId,
    pub frame: u32,
    pub queue: Queue,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Unrolled {
    pub frames: u32,
    pub slots: Vec<Slot>,
}

/// How many frames to unroll: one more than may be in flight, so the steady state shows
/// (3 for 2 in flight); a single frame in flight needs 2 only to show cross-frame resources.
pub fn frame_count(graph: &Graph, order: &[PassId]) -> u32 {
    if graph.frames_in_flight >= 2 {
        return graph.frames_in_flight + 1;
    }
    let crosses_frames = order.iter().any(|&p| {
        graph
            .accesses_of(p)
            .iter()
            .any(|a| graph.resource(a.resource).lifetime != Lifetime::Transient)
    });
    if crosses_frames { 2 } else { 1 }
}

pub fn unroll(graph: &Graph, order: &[PassId]) -> Unrolled {
    let frames = frame_count(graph, order);
    let per_frame = order.len();
    let mut position = vec![usize::MAX; graph.passes.len()];
    for (i, &p) in order.iter().enumerate() {
        position[p.index()] = i;
    }
    // Predecessors of each (frame-relative) position within the frame: its pass's run of
    // `graph.deps` (sorted by `to`), read in place rather than copied into lists. One sweep
    // over the runs finds them all (a search per pass costs more).
    let mut dep_runs = vec![(0u32, 0u32); per_frame];
    let mut first = 0;
    for run in graph.deps.chunk_by(|a, b| a.to == b.to) {
        let end = first + run.len() as u32;
        let pos = position[run[0].to.index()];
        if pos != usize::MAX {
            dep_runs[pos] = (first, end);
        }
        first = end;
    }
    let preds_same = |pos: usize| {
        let (first, end) = dep_runs[pos];
        graph.deps[first as usize..end as usize]
            .iter()
            .filter(|d| !d.previous)
            .map(|d| position[d.from.index()])
            .filter(|&from| from != usize::MAX)
    };
    // Predecessors from 1 or 2 frames back. Cross-frame dependencies only ever point 1 or 2 frames back: a single frame has none.
    let cross = (frames > 1).then(|| cross_frame_deps(graph, order, &position));

    let queue_of = |pos: usize| queue_index(graph.pass(order[pos]).queue);
    let node = |frame: u32, pos: usize| frame as usize * per_frame + pos;
    // Every pass takes one unit of time, so a node ends at its start + 1.
    let mut start = vec![0u64; frames as usize * per_frame];
    let mut queue_free = [0u64; 2];
    let mut frame_end: SmallVec<[u64; 8]> = smallvec::smallvec![0; frames as usize];
    for frame in 0..frames {
        let gate = frame
            .checked_sub(graph.frames_in_flight)
            .map_or(0, |f| frame_end[f as usize]);
        for pos in 0..per_frame {
            let q = queue_of(pos);
            let mut t = queue_free[q].max(gate);
            for p in preds_same(pos) {
                t = t.max(start[node(frame, p)] + 1);
            }
            for &(back, p) in cross.as_ref().map_or(&[][..], |c| c.of(pos)) {
                if let Some(f) = frame.checked_sub(back) {
                    t = t.max(start[node(f, p as usize)] + 1);
                }
            }
            let n = node(frame, pos);
            start[n] = t;
            queue_free[q] = t + 1;
            frame_end[frame as usize] = frame_end[frame as usize].max(t + 1);
        }
    }
    // Submission order is by (start, queue). A queue's starts strictly increase (it runs one
    // unit-cost pass at a time), so each (start, queue) holds at most one node: a counting
    // sort into those cells is the sort.
    let cells = start.iter().max().map_or(0, |&t| 2 * (t as usize + 1));
    let mut by_start = vec![usize::MAX; cells];
    for (n, &t) in start.iter().enumerate() {
        let cell = 2 * t as usize + queue_of(n % per_frame);
        debug_assert_eq!(by_start[cell], usize::MAX, "one node per (start, queue)");
        by_start[cell] = n;
    }
    // Every node has a cell: sized once, where a filtered collect would grow step by step.
    let mut slots = Vec::with_capacity(start.len());
    slots.extend(by_start.into_iter().filter(|&n| n != usize::MAX).map(|n| {
        let pass = order[n % per_frame];
        Slot {
            pass,
            frame: (n / per_frame) as u32,
            queue: graph.pass(pass).queue,
        }
    }));
    Unrolled { frames, slots }
}

/// For each position in the frame order, `(frames back, position)` of the passes it must follow.
fn cross_frame_deps(graph: &Graph, order: &[PassId], position: &[usize]) -> FlatLists<(u32, u32)> {
    // (position, (frames back, position it must follow))
    let mut cross: Vec<(u32, (u32, u32))> = Vec::new();
    let (mut writers, mut readers, mut previous) = (Vec::new(), Vec::new(), Vec::new());
    // Readers declared before every writer of the sub-resource: they see last frame's contents.
    let mut early = Vec::new();
    for run in per_subresource(&graph.touches) {
        let lifetime = graph.resource(run[0].resource).lifetime;
        if lifetime == Lifetime::Transient {
            continue;
        }
        writers.clear();
        readers.clear();
        previous.clear();
        early.clear();
        for t in run
            .iter()
            .filter(|t| position[t.pass.index()] != usize::MAX)
        {
            let pos = position[t.pass.index()];
            match t.kind {
                TouchKind::Write => writers.push(pos),
                TouchKind::Read if writers.is_empty() => early.push(pos),
                TouchKind::Read => {}
                TouchKind::Previous => previous.push(pos),
            }
            if t.kind == TouchKind::Read {
                readers.push(pos);
            }
        }
        // Positions are in frame order; writers of one sub-resource keep declaration order.
        let (Some(&first_writer), Some(&last_writer)) =
            (writers.iter().min(), writers.iter().max())
        else {
            continue;
        };
        let earlier = readers.iter().copied().chain(std::iter::once(last_writer));
        let first = first_writer as u32;
        let own_copy_back = if lifetime == Lifetime::History { 2 } else { 1 };
        cross.extend(
            early
                .iter()
                .map(|&p| (p as u32, (own_copy_back, last_writer as u32))),
        );
        if lifetime == Lifetime::History {
            for &p in &previous {
                cross.push((p as u32, (1, last_writer as u32)));
            }
            cross.extend(earlier.map(|p| (first, (2, p as u32))));
            cross.extend(previous.iter().map(|&p| (first, (1, p as u32))));
        } else {
            cross.extend(earlier.map(|p| (first, (1, p as u32))));
        }
    }
    cross.sort_unstable();
    cross.dedup();
    FlatLists::from_pairs(order.len(), &cross)
}
