//! Metric preconditioning of path problems whose variables are whole frames.
//!
//! With every step's metric frozen at one shape, `G`, the path energy
//! `E = τ Σ_s Δ_sᵀ G Δ_s` has the Hessian `2τ (T ⊗ G)` in the free frames, where
//! `T = DᵀD` restricted to them (`D` the `(N−1) × N` difference in time): `tridiag(−1, 2, −1)`
//! between fixed ends, with a diagonal 1 at a free end frame. Each free frame `a` carries its
//! own `G_a = G_{q_a}` ([`MetricPattern`]), and
//!
//! ```text
//! P⁻¹ = (1/2τ) · (S ⊗ I) · (⊕_a G_a⁻¹) · (S ⊗ I),     S = T^{−1/2}
//! ```
//!
//! is symmetric positive definite, equal to the inverse of `2τ (T ⊗ G)` when all `G_a` are
//! equal, and costs one sparse Cholesky solve per free frame.
//!
//! A fidelity term on a free end frame ([`PathPreconditioner::with_end_curvature`]) breaks
//! that product structure when there are several free frames: the end frame is then much
//! stiffer than the time matrix says. [`PathPreconditioner::coupled`] instead factorises the
//! assembled model once for the whole path,
//!
//! ```text
//! P = 2τ · ( Σ_s (D_s ⊗ I)ᵀ G_s (D_s ⊗ I)  +  Σ_e e_e e_eᵀ ⊗ (G'_e − G_e) ),
//! ```
//!
//! with `G_s` the mean metric of step `s`'s free frames, `G'_e` the metric of a frame `e` that
//! carries a fidelity term, with that term's curvature: symmetric positive definite (a sum of semi-definite steps, definite
//! once a frame is fixed or `a0 > 0`), block-tridiagonal, equal to the product form above when
//! all `G_a` are equal and there is no fidelity term. `G` behaves like a bilaplacian
//! (condition number ∝ h⁻⁴ in the edge length h), which is what slows first-order solvers on
//! fine meshes; `P⁻¹` removes that. The factorisations are formed at the first use and again
//! whenever a frame has moved by more than [`REFRESH`] times the shape's size since they were.

use std::ops::Range;
use std::sync::Arc;

use autodiff::Function;

use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;
use solvers::Preconditioner;
use solvers::sparse::{CholeskyFactor, SymmetricPattern};

use crate::energy::h2::{H2Metric, MetricPattern};
use crate::error::Error;
use crate::objective::TapeObjective;

/// Refactorise when a coordinate has moved by more than this fraction of the shape's size
/// (its bounding-box diagonal) since the factorisations were formed.
pub const REFRESH: f64 = 0.05;

/// The preconditioner of a path of `n_frames` frames whose variables are the frames `free`
/// (increasing), concatenated.
pub struct PathPreconditioner {
    metric: H2Metric,
    /// The free positions whose metric differs, with that metric (see
    /// [`PathPreconditioner::with_end_curvature`]).
    ends: Vec<(usize, H2Metric)>,
    pattern: Arc<MetricPattern>,
    free: Vec<usize>,
    /// `S = T^{−1/2}`, `m × m` row-major (`m` free frames).
    mix: Vec<f64>,
    /// `1/(2τ)`.
    scale: f64,
    factors: Vec<CholeskyFactor>,
    /// The variables at which `factors` were formed.
    built_at: Vec<f64>,
    /// The size of the shape at that point.
    size: f64,
    /// `(S ⊗ I) r`, then the frame solves.
    work: Vec<f64>,
    /// The assembled whole-path model ([`PathPreconditioner::coupled`]), else `None`.
    coupled: Option<Coupled>,
    /// Factorisations formed so far (for reports and tests).
    factorisations: usize,
}

impl PathPreconditioner {
    /// For `metric`'s path energy of `n_frames` frames with the frames `free` as variables.
    pub fn new(metric: &H2Metric, n_frames: usize, free: Vec<usize>) -> Result<Self, Error> {
        if free.is_empty() || free.iter().any(|&a| a >= n_frames) {
            return Err(Error::BadParameter {
                name: "preconditioner frames".into(),
                message: format!("{free:?} are not frames of a {n_frames}-frame path"),
            });
        }
        Ok(PathPreconditioner {
            metric: metric.clone(),
            ends: Vec::new(),
            pattern: metric.matrix_pattern()?,
            mix: inverse_sqrt(&time_matrix(n_frames, &free)),
            scale: 0.5 / metric.tau(n_frames).max(1.0),
            free,
            factors: Vec::new(),
            built_at: Vec::new(),
            size: 0.0,
            work: Vec::new(),
            coupled: None,
            factorisations: 0,
        })
    }

    /// Factorises the assembled model of the whole path (module head) instead of the product
    /// form: one Cholesky factorisation of `m · 3n` unknowns per refresh.
    pub fn coupled(mut self, n_frames: usize) -> Result<Self, Error> {
        let position = |f: usize| self.free.iter().position(|&g| g == f);
        let steps: Vec<_> = (0..n_frames - 1)
            .map(|s| (position(s), position(s + 1)))
            .filter(|(a, b)| a.is_some() || b.is_some())
            .collect();
        self.coupled = Some(Coupled::new(&self.pattern, self.free.len(), steps)?);
        Ok(self)
    }

    /// The assembled model (module head) of a Karcher mean's star of `n_paths` paths of
    /// `n_frames` frames each: every path runs from the shared mean `μ` through its interior
    /// frames to its sample, a fixed frame, or with `free_ends` a free frame (an unregistered
    /// sample, seen through a fidelity term: see [`PathPreconditioner::with_end_curvature`]).
    /// The variables are `μ`, then each path's free frames in order (`1 + n_paths·f` frames,
    /// `f = n_frames − 2`, or `n_frames − 1` with free ends); `P` is the sum of all the paths'
    /// step models, so `μ`'s block gathers one step of every path.
    pub fn star(
        metric: &H2Metric,
        n_frames: usize,
        n_paths: usize,
        free_ends: bool,
    ) -> Result<Self, Error> {
        if n_frames < 2 || n_paths == 0 {
            return Err(Error::BadParameter {
                name: "preconditioner frames".into(),
                message: format!("{n_paths} paths of {n_frames} frames do not make a mean"),
            });
        }
        let per_path = n_frames - 2 + usize::from(free_ends);
        let m = 1 + n_paths * per_path;
        let mut steps = Vec::with_capacity(n_paths * (n_frames - 1));
        for i in 0..n_paths {
            // positions of the path's free frames μ = q⁰, q¹ …; a fixed sample comes last
            let chain: Vec<usize> = std::iter::once(0)
                .chain((0..per_path).map(|j| 1 + i * per_path + j))
                .collect();
            steps.extend(chain.windows(2).map(|w| (Some(w[0]), Some(w[1]))));
            if !free_ends {
                steps.push((chain.last().copied(), None));
            }
        }
        let pattern = metric.matrix_pattern()?;
        Ok(PathPreconditioner {
            coupled: Some(Coupled::new(&pattern, m, steps)?),
            metric: metric.clone(),
            ends: Vec::new(),
            pattern,
            mix: Vec::new(),
            scale: 0.5 / metric.tau(n_frames).max(1.0),
            free: (0..m).collect(),
            factors: Vec::new(),
            built_at: Vec::new(),
            size: 0.0,
            work: Vec::new(),
            factorisations: 0,
        })
    }

    /// Adds the curvature of a fidelity term on the free frame at position `end` of the
    /// variables (whose value at the shape `q_end` is measured along the three unit
    /// translations of that frame: `curvature` is the sum of `vᵀ∇²f v` over them). Translations
    /// are where the H2 metric is weakest (only its a0 term sees them), and a fidelity term is
    /// strongest; that frame's metric then takes `a0' = a0 · max(1, curvature / (2τ Σ vᵀG v))`,
    /// so that `P` has the objective's curvature along them. Without an a0 term (a0 = 0)
    /// nothing is added.
    pub fn with_end_curvature(
        mut self,
        end: usize,
        curvature: f64,
        q_end: &[f64],
    ) -> Result<Self, Error> {
        if end >= self.free.len() {
            return Err(Error::BadParameter {
                name: "preconditioner frames".into(),
                message: format!("{end} is not one of the {} free frames", self.free.len()),
            });
        }
        let c = self.metric.coefficients();
        let values = self.metric.matrix_values(&self.pattern, q_end);
        let mut along = 0.0;
        let (mut v, mut gv) = (vec![0.0; q_end.len()], vec![0.0; q_end.len()]);
        for axis in 0..3 {
            v.iter_mut()
                .enumerate()
                .for_each(|(i, x)| *x = if i % 3 == axis { 1.0 } else { 0.0 });
            self.pattern.multiply(&values, &v, &mut gv);
            along += v.iter().zip(&gv).map(|(a, b)| a * b).sum::<f64>();
        }
        let ratio = curvature * self.scale / along;
        if c.a0 > 0.0 && ratio.is_finite() && ratio > 1.0 {
            let coefficients = crate::energy::h2::H2Coefficients {
                a0: c.a0 * ratio,
                ..c
            };
            let metric = H2Metric::with_index(
                self.metric.index().clone(),
                coefficients,
                self.metric.discretization(),
            )?;
            self.ends.retain(|(a, _)| *a != end);
            self.ends.push((end, metric));
        }
        Ok(self)
    }

    /// How many times the frame matrices were factorised.
    pub fn factorisations(&self) -> usize {
        self.factorisations
    }

    fn frame_len(&self) -> usize {
        self.pattern.dim()
    }

    /// Whether the factorisations of the last refresh exist.
    fn is_formed(&self) -> bool {
        match &self.coupled {
            Some(coupled) => coupled.factor.is_some(),
            None => !self.factors.is_empty(),
        }
    }

    /// Forms the factorisations at `x` unless they are recent enough.
    fn refresh(&mut self, x: &[f64]) -> Result<(), Error> {
        let moved = self
            .built_at
            .iter()
            .zip(x)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if !self.built_at.is_empty() && moved <= REFRESH * self.size {
            // recent enough: the factors, or the failure to form them (not retried every call)
            return if !self.is_formed() {
                Err(Error::BadParameter {
                    name: "preconditioner".into(),
                    message: "no factorisation near this point".into(),
                })
            } else {
                Ok(())
            };
        }
        let k = self.frame_len();
        self.built_at = x.to_vec();
        self.size = diagonal(&x[..k]);
        self.factors = Vec::new();
        if let Some(coupled) = &mut self.coupled {
            coupled.factor = None;
        }
        let pattern = &self.pattern;
        let metric = |a: usize| {
            self.ends
                .iter()
                .find(|(e, _)| *e == a)
                .map_or(&self.metric, |(_, m)| m)
        };
        if let Some(coupled) = &mut self.coupled {
            let values: Vec<Vec<f64>> = x
                .par_chunks_exact(k)
                .map(|q| self.metric.matrix_values(pattern, q))
                .collect();
            let ends: Vec<(usize, Vec<f64>)> = self
                .ends
                .iter()
                .map(|(a, end)| {
                    let q = &x[a * k..(a + 1) * k];
                    let extra = end
                        .matrix_values(pattern, q)
                        .iter()
                        .zip(&values[*a])
                        .map(|(e, p)| e - p)
                        .collect();
                    (*a, extra)
                })
                .collect();
            coupled.factor(&values, &ends)?;
            self.factorisations += 1;
            return Ok(());
        }
        self.factors = x
            .par_chunks_exact(k)
            .enumerate()
            .map(|(a, q)| pattern.factor(&metric(a).matrix_values(pattern, q)))
            .collect::<Result<_, _>>()?;
        self.factorisations += 1;
        Ok(())
    }

    /// `out_a = Σ_b S_ab in_b` (frames of `k` values).
    fn mix_frames(&self, input: &[f64], out: &mut [f64], factor: f64) {
        let (m, k) = (self.free.len(), self.frame_len());
        out.par_chunks_exact_mut(k).enumerate().for_each(|(a, oa)| {
            oa.iter_mut().for_each(|v| *v = 0.0);
            for b in 0..m {
                let s = factor * self.mix[a * m + b];
                for (o, i) in oa.iter_mut().zip(&input[b * k..(b + 1) * k]) {
                    *o += s * i;
                }
            }
        });
    }
}

impl Preconditioner for PathPreconditioner {
    fn apply(&mut self, x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        if x.len() != self.free.len() * self.frame_len() || self.refresh(x).is_err() {
            return false;
        }
        if let Some(factor) = self.coupled.as_ref().and_then(|c| c.factor.as_ref()) {
            z.iter_mut()
                .zip(r)
                .for_each(|(zi, ri)| *zi = self.scale * ri);
            factor.solve_in_place(z);
            return z.iter().all(|v| v.is_finite());
        }
        let mut work = std::mem::take(&mut self.work);
        work.resize(r.len(), 0.0);
        self.mix_frames(r, &mut work, 1.0);
        let k = self.frame_len();
        work.par_chunks_exact_mut(k)
            .zip(&self.factors)
            .for_each(|(frame, factor)| factor.solve_in_place(frame));
        self.mix_frames(&work, z, self.scale);
        self.work = work;
        z.iter().all(|v| v.is_finite())
    }
}

/// The assembled path model of [`PathPreconditioner::coupled`]: its pattern over the `m` free
/// frames (frame `a`'s unknowns at `a·k..(a+1)·k`) and, once formed, its factorisation.
struct Coupled {
    pattern: SymmetricPattern,
    /// Per step touching a free frame: the free positions `(a, b)` of its frames, in step
    /// order.
    steps: Vec<(Option<usize>, Option<usize>)>,
    /// Frame entries `(r, c)` with `r ≠ c` (their transposes fill the off-diagonal blocks).
    off_diagonal: Vec<usize>,
    factor: Option<CholeskyFactor>,
}

impl Coupled {
    /// The pattern of `m` free frames joined by `steps` (pairs of free positions, `None` for a
    /// fixed frame; each step touches a free frame).
    fn new(
        frame: &MetricPattern,
        m: usize,
        steps: Vec<(Option<usize>, Option<usize>)>,
    ) -> Result<Self, Error> {
        let k = frame.dim();
        let entries = frame.entries();
        let off_diagonal: Vec<usize> = (0..entries.len())
            .filter(|&e| entries[e].0 != entries[e].1)
            .collect();
        let mut all = Vec::new();
        for a in 0..m {
            all.extend(entries.iter().map(|&(r, c)| (a * k + r, a * k + c)));
        }
        for &(a, b) in &steps {
            if let (Some(a), Some(b)) = (a, b) {
                all.extend(entries.iter().map(|&(r, c)| (b * k + r, a * k + c)));
                all.extend(
                    off_diagonal
                        .iter()
                        .map(|&e| (b * k + entries[e].1, a * k + entries[e].0)),
                );
            }
        }
        let pattern =
            SymmetricPattern::new(m * k, &all).map_err(Error::sparse("path preconditioner"))?;
        Ok(Coupled {
            pattern,
            steps,
            off_diagonal,
            factor: None,
        })
    }

    /// Assembles the model from the frame matrices `values[a]` (entries of the frame pattern)
    /// and the extra `G'_e − G_e` of the frames `e` in `ends`, and factorises it.
    fn factor(&mut self, values: &[Vec<f64>], ends: &[(usize, Vec<f64>)]) -> Result<(), Error> {
        let (m, e) = (values.len(), values[0].len());
        let mut diagonal = vec![0.0; m * e];
        let mut off = Vec::new();
        for &(a, b) in &self.steps {
            let step: Vec<f64> = match (a, b) {
                (Some(a), Some(b)) => values[a]
                    .iter()
                    .zip(&values[b])
                    .map(|(x, y)| 0.5 * (x + y))
                    .collect(),
                (Some(a), None) | (None, Some(a)) => values[a].clone(),
                (None, None) => unreachable!("steps touch a free frame"),
            };
            for frame in [a, b].into_iter().flatten() {
                diagonal[frame * e..(frame + 1) * e]
                    .iter_mut()
                    .zip(&step)
                    .for_each(|(d, v)| *d += v);
            }
            if a.is_some() && b.is_some() {
                off.extend(step.iter().map(|v| -v));
                off.extend(self.off_diagonal.iter().map(|&i| -step[i]));
            }
        }
        for (a, extra) in ends {
            diagonal[a * e..(a + 1) * e]
                .iter_mut()
                .zip(extra)
                .for_each(|(d, v)| *d += v);
        }
        diagonal.extend(off);
        let factor = self
            .pattern
            .factor(&diagonal)
            .map_err(Error::sparse("path preconditioner"))?;
        self.factor = Some(factor);
        Ok(())
    }
}

/// `Σ_axes vᵀ∇²f v` of `f` at `x` along the three unit translations `v` of the frame whose
/// flat `n × 3` coordinates are `x[frame]`, by Hessian-vector products on the tape: the
/// curvature [`PathPreconditioner::with_end_curvature`] takes.
pub fn translation_curvature<F: Function>(f: &F, x: &[f64], frame: Range<usize>) -> f64 {
    let mut objective = TapeObjective::new(f);
    let (mut v, mut hv) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    (0..3)
        .map(|axis| {
            v.iter_mut().enumerate().for_each(|(i, vi)| {
                let along = frame.contains(&i) && (i - frame.start) % 3 == axis;
                *vi = if along { 1.0 } else { 0.0 };
            });
            solvers::Objective::hvp(&mut objective, x, &v, &mut hv);
            v.iter().zip(&hv).map(|(a, b)| a * b).sum::<f64>()
        })
        .sum()
}

/// `T = DᵀD` on the frames `free` of an `n_frames`-frame path (`m × m`).
fn time_matrix(n_frames: usize, free: &[usize]) -> DMatrix<f64> {
    let m = free.len();
    DMatrix::from_fn(m, m, |a, b| {
        let (fa, fb) = (free[a], free[b]);
        // steps s = (s, s + 1) touching both frames: D_sa D_sb
        (0..n_frames - 1)
            .map(|s| {
                let d = |f: usize| match f {
                    f if f == s => -1.0,
                    f if f == s + 1 => 1.0,
                    _ => 0.0,
                };
                d(fa) * d(fb)
            })
            .sum()
    })
}

/// `T^{−1/2}` of a symmetric positive semi-definite matrix, row-major; eigenvalues below
/// `10⁻³ λ_max` (a path with no fixed frame is free to translate in time) are raised to it.
fn inverse_sqrt(t: &DMatrix<f64>) -> Vec<f64> {
    let eigen = SymmetricEigen::new(t.clone());
    let top = eigen.eigenvalues.max().max(f64::MIN_POSITIVE);
    let scales = eigen.eigenvalues.map(|l| l.max(1e-3 * top).sqrt().recip());
    let s = &eigen.eigenvectors * DMatrix::from_diagonal(&scales) * eigen.eigenvectors.transpose();
    let m = t.nrows();
    (0..m * m).map(|i| s[(i / m, i % m)]).collect()
}

/// The bounding-box diagonal of a frame (row-major `n × 3`).
fn diagonal(q: &[f64]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in q.chunks_exact(3) {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    (0..3).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt()
}
