//! Spatial clusters of faces: the block structure of the pair loop and of its certified
//! truncation.
//!
//! Faces are ordered by a median-split tree on their centres (split on the longest side of the
//! node's bounding box), so that every leaf holds [`LEAF`] consecutive faces (only the last one
//! fewer) and every node a consecutive run of leaves. A query box then collects the runs of
//! faces it must be paired with: a node whose box is at squared distance ≥ `cutoff²` from the
//! query is skipped, and `k(d_min²) · M_query · M_node` (masses = sums of areas) is added to the
//! dropped bound, which is rigorous because every orientation weight obeys
//! `|Φ(f, g)| ≤ a_f a_g` and the spatial kernels decrease with the distance.

use std::ops::Range;

/// Faces per leaf (a multiple of every lane count).
pub(super) const LEAF: usize = 8;
/// Slots are padded to a multiple of this with faces of zero area.
pub(super) const PAD: usize = 8;
/// Leaves whose distances to a query box [`Clusters::near`] computes in one batch.
const BATCH: usize = 32;

/// A box and the area it holds.
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounds {
    lo: [f64; 3],
    hi: [f64; 3],
    pub mass: f64,
}

impl Bounds {
    /// The box of the points `ps` holding `mass`.
    pub fn of(ps: &[[f64; 3]], mass: f64) -> Self {
        let mut b = Bounds {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
            mass,
        };
        for p in ps {
            for ((lo, hi), &x) in b.lo.iter_mut().zip(&mut b.hi).zip(p) {
                *lo = lo.min(x);
                *hi = hi.max(x);
            }
        }
        b
    }

    /// Squared distance between two boxes (0 when they overlap).
    #[inline(always)]
    pub fn distance2(&self, other: &Bounds) -> f64 {
        (0..3)
            .map(|i| {
                let gap = (self.lo[i] - other.hi[i]).max(other.lo[i] - self.hi[i]);
                if gap > 0.0 { gap * gap } else { 0.0 }
            })
            .sum()
    }
}

struct Node {
    bounds: Bounds,
    /// Its leaves, `first..end`.
    first: usize,
    end: usize,
    /// Child node indices, `None` for a leaf.
    children: Option<(usize, usize)>,
}

/// The order of a face set and its tree.
pub(super) struct Clusters {
    /// Original face index at each slot, `u32::MAX` for padding.
    pub order: Vec<u32>,
    /// Real faces.
    pub n_faces: usize,
    /// Centre and area of the face at each slot (`f64`, zero for padding).
    pub points: Vec<[f64; 3]>,
    pub areas: Vec<f64>,
    nodes: Vec<Node>,
    /// Node index of each leaf.
    leaves: Vec<usize>,
    /// The leaves' boxes.
    boxes: LeafBoxes,
}

/// The boxes and masses of the leaves as columns, so that the distances of many leaves to one
/// query box are computed in lanes.
#[derive(Default)]
struct LeafBoxes {
    lo: [Vec<f64>; 3],
    hi: [Vec<f64>; 3],
    mass: Vec<f64>,
}

impl LeafBoxes {
    fn new(bounds: impl Iterator<Item = Bounds>) -> Self {
        let mut boxes = LeafBoxes::default();
        for b in bounds {
            for i in 0..3 {
                boxes.lo[i].push(b.lo[i]);
                boxes.hi[i].push(b.hi[i]);
            }
            boxes.mass.push(b.mass);
        }
        boxes
    }

    /// `out[j]` = [`Bounds::distance2`] from `query` to leaf `leaves.start + j` (the same
    /// values: the larger gap by a comparison, squares summed in axis order), one pass.
    #[inline(always)]
    fn distances2(&self, query: &Bounds, leaves: Range<usize>, out: &mut [f64]) {
        let n = leaves.len();
        let lo: [&[f64]; 3] = std::array::from_fn(|i| &self.lo[i][leaves.clone()]);
        let hi: [&[f64]; 3] = std::array::from_fn(|i| &self.hi[i][leaves.clone()]);
        for (j, d2) in out[..n].iter_mut().enumerate() {
            let mut sum = 0.0;
            for i in 0..3 {
                let (a, b) = (query.lo[i] - hi[i][j], lo[i][j] - query.hi[i]);
                let gap = if a > b { a } else { b };
                sum += if gap > 0.0 { gap * gap } else { 0.0 };
            }
            *d2 = sum;
        }
    }
}

impl Clusters {
    /// From face centres and areas (`f64`, original order).
    pub fn new(centres: &[[f64; 3]], areas: &[f64]) -> Self {
        let n_faces = centres.len();
        let mut ids: Vec<u32> = (0..n_faces as u32).collect();
        let mut clusters = Clusters {
            order: Vec::new(),
            n_faces,
            points: Vec::new(),
            areas: Vec::new(),
            nodes: Vec::new(),
            leaves: Vec::new(),
            boxes: LeafBoxes::default(),
        };
        if n_faces > 0 {
            clusters.build(&mut ids, 0, centres, areas);
        }
        clusters.boxes = LeafBoxes::new(clusters.leaves.iter().map(|&n| clusters.nodes[n].bounds));
        ids.resize(n_faces.div_ceil(PAD) * PAD, u32::MAX);
        let slot = |f: u32| (f != u32::MAX).then_some(f as usize);
        clusters.points = ids
            .iter()
            .map(|&f| slot(f).map_or([0.0; 3], |f| centres[f]))
            .collect();
        clusters.areas = ids
            .iter()
            .map(|&f| slot(f).map_or(0.0, |f| areas[f]))
            .collect();
        clusters.order = ids;
        clusters
    }

    fn build(
        &mut self,
        ids: &mut [u32],
        first: usize,
        centres: &[[f64; 3]],
        areas: &[f64],
    ) -> usize {
        let mut b = Bounds {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
            mass: 0.0,
        };
        for &f in ids.iter() {
            let c = centres[f as usize];
            for ((lo, hi), x) in b.lo.iter_mut().zip(&mut b.hi).zip(c) {
                *lo = lo.min(x);
                *hi = hi.max(x);
            }
            b.mass += areas[f as usize];
        }
        let count = ids.len().div_ceil(LEAF);
        let index = self.nodes.len();
        self.nodes.push(Node {
            bounds: b,
            first,
            end: first + count,
            children: None,
        });
        if count == 1 {
            self.leaves.push(index);
            return index;
        }
        let axis = (0..3)
            .max_by(|&i, &j| (b.hi[i] - b.lo[i]).total_cmp(&(b.hi[j] - b.lo[j])))
            .unwrap_or(0);
        let left_faces = count.div_ceil(2) * LEAF;
        ids.select_nth_unstable_by(left_faces, |&p, &q| {
            centres[p as usize][axis].total_cmp(&centres[q as usize][axis])
        });
        let (left, right) = ids.split_at_mut(left_faces);
        let l = self.build(left, first, centres, areas);
        let r = self.build(right, first + count.div_ceil(2), centres, areas);
        self.nodes[index].children = Some((l, r));
        index
    }

    pub fn n_leaves(&self) -> usize {
        self.leaves.len()
    }

    #[inline(always)]
    pub fn n_slots(&self) -> usize {
        self.order.len()
    }

    /// Slots of leaf `leaf`.
    #[inline(always)]
    pub fn leaf_slots(&self, leaf: usize) -> Range<usize> {
        let start = leaf * LEAF;
        start..(start + LEAF).min(self.n_slots())
    }

    #[inline(always)]
    pub fn leaf_bounds(&self, leaf: usize) -> &Bounds {
        &self.nodes[self.leaves[leaf]].bounds
    }

    /// Appends to `runs` the slot runs of the leaves `leaves` of this set within squared
    /// distance `cutoff2` of `query` (consecutive runs merged; all of them when `cutoff2` is
    /// infinite) and returns the dropped bound `Σ k(d²) M_query M_node` over the skipped nodes.
    /// A far node that straddles the ends of `leaves` is opened, so the bound counts exactly
    /// the skipped leaves of the range.
    pub fn collect(
        &self,
        query: &Bounds,
        cutoff2: f64,
        kernel: impl Fn(f64) -> f64,
        leaves: Range<usize>,
        runs: &mut Vec<Range<usize>>,
    ) -> f64 {
        runs.clear();
        if self.nodes.is_empty() || leaves.is_empty() {
            return 0.0;
        }
        let slots = |first: usize, end: usize| first * LEAF..(end * LEAF).min(self.n_slots());
        if cutoff2.is_infinite() {
            runs.push(slots(leaves.start, leaves.end));
            return 0.0;
        }
        let mut dropped = 0.0;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            if node.end <= leaves.start || node.first >= leaves.end {
                continue;
            }
            let inside = leaves.start <= node.first && node.end <= leaves.end;
            let d2 = query.distance2(&node.bounds);
            if inside && d2 >= cutoff2 {
                dropped += kernel(d2) * query.mass * node.bounds.mass;
                continue;
            }
            match node.children {
                // Right first so runs come out in slot order.
                Some((l, r)) => stack.extend([r, l]),
                None => {
                    let run = slots(node.first, node.end);
                    match runs.last_mut() {
                        Some(last) if last.end == run.start => last.end = run.end,
                        _ => runs.push(run),
                    }
                }
            }
        }
        dropped
    }

    /// The box of the faces at `slots` (their centres) and their area.
    pub fn faces_bounds(&self, slots: Range<usize>) -> Bounds {
        Bounds::of(&self.points[slots.clone()], self.areas[slots].iter().sum())
    }

    /// Sets `runs` to the runs of slots of `pieces` (whole leaves) whose leaf lies within
    /// squared distance `cutoff2` of `query` (the box of one or a few source faces), and
    /// returns the faces they hold and the bound `Σ k(d²) M_query M_leaf` over the leaves
    /// skipped.
    #[inline(always)]
    pub fn near(
        &self,
        pieces: &[Range<usize>],
        query: &Bounds,
        cutoff2: f64,
        kernel: impl Fn(f64) -> f64,
        runs: &mut Vec<Range<usize>>,
    ) -> (u64, f64) {
        runs.clear();
        let mut pairs = 0;
        if cutoff2.is_infinite() {
            for piece in pieces {
                pairs += self.real_in(piece) as u64;
                runs.push(piece.clone());
            }
            return (pairs, 0.0);
        }
        let mut dropped = 0.0;
        let mut d2 = [0.0; BATCH];
        for piece in pieces {
            let mut open: Option<Range<usize>> = None;
            let leaves = piece.start / LEAF..piece.end.div_ceil(LEAF);
            for start in leaves.clone().step_by(BATCH) {
                let batch = start..(start + BATCH).min(leaves.end);
                self.boxes.distances2(query, batch.clone(), &mut d2);
                for (leaf, &d2) in batch.zip(&d2) {
                    let slots = self.leaf_slots(leaf);
                    if d2 >= cutoff2 {
                        dropped += kernel(d2) * query.mass * self.boxes.mass[leaf];
                        if let Some(run) = open.take() {
                            pairs += self.real_in(&run) as u64;
                            runs.push(run);
                        }
                    } else {
                        open = Some(open.map_or(slots.clone(), |run| run.start..slots.end));
                    }
                }
            }
            if let Some(run) = open {
                pairs += self.real_in(&run) as u64;
                runs.push(run);
            }
        }
        (pairs, dropped)
    }

    /// Real faces in a slot run (padding sits at the end of the slots).
    #[inline(always)]
    pub fn real_in(&self, run: &Range<usize>) -> usize {
        run.end.min(self.n_faces).saturating_sub(run.start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> (Vec<[f64; 3]>, Vec<f64>) {
        let centres: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                [
                    (i % 13) as f64,
                    ((i / 13) % 7) as f64,
                    (i / 91) as f64 * 0.5,
                ]
            })
            .collect();
        let areas = (0..n).map(|i| 1.0 + (i % 3) as f64).collect();
        (centres, areas)
    }

    #[test]
    fn leaves_partition_the_faces_in_full_blocks() {
        let (centres, areas) = grid(1000);
        let c = Clusters::new(&centres, &areas);
        assert_eq!(c.n_leaves(), 1000usize.div_ceil(LEAF));
        assert_eq!(c.n_slots(), 1000usize.div_ceil(PAD) * PAD);
        let mut seen: Vec<u32> = c.order.iter().copied().filter(|&f| f != u32::MAX).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..1000).collect::<Vec<_>>());
        assert!(c.order[..1000].iter().all(|&f| f != u32::MAX));
        let mass: f64 = (0..c.n_leaves()).map(|l| c.leaf_bounds(l).mass).sum();
        assert!((mass - areas.iter().sum::<f64>()).abs() < 1e-9);
    }

    #[test]
    fn collect_keeps_every_near_face_and_bounds_the_rest() {
        let (centres, areas) = grid(1000);
        let c = Clusters::new(&centres, &areas);
        let kernel = |d2: f64| (-d2).exp();
        let n = c.n_leaves();
        for leaf in [0, 17, n - 1] {
            let q = c.leaf_bounds(leaf);
            let mut runs = Vec::new();
            // The whole set, and a partition of it into three ranges of leaves.
            let full = c.collect(q, 9.0, kernel, 0..n, &mut runs);
            let mut parts = 0.0;
            for range in [0..n, 0..n / 3, n / 3..2 * n / 3 + 1, 2 * n / 3 + 1..n] {
                let dropped = c.collect(q, 9.0, kernel, range.clone(), &mut runs);
                if range != (0..n) {
                    parts += dropped;
                }
                let kept: Vec<usize> = runs.iter().flat_map(|r| r.clone()).collect();
                let slots = range.start * LEAF..(range.end * LEAF).min(c.n_slots());
                assert!(
                    kept.iter().all(|s| slots.contains(s)),
                    "a slot outside {range:?}"
                );
                let mut bound = 0.0;
                for slot in slots.take_while(|&s| s < 1000) {
                    let f = c.order[slot] as usize;
                    let d2 = q.distance2(&Bounds::of(&[centres[f]], areas[f]));
                    if !kept.contains(&slot) {
                        assert!(d2 >= 9.0 - 1e-12, "a face within the cutoff was skipped");
                        bound += kernel(d2) * q.mass * areas[f];
                    }
                }
                assert!(bound <= dropped * (1.0 + 1e-12), "{bound} > {dropped}");
            }
            // Opening the nodes that straddle a range only tightens the bound.
            assert!(parts <= full * (1.0 + 1e-12), "{parts} > {full}");
            let mut all = Vec::new();
            assert_eq!(c.collect(q, f64::INFINITY, kernel, 0..n, &mut all), 0.0);
            assert_eq!(all, vec![0..c.n_slots()]);
        }
    }

    #[test]
    fn near_a_group_then_near_a_leaf_is_near_the_leaf() {
        let (centres, areas) = grid(1000);
        let c = Clusters::new(&centres, &areas);
        let kernel = |d2: f64| (-d2).exp();
        let n = c.n_leaves();
        for (first, count) in [(0, 4), (17, 4), (40, 3), (n - 2, 2)] {
            let slots = c.leaf_slots(first).start..c.leaf_slots(first + count - 1).end;
            let group = c.faces_bounds(slots.start..slots.end.min(c.n_faces));
            let (mut near_group, mut from_group, mut direct) = (Vec::new(), Vec::new(), Vec::new());
            c.collect(&group, 9.0, kernel, 0..n, &mut near_group);
            for leaf in first..first + count {
                let q = c.leaf_bounds(leaf);
                c.near(&near_group, q, 9.0, kernel, &mut from_group);
                c.collect(q, 9.0, kernel, 0..n, &mut direct);
                assert_eq!(from_group, direct, "leaf {leaf} of the group from {first}");
            }
        }
    }
}
