//! Alias: place transient instances in heaps so that instances alive together never share memory.
//!
//! "Alive" is the interval [first access, last access] in submission order, the same notion as
//! the schedule's `transient_bytes_lower_bound`, so a good placement meets the bound. Sharing
//! memory across queues needs the later instance's first accesses to wait for the earlier
//! one's last accesses: [`memory_predecessors`] lists, per instance, the instances whose memory
//! it takes over, and [`super::sync`] orders them (a memory hazard is a hazard like any other).
//!
//! Textures and buffers go to separate heaps (as real APIs want, and so the executor can
//! sub-allocate the buffer heap as one arena). History, Persistent and Imported instances are
//! never placed. Placement is first-fit at the lowest 256-byte-aligned offset among the
//! instances alive at the same time, tried in several orders, keeping the smallest heap: first
//! use first (a linear scan over the instances still alive), and, for up to
//! [`GREEDY_BY_SIZE_LIMIT`] instances (the greedy orders cost O(overlaps log overlaps) each, and
//! overlaps can grow as n^2), largest first (the classic greedy by size), largest size x
//! duration first, and longest first.

use crate::flat_lists::FlatLists;
use crate::graph::Graph;
use crate::schedule::{Heap, HeapKind, Instance, InstanceId, Placement};

pub const ALIGNMENT: u64 = 256;
pub const GREEDY_BY_SIZE_LIMIT: usize = 4000;

/// Heaps, and the placement of each instance (None for non-transients).
pub fn alias(
    graph: &Graph,
    instances: &[Instance],
    no_alias: bool,
) -> (Vec<Heap>, Vec<Option<Placement>>) {
    let mut placements = vec![None; instances.len()];
    let mut heaps = Vec::new();
    // Transient instances split by heap in one pass, in instance order; textures are most of
    // a frame, so their list is sized once up front.
    let (mut textures, mut buffers) = (Vec::with_capacity(instances.len()), Vec::new());
    for (i, instance) in instances.iter().enumerate() {
        let r = graph.resource(instance.resource);
        match (r.is_transient(), r.is_texture()) {
            (true, true) => textures.push(i),
            (true, false) => buffers.push(i),
            (false, _) => {}
        }
    }
    for (kind, members) in [(HeapKind::Textures, textures), (HeapKind::Buffers, buffers)] {
        if members.is_empty() {
            continue;
        }
        let intervals: Vec<Interval> = members
            .iter()
            .map(|&i| Interval {
                first: instances[i].first as u32,
                last: instances[i].last as u32,
                bytes: instances[i].bytes,
            })
            .collect();
        let offsets = if no_alias {
            let mut cursor = 0;
            intervals
                .iter()
                .map(|m| {
                    let at = cursor;
                    cursor = align(cursor + m.bytes);
                    at
                })
                .collect()
        } else {
            best_placement(&intervals)
        };
        let heap = heaps.len() as u32;
        for (&i, &offset) in members.iter().zip(&offsets) {
            placements[i] = Some(Placement { heap, offset });
        }
        heaps.push(Heap {
            kind,
            bytes: top(&intervals, &offsets),
        });
    }
    (heaps, placements)
}

/// One member of a heap: its live interval in submission order and its size, copied out of
/// the instance list so that the placement loops read one small array.
#[derive(Clone, Copy, Debug)]
struct Interval {
    first: u32,
    last: u32,
    bytes: u64,
}

fn align(v: u64) -> u64 {
    v.div_ceil(ALIGNMENT) * ALIGNMENT
}

/// The heap size a placement needs.
fn top(members: &[Interval], offsets: &[u64]) -> u64 {
    members
        .iter()
        .zip(offsets)
        .map(|(m, &o)| o + m.bytes)
        .max()
        .unwrap_or(0)
}

/// For each member, the members alive at the same time as it, ascending. Members come in
/// instance order, which is first-use order ([`super::lifetimes`] numbers instances so), so
/// the later ones overlapping a member are the run after it that starts before it ends, and
/// the earlier ones are those still alive at its start. The lists are filled in order, with
/// no pair list to sort into them. Also returns the heap's lower bound, the most bytes alive at
/// once: the sweep knows the bytes alive at each start, and the most is at some start.
/// O(n + overlaps).
fn overlaps(members: &[Interval]) -> (FlatLists<u32>, u64) {
    debug_assert!(members.windows(2).all(|w| w[0].first <= w[1].first));
    let mut lists = FlatLists::with_capacity(members.len(), 2 * members.len());
    // Earlier members alive at the current one's start, ascending: starts ascend, so one that
    // ended before this start has ended before every later start too.
    let mut alive: Vec<u32> = Vec::with_capacity(members.len());
    let (mut alive_bytes, mut peak) = (0u64, 0u64);
    for (a, m) in members.iter().enumerate() {
        // Drop the members that ended before this start, in place (`Vec::retain`'s call
        // costs more than this loop over the few members alive).
        let mut kept = 0;
        for k in 0..alive.len() {
            let p = alive[k];
            if members[p as usize].last >= m.first {
                alive[kept] = p;
                kept += 1;
            } else {
                alive_bytes -= members[p as usize].bytes;
            }
        }
        alive.truncate(kept);
        // Every member alive at this start is in `alive` once the last member starting here
        // is reached, so the largest of these sums is the peak.
        peak = peak.max(alive_bytes + m.bytes);
        for &p in &alive {
            lists.push(p);
        }
        for (b, _) in members
            .iter()
            .enumerate()
            .skip(a + 1)
            .take_while(|(_, other)| other.first <= m.last)
        {
            lists.push(b as u32);
        }
        lists.end_list();
        alive.push(a as u32);
        alive_bytes += m.bytes;
    }
    (lists, peak)
}

/// Tries orders until one meets the heap's lower bound: (small heaps only) largest first,
/// largest size x duration, longest; then first use; then, for the smallest heaps, seeded
/// random orders.
fn best_placement(members: &[Interval]) -> Vec<u64> {
    if members.len() > GREEDY_BY_SIZE_LIMIT {
        return place_by_first_use(members);
    }
    let (overlaps, bound) = overlaps(members);
    let duration = |m: &Interval| (m.last - m.first + 1) as u64;
    let keys: [&dyn Fn(&Interval) -> u64; 3] =
        [&|m| m.bytes, &|m| m.bytes * duration(m), &duration];
    let mut best: Option<(Vec<u64>, u64)> = None;
    // Each order is a packed sort key per member with the member in its low bits.
    let mut packed: Vec<u64> = Vec::with_capacity(members.len());
    let member = |p: &u64| (p & ((1 << INDEX_BITS) - 1)) as usize;
    // Sized for the longest overlap list, so that it never grows.
    let mut taken = Vec::with_capacity(overlaps.iter().map(<[u32]>::len).max().unwrap_or(0));
    for key in keys {
        by_key_descending(members, key, &mut packed);
        let offsets = place_in_sequence(members, &overlaps, packed.iter().map(member), &mut taken);
        let height = top(members, &offsets);
        if best.as_ref().is_none_or(|(_, b)| height < *b) {
            best = Some((offsets, height));
        }
        if let Some((b, _)) = best.take_if(|(_, b)| *b <= bound) {
            return b;
        }
    }
    let by_first_use = place_by_first_use(members);
    let by_first_use_height = top(members, &by_first_use);
    let (mut best, mut best_height) = match best {
        Some((b, height)) if height <= by_first_use_height => (b, height),
        _ => (by_first_use, by_first_use_height),
    };
    // Small heaps that still miss the bound (alternating chains, where every greedy order
    // stacks the long instances on one offset) get seeded random orders: cheap at this size,
    // and deterministic.
    if members.len() <= SHUFFLED_LIMIT {
        // Shuffled from the last greedy order.
        let mut sequence: Vec<usize> = packed.iter().map(member).collect();
        let mut rng = crate::synth::Rng::new(members.len() as u64);
        for _ in 0..SHUFFLES {
            if best_height <= bound {
                break;
            }
            for i in (1..sequence.len()).rev() {
                sequence.swap(i, rng.below(i + 1));
            }
            let offsets =
                place_in_sequence(members, &overlaps, sequence.iter().copied(), &mut taken);
            let height = top(members, &offsets);
            if height < best_height {
                best = offsets;
                best_height = height;
            }
        }
    }
    best
}

const SHUFFLED_LIMIT: usize = 64;
const SHUFFLES: usize = 64;

/// Bits of a packed sort key that hold the member's index.
const INDEX_BITS: u32 = 12;
const _: () = assert!(GREEDY_BY_SIZE_LIMIT < 1 << INDEX_BITS);

/// Fills `packed` with the members by `key` descending, then first use, then member, each
/// with its index in the low [`INDEX_BITS`] bits. Members come in first-use order, so that is
/// key descending, then member. Each member's key and index are packed into one integer (the
/// key subtracted from the largest, so that ascending order is descending key), so that the
/// sort compares integers instead of calling back into the key: a u64 when every key fits
/// beside the index (the usual case), else a u128 (and `packed` then holds bare indices).
fn by_key_descending(members: &[Interval], key: &dyn Fn(&Interval) -> u64, packed: &mut Vec<u64>) {
    const LARGEST: u64 = (1 << (64 - INDEX_BITS)) - 1;
    packed.clear();
    // Packed in one pass, each key computed once; one key too large for the u64 form sends
    // the whole order to the u128 one.
    let mut fits = true;
    packed.extend(members.iter().enumerate().map(|(k, m)| {
        let key = key(m);
        fits &= key <= LARGEST;
        (LARGEST.wrapping_sub(key) << INDEX_BITS) | k as u64
    }));
    if fits {
        packed.sort_unstable();
    } else {
        packed.clear();
        let mut wide: Vec<u128> = members
            .iter()
            .enumerate()
            .map(|(k, m)| ((!key(m) as u128) << 64) | k as u128)
            .collect();
        wide.sort_unstable();
        packed.extend(wide.iter().map(|&p| p as u64));
    }
}

/// The lowest aligned offset where `bytes` fits between the `taken` ranges.
fn first_fit(taken: &mut [(u64, u64)], bytes: u64) -> u64 {
    // By start only: ranges with one start pass the gap test alike, whatever their order.
    taken.sort_unstable_by_key(|&(start, _)| start);
    let mut cursor = 0;
    for &(start, end) in taken.iter() {
        if start >= cursor + bytes {
            break;
        }
        cursor = cursor.max(align(end));
    }
    cursor
}

/// First fit, placing member k for each k of `sequence` in turn, against the placed
/// members alive at the same time. O(overlaps log overlaps).
/// `taken` is scratch space, kept by the caller across orders.
fn place_in_sequence(
    members: &[Interval],
    overlaps: &FlatLists<u32>,
    sequence: impl Iterator<Item = usize>,
    taken: &mut Vec<(u64, u64)>,
) -> Vec<u64> {
    // Not yet placed: no real offset is this large. Every member is placed by the end.
    const UNPLACED: u64 = u64::MAX;
    let mut offsets = vec![UNPLACED; members.len()];
    for k in sequence {
        taken.clear();
        for &p in overlaps.of(k) {
            let p = p as usize;
            if offsets[p] != UNPLACED {
                taken.push((offsets[p], offsets[p] + members[p].bytes));
            }
        }
        offsets[k] = first_fit(taken, members[k].bytes);
    }
    offsets
}

/// First fit in first-use order (the members' own order), against the members still alive.
fn place_by_first_use(members: &[Interval]) -> Vec<u64> {
    let mut offsets = vec![0; members.len()];
    let mut alive: Vec<usize> = Vec::new();
    let mut taken = Vec::new();
    for (k, m) in members.iter().enumerate() {
        alive.retain(|&p| members[p].last >= m.first);
        taken.clear();
        taken.extend(
            alive
                .iter()
                .map(|&p| (offsets[p], offsets[p] + members[p].bytes)),
        );
        offsets[k] = first_fit(&mut taken, m.bytes);
        alive.push(k);
    }
    offsets
}

/// Per instance, the earlier instances whose memory it reuses and that no later such
/// instance already follows: the last owners of each byte range it covers. Every access of
/// those must happen before its first access. Per heap, a sorted list of disjoint segments
/// `(start, end, owner)` is updated in first-use order.
pub fn memory_predecessors(instances: &[Instance]) -> FlatLists<InstanceId> {
    // Instances are numbered in first-use order, so this is the update order, and each
    // instance's list is complete when its turn ends: the lists are filled in order.
    let mut predecessors = FlatLists::with_capacity(instances.len(), instances.len());
    let mut heaps: Vec<Vec<(u64, u64, usize)>> = Vec::new();
    // One instance's owners, and the segments that replace the ones it covers.
    let mut owners: Vec<u32> = Vec::new();
    // At most three: the part of the first covered segment before it, its own, and the part
    // of the last covered segment after it.
    let mut replacement = [(0u64, 0u64, 0usize); 3];
    for (i, instance) in instances.iter().enumerate() {
        if let Some(p) = instance.placement
            && instance.bytes > 0
        {
            if heaps.len() <= p.heap as usize {
                // Each instance adds at most two segments: sized once, never regrown.
                let most = 2 * instances.len() + 1;
                heaps.resize_with(p.heap as usize + 1, || Vec::with_capacity(most));
            }
            let segments = &mut heaps[p.heap as usize];
            let (start, end) = (p.offset, p.offset + instance.bytes);
            // Segments are disjoint and sorted, so their ends are sorted too.
            let first = segments.partition_point(|&(_, e, _)| e <= start);
            let last = first
                + segments[first..]
                    .iter()
                    .take_while(|&&(s, _, _)| s < end)
                    .count();
            let mut replacing = 0;
            owners.clear();
            for &(s, _, owner) in &segments[first..last] {
                owners.push(owner as u32);
                if s < start {
                    replacement[replacing] = (s, start, owner);
                    replacing += 1;
                }
            }
            replacement[replacing] = (start, end, i);
            replacing += 1;
            if let Some(&(_, e, owner)) = segments[first..last].last()
                && e > end
            {
                replacement[replacing] = (end, e, owner);
                replacing += 1;
            }
            replace_range(segments, first..last, &replacement[..replacing]);
            if owners.len() > 1 {
                owners.sort_unstable();
                owners.dedup();
            }
            for &owner in &owners {
                predecessors.push(InstanceId(owner));
            }
        }
        predecessors.end_list();
    }
    predecessors
}

/// `items[range] = with`, shifting the tail once: `Vec::splice`'s general machinery costs more
/// than the move itself for the one to three segments replaced here.
fn replace_range<T: Copy>(items: &mut Vec<T>, range: std::ops::Range<usize>, with: &[T]) {
    let (removed, added) = (range.len(), with.len());
    let tail = range.end..items.len();
    // The usual reuse replaces one segment with one (same-sized instances): nothing moves.
    if added > removed {
        let grow = added - removed;
        items.resize(items.len() + grow, with[0]);
        items.copy_within(tail, range.end + grow);
    } else if added < removed {
        items.copy_within(tail, range.start + added);
        items.truncate(items.len() - (removed - added));
    }
    items[range.start..range.start + added].copy_from_slice(with);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlaps_list_every_member_alive_at_the_same_time_ascending() {
        let spans = [(0, 3), (1, 1), (2, 6), (4, 4), (5, 9), (7, 8), (10, 10)];
        let members: Vec<Interval> = spans
            .iter()
            .enumerate()
            .map(|(k, &(first, last))| Interval {
                first,
                last,
                bytes: 1 << k,
            })
            .collect();
        let (lists, peak) = overlaps(&members);
        let most_alive = super::super::lifetimes::peak_bytes(
            members
                .iter()
                .map(|m| (m.first as usize, m.last as usize, m.bytes)),
        );
        assert_eq!(peak, most_alive);
        for (a, m) in members.iter().enumerate() {
            let expected: Vec<u32> = (0..members.len() as u32)
                .filter(|&b| {
                    let o = &members[b as usize];
                    b as usize != a && o.first <= m.last && m.first <= o.last
                })
                .collect();
            assert_eq!(lists.of(a), expected, "member {a}");
        }
    }

    #[test]
    fn by_key_descending_orders_by_key_then_member_in_either_packed_form() {
        // The second list has a key too large for the u64 form.
        for sizes in [[5, 9, 5, 1, 9], [5, 1 << 60, 5, 1, 1 << 60]] {
            let members: Vec<Interval> = sizes
                .iter()
                .map(|&bytes| Interval {
                    first: 0,
                    last: 0,
                    bytes,
                })
                .collect();
            let mut packed = Vec::new();
            by_key_descending(&members, &|m| m.bytes, &mut packed);
            let order: Vec<usize> = packed
                .iter()
                .map(|&p| (p & ((1 << INDEX_BITS) - 1)) as usize)
                .collect();
            let mut expected: Vec<usize> = (0..sizes.len()).collect();
            expected.sort_by_key(|&k| (std::cmp::Reverse(sizes[k]), k));
            assert_eq!(order, expected, "sizes {sizes:?}");
        }
    }

    #[test]
    fn replace_range_grows_shrinks_and_keeps_the_tail() {
        let mut items = vec![1, 2, 3, 4, 5];
        replace_range(&mut items, 1..2, &[7, 8, 9]);
        assert_eq!(items, [1, 7, 8, 9, 3, 4, 5]);
        replace_range(&mut items, 1..5, &[6]);
        assert_eq!(items, [1, 6, 4, 5]);
        replace_range(&mut items, 4..4, &[0]);
        assert_eq!(items, [1, 6, 4, 5, 0]);
        replace_range(&mut items, 0..2, &[2, 3]);
        assert_eq!(items, [2, 3, 4, 5, 0]);
    }
}
