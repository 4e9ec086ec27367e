//! Window repair: lowers a heap's top by re-placing the members around the one that reaches it.
//!
//! A whole-heap greedy order can leave a gap at one crowded submission that a member started
//! later cannot use (on long-lived frames, a 3.5 MiB hole under two 7 MiB targets that start
//! together), and every order then pays the same few percent over the bound there, though the
//! members alive around that submission pack without it. So, while the heap is over a target:
//! the member reaching the top and the members alive at some submission of its lifetime (its
//! overlap list) are lifted out, and re-placed first fit against the rest, which stay where
//! they are, in orders found by a short local search (move one member elsewhere in the
//! order, keep the change unless the window's top rises), from largest first. The best
//! window placement is kept only where its top is below the old one; a window that cannot be
//! lowered is retried once widened by a step (the members alive with any of its members,
//! which frees the neighbours that held it). The repair stops at its target, at a window it
//! cannot lower even widened, or after [`ROUNDS`] windows, and leaves the placement as it
//! was unless the heap got smaller. Each round scans the heap once (O(n)) and tries at most
//! [`TRIES`] orders of its window, a few dozen members, each O(window overlaps log
//! overlaps): the fixed neighbours' ranges are sorted once per window, a try sorts only the
//! window's own. The search is seeded, so the placement is deterministic.

use super::{ALIGNMENT, Aligns, Interval, packed_range, top, unpack_range, up};
use crate::flat_lists::FlatLists;

/// Windows repaired at most per heap.
const ROUNDS: usize = 64;
/// Orders tried per window (the first is largest first).
const TRIES: usize = 300;

/// Re-places windows of `offsets` until the heap's top is at most `target` (see the module
/// docs). `offsets` stays a valid placement throughout, and is left as it was unless the
/// heap got smaller (a window can be lowered while another member holds the top).
pub(super) fn repair(
    members: &[Interval],
    aligns: Aligns,
    overlaps: &FlatLists<u32>,
    offsets: &mut [u64],
    target: u64,
) {
    let (before, height) = (offsets.to_vec(), top(members, offsets));
    lower_windows(members, aligns, overlaps, offsets, target);
    if top(members, offsets) >= height {
        offsets.copy_from_slice(&before);
    }
}

fn lower_windows(
    members: &[Interval],
    aligns: Aligns,
    overlaps: &FlatLists<u32>,
    offsets: &mut [u64],
    target: u64,
) {
    // Per member, its slot in the current window (NOT_IN otherwise).
    const NOT_IN: u32 = u32::MAX;
    let mut slot = vec![NOT_IN; members.len()];
    let mut rng = crate::synth::Rng::new(members.len() as u64);
    let mut taken: Vec<u64> = Vec::new();
    let mut window: Vec<u32> = Vec::new();
    // Per slot s, `fixed[starts[s].0..starts[s + 1].0]` and `inside[starts[s].1..starts[s + 1].1]`.
    let (mut fixed, mut inside, mut starts): (Vec<u64>, Vec<u32>, Vec<(usize, usize)>) =
        (Vec::new(), Vec::new(), Vec::new());
    // Per slot: its offset in the order being tried, and its position in that order.
    let (mut trial, mut best, mut position): (Vec<u64>, Vec<u64>, Vec<usize>) =
        (Vec::new(), Vec::new(), Vec::new());
    let end = |k: usize, offset: u64| offset + members[k].bytes;
    // A window that cannot be lowered is tried once more widened by a step (the members alive
    // with any of its members), which frees the neighbours that held it.
    let mut widened = false;
    for _ in 0..ROUNDS {
        let height = top(members, offsets);
        if height <= target {
            return;
        }
        let highest = (0..members.len())
            .find(|&k| end(k, offsets[k]) == height)
            .expect("some member reaches the top");
        window.clear();
        window.push(highest as u32);
        window.extend_from_slice(overlaps.of(highest));
        if widened {
            for &k in &window {
                slot[k as usize] = 0;
            }
            for w in 0..window.len() {
                for &p in overlaps.of(window[w] as usize) {
                    if slot[p as usize] == NOT_IN {
                        slot[p as usize] = 0;
                        window.push(p);
                    }
                }
            }
        }
        // Largest first, then first use.
        window.sort_unstable_by_key(|&k| (std::cmp::Reverse(members[k as usize].bytes), k));
        for (s, &k) in window.iter().enumerate() {
            slot[k as usize] = s as u32;
        }
        let old_top = height;
        // Lowering the window below the rest of the heap gains nothing now: the search stops
        // there (or at the target). Members outside it at the top (a window repeated in the
        // next frame) get their own rounds, so the level that counts is the next one down.
        let rest_top = (0..members.len())
            .filter(|&k| slot[k] == NOT_IN)
            .map(|k| end(k, offsets[k]))
            .filter(|&e| e < old_top)
            .max()
            .unwrap_or(0);
        let good_enough = rest_top.max(target);
        // Per slot, its neighbours outside the window (fixed: their ranges, sorted once) and
        // inside it (their slots), so that a try sorts only the few placed before it.
        fixed.clear();
        inside.clear();
        starts.clear();
        for &k in &window {
            starts.push((fixed.len(), inside.len()));
            for &p in overlaps.of(k as usize) {
                match slot[p as usize] {
                    NOT_IN => {
                        fixed.push(packed_range(offsets[p as usize], members[p as usize].bytes))
                    }
                    q => inside.push(q),
                }
            }
            let from = starts.last().map_or(0, |&(f, _)| f);
            fixed[from..].sort_unstable();
        }
        starts.push((fixed.len(), inside.len()));
        // Places the order's slots from position `from` on (those before it are where the
        // last call put them: an order that differs only from there has them there too).
        let mut place =
            |order: &[usize], from: usize, trial: &mut Vec<u64>, position: &mut Vec<usize>| {
                for (at, &s) in order.iter().enumerate().skip(from) {
                    position[s] = at;
                }
                for (at, &s) in order.iter().enumerate().skip(from) {
                    let k = window[s] as usize;
                    taken.clear();
                    for &q in &inside[starts[s].1..starts[s + 1].1] {
                        if position[q as usize] < at {
                            let p = window[q as usize] as usize;
                            taken.push(packed_range(trial[q as usize], members[p].bytes));
                        }
                    }
                    taken.sort_unstable();
                    trial[s] = first_fit_merged(
                        &fixed[starts[s].0..starts[s + 1].0],
                        &taken,
                        members[k].bytes,
                        aligns.of(k),
                    );
                }
                order
                    .iter()
                    .map(|&s| end(window[s] as usize, trial[s]))
                    .max()
                    .unwrap_or(0)
            };
        let mut order: Vec<usize> = (0..window.len()).collect();
        trial.clear();
        trial.resize(window.len(), 0);
        position.clear();
        position.resize(window.len(), 0);
        let mut current = place(&order, 0, &mut trial, &mut position);
        let mut lowest = current;
        best.clone_from(&trial);
        // `trial` and `position` always describe `order` once a try is settled.
        let mut kept = trial.clone();
        for _ in 1..TRIES {
            if lowest <= good_enough || window.len() < 2 {
                break;
            }
            let from = rng.below(order.len());
            let to = rng.below(order.len());
            let s = order.remove(from);
            order.insert(to, s);
            let first = from.min(to);
            let height = place(&order, first, &mut trial, &mut position);
            if height <= current {
                current = height;
                kept.clone_from(&trial);
                if height < lowest {
                    lowest = height;
                    best.clone_from(&trial);
                }
            } else {
                // Undo the move, and the offsets and positions it changed.
                let s = order.remove(to);
                order.insert(from, s);
                for (at, &s) in order.iter().enumerate().skip(first) {
                    position[s] = at;
                    trial[s] = kept[s];
                }
            }
        }
        for (s, &k) in window.iter().enumerate() {
            slot[k as usize] = NOT_IN;
            if lowest < old_top {
                offsets[k as usize] = best[s];
            }
        }
        if lowest >= old_top {
            if widened {
                return;
            }
            widened = true;
        } else {
            widened = false;
        }
    }
}

/// [`super::first_fit`] over the union of two sorted lists of packed ranges, without sorting
/// them together.
fn first_fit_merged(a: &[u64], b: &[u64], bytes: u64, align: u64) -> u64 {
    let need = bytes.div_ceil(ALIGNMENT);
    let (mut cursor, mut i, mut j) = (0u64, 0, 0);
    loop {
        let range = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) if x <= y => {
                i += 1;
                x
            }
            (_, Some(&y)) => {
                j += 1;
                y
            }
            (Some(&x), None) => {
                i += 1;
                x
            }
            (None, None) => break,
        };
        let (start, end) = unpack_range(range);
        if start >= up(cursor, align) + need {
            break;
        }
        cursor = cursor.max(end);
    }
    up(cursor, align) * ALIGNMENT
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repair_fills_the_hole_a_placement_leaves_and_keeps_members_apart() {
        // In units: a (2) lives 0..=3, b (2) 0, c (1) 1..=2, d (1) 2..=3, e (1) 3: at most 4
        // alive at once. The placement below puts c at the bottom and d above it, so at 3
        // the hole c leaves is one unit under d and e goes on top (5); moving d and e down
        // (the window around e: a, d, e) meets the bound.
        let u = super::super::ALIGNMENT;
        let spans = [(0, 3, 2), (0, 0, 2), (1, 2, 1), (2, 3, 1), (3, 3, 1)];
        let members: Vec<Interval> = spans
            .iter()
            .map(|&(first, last, units)| Interval {
                first,
                last,
                bytes: units * u,
            })
            .collect();
        let (lists, bound) = super::super::overlaps(&members);
        assert_eq!(bound, 4 * u);
        let mut offsets = vec![2 * u, 0, 0, u, 4 * u];
        assert_eq!(top(&members, &offsets), 5 * u);
        repair(&members, Aligns::NONE, &lists, &mut offsets, bound);
        assert_eq!(top(&members, &offsets), bound);
        for (a, m) in members.iter().enumerate() {
            for (b, o) in members.iter().enumerate().skip(a + 1) {
                let alive = o.first <= m.last && m.first <= o.last;
                let apart =
                    offsets[a] + m.bytes <= offsets[b] || offsets[b] + o.bytes <= offsets[a];
                assert!(!alive || apart, "members {a} and {b} overlap");
            }
        }
    }
}
