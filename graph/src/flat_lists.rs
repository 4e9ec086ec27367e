//! Many short lists in two flat arrays (compressed sparse rows): adjacency lists in the
//! stages, each submission's accesses and barriers in the schedule. One allocation for all of
//! them, not one per list, is what keeps compilation fast.

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FlatLists<T> {
    /// `items[offsets[i]..offsets[i + 1]]` is node i's list.
    offsets: Vec<u32>,
    items: Vec<T>,
}

impl<T: Copy> FlatLists<T> {
    /// Lists for `nodes` nodes from `(node, item)` pairs; each list keeps the pairs' order.
    pub fn from_pairs(nodes: usize, pairs: &[(u32, T)]) -> Self {
        let mut offsets = vec![0u32; nodes + 1];
        let Some(&(_, filler)) = pairs.first() else {
            return FlatLists {
                offsets,
                items: Vec::new(),
            };
        };
        for &(node, _) in pairs {
            offsets[node as usize + 1] += 1;
        }
        for i in 0..nodes {
            offsets[i + 1] += offsets[i];
        }
        // Place each item at its node's cursor (offsets[node], advanced as we go), then shift
        // the advanced cursors back into starts.
        let mut items = vec![filler; pairs.len()];
        for &(node, item) in pairs {
            items[offsets[node as usize] as usize] = item;
            offsets[node as usize] += 1;
        }
        for i in (1..=nodes).rev() {
            offsets[i] = offsets[i - 1];
        }
        offsets[0] = 0;
        FlatLists { offsets, items }
    }

    /// No lists yet, room for `lists` lists of `items` items in all; fill them in order with
    /// [`FlatLists::push`] and [`FlatLists::end_list`].
    pub fn with_capacity(lists: usize, items: usize) -> Self {
        let mut offsets = Vec::with_capacity(lists + 1);
        offsets.push(0);
        FlatLists {
            offsets,
            items: Vec::with_capacity(items),
        }
    }

    /// Appends an item to the list being filled.
    pub fn push(&mut self, item: T) {
        self.items.push(item);
    }

    /// Appends items to the list being filled (one capacity check for a run, not one each).
    pub fn extend(&mut self, items: impl IntoIterator<Item = T>) {
        self.items.extend(items);
    }

    /// Closes the list being filled; the next push starts the next list.
    pub fn end_list(&mut self) {
        self.offsets.push(self.items.len() as u32);
    }

    /// Node (or list) i's items.
    pub fn of(&self, node: usize) -> &[T] {
        &self.items[self.offsets[node] as usize..self.offsets[node + 1] as usize]
    }

    /// How many lists there are.
    pub fn lists(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Every list's items, one after another.
    pub fn items(&self) -> &[T] {
        &self.items
    }

    /// The lists in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[T]> {
        self.offsets
            .windows(2)
            .map(|w| &self.items[w[0] as usize..w[1] as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_keep_pair_order_and_empty_nodes_are_empty() {
        let a = FlatLists::from_pairs(4, &[(2, 'x'), (0, 'a'), (2, 'y'), (0, 'b')]);
        assert_eq!(a.of(0), ['a', 'b']);
        assert_eq!(a.of(1), [] as [char; 0]);
        assert_eq!(a.of(2), ['x', 'y']);
        assert_eq!(a.of(3), [] as [char; 0]);
    }

    #[test]
    fn lists_filled_in_order_read_back_in_order() {
        let mut a = FlatLists::with_capacity(3, 3);
        a.push(1);
        a.push(2);
        a.end_list();
        a.end_list();
        a.push(3);
        a.end_list();
        assert_eq!(a.lists(), 3);
        assert_eq!(a.iter().collect::<Vec<_>>(), [&[1, 2][..], &[], &[3]]);
        assert_eq!(a.items(), [1, 2, 3]);
    }
}
