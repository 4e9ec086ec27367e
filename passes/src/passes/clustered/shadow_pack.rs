//! The shadow atlas's packing, apart from the GPU work: a buddy allocator of square
//! power-of-two cells (the atlas cut into `tile`-texel roots, each a quadtree down to
//! `min_tile`), the tile size a light's distance asks for (the talk: "variable resolution based
//! on distance"), and the plan that makes the wanted tiles fit: lower resolutions first (the
//! least important light first), then drop the least important lights.

use std::collections::BTreeSet;

/// Square power-of-two cells of an atlas: roots of `root` texels in rows, each split in four
/// as needed down to `min` texels. Every cell handed out is aligned to its size inside a root,
/// so two live cells never overlap and every cell lies inside the atlas.
#[derive(Clone, Debug)]
pub struct Packer {
    root: u32,
    min: u32,
    /// Free cells per level (0: `root`, each level half the edge), as (y, x) texel origins so
    /// that the first free cell is the top-left-most: packing is deterministic.
    free: Vec<BTreeSet<(u32, u32)>>,
}

impl Packer {
    /// An empty packer over `columns x rows` roots of `root` texels; `root` and `min` powers of
    /// two, `min <= root`.
    pub fn new(columns: u32, rows: u32, root: u32, min: u32) -> Packer {
        debug_assert!(root.is_power_of_two() && min.is_power_of_two() && min <= root);
        let levels = (root / min).trailing_zeros() as usize + 1;
        let mut free = vec![BTreeSet::new(); levels];
        for row in 0..rows {
            for column in 0..columns {
                free[0].insert((row * root, column * root));
            }
        }
        Packer { root, min, free }
    }

    fn level(&self, size: u32) -> Option<usize> {
        (size.is_power_of_two() && size >= self.min && size <= self.root)
            .then(|| (self.root / size).trailing_zeros() as usize)
    }

    /// A free cell of `size` texels: its (x, y) origin, or None when none is left.
    pub fn alloc(&mut self, size: u32) -> Option<(u32, u32)> {
        let level = self.level(size)?;
        // The smallest free cell at least as large, split down to `size`.
        let from = (0..=level).rev().find(|&l| !self.free[l].is_empty())?;
        let (y, x) = self.free[from].pop_first()?;
        for l in from + 1..=level {
            let half = self.root >> l;
            // Keep the top-left quarter, free the other three.
            self.free[l].insert((y, x + half));
            self.free[l].insert((y + half, x));
            self.free[l].insert((y + half, x + half));
        }
        Some((x, y))
    }

    /// Gives back the cell of `size` texels at `origin` (from `alloc`), merging free quarters.
    pub fn free(&mut self, origin: (u32, u32), size: u32) {
        let Some(mut level) = self.level(size) else {
            return;
        };
        let (mut x, mut y) = origin;
        while level > 0 {
            let parent = self.root >> (level - 1);
            let (px, py) = (x - x % parent, y - y % parent);
            let half = parent / 2;
            let quarters = [
                (py, px),
                (py, px + half),
                (py + half, px),
                (py + half, px + half),
            ];
            let others: Vec<_> = quarters.into_iter().filter(|&q| q != (y, x)).collect();
            if !others.iter().all(|q| self.free[level].contains(q)) {
                break;
            }
            for q in &others {
                self.free[level].remove(q);
            }
            (x, y, level) = (px, py, level - 1);
        }
        self.free[level].insert((y, x));
    }

    /// Free area in `min`-texel cells.
    pub fn free_cells(&self) -> u64 {
        self.free
            .iter()
            .enumerate()
            .map(|(level, cells)| {
                cells.len() as u64 * (1u64 << (2 * (self.free.len() - 1 - level)))
            })
            .sum()
    }
}

/// The tile edge a light at `distance` metres from the camera asks for: `tile` within
/// `lod_distance`, half as much each time the distance doubles beyond it, at least `min_tile`.
pub fn size_for_distance(distance: f32, tile: u32, min_tile: u32, lod_distance: f32) -> u32 {
    let ratio = distance / lod_distance.max(1e-6);
    // NaN or below 1: the full size; each doubling of the ratio one level down.
    let halvings = if ratio > 1.0 {
        ratio.log2().floor().min(31.0) as u32 + 1
    } else {
        0
    };
    (tile >> halvings.min(31)).max(min_tile)
}

/// Sizes for the wanted lights, most important first, each `(tiles, asked size)`: what fits
/// in `capacity` cells of `min` texels (the area a packer of that many starts with). While the
/// sum of areas exceeds it, the least important light above `min` is halved; when every light
/// is at `min`, the least important is dropped (None).
pub fn plan_sizes(wanted: &[(usize, u32)], min: u32, capacity: u64) -> Vec<Option<u32>> {
    let cells = |tiles: usize, size: u32| tiles as u64 * (u64::from(size / min)).pow(2);
    let mut sizes: Vec<Option<u32>> = wanted.iter().map(|&(_, s)| Some(s.max(min))).collect();
    let mut area: u64 = wanted
        .iter()
        .zip(&sizes)
        .map(|(&(t, _), s)| cells(t, s.unwrap_or(0)))
        .sum();
    while area > capacity {
        let lower = sizes.iter().rposition(|s| s.is_some_and(|s| s > min));
        let index = match lower {
            Some(index) => index,
            None => match sizes.iter().rposition(Option::is_some) {
                Some(index) => index,
                None => break,
            },
        };
        let (tiles, size) = (wanted[index].0, sizes[index].unwrap_or(min));
        area -= cells(tiles, size);
        if lower.is_some() {
            sizes[index] = Some(size / 2);
            area += cells(tiles, size / 2);
        } else {
            sizes[index] = None;
        }
    }
    sizes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn overlap(a: ((u32, u32), u32), b: ((u32, u32), u32)) -> bool {
        let (((ax, ay), asz), ((bx, by), bsz)) = (a, b);
        ax < bx + bsz && bx < ax + asz && ay < by + bsz && by < ay + asz
    }

    #[test]
    fn the_packer_packs_three_sizes_without_overlap_inside_the_atlas_and_merges_freed_cells() {
        // A 3 x 2 atlas of 256-texel roots, cells 32..=256.
        let mut packer = Packer::new(3, 2, 256, 32);
        let total = packer.free_cells();
        assert_eq!(total, 6 * 64);
        let mut live = Vec::new();
        // Sizes mixed in an order that splits roots early.
        for size in [64, 256, 32, 128, 32, 64, 256, 128, 64, 32, 128, 64] {
            let origin = packer.alloc(size).expect("room left");
            live.push((origin, size));
        }
        for (i, &a) in live.iter().enumerate() {
            let ((x, y), size) = a;
            assert!(x + size <= 3 * 256 && y + size <= 2 * 256, "{a:?} outside");
            assert!(x % size == 0 && y % size == 0, "{a:?} unaligned");
            for &b in &live[i + 1..] {
                assert!(!overlap(a, b), "{a:?} overlaps {b:?}");
            }
        }
        let used: u64 = live.iter().map(|&(_, s)| u64::from(s / 32).pow(2)).sum();
        assert_eq!(packer.free_cells(), total - used);
        // Fill what is left with the smallest cells: exactly the free area, still no overlap.
        while let Some(origin) = packer.alloc(32) {
            live.push((origin, 32));
        }
        let used: u64 = live.iter().map(|&(_, s)| u64::from(s / 32).pow(2)).sum();
        assert_eq!(used, total, "the packer lost area");
        for (i, &a) in live.iter().enumerate() {
            for &b in &live[i + 1..] {
                assert!(!overlap(a, b), "{a:?} overlaps {b:?}");
            }
        }
        assert_eq!(packer.alloc(32), None, "full");
        // Freeing everything merges back to whole roots.
        for (origin, size) in live {
            packer.free(origin, size);
        }
        assert_eq!(packer.free_cells(), total);
        for _ in 0..6 {
            assert!(packer.alloc(256).is_some(), "a root did not merge back");
        }
        assert_eq!(packer.alloc(32), None);
    }

    #[test]
    fn sizes_halve_with_each_doubling_of_distance_down_to_the_minimum() {
        let size = |d| size_for_distance(d, 256, 32, 4.0);
        assert_eq!(
            [0.0, 3.9, 4.1, 7.9, 8.1, 16.5, 100.0, f32::NAN].map(size),
            [256, 256, 128, 128, 64, 32, 32, 256]
        );
    }

    #[test]
    fn the_plan_lowers_the_least_important_first_then_drops_the_least_important() {
        // Capacity: one 256 root in 32-texel cells (64); a cube (6 tiles) and two projectors.
        let wanted = [(6, 128), (1, 128), (1, 128)];
        // 6 * 16 + 16 + 16 = 128 cells: the last projector goes down to 32, then the first,
        // then the cube to 64: 6 * 4 + 1 + 1 = 26 cells.
        assert_eq!(
            plan_sizes(&wanted, 32, 64),
            vec![Some(64), Some(32), Some(32)]
        );
        // Fits as asked: unchanged.
        assert_eq!(
            plan_sizes(&wanted, 32, 128),
            vec![Some(128), Some(128), Some(128)]
        );
        // Room for 7 cells: all at 32 take 8, so the last projector is dropped.
        assert_eq!(plan_sizes(&wanted, 32, 7), vec![Some(32), Some(32), None]);
        assert_eq!(plan_sizes(&wanted, 32, 0), vec![None, None, None]);
    }
}
