//! The self term `⟨S,S⟩ = Σ_f Σ_g K(f, g)` over unordered face pairs: the kernel of a pair is
//! evaluated once and its gradient goes to both faces, since `K` is symmetric
//! (`∂₂K(f, g) = ∂₁K(g, f)`).
//!
//! For a pair, with `ω = a_f a_g k(ρ)` and `d = (c_f − c_g)/σ`, the sums carry each face's
//! own area: `Σ ω ζ` (value), `Σ ω (k'/k) ζ d` (centre; `−d` for `g`), `Σ ω ζ' n_other` (unit
//! normal) and `Σ ω (ζ − u ζ')` (area), so the rows follow as in the ordered pass, the normal
//! sum divided by the face's area (see `kernels`).
//!
//! The pair loop takes two first faces (the halves of a [`Two`]) against one vector of second
//! faces, so the second faces are loaded, and their sums read and written, once per two pairs.
//! Measured on 20k faces (Zen 1, f64, one thread): 0.78× the time of the ordered double sum.
//!
//! The source leaves are cut into [`GROUPS`] runs of consecutive leaves. A task is a pair of
//! groups `p ≤ q`: each leaf `A` of `p` meets the leaves of `q` after it (for `p = q`) or all
//! of them, pruned like the ordered pass (nodes by the leaf's box, then leaves by the box of
//! the two first faces), and itself at half weight (all ordered pairs of `A × A`, each worth
//! half an unordered pair). Tasks are fixed by the data, keep their sums apart and are added
//! in task order, so the result is bit-identical for any number of threads.

use std::ops::Range;

use autodiff::Scalar;

use rayon::prelude::*;

use super::clusters::{Clusters, LEAF};
use super::kernels::{Orientation, Spatial};
use super::lanes::{Arith, Pack, Two};
use super::layout::{Faces, Set};
use super::pairs::{First, Pair, ROW, Sums, Work, first_faces, first_pair, next_tile, tiles};

/// Runs of consecutive leaves the source is cut into; `GROUPS (GROUPS + 1) / 2` tasks.
const GROUPS: usize = 16;
/// Sums per slot: value, centre (3), normal (3), area.
const RAW: usize = 8;
/// Accumulator columns of the second face of a pair: centre (3), normal (3), area.
const ACC: usize = 7;

/// The leaves of group `p`.
fn group(clusters: &Clusters, p: usize) -> Range<usize> {
    let n = clusters.n_leaves();
    p * n / GROUPS..(p + 1) * n / GROUPS
}

/// The slots of a run of leaves.
fn slots_of(clusters: &Clusters, leaves: &Range<usize>) -> Range<usize> {
    leaves.start * LEAF..(leaves.end * LEAF).min(clusters.n_slots())
}

/// The leaves of group `q` that leaf `leaf` of group `p` meets (those after it when `p = q`).
fn partners(clusters: &Clusters, p: usize, q: usize, leaf: usize) -> Range<usize> {
    let leaves = group(clusters, q);
    if p == q { leaf + 1..leaves.end } else { leaves }
}

/// Every task `(p, q)`, `p ≤ q`, in the order their sums are added.
fn tasks() -> Vec<(usize, usize)> {
    (0..GROUPS)
        .flat_map(|p| (p..GROUPS).map(move |q| (p, q)))
        .collect()
}

/// The sums of the second faces of a task's pairs over the slots of group `q` (first
/// `offset`), in the pair loop's arithmetic: [`ACC`] columns of `stride` values.
struct Second<E> {
    acc: Vec<E>,
    stride: usize,
    offset: usize,
}

impl<E: Copy + Default> Second<E> {
    fn new(slots: &Range<usize>) -> Self {
        let stride = slots.len();
        Second {
            acc: vec![E::default(); ACC * stride],
            stride,
            offset: slots.start,
        }
    }
}

/// One vector of second faces at `g` of `set` (`h` in `acc`) against both first faces: their
/// sums into the halves of `s`, the second faces' into `acc`. `P::LANES` divides [`LEAF`], so
/// runs of whole leaves hold whole vectors.
#[inline(always)]
fn pair_sums<P: Pack, K: Spatial, Z: Orientation>(
    k: K,
    z: Z,
    f: &First<P>,
    set: &Faces<P::Elem>,
    (g, h): (usize, usize),
    (acc, stride): (&mut [P::Elem], usize),
    mut s: Sums<Two<P>>,
) -> Sums<Two<P>> {
    let p = Pair::new(k, z, f, set, g);
    let w = p.k * (f.a * p.area);
    let wz = w * p.zeta;
    s.value = s.value + wz;
    let wr = p.ratio * wz;
    let wd = w * p.dzeta;
    let wt = w * p.tangential;
    s.da = s.da + wt;
    // The second faces take both halves at once: one load and store per column.
    let column = |j: usize| h + j * stride;
    let (t0, t1) = wt.halves();
    (P::load(acc, column(6)) + (t0 + t1)).store(acc, column(6));
    for i in 0..3 {
        let dc = wr * p.d[i];
        s.dc[i] = s.dc[i] + dc;
        s.dn[i] = wd.mul_add(p.ng[i], s.dn[i]);
        let (c0, c1) = dc.halves();
        (P::load(acc, column(i)) - (c0 + c1)).store(acc, column(i));
        let (w0, w1) = wd.halves();
        let (n0, n1) = f.n[i].halves();
        let dn = w0.mul_add(n0, w1.mul_add(n1, P::load(acc, column(3 + i))));
        dn.store(acc, column(3 + i));
    }
    s
}

/// [`pair_sums`] over the slots `run` of `set`, `P::LANES` at a time.
#[inline(always)]
fn run_sums<P: Pack, K: Spatial, Z: Orientation>(
    k: K,
    z: Z,
    f: &First<P>,
    set: &Faces<P::Elem>,
    run: Range<usize>,
    second: &mut Second<P::Elem>,
    mut s: Sums<Two<P>>,
) -> Sums<Two<P>> {
    let (offset, stride) = (second.offset, second.stride);
    let acc = second.acc.as_mut_slice();
    for g in run.step_by(P::LANES) {
        s = pair_sums(k, z, f, set, (g, g - offset), (acc, stride), s);
    }
    s
}

/// Adds the second faces' sums over `pieces` to `out` (the sums of group `q`'s slots) and
/// clears them.
fn flush<E: Copy + Default, S: Scalar>(
    second: &mut Second<E>,
    pieces: &[Range<usize>],
    out: &mut [S],
    to_sum: impl Fn(E) -> S,
) {
    for piece in pieces {
        for slot in piece.clone() {
            let h = slot - second.offset;
            let row = &mut out[RAW * h..RAW * h + RAW];
            for j in 0..ACC {
                let x = &mut second.acc[j * second.stride + h];
                row[1 + j] += to_sum(*x);
                *x = E::default();
            }
        }
    }
}

/// The sums of one task: for the slots of group `p` and, when `q ≠ p`, of group `q`.
pub(super) struct TaskSums<S> {
    p: Vec<S>,
    q: Vec<S>,
}

/// Task `(p, q)` over the source `set` (truncated at `cutoff2`); `None` when it met no pair.
#[inline(always)]
pub(super) fn task<P: Pack, K: Spatial, Z: Orientation>(
    k: K,
    z: Z,
    set: &Set<'_, P::Elem>,
    cutoff2: f64,
    (p, q): (usize, usize),
) -> Option<TaskSums<P::Sum>> {
    let (clusters, faces) = (set.clusters, set.faces);
    let (leaves_p, leaves_q) = (group(clusters, p), group(clusters, q));
    if leaves_p.is_empty() || leaves_q.is_empty() {
        return None;
    }
    let (slots_p, slots_q) = (slots_of(clusters, &leaves_p), slots_of(clusters, &leaves_q));
    let mut out = TaskSums {
        p: vec![<P::Sum as Scalar>::cst(0.0); RAW * slots_p.len()],
        q: if p == q {
            Vec::new()
        } else {
            vec![<P::Sum as Scalar>::cst(0.0); RAW * slots_q.len()]
        },
    };
    let mut second = Second::<P::Elem>::new(&slots_q);
    let (mut runs, mut face_runs, mut tile) = (Vec::new(), Vec::new(), Vec::new());
    let (whole, half, none) = (P::one(), P::cst(0.5), P::zero());
    let mut met = false;
    for leaf in leaves_p {
        let slots = clusters.leaf_slots(leaf);
        let n_real = clusters.real_in(&slots);
        if n_real == 0 {
            continue;
        }
        let mut sums = [Sums::<P::Sum>::zero(); LEAF];
        if p == q {
            // The leaf with itself: every ordered pair at half weight.
            let own = std::slice::from_ref(&slots);
            for i in (0..n_real).step_by(2) {
                let (f, share) = first_pair(slots.start + i, n_real - i, half, none);
                let f = First::<P>::new(faces, f, share);
                let lanes = run_sums(k, z, &f, faces, slots.clone(), &mut second, Sums::zero());
                let (s0, s1) = sums.split_at_mut(i + 1);
                lanes.split_into((&mut s0[i], &mut s1[0]));
            }
            flush(&mut second, own, &mut out.p, P::to_sum);
            met = true;
        }
        let query = clusters.leaf_bounds(leaf);
        let within = partners(clusters, p, q, leaf);
        clusters.collect(query, cutoff2, |_| 0.0, within, &mut runs);
        let mut pieces = runs.iter().flat_map(|r| tiles(r.clone()));
        while next_tile(&mut pieces, &mut tile) {
            met = true;
            for i in (0..n_real).step_by(2) {
                let (f, share) = first_pair(slots.start + i, n_real - i, whole, none);
                let query = clusters.faces_bounds(f.0..f.1 + 1);
                clusters.near(&tile, &query, cutoff2, |_| 0.0, &mut face_runs);
                let f = First::<P>::new(faces, f, share);
                let mut lanes = Sums::<Two<P>>::zero();
                for run in &face_runs {
                    lanes = run_sums(k, z, &f, faces, run.clone(), &mut second, lanes);
                }
                let (s0, s1) = sums.split_at_mut(i + 1);
                lanes.split_into((&mut s0[i], &mut s1[0]));
            }
            let target = if p == q { &mut out.p } else { &mut out.q };
            flush(&mut second, &tile, target, P::to_sum);
        }
        for (i, s) in sums.iter().take(n_real).enumerate() {
            let h = slots.start + i - slots_p.start;
            let row = &mut out.p[RAW * h..RAW * h + RAW];
            row[0] += s.value;
            for j in 0..3 {
                row[1 + j] += s.dc[j];
                row[4 + j] += s.dn[j];
            }
            row[7] += s.da;
        }
    }
    met.then_some(out)
}

/// Adds `w_v ⟨S,S⟩` (values) and the gradient rows of `w_g Σ_g ∂₁K(f, g)` for the source `set`
/// to `rows` (`ROW` per slot), running `task` on every task in parallel; `two_over_sigma` is
/// `∂ρ/∂c` per scaled unit.
pub(super) fn add_rows<P: Pack>(
    rows: &mut [P::Sum],
    set: &Set<'_, P::Elem>,
    (wv, wg): (f64, f64),
    two_over_sigma: f64,
    task: impl Fn((usize, usize)) -> Option<TaskSums<P::Sum>> + Sync,
) where
    P::Sum: Send,
{
    let (clusters, faces) = (set.clusters, set.faces);
    let list = tasks();
    let done: Vec<_> = list.par_iter().map(|&t| task(t)).collect();
    let mut raw = vec![<P::Sum as Scalar>::cst(0.0); RAW * clusters.n_slots()];
    for (&(p, q), sums) in list.iter().zip(done) {
        let Some(sums) = sums else { continue };
        for (g, part) in [(p, &sums.p), (q, &sums.q)] {
            let start = RAW * slots_of(clusters, &group(clusters, g)).start;
            for (r, &x) in raw[start..].iter_mut().zip(part) {
                *r += x;
            }
        }
    }
    let cst = <P::Sum as Scalar>::cst;
    let (wv2, wg, wc) = (cst(2.0 * wv), cst(wg), cst(wg * two_over_sigma));
    let n_real = clusters.n_faces;
    for (f, (row, s)) in rows
        .chunks_exact_mut(ROW)
        .zip(raw.chunks_exact(RAW))
        .take(n_real)
        .enumerate()
    {
        let area = P::to_sum(faces.area[f]);
        let inv_area = if area > <P::Sum as Scalar>::cst(0.0) {
            Scalar::recip(area)
        } else {
            <P::Sum as Scalar>::cst(0.0)
        };
        // ∂a_f/∂N_f = slope · N_f = slope · a_f n_f, and `s[7]` already holds a factor a_f.
        let slope = s[7] * P::to_sum(faces.slope[f]);
        row[0] += wv2 * s[0];
        for j in 0..3 {
            row[1 + j] += wc * s[1 + j];
            row[4 + j] += wg * (inv_area * s[4 + j] + slope * P::to_sum(faces.n[j][f]));
        }
    }
}

/// The pairs the self term evaluates, those it covers (both orders) and the bound on what its
/// truncation drops from `w_v ⟨S,S⟩`, without evaluating the kernel; `bound` is `k(d²)`.
pub(super) fn work(
    clusters: &Clusters,
    cutoff2: f64,
    bound: impl Fn(f64) -> f64 + Sync,
    wv: f64,
) -> Work {
    let per_task: Vec<Work> = tasks()
        .par_iter()
        .map(|&(p, q)| {
            let (mut runs, mut face_runs) = (Vec::new(), Vec::new());
            let mut w = Work::default();
            for leaf in group(clusters, p) {
                let slots = clusters.leaf_slots(leaf);
                let n_real = clusters.real_in(&slots) as u64;
                if p == q {
                    w.pairs += n_real * n_real;
                    w.covered += n_real * n_real;
                }
                let query = clusters.leaf_bounds(leaf);
                let within = partners(clusters, p, q, leaf);
                let dropped = clusters.collect(query, cutoff2, &bound, within, &mut runs);
                w.dropped_bound += 2.0 * wv.abs() * dropped;
                for (f, count) in first_faces(slots.start, n_real as usize) {
                    let query = clusters.faces_bounds(f..f + count);
                    let (faces, dropped) =
                        clusters.near(&runs, &query, cutoff2, &bound, &mut face_runs);
                    w.pairs += faces * count as u64;
                    w.covered += 2 * faces * count as u64;
                    w.dropped_bound += 2.0 * wv.abs() * dropped;
                }
            }
            w
        })
        .collect();
    per_task.into_iter().fold(Work::default(), |mut total, w| {
        total.add(w);
        total
    })
}
