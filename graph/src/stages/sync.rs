//! Sync: the cross-queue waits the accesses and the reused memory need, and no more.
//!
//! Walking submissions in order, each sub-resource remembers its last write and the reads
//! since. An access conflicts with an earlier one when either writes or their usages differ;
//! an access that changes the sub-resource's state counts as a write (its barrier transitions
//! the layout, which every later access must see);
//! conflicts on the same queue are ordered by the queue, conflicts on the other queue need a
//! wait, unless an earlier wait on this queue already implies it (the vector clocks of
//! [`crate::hb`] tell). A submission waits for the latest conflicting submission only, so it
//! has at most one wait, and it waits only when it must.
//!
//! Memory that [`super::alias`] hands from one transient instance to another is a hazard too:
//! the new owner's first access on a queue waits for the old owner's last access on the other.

use crate::flat_lists::FlatLists;

use crate::graph::queue_index;
use crate::hb::Clocks;
use crate::schedule::{InstanceAccess, InstanceId};
use crate::stages::lifetimes::SubresourceTable;
use crate::stages::unroll::Unrolled;

#[derive(Clone, Debug, PartialEq)]
pub struct Sync {
    /// Per submission, the submission on the other queue it waits for.
    pub waits: Vec<Option<usize>>,
    /// Per submission, its queue's signal count after it, when something waits on it.
    pub signals: Vec<Option<u32>>,
    pub clocks: Clocks,
}

#[derive(Clone, Copy, Default)]
struct Track {
    /// The usage of the last access: the state the barriers stage leaves it in.
    state: Option<crate::desc::Usage>,
    /// The last write, or the last access that changed the state (a transition is a write to
    /// the layout: every later access must come after it).
    last_write: Option<u32>,
    /// Per queue, the latest read since the last write. A read that keeps the state is in
    /// the state's usage (any other usage changes the state, so counts as a write), so one
    /// read per queue is all there is to remember.
    /// Submissions as u32 keep a track small: there is one per sub-resource of every instance.
    reads: [Option<u32>; 2],
}

pub fn sync(
    unrolled: &Unrolled,
    accesses: &FlatLists<InstanceAccess>,
    table: &SubresourceTable,
    memory_predecessors: &FlatLists<InstanceId>,
) -> Sync {
    let n = unrolled.slots.len();
    // One track per sub-resource of every instance, laid out flat.
    let mut tracks = vec![Track::default(); table.total()];
    let mut waits: Vec<Option<usize>> = vec![None; n];
    // Every submission's queue is known up front; positions and clocks fill in as we go.
    let mut clocks = Clocks {
        queue: unrolled
            .slots
            .iter()
            .map(|s| queue_index(s.queue))
            .collect(),
        position: Vec::with_capacity(n),
        clock: Vec::with_capacity(n),
    };
    let mut last_on_queue: [Option<usize>; 2] = [None, None];
    let mut count = [0u32; 2];
    // Per instance and queue, the last submission that accessed it so far.
    let mut last_access: Vec<[Option<usize>; 2]> = vec![[None, None]; table.instances()];
    for (s, wait) in waits.iter_mut().enumerate() {
        let q = clocks.queue[s];
        let mut clock = last_on_queue[q].map_or([0, 0], |p| clocks.clock[p]);
        let mut need: Option<usize> = None;
        // A pass touches each sub-resource once, so each access's tracks are updated as soon
        // as they are read: no later access of this submission reads them.
        for a in accesses.of(s) {
            // Reused memory: on first touching an instance from this queue, everything the
            // previous owners did on the other queue must be done.
            let first_here = last_access[a.instance.index()][q].is_none();
            last_access[a.instance.index()][q] = Some(s);
            if first_here {
                for owner in memory_predecessors.of(a.instance.index()) {
                    need = need.max(last_access[owner.index()][1 - q]);
                }
            }
            for entry in table.of(a) {
                let track = &mut tracks[entry];
                let writes = a.write || track.state != Some(a.usage);
                // Only the other queue's accesses need a wait; a read conflicts only with
                // an access that writes.
                if let Some(w) = track.last_write.filter(|&w| clocks.queue[w as usize] != q) {
                    need = need.max(Some(w as usize));
                }
                if writes && let Some(r) = track.reads[1 - q] {
                    need = need.max(Some(r as usize));
                }
                if writes {
                    *track = Track {
                        state: Some(a.usage),
                        last_write: Some(s as u32),
                        reads: [None, None],
                    };
                } else {
                    track.reads[q] = Some(s as u32);
                }
            }
        }
        if let Some(w) = need
            && clocks.position[w] >= clock[clocks.queue[w]]
        {
            *wait = Some(w);
            let other = clocks.clock[w];
            clock = [clock[0].max(other[0]), clock[1].max(other[1])];
        }
        clock[q] = count[q] + 1;
        clocks.position.push(count[q]);
        clocks.clock.push(clock);
        count[q] += 1;
        last_on_queue[q] = Some(s);
    }
    // Mark the submissions something waits on, then number each queue's marks in order.
    let mut signals = vec![None; n];
    for w in waits.iter().flatten() {
        signals[*w] = Some(0);
    }
    let mut counter = [0u32; 2];
    for (s, signal) in signals.iter_mut().enumerate() {
        if signal.is_some() {
            counter[clocks.queue[s]] += 1;
            *signal = Some(counter[clocks.queue[s]]);
        }
    }
    Sync {
        waits,
        signals,
        clocks,
    }
}
