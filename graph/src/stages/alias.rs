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
//! never placed. An instance's offset is a multiple of its alignment: 256 bytes, or a memory
//! model's larger one ([`crate::memory_model`]); gaps and heights are counted in 256-byte
//! units either way. Placement is first fit at the lowest aligned offset among the
//! instances alive at the same time, largest first (the classic greedy by size; ties in first
//! use order), which meets each heap's bound on most frames. A heap that misses its bound tries
//! more orders, keeping the smallest heap: up to [`GREEDY_BY_SIZE_LIMIT`] instances, largest
//! size x duration first, longest first, and first use (a linear scan over the instances still
//! alive), then for the smallest heaps seeded random orders; where the heap is still more than
//! 1% over its bound (2% past the limit, where each whole-heap order costs about a fifth of
//! the compile), best fit (the smallest gap that holds it) by breadth:
//! the instances alive at the fullest submissions first, which packs a heap of long-lived
//! instances tighter where it peaks, and window repair ([`repair`]): the members around the
//! one at the top re-placed in a local search, the rest left where they are, which fills the
//! holes one crowded submission leaves in every whole-heap order. Past the limit the repair
//! goes first and breadth runs only where it leaves the heap over. The bound is the heap's
//! own (its most bytes alive at once): textures and buffers never share a heap, so where they
//! peak at different submissions the schedule's `transient_bytes_lower_bound` is out of
//! reach, and [`heap_lower_bounds`] is the tighter bound to measure against. Since any two
//! members alive at a common submission conflict and no others do, the conflicts form an
//! interval graph, whose heaviest clique is exactly that peak: no clique (or antichain)
//! bound is tighter; what a placement misses it loses to fragmentation. Each order costs
//! O(n log n + overlaps log overlaps), and overlaps grow with the instances alive at once
//! (a few dozen), not with the frame. Sorting the placed neighbours' ranges is most of an
//! order, so ranges are packed into one integer each (in 256-byte units: start and end in 32
//! bits each); a heap whose instances stacked reach 1 TiB, too large to pack, is laid out with
//! no sharing.

mod repair;

use crate::flat_lists::FlatLists;
use crate::graph::Graph;
use crate::schedule::{Heap, HeapKind, Instance, InstanceId, Placement};

pub const ALIGNMENT: u64 = 256;
/// Heaps of up to this many instances that miss their bound try every greedy order; larger
/// ones (frames of about a thousand passes and more) try greedy by size and best fit by
/// breadth only: on long-lived frames of 1,000 passes (3,900 texture instances) the other
/// orders were half the compile and changed no placement in the schedule digest's corpus.
pub const GREEDY_BY_SIZE_LIMIT: usize = 3000;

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
        // Alignments in units apart from the intervals (which the fits read most), and only
        // where one is above 256: none without a memory model.
        let aligns: Vec<u64> = if members.iter().any(|&i| instances[i].alignment > ALIGNMENT) {
            members
                .iter()
                .map(|&i| (instances[i].alignment / ALIGNMENT).max(1))
                .collect()
        } else {
            Vec::new()
        };
        let aligns = Aligns(&aligns);
        let offsets = if no_alias {
            stacked(&intervals, aligns)
        } else {
            best_placement(&intervals, aligns)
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

/// Per heap, the most bytes of its instances alive at once. Textures and buffers never share
/// a heap, so their sum is a lower bound at least as tight as the schedule's
/// `transient_bytes_lower_bound` (the most bytes of all transients alive at once): larger
/// where the two kinds peak at different submissions.
pub fn heap_lower_bounds(instances: &[Instance], heaps: &[Heap]) -> Vec<u64> {
    (0..heaps.len() as u32)
        .map(|heap| {
            super::lifetimes::peak_bytes(
                instances
                    .iter()
                    .filter(|i| i.placement.is_some_and(|p| p.heap == heap))
                    .map(|i| (i.first, i.last, i.bytes)),
            )
        })
        .collect()
}

/// One member of a heap: its live interval in submission order and its size, copied out of
/// the instance list so that the placement loops read one small array.
#[derive(Clone, Copy, Debug)]
struct Interval {
    first: u32,
    last: u32,
    bytes: u64,
}

/// Per member, its offset's alignment in [`ALIGNMENT`] units (a power of two); an empty list
/// is 1 for every member (no memory model).
#[derive(Clone, Copy)]
struct Aligns<'a>(&'a [u64]);

impl Aligns<'_> {
    #[cfg(test)]
    const NONE: Aligns<'static> = Aligns(&[]);

    fn of(self, k: usize) -> u64 {
        self.0.get(k).copied().unwrap_or(1)
    }
}

/// Each member above the one before, at its alignment: no sharing.
fn stacked(members: &[Interval], aligns: Aligns) -> Vec<u64> {
    let mut cursor = 0u64;
    members
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let at = up(cursor / ALIGNMENT, aligns.of(k)) * ALIGNMENT;
            cursor = (at + m.bytes).next_multiple_of(ALIGNMENT);
            at
        })
        .collect()
}

/// A placed member's range in [`ALIGNMENT`] units, packed as `start << 32 | aligned end`, so
/// that the fits sort plain integers (cheaper than tuples by key, and the sort is most of a
/// placement). Every range fits where the heap's members stacked do, which
/// [`best_placement`] checks.
fn packed_range(offset: u64, bytes: u64) -> u64 {
    let start = offset / ALIGNMENT;
    (start << 32) | (start + bytes.div_ceil(ALIGNMENT))
}

fn unpack_range(range: u64) -> (u64, u64) {
    (range >> 32, range & u32::MAX as u64)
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
        // Copied as runs: a slice, then the range of later members.
        lists.extend(alive.iter().copied());
        let later = members[a + 1..]
            .iter()
            .take_while(|other| other.first <= m.last)
            .count();
        lists.extend(a as u32 + 1..(a + 1 + later) as u32);
        lists.end_list();
        alive.push(a as u32);
        alive_bytes += m.bytes;
    }
    (lists, peak)
}

/// Tries orders until one meets the heap's lower bound (see the module docs): largest first;
/// for heaps up to [`GREEDY_BY_SIZE_LIMIT`], largest size x duration, longest, first use and,
/// for the smallest heaps, seeded random orders; then, more than 1% over (2% past the limit),
/// best fit by breadth.
fn best_placement(members: &[Interval], aligns: Aligns) -> Vec<u64> {
    // A heap whose members stacked reach 2^32 - 1 units (1 TiB) has ranges too large to pack
    // (each member at most `align - 1` units above the one before).
    let units: u64 = members
        .iter()
        .enumerate()
        .map(|(k, m)| m.bytes.div_ceil(ALIGNMENT) + aligns.of(k) - 1)
        .sum();
    if units >= u32::MAX as u64 {
        return stacked(members, aligns);
    }
    if members.len() >= 1 << INDEX_BITS {
        return place_by_first_use(members, aligns);
    }
    let (overlaps, bound) = overlaps(members);
    let duration = |m: &Interval| (m.last - m.first + 1) as u64;
    let all_keys: [&dyn Fn(&Interval) -> u64; 3] =
        [&|m| m.bytes, &|m| m.bytes * duration(m), &duration];
    let keys = if members.len() <= GREEDY_BY_SIZE_LIMIT {
        &all_keys[..]
    } else {
        &all_keys[..1]
    };
    let mut best: Option<(Vec<u64>, u64)> = None;
    // Each order is a packed sort key per member with the member in its low bits.
    let mut packed: Vec<u64> = Vec::with_capacity(members.len());
    let member = |p: &u64| (p & ((1 << INDEX_BITS) - 1)) as usize;
    // Sized for the longest overlap list, so that it never grows.
    let mut taken = Vec::with_capacity(overlaps.iter().map(<[u32]>::len).max().unwrap_or(0));
    let keep = |offsets: Vec<u64>, best: &mut Option<(Vec<u64>, u64)>| {
        let height = top(members, &offsets);
        if best.as_ref().is_none_or(|(_, b)| height < *b) {
            *best = Some((offsets, height));
        }
    };
    for key in keys {
        by_key_descending(members, key, &mut packed);
        let offsets = place_in_sequence(
            members,
            aligns,
            &overlaps,
            packed.iter().map(member),
            &mut taken,
            first_fit,
        );
        keep(offsets, &mut best);
        if let Some((b, _)) = best.take_if(|(_, b)| *b <= bound) {
            return b;
        }
    }
    if members.len() <= GREEDY_BY_SIZE_LIMIT {
        keep(place_by_first_use(members, aligns), &mut best);
    }
    let (mut best, mut best_height) = best.expect("at least one order was tried");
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
            let offsets = place_in_sequence(
                members,
                aligns,
                &overlaps,
                sequence.iter().copied(),
                &mut taken,
                first_fit,
            );
            let height = top(members, &offsets);
            if height < best_height {
                best = offsets;
                best_height = height;
            }
        }
    }
    // Another whole-heap order, then window repair ([`repair`]), only where the greedy ones
    // leave more than 1% over the bound (2% past the limit, see the module docs). Past the
    // limit the repair goes first: it reaches the 2% in a fraction of best fit by breadth's
    // cost, which then runs only where it does not.
    let slack = if members.len() <= GREEDY_BY_SIZE_LIMIT {
        bound / 100
    } else {
        bound / 50
    };
    let large = members.len() > GREEDY_BY_SIZE_LIMIT;
    // The repair, once started, aims at half the slack: on long-lived frames of 10,000 passes
    // that costs no more than stopping at the slack and leaves a third of the excess.
    let repair_over = |best: &mut Vec<u64>, best_height: &mut u64| {
        if *best_height > bound + slack {
            repair::repair(members, aligns, &overlaps, best, bound + slack / 2);
            *best_height = top(members, best);
        }
    };
    if large {
        repair_over(&mut best, &mut best_height);
    }
    if best_height > bound + slack {
        let offsets = place_in_sequence(
            members,
            aligns,
            &overlaps,
            by_breadth(members).into_iter(),
            &mut taken,
            best_fit,
        );
        let height = top(members, &offsets);
        if height < best_height {
            best = offsets;
            best_height = height;
        }
    }
    if !large {
        repair_over(&mut best, &mut best_height);
    }
    best
}

/// The members by breadth descending (the most bytes alive at any submission of their
/// lifetime), then size descending, then first use. Instances alive at the fullest
/// submissions are the ones that must stack without gaps; placing them first keeps the
/// smaller, shorter ones from fragmenting the heap there. A max segment tree over the load
/// per submission answers each member's breadth in O(log submissions).
fn by_breadth(members: &[Interval]) -> Vec<usize> {
    let end = members
        .iter()
        .map(|m| m.last as usize + 1)
        .max()
        .unwrap_or(0);
    // Load per submission from per-submission deltas (submissions are dense: no sort).
    let mut delta = vec![0i64; end + 1];
    for m in members {
        delta[m.first as usize] += m.bytes as i64;
        delta[m.last as usize + 1] -= m.bytes as i64;
    }
    // Leaves at end..2 * end, node i the max of 2i and 2i + 1.
    let mut tree = vec![0u64; 2 * end];
    let mut live = 0i64;
    for t in 0..end {
        live += delta[t];
        tree[end + t] = live as u64;
    }
    for i in (1..end).rev() {
        tree[i] = tree[2 * i].max(tree[2 * i + 1]);
    }
    let breadth = |m: &Interval| {
        let (mut lo, mut hi) = (m.first as usize + end, m.last as usize + end + 1);
        let mut most = 0;
        while lo < hi {
            if lo & 1 == 1 {
                most = most.max(tree[lo]);
                lo += 1;
            }
            if hi & 1 == 1 {
                hi -= 1;
                most = most.max(tree[hi]);
            }
            lo /= 2;
            hi /= 2;
        }
        most
    };
    // Packed as one integer for the sort, as in [`by_key_descending`]: breadth, then size
    // (under 2^40: [`best_placement`] checked the heap) and member, each subtracted from its
    // largest so that ascending is descending.
    const LARGEST_BYTES: u64 = (1 << (64 - INDEX_BITS)) - 1;
    let mut keyed: Vec<u128> = members
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let low = ((LARGEST_BYTES - m.bytes) << INDEX_BITS) | k as u64;
            (((u64::MAX - breadth(m)) as u128) << 64) | low as u128
        })
        .collect();
    keyed.sort_unstable();
    let member = (1 << INDEX_BITS) - 1;
    keyed
        .into_iter()
        .map(|p| (p as u64 & member) as usize)
        .collect()
}

const SHUFFLED_LIMIT: usize = 64;
const SHUFFLES: usize = 64;

/// Bits of a packed sort key that hold the member's index (a million instances per heap; a
/// larger heap is placed in first-use order alone).
const INDEX_BITS: u32 = 20;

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

/// `units` rounded up to a multiple of `align`, a power of two: a mask, not a division, since
/// the fits round at every placed neighbour.
fn up(units: u64, align: u64) -> u64 {
    (units + align - 1) & !(align - 1)
}

/// The lowest offset, a multiple of `align` units, where `bytes` fits between the `taken`
/// ranges ([`packed_range`]s).
fn first_fit(taken: &mut [u64], bytes: u64, align: u64) -> u64 {
    // Sorted by start, then end: ranges with one start pass the gap test alike, whatever
    // their order. Starts and the cursor are in units, so `bytes` is rounded up to units.
    taken.sort_unstable();
    let need = bytes.div_ceil(ALIGNMENT);
    let mut cursor = 0u64;
    for &range in taken.iter() {
        let (start, end) = unpack_range(range);
        if start >= up(cursor, align) + need {
            break;
        }
        cursor = cursor.max(end);
    }
    up(cursor, align) * ALIGNMENT
}

/// The offset, a multiple of `align` units, where `bytes` fits in the smallest gap between
/// the `taken` ranges ([`packed_range`]s), or above them all.
fn best_fit(taken: &mut [u64], bytes: u64, align: u64) -> u64 {
    taken.sort_unstable();
    let need = bytes.div_ceil(ALIGNMENT);
    let (mut cursor, mut best): (u64, Option<(u64, u64)>) = (0, None);
    for &range in taken.iter() {
        let (start, end) = unpack_range(range);
        let at = up(cursor, align);
        if start >= at + need && best.is_none_or(|(gap, _)| start - cursor < gap) {
            best = Some((start - cursor, at));
        }
        cursor = cursor.max(end);
    }
    best.map_or(up(cursor, align), |(_, at)| at) * ALIGNMENT
}

/// Places member k for each k of `sequence` in turn by `fit`, against the placed members
/// alive at the same time. O(overlaps log overlaps).
/// `taken` is scratch space, kept by the caller across orders.
fn place_in_sequence(
    members: &[Interval],
    aligns: Aligns,
    overlaps: &FlatLists<u32>,
    sequence: impl Iterator<Item = usize>,
    taken: &mut Vec<u64>,
    fit: fn(&mut [u64], u64, u64) -> u64,
) -> Vec<u64> {
    // Each member's packed range once placed, so that the overlap scan (most of the work)
    // copies ranges without recomputing them. Not yet placed: no range is this large (starts
    // are under u32::MAX). Every member is placed by the end.
    const UNPLACED: u64 = u64::MAX;
    let mut ranges = vec![UNPLACED; members.len()];
    for k in sequence {
        taken.clear();
        taken.extend(
            overlaps
                .of(k)
                .iter()
                .map(|&p| ranges[p as usize])
                .filter(|&r| r != UNPLACED),
        );
        let m = &members[k];
        ranges[k] = packed_range(fit(taken, m.bytes, aligns.of(k)), m.bytes);
    }
    ranges
        .into_iter()
        .map(|r| unpack_range(r).0 * ALIGNMENT)
        .collect()
}

/// First fit in first-use order (the members' own order), against the members still alive.
fn place_by_first_use(members: &[Interval], aligns: Aligns) -> Vec<u64> {
    let mut offsets = vec![0; members.len()];
    let mut alive: Vec<usize> = Vec::new();
    let mut taken = Vec::new();
    for (k, m) in members.iter().enumerate() {
        alive.retain(|&p| members[p].last >= m.first);
        taken.clear();
        taken.extend(
            alive
                .iter()
                .map(|&p| packed_range(offsets[p], members[p].bytes)),
        );
        offsets[k] = first_fit(&mut taken, m.bytes, aligns.of(k));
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
    fn best_fit_takes_the_smallest_gap_that_holds_it_else_the_top() {
        // Gaps: [512, 1536) (1024 bytes), [2048, 2560) (512 bytes); top at 3072.
        let taken = [(2560, 3072), (0, 512), (1536, 2048)].map(|(s, e)| packed_range(s, e - s));
        assert_eq!(best_fit(&mut taken.clone(), 512, 1), 2048);
        assert_eq!(first_fit(&mut taken.clone(), 512, 1), 512);
        assert_eq!(best_fit(&mut taken.clone(), 1000, 1), 512);
        assert_eq!(best_fit(&mut taken.clone(), 2000, 1), 3072);
    }

    #[test]
    fn fits_start_at_the_alignment_and_skip_a_gap_it_leaves_too_small() {
        // Gaps: [512, 1536) and [2048, 2560); top at 3072. At 1024-byte alignment (4 units)
        // the first gap holds 512 bytes from 1024, the second holds nothing (its aligned
        // start, 2048, leaves 512 bytes: 512 fit, 513 do not).
        let taken = [(2560, 3072), (0, 512), (1536, 2048)].map(|(s, e)| packed_range(s, e - s));
        assert_eq!(first_fit(&mut taken.clone(), 512, 4), 1024);
        assert_eq!(first_fit(&mut taken.clone(), 513, 4), 3072);
        assert_eq!(best_fit(&mut taken.clone(), 512, 4), 2048);
        assert_eq!(best_fit(&mut taken.clone(), 600, 4), 3072);
        // At 2048 bytes, only 2048 and the top's aligned start, 4096, are candidates.
        assert_eq!(first_fit(&mut taken.clone(), 256, 8), 2048);
        assert_eq!(best_fit(&mut taken.clone(), 1024, 8), 4096);
    }

    #[test]
    fn aligned_members_land_on_their_alignment_and_never_overlap_while_alive() {
        // Odd sizes with mixed alignments (256 B to 64 KiB), alive in overlapping windows:
        // every order the placement tries keeps offsets aligned and live members apart.
        let mut rng = crate::synth::Rng::new(7);
        let members: Vec<Interval> = (0..300u32)
            .map(|k| {
                let first = k / 3;
                Interval {
                    first,
                    last: first + rng.below(12) as u32,
                    bytes: 1 + rng.below(1 << 20) as u64,
                }
            })
            .collect();
        let units: Vec<u64> = members.iter().map(|_| 1 << rng.below(9)).collect();
        let aligns = Aligns(&units);
        let no_sharing = stacked(&members, aligns);
        for offsets in [
            best_placement(&members, aligns),
            no_sharing.clone(),
            place_by_first_use(&members, aligns),
        ] {
            for (a, m) in members.iter().enumerate() {
                assert_eq!(offsets[a] % (units[a] * ALIGNMENT), 0, "member {a}");
                for (b, o) in members.iter().enumerate().skip(a + 1) {
                    let alive = o.first <= m.last && m.first <= o.last;
                    let apart =
                        offsets[a] + m.bytes <= offsets[b] || offsets[b] + o.bytes <= offsets[a];
                    assert!(!alive || apart, "members {a} and {b} overlap");
                }
            }
        }
        assert!(top(&members, &best_placement(&members, aligns)) < top(&members, &no_sharing));
    }

    #[test]
    fn a_heap_too_large_to_pack_is_stacked() {
        // Three overlapping 512 GiB members: 1.5 TiB stacked, past the packed ranges.
        let members = [Interval {
            first: 0,
            last: 1,
            bytes: 1 << 39,
        }; 3];
        assert_eq!(
            best_placement(&members, Aligns::NONE),
            [0, 1 << 39, 2 << 39]
        );
    }

    #[test]
    fn by_breadth_puts_the_instances_alive_at_the_fullest_submission_first() {
        // Load per submission: 1, 2, 11, 10, 5: the peak is at 2, where 1 and 2 are alive.
        let spans = [(0, 1, 1), (1, 2, 1), (2, 3, 10), (4, 4, 5)];
        let members: Vec<Interval> = spans
            .iter()
            .map(|&(first, last, bytes)| Interval { first, last, bytes })
            .collect();
        // Breadths: 2, 11, 11, 5; ties by size descending.
        assert_eq!(by_breadth(&members), [2, 1, 3, 0]);
    }

    #[test]
    fn heap_lower_bounds_count_each_heap_apart() {
        let instance = |heap: u32, first, last, bytes| Instance {
            resource: crate::graph::ResourceId(0),
            copy: crate::schedule::InstanceCopy::Single,
            bytes,
            alignment: ALIGNMENT,
            first,
            last,
            placement: Some(Placement { heap, offset: 0 }),
        };
        // Textures peak at 0 (300), buffers at 1 (50): together never more than 320 at once.
        let instances = [
            instance(0, 0, 0, 200),
            instance(0, 0, 1, 100),
            instance(1, 0, 0, 20),
            instance(1, 1, 1, 50),
            Instance {
                placement: None,
                ..instance(0, 0, 1, 1000)
            },
        ];
        let heaps = [
            Heap {
                kind: HeapKind::Textures,
                bytes: 0,
            },
            Heap {
                kind: HeapKind::Buffers,
                bytes: 0,
            },
        ];
        assert_eq!(heap_lower_bounds(&instances, &heaps), [300, 50]);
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
