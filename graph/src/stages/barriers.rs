//! Barriers: the state transitions each submission records before its work.
//!
//! Every sub-resource starts undefined. Walking submissions in order, an access needs a barrier
//! on its queue when
//! - its sub-resource is in another state, or
//! - it writes (a write after a write in one usage is still a hazard), or
//! - an earlier conflicting access (a write, a transition, or another usage) is not yet fenced
//!   by a barrier to this usage on this queue after it: the acquire half of a queue hand-over,
//!   needed even when the other queue already left the state as this access wants it.
//!
//! Reads in one usage need nothing, so no barrier is redundant. Cross-queue hazards are ordered
//! by [`super::sync`]; the barrier sits in the later submission, after its wait. Sub-resources
//! that need a barrier from the same old state merge into rectangles of mips x layers.

use crate::desc::Usage;

use crate::flat_lists::FlatLists;
use crate::hb::Clocks;
use crate::schedule::{Barrier, InstanceAccess, State};
use crate::stages::lifetimes::SubresourceTable;

/// What one sub-resource's barriers depend on. Reads since the last write are not kept: a read
/// conflicts only with an access that writes or changes the state, and that access needs a
/// barrier whatever came before it.
#[derive(Clone, Copy, Default)]
struct Track {
    state: State,
    // Submissions as u32 keep a track small: there is one per sub-resource of every instance.
    last_write: Option<u32>,
    /// The last read that changed the state (its barrier transitioned the layout): later
    /// accesses on its queue follow the transition in queue order, those on the other queue
    /// need an acquire barrier after it.
    last_transition: Option<u32>,
    /// Per queue, the latest barrier on this sub-resource: (submission, to).
    last_barrier: [Option<(u32, Usage)>; 2],
}

pub fn barriers(
    accesses: &FlatLists<InstanceAccess>,
    table: &SubresourceTable,
    clocks: &Clocks,
) -> FlatLists<Barrier> {
    let mut tracks = vec![Track::default(); table.total()];
    let mut barriers = FlatLists::with_capacity(accesses.lists(), accesses.items().len());
    // Per sub-resource of the current access: the old state if it needs a barrier.
    let mut needed: Vec<Option<State>> = Vec::new();
    for (s, list) in accesses.iter().enumerate() {
        let q = clocks.queue[s];
        for a in list {
            needed.clear();
            // A pass touches each sub-resource once, so each track is updated as soon as it
            // is read: no later access of this submission reads it.
            for entry in table.of(a) {
                let t = &mut tracks[entry];
                let fenced = |e: u32| {
                    t.last_barrier[q].is_some_and(|(b, to)| {
                        to == a.usage && b != e && clocks.hb(e as usize, b as usize)
                    })
                };
                // An access in the state it finds, and reading, needs a barrier only for a
                // write or another queue's transition that no barrier of its own fences yet.
                let need = t.state != Some(a.usage)
                    || a.write
                    || t.last_write.is_some_and(|e| !fenced(e))
                    || t.last_transition
                        .is_some_and(|e| clocks.queue[e as usize] != q && !fenced(e));
                needed.push(need.then_some(t.state));
                let s = s as u32;
                if need {
                    t.last_barrier[q] = Some((s, a.usage));
                }
                if a.write {
                    t.last_write = Some(s);
                    t.last_transition = None;
                } else if t.state != Some(a.usage) {
                    t.last_transition = Some(s);
                }
                t.state = Some(a.usage);
            }
            if needed.iter().all(|n| *n == needed[0]) {
                // The common case: one answer across the whole range, one barrier (or none).
                if let Some(from) = needed[0] {
                    barriers.push(Barrier {
                        instance: a.instance,
                        from,
                        to: a.usage,
                        mips: a.mips,
                        layers: a.layers,
                    });
                }
            } else {
                rectangles(a, &needed, &mut barriers);
            }
        }
        barriers.end_list();
    }
    barriers
}

/// Barriers for an access whose sub-resources differ in what they need (`needed` is in
/// [`SubresourceTable::of`] order: mip-major): per mip, runs of layers with one old state; the same
/// runs on consecutive mips merge.
fn rectangles(a: &InstanceAccess, needed: &[Option<State>], barriers: &mut FlatLists<Barrier>) {
    let (mip_base, mip_count) = a.mips;
    let (layer_base, layers) = a.layers;
    let runs_of = |m: u32| {
        let row = &needed[(m * layers) as usize..((m + 1) * layers) as usize];
        let mut runs: Vec<(State, u32, u32)> = Vec::new();
        for (k, need) in row.iter().enumerate() {
            let layer = layer_base + k as u32;
            match (need, runs.last_mut()) {
                (Some(from), Some((prev, start, count)))
                    if prev == from && *start + *count == layer =>
                {
                    *count += 1
                }
                (Some(from), _) => runs.push((*from, layer, 1)),
                (None, _) => {}
            }
        }
        runs
    };
    let mut pending: Vec<(State, u32, u32)> = Vec::new();
    let mut pending_mip = mip_base;
    for m in 0..mip_count {
        let runs = runs_of(m);
        if runs != pending {
            flush(a, &pending, pending_mip, mip_base + m, barriers);
            pending = runs;
            pending_mip = mip_base + m;
        }
    }
    flush(a, &pending, pending_mip, mip_base + mip_count, barriers);
}

fn flush(
    a: &InstanceAccess,
    runs: &[(State, u32, u32)],
    mip_start: u32,
    mip_end: u32,
    barriers: &mut FlatLists<Barrier>,
) {
    for &(from, layer, count) in runs {
        barriers.push(Barrier {
            instance: a.instance,
            from,
            to: a.usage,
            mips: (mip_start, mip_end - mip_start),
            layers: (layer, count),
        });
    }
}
