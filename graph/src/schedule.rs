//! The compiled schedule, as the compile stages produce it: indices into the [`Graph`], no strings.
//!
//! [`crate::contract`] turns it into the JSON contract of docs/SCHEDULE.md (names instead of indices);
//! the executor reads this form directly.
//!
//! Submission order is a topological order of the unrolled frames. Each queue runs its own
//! submissions in that order; a [`Wait`] holds a submission until the other queue's n-th signal.

use crate::desc::{Queue, Usage};
use crate::flat_lists::FlatLists;
use crate::graph::{Graph, PassId, ResourceId};
use smallvec::SmallVec;

/// Index into [`Schedule::instances`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InstanceId(pub u32);

impl InstanceId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// How many consecutive frames are unrolled.
    pub frames: u32,
    pub instances: Vec<Instance>,
    pub heaps: Vec<Heap>,
    pub submissions: Vec<Submission>,
    /// Per submission (by index), the barriers it records before its work.
    pub barriers: FlatLists<Barrier>,
    /// Per submission (by index), its pass's accesses resolved to instances, in declared order.
    pub accesses: FlatLists<InstanceAccess>,
    pub culled: Vec<Culled>,
    pub stats: Stats,
    /// The target whose memory model gave the instances' bytes and alignments; `None` when
    /// they follow the contract's formula and 256-byte offsets.
    pub memory_model: Option<String>,
}

/// Which copy of a resource an instance is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum InstanceCopy {
    /// A transient's instance for one frame: `name@frame`.
    Frame(u32),
    /// The one instance of a Persistent or Imported resource: `name`.
    Single,
    /// One of a History resource's pair: `name[k]`.
    History(u32),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    pub resource: ResourceId,
    pub copy: InstanceCopy,
    /// The formula's bytes, or the memory model's for the target.
    pub bytes: u64,
    /// What its heap offset is a multiple of: 256, or the model's alignment where larger.
    pub alignment: u64,
    /// First and last submission index that accesses it.
    pub first: usize,
    pub last: usize,
    /// Heap placement; transient instances only.
    pub placement: Option<Placement>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    pub heap: u32,
    pub offset: u64,
}

/// What a heap holds: real APIs keep buffers and textures in separate heaps, and the executor
/// sub-allocates the buffer heap as one arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeapKind {
    Textures,
    Buffers,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Heap {
    pub kind: HeapKind,
    pub bytes: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Submission {
    pub pass: PassId,
    pub frame: u32,
    pub queue: Queue,
    /// [`crate::stages::sync`] gives a submission at most one wait: held inline, so the
    /// submissions that wait cost no allocation each.
    pub waits: SmallVec<[Wait; 1]>,
    /// After this submission its queue has signalled this many times; `None` when nothing waits on it.
    pub signal: Option<u32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Wait {
    pub queue: Queue,
    pub signal: u32,
}

/// A state an instance's sub-resource can be in: undefined, or ready for one usage.
pub type State = Option<Usage>;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Barrier {
    pub instance: InstanceId,
    pub from: State,
    pub to: Usage,
    pub mips: (u32, u32),
    pub layers: (u32, u32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InstanceAccess {
    pub instance: InstanceId,
    pub usage: Usage,
    pub mips: (u32, u32),
    pub layers: (u32, u32),
    pub write: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Culled {
    pub pass: PassId,
    pub reason: &'static str,
}

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Passes scheduled in each frame.
    pub passes: usize,
    pub culled: usize,
    pub submissions: usize,
    pub barriers: usize,
    pub cross_queue_waits: usize,
    pub transient_bytes_unaliased: u64,
    pub transient_bytes_aliased: u64,
    pub transient_bytes_lower_bound: u64,
    pub compile_us: f64,
}

impl Schedule {
    pub fn instance(&self, id: InstanceId) -> &Instance {
        &self.instances[id.index()]
    }

    /// The schedule's name for an instance: `depth@1`, `shadow_atlas`, `taa_history[0]`.
    pub fn instance_name(&self, graph: &Graph, id: InstanceId) -> String {
        let instance = self.instance(id);
        let name = &graph.resource(instance.resource).name;
        match instance.copy {
            InstanceCopy::Frame(f) => format!("{name}@{f}"),
            InstanceCopy::Single => name.to_string(),
            InstanceCopy::History(k) => format!("{name}[{k}]"),
        }
    }

    /// Barriers per frame, in frame order.
    pub fn barriers_per_frame(&self) -> Vec<usize> {
        let mut counts = vec![0; self.frames as usize];
        for (s, submission) in self.submissions.iter().enumerate() {
            counts[submission.frame as usize] += self.barriers.of(s).len();
        }
        counts
    }
}
