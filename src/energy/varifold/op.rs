//! The fused pairwise varifold op: value and gradient of `D = ⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩` in one
//! pass over face pairs, nothing stored per pair, and its driver [`evaluate`] (the weighted
//! sums `Σ_terms w_v ⟨S, set⟩` and their gradients).
//!
//! Faces are laid out in the order of their clusters (`layout`). For `⟨S,T⟩` each task takes a
//! few consecutive leaves of source faces, walks the target's tree once for the box of all of
//! them, keeps per leaf the runs of target faces it must meet (all of them, or those the
//! certified truncation keeps: the same runs as a walk per leaf) and sums over them, two source
//! faces at a time (the halves of a [`Two`]) against one vector of target faces; `⟨S,S⟩` goes
//! over unordered pairs in [`symmetric`], both built from the pieces in `pairs`. On `f64`/`f32`
//! tapes with AVX2 and FMA the vectors hold 4 (`f64`) or 8 (`f32`) faces and `exp` is a
//! polynomial; otherwise (dual numbers, other CPUs) one face in the tape's scalar. Tasks are
//! fixed by the data and their results are added in a fixed order: bit-identical for any number
//! of threads. A pass without gradient (`want_grad` false, [`cross`]) sums only the kernel
//! values of the other sets.

use std::any::TypeId;
use std::ops::Range;
use std::sync::Arc;

use autodiff::{CustomOp, Scalar, View};
use rayon::prelude::*;

use super::clusters::LEAF;
use super::kernels::{self, KernelPass, Orientation, Spatial, dispatch};
use super::lanes::{Arith, Pack, Two};
#[cfg(target_arch = "x86_64")]
use super::lanes::{F32x8, F64x4};
use super::layout::{Faces, Frame, Prepared, Set, prepare};
use super::pairs::{
    First, Geometry, Pair, ROW, Sums, Work, first_faces, first_pair, next_tile, tiles,
};
use super::symmetric;
use super::{Precision, TargetData, VarifoldParams};

/// Consecutive source leaves that share one walk of each target tree (a task of the pass).
const GROUP: usize = 4;

/// A face set with its weights `(w_v, w_g)`.
type Weighted<'a, E> = (Set<'a, E>, (f64, f64));

/// One face set paired with every source face, the value weighted by `value_weight` and the
/// gradient (w.r.t. the source face, first argument of the kernel) by `grad_weight`.
pub(super) struct Term<'a, E> {
    pub set: Set<'a, E>,
    pub value_weight: f64,
    pub grad_weight: f64,
}

impl<'a, E> Term<'a, E> {
    /// `set` with its weights `(w_v, w_g)`.
    fn new(set: Set<'a, E>, (value_weight, grad_weight): (f64, f64)) -> Self {
        Term {
            set,
            value_weight,
            grad_weight,
        }
    }
}

/// A pass over the source leaves: the source set, the weights `(w_v, w_g)` of its self term
/// (summed by [`symmetric`]), the other sets, the squared cut-off distance of the truncation
/// (∞: exact) and whether the other sets' gradient rows are formed (else only their values,
/// the first entry of each row, and the pair loop skips the gradient sums).
struct Job<'a, E> {
    source: Set<'a, E>,
    self_weights: Option<(f64, f64)>,
    terms: &'a [Term<'a, E>],
    cutoff2: f64,
    grad: bool,
}

/// The runs of `term`'s set that source leaf `leaf` may meet (whole leaves), and the bound on
/// what the nodes skipped at leaf level drop.
fn collect_runs<E, K: Spatial>(
    k: K,
    job: &Job<'_, E>,
    leaf: usize,
    term: &Term<'_, E>,
    runs: &mut Vec<Range<usize>>,
) -> Work {
    let query = job.source.clusters.leaf_bounds(leaf);
    let clusters = term.set.clusters;
    let all = 0..clusters.n_leaves();
    let dropped = clusters.collect(query, job.cutoff2, |d2| k.bound(d2), all, runs);
    Work {
        pairs: 0,
        covered: 0,
        dropped_bound: term.value_weight.abs() * dropped,
    }
}

/// The pair loop's body: two first faces of the source against one vector of target faces at
/// `g` (`B::LANES` divides [`LEAF`], so runs of whole leaves hold whole vectors). Over the
/// target faces `g` of the pairs with a first face: `Σ k a_g ζ` (`k ζ` by
/// [`kernels::product`], one exponential for two exponential kernels) and, when `GRAD`,
/// `Σ (k'/k) k a_g ζ d`, `Σ k a_g ζ' n_g` and `Σ k a_g (ζ − u ζ')` (see `kernels`).
/// (No closures: they would not inherit the caller's target features.)
#[inline(always)]
fn pair_sums<B: Pack, K: Spatial, Z: Orientation, const GRAD: bool>(
    k: K,
    z: Z,
    f: &First<B>,
    set: &Faces<B::Elem>,
    g: usize,
    mut s: Sums<Two<B>>,
) -> Sums<Two<B>> {
    if !GRAD {
        let geometry = Geometry::new(f, set, g);
        let kz = kernels::product(k, z, geometry.rho, geometry.u);
        s.value = geometry.area.mul_add(kz, s.value);
        return s;
    }
    let p = Pair::new(k, z, f, set, g);
    let ka = p.k * p.area;
    let kaz = ka * p.zeta;
    s.value = s.value + kaz;
    let w = p.ratio * kaz;
    let kad = ka * p.dzeta;
    for i in 0..3 {
        s.dc[i] = w.mul_add(p.d[i], s.dc[i]);
        s.dn[i] = kad.mul_add(p.ng[i], s.dn[i]);
    }
    s.da = ka.mul_add(p.tangential, s.da);
    s
}

/// Rows of the source faces of the leaves of group `group` (the [`GROUP`] leaves from
/// `group · GROUP`) against the other sets (`rows` holds `ROW` values per slot of the group;
/// only the values unless `GRAD`): per set, the tree gives the target leaves near the box of
/// the group's faces, those near each leaf's box are kept of them, and [`leaf_rows`] sums.
#[inline(always)]
fn group_rows<B: Pack, K: Spatial, Z: Orientation, const GRAD: bool>(
    k: K,
    z: Z,
    job: &Job<'_, B::Elem>,
    group: usize,
    rows: &mut [B::Sum],
) {
    let clusters = job.source.clusters;
    let leaves = group * GROUP..((group + 1) * GROUP).min(clusters.n_leaves());
    let slots = clusters.leaf_slots(leaves.start).start..clusters.leaf_slots(leaves.end - 1).end;
    let query = clusters.faces_bounds(slots.start..slots.end.min(clusters.n_faces));
    let mut runs = Runs::default();
    for term in job.terms {
        let target = term.set.clusters;
        let all = 0..target.n_leaves();
        target.collect(&query, job.cutoff2, |_| 0.0, all, &mut runs.group);
        for (leaf, rows) in leaves.clone().zip(rows.chunks_mut(ROW * LEAF)) {
            let near = clusters.leaf_bounds(leaf);
            target.near(&runs.group, near, job.cutoff2, |_| 0.0, &mut runs.leaf);
            leaf_rows::<B, K, Z, GRAD>(k, z, job, leaf, term, &mut runs, rows);
        }
    }
}

/// The runs of target slots [`group_rows`] and [`leaf_rows`] work on, kept across leaves.
#[derive(Default)]
struct Runs {
    /// Near the group's box.
    group: Vec<Range<usize>>,
    /// Near the leaf's box.
    leaf: Vec<Range<usize>>,
    /// The current tile of `leaf`.
    tile: Vec<Range<usize>>,
    /// Near the box of the current two first faces.
    faces: Vec<Range<usize>>,
}

/// Adds to `rows` (`ROW` values per slot of `leaf`; only the values unless `GRAD`) the sums of
/// the source faces of `leaf` against the slots `runs.leaf` of `term`'s set: the leaf's faces
/// go two at a time, each pair of them against the target leaves near the box of their
/// centres.
#[inline(always)]
fn leaf_rows<B: Pack, K: Spatial, Z: Orientation, const GRAD: bool>(
    k: K,
    z: Z,
    job: &Job<'_, B::Elem>,
    leaf: usize,
    term: &Term<'_, B::Elem>,
    runs: &mut Runs,
    rows: &mut [B::Sum],
) {
    let src = job.source.faces;
    let slots = job.source.clusters.leaf_slots(leaf);
    let n_real = job.source.clusters.real_in(&slots);
    let (one, none) = (B::one(), B::zero());
    let set = &term.set;
    let (wv, wg) = (
        <B::Sum as Scalar>::cst(term.value_weight),
        <B::Sum as Scalar>::cst(term.grad_weight),
    );
    let mut sums = [Sums::<B::Sum>::zero(); LEAF];
    let mut pieces = runs.leaf.iter().flat_map(|r| tiles(r.clone()));
    while next_tile(&mut pieces, &mut runs.tile) {
        for i in (0..n_real).step_by(2) {
            let (f, share) = first_pair(slots.start + i, n_real - i, one, none);
            let query = job.source.clusters.faces_bounds(f.0..f.1 + 1);
            set.clusters
                .near(&runs.tile, &query, job.cutoff2, |_| 0.0, &mut runs.faces);
            let first = First::<B>::new(src, f, share);
            let mut lanes = Sums::<Two<B>>::zero();
            for run in &runs.faces {
                for g in run.clone().step_by(B::LANES) {
                    lanes = pair_sums::<B, K, Z, GRAD>(k, z, &first, set.faces, g, lanes);
                }
            }
            let (s0, s1) = sums.split_at_mut(i + 1);
            lanes.split_into((&mut s0[i], &mut s1[0]));
        }
    }
    // ∂ρ/∂c_f = 2 (c_f − c_g)/σ² = (2/σ) d in scaled units.
    let two_over_sigma = <B::Sum as Scalar>::cst(2.0 * k.inv_sigma2().sqrt());
    for (i, (row, s)) in rows
        .chunks_exact_mut(ROW)
        .zip(&sums)
        .take(n_real)
        .enumerate()
    {
        let f = slots.start + i;
        let area = B::to_sum(src.area[f]);
        row[0] += wv * area * s.value;
        if !GRAD {
            continue;
        }
        // ∂a_f/∂N_f = s N_f = s a_f n_f
        let slope = s.da * B::to_sum(src.slope[f]) * area;
        for j in 0..3 {
            row[1 + j] += wg * area * two_over_sigma * s.dc[j];
            row[4 + j] += wg * (s.dn[j] + slope * B::to_sum(src.n[j][f]));
        }
    }
}

/// [`group_rows`] in lanes, compiled for AVX2 + FMA.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn group_rows_avx2<B: Pack<Sum = f64>, K: Spatial, Z: Orientation, const GRAD: bool>(
    k: K,
    z: Z,
    job: &Job<'_, B::Elem>,
    group: usize,
    rows: &mut [f64],
) {
    group_rows::<B, K, Z, GRAD>(k, z, job, group, rows)
}

/// [`symmetric::task`] in lanes, compiled for AVX2 + FMA.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn self_task_avx2<P: Pack<Sum = f64>, K: Spatial, Z: Orientation>(
    k: K,
    z: Z,
    set: &Set<'_, P::Elem>,
    cutoff2: f64,
    task: (usize, usize),
) -> Option<symmetric::TaskSums<f64>> {
    symmetric::task::<P, K, Z>(k, z, set, cutoff2, task)
}

/// True when this CPU runs the lane kernels.
pub(super) fn has_lanes() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Rows in slot order: the other sets by all groups of leaves of `job` in parallel, then the
/// self term.
fn all_rows<P: Pack>(
    job: &Job<'_, P::Elem>,
    inv_sigma2: f64,
    group: impl Fn(&Job<'_, P::Elem>, usize, &mut [P::Sum]) + Sync,
    task: impl Fn((usize, usize)) -> Option<symmetric::TaskSums<P::Sum>> + Sync,
) -> Vec<P::Sum> {
    let clusters = job.source.clusters;
    let mut rows = vec![<P::Sum as Scalar>::cst(0.0); ROW * clusters.n_slots()];
    if !job.terms.is_empty() {
        rows.par_chunks_mut(ROW * LEAF * GROUP)
            .enumerate()
            .for_each(|(g, chunk)| group(job, g, chunk));
    }
    if let Some(weights) = job.self_weights {
        let two_over_sigma = 2.0 * inv_sigma2.sqrt();
        symmetric::add_rows::<P>(&mut rows, &job.source, weights, two_over_sigma, task);
    }
    rows
}

/// Value (`Σ_terms w_v Σ_f Σ_g K(f, g)`), gradient rows per slot and work, on the lanes of
/// `E` when `lanes`, else face by face in `T`.
struct Pass<'a, T> {
    job: Job<'a, T>,
}

impl<T: Scalar> KernelPass for Pass<'_, T> {
    type Output = Vec<T>;

    fn run<K: Spatial, Z: Orientation>(self, k: K, z: Z) -> Vec<T> {
        let job = &self.job;
        let task = |t| symmetric::task::<T, K, Z>(k, z, &job.source, job.cutoff2, t);
        let inv_sigma2 = k.inv_sigma2();
        if job.grad {
            let leaf = |job: &Job<'_, T>, l, rows: &mut [T]| {
                group_rows::<T, K, Z, true>(k, z, job, l, rows)
            };
            all_rows::<T>(job, inv_sigma2, leaf, task)
        } else {
            let leaf = |job: &Job<'_, T>, l, rows: &mut [T]| {
                group_rows::<T, K, Z, false>(k, z, job, l, rows)
            };
            all_rows::<T>(job, inv_sigma2, leaf, task)
        }
    }
}

#[cfg(target_arch = "x86_64")]
struct LanePass<'a, P: Pack> {
    job: Job<'a, P::Elem>,
}

#[cfg(target_arch = "x86_64")]
impl<P: Pack<Sum = f64>> KernelPass for LanePass<'_, P> {
    type Output = Vec<f64>;

    fn run<K: Spatial, Z: Orientation>(self, k: K, z: Z) -> Vec<f64> {
        let job = &self.job;
        // SAFETY (all): lane passes are only built when `has_lanes()` holds.
        let task = |t| unsafe { self_task_avx2::<P, K, Z>(k, z, &job.source, job.cutoff2, t) };
        let inv_sigma2 = k.inv_sigma2();
        if job.grad {
            let leaf = |job: &Job<'_, P::Elem>, l, rows: &mut [f64]| unsafe {
                group_rows_avx2::<P, K, Z, true>(k, z, job, l, rows)
            };
            all_rows::<P>(job, inv_sigma2, leaf, task)
        } else {
            let leaf = |job: &Job<'_, P::Elem>, l, rows: &mut [f64]| unsafe {
                group_rows_avx2::<P, K, Z, false>(k, z, job, l, rows)
            };
            all_rows::<P>(job, inv_sigma2, leaf, task)
        }
    }
}

/// The squared distance beyond which the truncation `τ` skips blocks (∞ for `τ = 0`).
pub(super) fn cutoff2(params: &VarifoldParams) -> f64 {
    struct Cutoff(f64);
    impl KernelPass for Cutoff {
        type Output = f64;
        fn run<K: Spatial, Z: Orientation>(self, k: K, _: Z) -> f64 {
            if self.0 > 0.0 {
                k.cutoff2(self.0)
            } else {
                f64::INFINITY
            }
        }
    }
    dispatch(params, Cutoff(params.truncation))
}

/// What one [`evaluate`] sums: a source given row-major in `T` and the sets it is paired with
/// (the source itself and the target), each optional with its weights `(w_v, w_g)`.
pub(super) struct Terms<'a, T> {
    /// Kernels, σ, discretisation, precision and truncation.
    pub params: &'a VarifoldParams,
    /// The source's face centres, row-major `F × 3` (unit).
    pub centres: &'a [T],
    /// The source's face area-normals, row-major `F × 3` (unit²).
    pub normals: &'a [T],
    /// The point the centres are taken relative to (unit): the target's mean face centre.
    pub origin: [f64; 3],
    /// Weights `(w_v, w_g)` of the self term `⟨S,S⟩` (summed by [`symmetric`]); `None` leaves
    /// it out.
    pub self_weights: Option<(f64, f64)>,
    /// The target `T` and the weights `(w_v, w_g)` of `⟨S,T⟩`; `None` leaves it out.
    pub target: Option<(&'a TargetData, (f64, f64))>,
    /// Whether to form the gradient (else it is `None`).
    pub want_grad: bool,
}

/// `(Σ_terms w_v ⟨S, set⟩, ∂/∂(centres, area-normals) of Σ_terms w_g ⟨S, set⟩)` over the
/// [`Terms`]. Gradient in original face order, `F × 3` centres then `F × 3` normals.
pub(super) fn evaluate<T: Scalar>(terms: Terms<'_, T>) -> (T, Option<Vec<T>>) {
    let Terms {
        params,
        centres,
        normals,
        origin,
        self_weights,
        target,
        want_grad,
    } = terms;
    let primal =
        TypeId::of::<T>() == TypeId::of::<f64>() || TypeId::of::<T>() == TypeId::of::<f32>();
    let frame = Frame::new(params, origin);
    let cut = cutoff2(params);
    #[cfg(target_arch = "x86_64")]
    let lanes = primal && has_lanes();
    #[cfg(not(target_arch = "x86_64"))]
    let lanes = false;
    let (rows, order): (Vec<T>, Vec<u32>) = if lanes {
        #[cfg(target_arch = "x86_64")]
        let (rows, order) = match params.precision {
            Precision::F64 => {
                let src = prepare(centres, normals, &frame, |x: T| x.re());
                let t = target.map(|(t, w)| (t.f64.set(), w));
                let rows = lane_pass::<F64x4>(params, &src, self_weights, t, cut, want_grad);
                (rows, src.clusters.order)
            }
            Precision::F32 => {
                let src = prepare(centres, normals, &frame, |x: T| x.re() as f32);
                let t = target.map(|(t, w)| (t.f32.set(), w));
                let rows = lane_pass::<F32x8>(params, &src, self_weights, t, cut, want_grad);
                (rows, src.clusters.order)
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (rows, order) = (Vec::<f64>::new(), Vec::new());
        (rows.into_iter().map(T::cst).collect(), order)
    } else {
        let src = prepare(centres, normals, &frame, |x: T| x);
        let cast = target.map(|(t, w)| (&t.f64.clusters, t.f64.faces.cast::<T>(), w));
        let terms: Vec<_> = cast
            .iter()
            .map(|(clusters, faces, w)| Term::new(Set { clusters, faces }, *w))
            .collect();
        let job = Job {
            source: src.set(),
            self_weights,
            terms: &terms,
            cutoff2: cut,
            grad: want_grad,
        };
        let rows = dispatch(params, Pass { job });
        let order = src.clusters.order.clone();
        (rows, order)
    };
    let value = rows.chunks_exact(ROW).fold(T::zero(), |acc, r| acc + r[0]);
    let grad = want_grad.then(|| {
        let f_count = centres.len() / 3;
        let mut grad = vec![T::zero(); 6 * f_count];
        let (gc, gn) = grad.split_at_mut(3 * f_count);
        for (row, &f) in rows.chunks_exact(ROW).zip(&order) {
            if f != u32::MAX {
                let f = f as usize;
                gc[3 * f..3 * f + 3].copy_from_slice(&row[1..4]);
                gn[3 * f..3 * f + 3].copy_from_slice(&row[4..7]);
            }
        }
        grad
    });
    (value, grad)
}

/// `⟨S, T⟩ = Σ_f Σ_g K(f, g)` of two prepared face sets in one frame (the same origin and
/// `params`), no gradient: the pass of [`evaluate`] with `source` as the source set, already
/// laid out, and `target` the one other set. On the lanes of `params.precision` when the CPU
/// has them, else in `f64`.
pub(super) fn cross(params: &VarifoldParams, source: &TargetData, target: &TargetData) -> f64 {
    let cut = cutoff2(params);
    let weights = (1.0, 0.0);
    #[cfg(target_arch = "x86_64")]
    let rows = if has_lanes() {
        match params.precision {
            Precision::F64 => {
                let t = Some((target.f64.set(), weights));
                lane_pass::<F64x4>(params, &source.f64, None, t, cut, false)
            }
            Precision::F32 => {
                let t = Some((target.f32.set(), weights));
                lane_pass::<F32x8>(params, &source.f32, None, t, cut, false)
            }
        }
    } else {
        scalar_pass(params, &source.f64, target, weights, cut)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let rows = scalar_pass(params, &source.f64, target, weights, cut);
    rows.chunks_exact(ROW).fold(0.0, |acc, r| acc + r[0])
}

/// The face-by-face pass in `f64` of a prepared source against `target` with its weights.
fn scalar_pass(
    params: &VarifoldParams,
    source: &Prepared<f64>,
    target: &TargetData,
    weights: (f64, f64),
    cutoff2: f64,
) -> Vec<f64> {
    let terms = [Term::new(target.f64.set(), weights)];
    let job = Job {
        source: source.set(),
        self_weights: None,
        terms: &terms,
        cutoff2,
        grad: false,
    };
    dispatch(params, Pass { job })
}

/// The lane pass of a prepared source in `E` against itself and optionally a target set (its
/// gradient rows only when `grad`).
#[cfg(target_arch = "x86_64")]
fn lane_pass<P: Pack<Sum = f64>>(
    params: &VarifoldParams,
    src: &Prepared<P::Elem>,
    self_weights: Option<(f64, f64)>,
    target: Option<Weighted<'_, P::Elem>>,
    cutoff2: f64,
    grad: bool,
) -> Vec<f64> {
    let terms: Vec<_> = target
        .into_iter()
        .map(|(set, weights)| Term::new(set, weights))
        .collect();
    let job = Job {
        source: src.set(),
        self_weights,
        terms: &terms,
        cutoff2,
        grad,
    };
    dispatch(params, LanePass::<P> { job })
}

/// The work of a pass of `source` against its own self term with value weight `self_weight`
/// (if any) and each other set with its value weight, without evaluating the kernel.
pub(super) fn work(
    params: &VarifoldParams,
    source: &Prepared<f64>,
    self_weight: Option<f64>,
    sets: &[(&Prepared<f64>, f64)],
) -> Work {
    struct Count<'a>(&'a Job<'a, f64>);
    impl KernelPass for Count<'_> {
        type Output = Work;
        fn run<K: Spatial, Z: Orientation>(self, k: K, _: Z) -> Work {
            let job = self.0;
            let leaves = job.source.clusters.n_leaves();
            let per_leaf: Vec<Work> = (0..leaves)
                .into_par_iter()
                .map(|leaf| {
                    let (mut runs, mut face_runs) = (Vec::new(), Vec::new());
                    let mut w = Work::default();
                    let slots = job.source.clusters.leaf_slots(leaf);
                    let n_real = job.source.clusters.real_in(&slots);
                    for term in job.terms {
                        w.add(collect_runs(k, job, leaf, term, &mut runs));
                        for (f, count) in first_faces(slots.start, n_real) {
                            let query = job.source.clusters.faces_bounds(f..f + count);
                            let (faces, dropped) = term.set.clusters.near(
                                &runs,
                                &query,
                                job.cutoff2,
                                |d2| k.bound(d2),
                                &mut face_runs,
                            );
                            let pairs = faces * count as u64;
                            w.add(Work {
                                pairs,
                                covered: pairs,
                                dropped_bound: term.value_weight.abs() * dropped,
                            });
                        }
                    }
                    w
                })
                .collect();
            let mut total = Work::default();
            per_leaf.into_iter().for_each(|w| total.add(w));
            if let Some((wv, _)) = job.self_weights {
                let clusters = job.source.clusters;
                total.add(symmetric::work(clusters, job.cutoff2, |d2| k.bound(d2), wv));
            }
            total
        }
    }
    let terms: Vec<Term<'_, f64>> = sets
        .iter()
        .map(|&(set, value_weight)| Term::new(set.set(), (value_weight, 0.0)))
        .collect();
    let job = Job {
        source: source.set(),
        self_weights: self_weight.map(|w| (w, 0.0)),
        terms: &terms,
        cutoff2: cutoff2(params),
        grad: false,
    };
    dispatch(params, Count(&job))
}

/// `D(S, T)` as a tape op on the source's face centres and area-normals (both `F × 3`).
pub(super) struct VarifoldOp {
    pub target: Arc<TargetData>,
}

impl<T: Scalar> CustomOp<T> for VarifoldOp {
    fn name(&self) -> &'static str {
        "varifold"
    }

    fn output_shape(&self, inputs: &[(usize, usize)]) -> (usize, usize) {
        assert!(
            inputs.len() == 2 && inputs[0] == inputs[1] && inputs[0].1 == 3,
            "varifold: expected centres and area-normals, both F x 3, got {inputs:?}"
        );
        (1, 1)
    }

    fn forward(&self, inputs: &[View<'_, T>], out: &mut [T], saved: &mut Vec<T>) {
        let (value, grad) = evaluate(Terms {
            params: &self.target.params,
            centres: inputs[0].data,
            normals: inputs[1].data,
            origin: self.target.origin,
            self_weights: Some((1.0, 2.0)),
            target: Some((&self.target, (-2.0, -2.0))),
            want_grad: true,
        });
        *saved = grad.unwrap_or_default();
        out[0] = value + T::cst(self.target.self_term);
    }

    fn backward(
        &self,
        inputs: &[View<'_, T>],
        _: &[T],
        saved: &[T],
        grad_out: &[T],
        grad_inputs: &mut [Option<&mut [T]>],
    ) {
        let n = inputs[0].data.len();
        for (slot, part) in grad_inputs.iter_mut().zip(saved.chunks_exact(n)) {
            if let Some(g) = slot.as_deref_mut() {
                g.iter_mut()
                    .zip(part)
                    .for_each(|(x, &s)| *x += grad_out[0] * s);
            }
        }
    }
}
