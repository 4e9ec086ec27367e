//! The schedule contract of docs/SCHEDULE.md, exactly: what `fgc compile --emit json` prints
//! and what outside tools (and [`crate::verify`]) read. Names instead of indices; stable field
//! order.
//!
//! Bump [`FORMAT`] on any breaking change. fgc-schedule/2 added each read's `sees`: the
//! submission whose write it reads. A schedule planned with a target's memory model is
//! [`MODEL_FORMAT`] (fgc-schedule/3): its bytes and offsets follow the model, not the
//! formula, so a /2 reader must not take it for one of its own; one planned without a model
//! is written as /2, byte for byte as before, since every /2 rule holds for it.

use serde::{Deserialize, Serialize};

use crate::graph::{Graph, lifetime_name, queue_name, subresource_rectangle, usage_name};
use crate::schedule::{self as ir, InstanceCopy};

pub const FORMAT: &str = "fgc-schedule/2";
/// The format of a schedule planned with a memory model: /2, plus `memory_model` and each
/// resource's `alignment`; `bytes` and offsets follow the model.
pub const MODEL_FORMAT: &str = "fgc-schedule/3";

/// The formats this fgc writes and reads.
pub fn is_known_format(format: &str) -> bool {
    format == FORMAT || format == MODEL_FORMAT
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub format: String,
    pub name: String,
    /// fgc-schedule/3: the target whose memory model gave the bytes and alignments.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory_model: Option<MemoryModelRef>,
    pub frames: u32,
    pub queues: Vec<String>,
    pub resources: Vec<Resource>,
    pub heaps: Vec<Heap>,
    pub submissions: Vec<Submission>,
    pub culled: Vec<Culled>,
    pub stats: Stats,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Resource {
    pub id: String,
    pub resource: String,
    /// The frame of a transient instance; null otherwise.
    pub frame: Option<u32>,
    pub kind: String,
    pub lifetime: String,
    pub bytes: u64,
    pub heap: Option<u32>,
    pub offset: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mips: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<u32>,
    /// fgc-schedule/3: what the offset is a multiple of (the model's alignment, at least 256).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alignment: Option<u64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MemoryModelRef {
    pub target: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Heap {
    pub id: u32,
    pub bytes: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    pub index: usize,
    pub pass: String,
    pub frame: u32,
    pub queue: String,
    pub waits: Vec<Wait>,
    pub barriers: Vec<Barrier>,
    pub accesses: Vec<Access>,
    pub signal: Option<u32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wait {
    pub queue: String,
    pub signal: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Barrier {
    pub instance: String,
    pub from: String,
    pub to: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mips: Option<[u32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<[u32; 2]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Access {
    pub instance: String,
    pub usage: String,
    pub write: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mips: Option<[u32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<[u32; 2]>,
    /// A read's version: which submission's write it sees. Absent on writes.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "inner",
        deserialize_with = "present"
    )]
    pub sees: Option<Sees>,
}

/// The writer a read sees: a submission index, or null where the contents come from before
/// the schedule (an earlier frame's, or an imported resource's). One for the whole access when
/// its sub-resources agree, else one per sub-resource (mip-major, as barriers count them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Sees {
    One(Option<usize>),
    Each(Vec<Option<usize>>),
}

impl Sees {
    /// The writer seen by the `k`-th sub-resource of the access.
    pub fn of(&self, k: usize) -> Option<Option<usize>> {
        match self {
            Sees::One(s) => Some(*s),
            Sees::Each(each) => each.get(k).copied(),
        }
    }
}

/// A present `sees` as its value alone (RON would wrap it in one more `Some`).
fn inner<S: serde::Serializer>(sees: &Option<Sees>, s: S) -> Result<S::Ok, S::Error> {
    match sees {
        Some(sees) => sees.serialize(s),
        None => s.serialize_none(),
    }
}

/// `sees: null` is a read of contents from before the schedule, not an absent field.
fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Sees>, D::Error> {
    Sees::deserialize(d).map(Some)
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Culled {
    pub pass: String,
    pub reason: String,
}

/// The stats are the IR's own: one type, so the two cannot drift apart.
pub use crate::schedule::Stats;

/// `None` when the range covers the whole count.
fn range(range: (u32, u32), total: u32) -> Option<[u32; 2]> {
    (range != (0, total)).then_some([range.0, range.1])
}

/// The contract form of a compiled schedule.
pub fn from_schedule(graph: &Graph, schedule: &ir::Schedule) -> Schedule {
    let names: Vec<String> = (0..schedule.instances.len())
        .map(|i| schedule.instance_name(graph, ir::InstanceId(i as u32)))
        .collect();
    let extent = |id: ir::InstanceId| {
        let r = graph.resource(schedule.instance(id).resource);
        (r.mips(), r.layers())
    };
    let resources = schedule
        .instances
        .iter()
        .zip(&names)
        .map(|(instance, id)| {
            let r = graph.resource(instance.resource);
            Resource {
                id: id.clone(),
                resource: r.name.to_string(),
                frame: match instance.copy {
                    InstanceCopy::Frame(f) => Some(f),
                    _ => None,
                },
                kind: if r.is_texture() { "texture" } else { "buffer" }.to_string(),
                lifetime: lifetime_name(r.lifetime).to_string(),
                bytes: instance.bytes,
                heap: instance.placement.map(|p| p.heap),
                offset: instance.placement.map(|p| p.offset),
                mips: r.is_texture().then(|| r.mips()),
                layers: r.is_texture().then(|| r.layers()),
                alignment: schedule
                    .memory_model
                    .is_some()
                    .then_some(instance.alignment),
            }
        })
        .collect();
    let seen = seen_writers(graph, schedule);
    let heaps = schedule
        .heaps
        .iter()
        .enumerate()
        .map(|(i, h)| Heap {
            id: i as u32,
            bytes: h.bytes,
        })
        .collect();
    let submissions = schedule
        .submissions
        .iter()
        .enumerate()
        .map(|(index, s)| Submission {
            index,
            pass: graph.pass(s.pass).name.to_string(),
            frame: s.frame,
            queue: queue_name(s.queue).to_string(),
            waits: s
                .waits
                .iter()
                .map(|w| Wait {
                    queue: queue_name(w.queue).to_string(),
                    signal: w.signal,
                })
                .collect(),
            barriers: schedule
                .barriers
                .of(index)
                .iter()
                .map(|b| {
                    let (mips, layers) = extent(b.instance);
                    Barrier {
                        instance: names[b.instance.index()].clone(),
                        from: b.from.map_or("undefined", usage_name).to_string(),
                        to: usage_name(b.to).to_string(),
                        mips: range(b.mips, mips),
                        layers: range(b.layers, layers),
                    }
                })
                .collect(),
            accesses: schedule
                .accesses
                .of(index)
                .iter()
                .zip(&seen[index])
                .map(|(a, sees)| {
                    let (mips, layers) = extent(a.instance);
                    Access {
                        instance: names[a.instance.index()].clone(),
                        usage: usage_name(a.usage).to_string(),
                        write: a.write,
                        mips: range(a.mips, mips),
                        layers: range(a.layers, layers),
                        sees: sees.clone(),
                    }
                })
                .collect(),
            signal: s.signal,
        })
        .collect();
    Schedule {
        format: match schedule.memory_model {
            Some(_) => MODEL_FORMAT,
            None => FORMAT,
        }
        .to_string(),
        name: graph.name.clone(),
        memory_model: schedule.memory_model.as_ref().map(|target| MemoryModelRef {
            target: target.clone(),
        }),
        frames: schedule.frames,
        queues: vec!["graphics".to_string(), "compute".to_string()],
        resources,
        heaps,
        submissions,
        culled: schedule
            .culled
            .iter()
            .map(|c| Culled {
                pass: graph.pass(c.pass).name.to_string(),
                reason: c.reason.to_string(),
            })
            .collect(),
        stats: schedule.stats.clone(),
    }
}

/// Per submission and access, the write each read sees: the last submission before it that
/// writes the sub-resource. Conflicting accesses are ordered by happens-before in submission
/// order (the verifier's rule 1), so this is the version the read gets on the GPU.
fn seen_writers(graph: &Graph, schedule: &ir::Schedule) -> Vec<Vec<Option<Sees>>> {
    // Each instance's sub-resources in one flat table: where they start, and the layer count.
    let mut base = Vec::with_capacity(schedule.instances.len());
    let mut total = 0;
    for instance in &schedule.instances {
        let r = graph.resource(instance.resource);
        base.push((total, r.layers()));
        total += r.subresource_count();
    }
    let mut last_write: Vec<Option<usize>> = vec![None; total];
    let mut seen = Vec::with_capacity(schedule.submissions.len());
    for s in 0..schedule.submissions.len() {
        let accesses = schedule.accesses.of(s);
        let entries = |a: &ir::InstanceAccess| {
            let (start, layers) = base[a.instance.index()];
            subresource_rectangle(a.mips, a.layers, layers).map(move |sub| start + sub)
        };
        let mine = accesses.iter().map(|a| {
            (!a.write).then(|| {
                let each: Vec<Option<usize>> = entries(a).map(|e| last_write[e]).collect();
                match each.split_first() {
                    Some((first, rest)) if rest.iter().all(|e| e == first) => Sees::One(*first),
                    _ => Sees::Each(each),
                }
            })
        });
        seen.push(mine.collect::<Vec<_>>());
        // A pass touches each sub-resource once: its writes are seen from the next pass on.
        for a in accesses.iter().filter(|a| a.write) {
            for e in entries(a) {
                last_write[e] = Some(s);
            }
        }
    }
    seen
}

/// Pretty JSON of the contract.
pub fn to_json(schedule: &Schedule) -> String {
    serde_json::to_string_pretty(schedule).unwrap_or_default()
}

/// RON of the contract (the same data, for RON readers and snapshot tests).
pub fn to_ron(schedule: &Schedule) -> String {
    ron::ser::to_string_pretty(
        schedule,
        ron::ser::PrettyConfig::default().struct_names(false),
    )
    .unwrap_or_default()
}
