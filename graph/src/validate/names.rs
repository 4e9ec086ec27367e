//! Names: the resource index, duplicate checks, and "did you mean" for a misspelt name.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::hash::BuildHasher;

use foldhash::fast::FixedState;

use crate::error::{ErrorKind as K, GraphError};
use crate::graph::ResourceId;

/// Names to indices, hashed with foldhash (names are short; SipHash's strength buys nothing here,
/// and a fixed seed keeps every run's order the same).
pub(super) struct NameIndex<'a> {
    map: HashMap<&'a str, u32, FixedState>,
    /// Each later definition of a name with the index of its first: `(first, again)`.
    duplicates: Vec<(usize, usize)>,
}

impl<'a> NameIndex<'a> {
    pub(super) fn new(names: impl ExactSizeIterator<Item = &'a str>) -> Self {
        let mut map = HashMap::with_capacity_and_hasher(names.len(), FixedState::default());
        let mut duplicates = Vec::new();
        for (index, name) in names.enumerate() {
            // One hash per name: the entry both finds a duplicate and inserts a new name.
            match map.entry(name) {
                Entry::Occupied(first) => duplicates.push((*first.get() as usize, index)),
                Entry::Vacant(slot) => {
                    slot.insert(index as u32);
                }
            }
        }
        NameIndex { map, duplicates }
    }

    pub(super) fn get(&self, name: &str) -> Option<ResourceId> {
        self.map.get(name).map(|&id| ResourceId(id))
    }

    pub(super) fn duplicates(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.duplicates.iter().copied()
    }

    pub(super) fn names(&self) -> impl Iterator<Item = &'a str> + '_ {
        self.map.keys().copied()
    }
}

/// Each later definition of a name with the index of its first, `(first, again)`, in order of
/// `again`. For names that are only checked, never looked up (pass names): sorting their
/// hashes, and comparing names only where hashes agree, costs less than filling a hash map.
pub(super) fn duplicate_names<T>(items: &[T], name: impl Fn(&T) -> &str) -> Vec<(usize, usize)> {
    // Each name's hash with its index in the low bits: sorted, equal names are neighbours,
    // in index order. Bits of the hash shifted out only make more neighbours to compare.
    let index_bits = usize::BITS - items.len().leading_zeros();
    let mut packed: Vec<u64> = items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            FixedState::default()
                .hash_one(name(item))
                .checked_shl(index_bits)
                .unwrap_or(0)
                | i as u64
        })
        .collect();
    packed.sort_unstable();
    let index = |p: u64| (p & ((1u64 << index_bits) - 1)) as usize;
    let mut duplicates = Vec::new();
    for group in packed.chunk_by(|a, b| a >> index_bits == b >> index_bits) {
        for (k, &again) in group.iter().enumerate().skip(1) {
            let again = index(again);
            if let Some(&first) = group[..k]
                .iter()
                .find(|&&p| name(&items[index(p)]) == name(&items[again]))
            {
                duplicates.push((index(first), again));
            }
        }
    }
    duplicates.sort_unstable_by_key(|&(_, again)| again);
    duplicates
}

pub(super) fn duplicate(
    what: &str,
    name: &str,
    first: std::ops::Range<usize>,
    again: std::ops::Range<usize>,
) -> GraphError {
    GraphError::new(
        K::DuplicateName,
        format!("{what} '{name}' is defined twice"),
    )
    .at(again, "defined again here")
    .at(first, "first defined here")
    .help(format!("{what} names must be unique; rename one of them"))
}

/// The candidate with the smallest edit distance, if it is close enough to be a likely typo.
pub(super) fn closest<'a>(
    name: &str,
    candidates: impl Iterator<Item = &'a str>,
) -> Option<&'a str> {
    candidates
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, c)| *d <= c.len().max(name.len()).div_ceil(3))
        .min()
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_names_pairs_each_repeat_with_the_first_definition_in_order() {
        let names = ["a", "b", "a", "c", "b", "a", "d"];
        assert_eq!(duplicate_names(&names, |n| n), [(0, 2), (1, 4), (0, 5)]);
        assert!(duplicate_names(&["x"], |n| n).is_empty());
        assert!(duplicate_names::<&str>(&[], |n| n).is_empty());
    }
}
