//! Lifetimes: the resource instances the unrolled frames touch, and each submission's accesses.
//!
//! An access names an instance by the IR's rules: a transient's copy for its frame, the one
//! copy of a Persistent or Imported resource, or a History copy (`f % 2`, or `(f + 1) % 2` for
//! last frame's). Instances are numbered in order of first access; each records the first and
//! last submission that touches it.

use crate::desc::Lifetime;
use crate::flat_lists::FlatLists;
use crate::graph::Graph;
use crate::memory_model::{BASE_ALIGNMENT, Need};
use crate::schedule::{Instance, InstanceAccess, InstanceCopy, InstanceId};
use crate::stages::unroll::Unrolled;

#[derive(Clone, Debug, PartialEq)]
pub struct Lifetimes {
    pub instances: Vec<Instance>,
    /// Per submission, its pass's accesses resolved to instances, in declared order.
    pub accesses: FlatLists<InstanceAccess>,
    pub table: SubresourceTable,
}

/// One flat table for every sub-resource of every instance, in instance order: sync and
/// barriers keep one track per entry, and share this layout instead of each building it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SubresourceTable {
    /// Per instance, where its sub-resources start and its resource's layer count
    /// (sub-resource `mip * layers + layer`).
    instances: Vec<(u32, u32)>,
    /// Entries in the table.
    total: usize,
}

impl SubresourceTable {
    fn push(&mut self, resource: &crate::graph::Resource) {
        self.instances.push((self.total as u32, resource.layers()));
        self.total += resource.subresource_count();
    }

    pub fn total(&self) -> usize {
        self.total
    }

    pub fn instances(&self) -> usize {
        self.instances.len()
    }

    /// The table entries an access covers, mip-major.
    pub fn of(&self, a: &InstanceAccess) -> impl Iterator<Item = usize> + use<> {
        let i = a.instance.index();
        let (base, layers) = self.instances[i];
        crate::graph::subresource_rectangle(a.mips, a.layers, layers)
            .map(move |sub| base as usize + sub)
    }
}

/// `needs`: per resource, a memory model's bytes and alignment in place of the formula's
/// bytes and 256 ([`crate::memory_model`]).
pub fn lifetimes(graph: &Graph, unrolled: &Unrolled, needs: Option<&[Option<Need>]>) -> Lifetimes {
    // Instance ids by (resource, copy slot): slot f for a transient's frame f, 0 for the one
    // copy of a Persistent or Imported resource, k for History copy k.
    let slots = unrolled.frames.max(2) as usize;
    let mut ids: Vec<u32> = vec![u32::MAX; graph.resources.len() * slots];
    // One instance per resource is the usual count (a single frame): room for that up front.
    let mut instances: Vec<Instance> = Vec::with_capacity(graph.resources.len());
    let total: usize = unrolled
        .slots
        .iter()
        .map(|slot| graph.accesses_of(slot.pass).len())
        .sum();
    let mut accesses = FlatLists::with_capacity(unrolled.slots.len(), total);
    let mut table = SubresourceTable {
        instances: Vec::with_capacity(graph.resources.len()),
        total: 0,
    };
    for (index, slot) in unrolled.slots.iter().enumerate() {
        for access in graph.accesses_of(slot.pass) {
            let resource = graph.resource(access.resource);
            let copy = match resource.lifetime {
                Lifetime::Transient => InstanceCopy::Frame(slot.frame),
                Lifetime::Persistent | Lifetime::Imported => InstanceCopy::Single,
                Lifetime::History if access.previous => InstanceCopy::History((slot.frame + 1) % 2),
                Lifetime::History => InstanceCopy::History(slot.frame % 2),
            };
            let slot = match copy {
                InstanceCopy::Frame(f) | InstanceCopy::History(f) => f as usize,
                InstanceCopy::Single => 0,
            };
            let key = access.resource.index() * slots + slot;
            if ids[key] == u32::MAX {
                ids[key] = instances.len() as u32;
                let need = needs.and_then(|n| n[access.resource.index()]);
                instances.push(Instance {
                    resource: access.resource,
                    copy,
                    bytes: need.map_or_else(|| resource.bytes(), |n| n.bytes),
                    alignment: need.map_or(BASE_ALIGNMENT, Need::placement_alignment),
                    first: index,
                    last: index,
                    placement: None,
                });
                table.push(resource);
            }
            let id = InstanceId(ids[key]);
            instances[id.index()].last = index;
            accesses.push(InstanceAccess {
                instance: id,
                usage: access.usage,
                mips: access.mips,
                layers: access.layers,
                write: access.is_write(),
            });
        }
        accesses.end_list();
    }
    Lifetimes {
        instances,
        accesses,
        table,
    }
}

/// Over every submission index, the largest sum of bytes of transient instances alive there
/// (first access <= index <= last access). O(n + submissions).
pub fn transient_lower_bound(graph: &Graph, instances: &[Instance]) -> u64 {
    peak_bytes(
        instances
            .iter()
            .filter(|i| graph.resource(i.resource).is_transient())
            .map(|i| (i.first, i.last, i.bytes)),
    )
}

/// The largest sum of bytes of `(first, last, bytes)` intervals alive at one submission
/// index: a prefix sum over per-index deltas (submission indices are dense, so no sort).
pub fn peak_bytes(intervals: impl Iterator<Item = (usize, usize, u64)> + Clone) -> u64 {
    let Some(end) = intervals.clone().map(|(_, last, _)| last + 2).max() else {
        return 0;
    };
    let mut delta = vec![0i64; end];
    for (first, last, bytes) in intervals {
        delta[first] += bytes as i64;
        delta[last + 1] -= bytes as i64;
    }
    let (mut live, mut peak) = (0i64, 0i64);
    for d in delta {
        live += d;
        peak = peak.max(live);
    }
    peak as u64
}
