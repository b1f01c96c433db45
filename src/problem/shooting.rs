//! Geodesic shooting by discrete geodesic calculus (thesis Algorithm 4).
//!
//! With the one-step energy `W(a, b) = E(F(a), F(b))` — the path energy of the
//! two-frame path, `F` the frame map (vertex space or a latent model) — a
//! discrete geodesic `z⁰, z¹, …` satisfies, at every interior frame,
//! `Φ(z^{k+1}) = ∂_b W(z^{k−1}, z^k) + ∂_a W(z^k, z^{k+1}) = 0`: exactly the
//! Euler–Lagrange equation of the path energy that the boundary problems
//! minimise, so shooting with a geodesic's initial velocity retraces it.
//! Each step solves `Φ = 0` with `J = ∂_b ∂_a W`, never by finite differences:
//! - `newton` (the default for an H2 energy in vertex space): Newton's method with
//!   `J` assembled exactly and sparse from the step Hessian
//!   ([`crate::energy::h2::StepHessian`], its `(a, b)` blocks on the vertex
//!   2-ring) and a sparse LU (symbolic analysis once per shot), with
//!   backtracking on `|Φ|`: quadratic convergence, a few iterations per step;
//! - `gauss-newton` / `levenberg-marquardt` on `½|Φ|²` for any energy and frame
//!   map (latent codes): `J·v` and `Jᵀ·w` from one forward-over-reverse pass on
//!   dual numbers each, dense or CGLS.
//!
//! Deviation from DESIGN §5, which writes `W(a, b) = ‖b − a‖²_a`: using the
//! path energy's own step (metric at the midpoint) makes shooting and the
//! boundary problems share one discretisation, so round trips are exact up to
//! solver tolerances instead of `O(1/N)`.

use autodiff::{Dual, Scalar, Tape};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use solvers::{
    GaussNewton, History, LeastSquares, LeastSquaresMinimizer, LeastSquaresOptions,
    LevenbergMarquardt, LineSearchOptions, StopCriteria,
};

use std::collections::BTreeMap;
use std::sync::Arc;

use solvers::sparse::GeneralPattern;

use crate::energy::h2::{H2Metric, PairPattern};
use crate::energy::latent::FrameMap;
use crate::error::Error;
use crate::problem::path::PathEnergy;
use crate::problem::solve::StageReport;

/// Settings of [`shoot`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShootingConfig {
    /// Number of steps.
    pub steps: usize,
    /// Length of the time interval covered: `z¹ = z⁰ + h·duration/steps`
    /// (1 reaches `exp(h)`; 2 extrapolates as far again).
    pub duration: f64,
    /// `newton` (sparse LU; an H2 energy in vertex space, else it falls back to
    /// `gauss-newton`), `gauss-newton` or `levenberg-marquardt`.
    pub solver: String,
    /// Each step stops when `|Φ| ≤ tolerance · |∂_b W(z^{k−1}, z^k)|`.
    pub tolerance: f64,
    /// Iterations per step (Newton: in all, over the continuation stages).
    pub max_iterations: usize,
    /// Above this many variables each Gauss–Newton step solves its linear
    /// system matrix-free (CGLS) instead of densely.
    pub dense_max_n: usize,
    /// CGLS iterations per Gauss–Newton step (inexact Newton: the outer
    /// iteration corrects what a truncated inner solve leaves).
    pub cg_max_iterations: usize,
    /// CGLS relative residual tolerance.
    pub cg_rtol: f64,
    /// `newton` with at least this many variables keeps a factorisation of `J` while it
    /// contracts `|Φ|` by 4× per step (factorising costs tens of residuals on large meshes).
    pub jacobian_reuse_min_n: usize,
}

impl Default for ShootingConfig {
    fn default() -> Self {
        ShootingConfig {
            steps: 10,
            duration: 1.0,
            solver: "newton".into(),
            tolerance: 1e-10,
            max_iterations: 50,
            dense_max_n: 2000,
            cg_max_iterations: 200,
            cg_rtol: 1e-8,
            jacobian_reuse_min_n: 20_000,
        }
    }
}

impl ShootingConfig {
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |name: &str, message: String| {
            Err(Error::BadParameter {
                name: format!("shooting.{name}"),
                message,
            })
        };
        if self.steps < 1 {
            return bad("steps", format!("{} (need at least 1)", self.steps));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad(
                "duration",
                format!("{} (need a positive number)", self.duration),
            );
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad(
                "tolerance",
                format!("{} (need a positive number)", self.tolerance),
            );
        }
        if self.cg_max_iterations == 0 || !(self.cg_rtol > 0.0 && self.cg_rtol < 1.0) {
            return bad(
                "cg_max_iterations",
                format!(
                    "{} and cg_rtol {} (need >= 1 and 0 < rtol < 1)",
                    self.cg_max_iterations, self.cg_rtol
                ),
            );
        }
        if !matches!(
            self.solver.as_str(),
            "newton" | "gauss-newton" | "levenberg-marquardt"
        ) {
            return bad(
                "solver",
                format!(
                    "{:?} (newton, gauss-newton or levenberg-marquardt)",
                    self.solver
                ),
            );
        }
        Ok(())
    }
}

/// `W(a, b)` and its derivatives on flat coordinates.
pub struct StepEnergy<'a, E, M> {
    pub energy: &'a E,
    pub map: &'a M,
}

impl<E: PathEnergy, M: FrameMap> StepEnergy<'_, E, M> {
    fn w<'t, T: Scalar>(
        &self,
        a: autodiff::Var<'t, T>,
        b: autodiff::Var<'t, T>,
    ) -> autodiff::Var<'t, T> {
        self.energy
            .path_energy(&[self.map.frame(a), self.map.frame(b)])
    }

    /// `(∂_a W(a, b), ∂_b W(a, b))`.
    pub fn gradients(&self, a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let tape = Tape::<f64>::new();
        let (va, vb) = (tape.var(a.len(), 1, a), tape.var(b.len(), 1, b));
        tape.backward(self.w(va, vb));
        (tape.grad(va), tape.grad(vb))
    }

    /// `∂_b ∂_a W(a, b) · v` (tangent `v` on `b`, gradient in `a`).
    fn mixed_jvp(&self, a: &[f64], b: &[f64], v: &[f64]) -> Vec<f64> {
        let tape = Tape::<Dual<f64>>::new();
        let ad: Vec<Dual<f64>> = a.iter().map(|&x| Dual::constant(x)).collect();
        let bd: Vec<Dual<f64>> = b.iter().zip(v).map(|(&x, &t)| Dual::new(x, t)).collect();
        let (va, vb) = (tape.var(a.len(), 1, &ad), tape.constant(b.len(), 1, &bd));
        tape.backward(self.w(va, vb));
        tape.grad(va).iter().map(|d| d.eps).collect()
    }

    /// `(∂_b ∂_a W)ᵀ · w = ∂_a ∂_b W · w` (tangent `w` on `a`, gradient in `b`).
    fn mixed_vjp(&self, a: &[f64], b: &[f64], w: &[f64]) -> Vec<f64> {
        let tape = Tape::<Dual<f64>>::new();
        let ad: Vec<Dual<f64>> = a.iter().zip(w).map(|(&x, &t)| Dual::new(x, t)).collect();
        let bd: Vec<Dual<f64>> = b.iter().map(|&x| Dual::constant(x)).collect();
        let (va, vb) = (tape.constant(a.len(), 1, &ad), tape.var(b.len(), 1, &bd));
        tape.backward(self.w(va, vb));
        tape.grad(vb).iter().map(|d| d.eps).collect()
    }
}

/// One shooting step as a least-squares problem in `z^{k+1}`:
/// `r(z) = c + ∂_a W(z^k, z)` with `c = ∂_b W(z^{k−1}, z^k)`.
struct Step<'s, 'a, E, M> {
    w: &'s StepEnergy<'a, E, M>,
    current: Vec<f64>,
    c: Vec<f64>,
}

impl<E: PathEnergy, M: FrameMap> LeastSquares for Step<'_, '_, E, M> {
    fn dims(&self) -> (usize, usize) {
        (self.c.len(), self.c.len())
    }
    fn residual(&mut self, x: &[f64], r: &mut [f64]) {
        let (ga, _) = self.w.gradients(&self.current, x);
        for ((ri, g), c) in r.iter_mut().zip(ga).zip(&self.c) {
            *ri = g + c;
        }
    }
    fn jvp(&mut self, x: &[f64], v: &[f64], jv: &mut [f64]) {
        jv.copy_from_slice(&self.w.mixed_jvp(&self.current, x, v));
    }
    fn vjp(&mut self, x: &[f64], w: &[f64], jtw: &mut [f64]) {
        jtw.copy_from_slice(&self.w.mixed_vjp(&self.current, x, w));
    }
    /// The dense Jacobian, one column `J e_j` per dual-number pass, columns in parallel.
    fn jacobian(&mut self, x: &[f64], jac: &mut [f64]) -> bool {
        let n = x.len();
        let columns: Vec<Vec<f64>> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                self.w.mixed_jvp(&self.current, x, &e)
            })
            .collect();
        for (j, col) in columns.iter().enumerate() {
            for (i, v) in col.iter().enumerate() {
                jac[i * n + j] = *v;
            }
        }
        true
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Result of [`shoot`]: the coordinates of every frame, per-step reports, and
/// the worst relative residual `|Φ| / |∂_b W|` over the steps.
pub struct Shot {
    pub coordinates: Vec<Vec<f64>>,
    pub reports: Vec<StageReport>,
    pub worst_residual: f64,
}

/// Shoots from `z0` with initial velocity `h` (per unit time).
pub fn shoot<E: PathEnergy, M: FrameMap>(
    energy: &E,
    map: &M,
    z0: &[f64],
    h: &[f64],
    config: &ShootingConfig,
) -> Result<Shot, Error> {
    config.validate()?;
    if z0.len() != map.dim() || h.len() != map.dim() {
        return Err(Error::BadParameter {
            name: "shooting".into(),
            message: format!(
                "start has {} and velocity {} coordinates, expected {}",
                z0.len(),
                h.len(),
                map.dim()
            ),
        });
    }
    let dt = config.duration / config.steps as f64;
    let w = StepEnergy { energy, map };
    let z1: Vec<f64> = z0.iter().zip(h).map(|(a, b)| a + dt * b).collect();
    let mut coords = vec![z0.to_vec(), z1];
    let options = LeastSquaresOptions {
        stop: StopCriteria {
            gtol: 0.0,
            ftol: 0.0,
            max_iterations: config.max_iterations,
            max_evaluations: 10 * config.max_iterations + 10,
        },
        xtol: 1e-15,
        dense_max_n: config.dense_max_n,
        cg_max_iterations: Some(config.cg_max_iterations),
        cg_rtol: config.cg_rtol,
        ..LeastSquaresOptions::default()
    };
    let solver: Box<dyn LeastSquaresMinimizer> = match config.solver.as_str() {
        "newton" | "gauss-newton" => Box::new(
            GaussNewton::new(options, LineSearchOptions::default()).map_err(|e| {
                Error::BadParameter {
                    name: "shooting.solver".into(),
                    message: e.to_string(),
                }
            })?,
        ),
        _ => Box::new(
            LevenbergMarquardt::new(options, 1e-3).map_err(|e| Error::BadParameter {
                name: "shooting.solver".into(),
                message: e.to_string(),
            })?,
        ),
    };
    let newton = match (config.solver.as_str(), energy.h2_metric()) {
        ("newton", Some(metric)) if map.is_vertex_space() => Some(
            SparseNewtonStep::new(metric)?.with_reuse(map.dim() >= config.jacobian_reuse_min_n),
        ),
        _ => None,
    };
    let mut reports = Vec::new();
    let mut worst: f64 = 0.0;
    for k in 1..config.steps {
        let start = std::time::Instant::now();
        let (prev, cur) = (&coords[k - 1], &coords[k]);
        let (x, mut report) = match &newton {
            Some(newton) => newton.solve(&w, prev, cur, config),
            None => least_squares_step(&*solver, &w, prev, cur, config),
        };
        let residual = report.terms["relative_residual"];
        worst = worst.max(residual);
        report.stage = format!("shooting step {k}");
        report.seconds = start.elapsed().as_secs_f64();
        reports.push(report);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(Error::BadParameter {
                name: format!("shooting step {k}"),
                message: "the step diverged (non-finite coordinates)".into(),
            });
        }
        coords.push(x);
    }
    Ok(Shot {
        coordinates: coords,
        reports,
        worst_residual: worst,
    })
}

/// The step `z^{k−1} = prev → z^k = cur → z` by a [`LeastSquaresMinimizer`] on `½|Φ|²` from the
/// linear extrapolation, stopped when `|Φ| ≤ tolerance · |∂_b W(z^{k−1}, z^k)|`.
fn least_squares_step<E: PathEnergy, M: FrameMap>(
    solver: &dyn LeastSquaresMinimizer,
    w: &StepEnergy<'_, E, M>,
    prev: &[f64],
    cur: &[f64],
    config: &ShootingConfig,
) -> (Vec<f64>, StageReport) {
    let (_, c) = w.gradients(prev, cur);
    let scale = norm(&c).max(f64::MIN_POSITIVE);
    let guess: Vec<f64> = cur.iter().zip(prev).map(|(a, b)| 2.0 * a - b).collect();
    let mut step = Step {
        w,
        current: cur.to_vec(),
        c,
    };
    let mut history = History::new();
    let mut stop_small = solvers::FnObserver(|r: &solvers::IterRecord| {
        // r.value = ½|Φ|²
        if (2.0 * r.value).sqrt() <= config.tolerance * scale {
            solvers::Control::Stop
        } else {
            solvers::Control::Continue
        }
    });
    let report = {
        let mut obs = solvers::Observers::new()
            .with(&mut history)
            .with(&mut stop_small);
        solver.minimize(&mut step, &guess, &mut obs)
    };
    let residual = (2.0 * report.value).sqrt() / scale;
    let converged = residual <= config.tolerance;
    let stop_reason = if converged {
        "residual_tolerance".into()
    } else {
        report.stop_reason.as_str().into()
    };
    let stage = StageReport {
        stage: String::new(),
        solver: solver.name().to_string(),
        stop_reason,
        converged,
        iterations: report.iterations,
        evaluations: report.evaluations,
        objective: report.value,
        gradient_norm: report.gradient_norm,
        terms: BTreeMap::from([("relative_residual".to_string(), residual)]),
        seconds: 0.0,
        history: history.values(),
    };
    (report.x, stage)
}

/// Newton's method on `Φ(z) = c + ∂_a W(z^k, z) = 0` with the exact sparse `J = ∂_b ∂_a W`
/// (the `(a, b)` blocks of the H2 step Hessian, 3 × 3 per vertex pair of the 2-ring) and a
/// sparse LU whose symbolic analysis is done once per shot. A step `z ← z + t d`, `J d = −Φ`,
/// halves `t` from 1 until `|Φ|` decreases by the fraction `10⁻⁴ t` (Newton's direction is one
/// of descent for `½|Φ|²`), so near the solution the full step is taken.
pub struct SparseNewtonStep<'m> {
    metric: &'m H2Metric,
    pairs: Arc<PairPattern>,
    pattern: GeneralPattern,
    /// Keep a factorisation for the next iteration while it contracts `|Φ|` (chord steps).
    reuse: bool,
}

impl<'m> SparseNewtonStep<'m> {
    /// The Jacobian's pattern (3 × 3 entries per vertex pair of `metric`'s 2-ring) and its
    /// symbolic LU analysis.
    pub fn new(metric: &'m H2Metric) -> Result<Self, Error> {
        let pairs = metric.pair_pattern();
        let n = pairs.n_vertices();
        let mut entries = Vec::with_capacity(9 * pairs.pairs());
        for u in 0..n {
            for &w in pairs.row(u) {
                for k in 0..3 {
                    for l in 0..3 {
                        entries.push((3 * u + k, 3 * w as usize + l));
                    }
                }
            }
        }
        let pattern =
            GeneralPattern::new(3 * n, &entries).map_err(Error::sparse("shooting Jacobian"))?;
        Ok(SparseNewtonStep {
            metric,
            pairs,
            pattern,
            reuse: false,
        })
    }

    /// The same solver keeping a factorisation of `J` for the next iteration while the full
    /// step it gives shrinks `|Φ|` by [`CHORD_CONTRACTION`] or more (a chord step: one solve
    /// instead of an assembly and a factorisation), and factorising afresh otherwise.
    pub fn with_reuse(self, reuse: bool) -> Self {
        SparseNewtonStep { reuse, ..self }
    }

    /// The pattern of [`SparseNewtonStep::jacobian`].
    pub fn pattern(&self) -> &GeneralPattern {
        &self.pattern
    }

    /// The values of `J = ∂_b ∂_a W(a, b)` in the pattern's entry order.
    pub fn jacobian(&self, a: &[f64], b: &[f64]) -> Vec<f64> {
        let hessian = self
            .metric
            .step_hessian(&self.pairs, a, b, self.metric.tau(2));
        hessian
            .blocks()
            .iter()
            .flat_map(|block| (0..9).map(move |kl| block[6 * (kl / 3) + 3 + kl % 3]))
            .collect()
    }

    /// Newton iterations from `z` until `|Φ| ≤ tolerance` or `max_iterations`; `stalled` when
    /// after `stall_after` iterations `|Φ|` has not dropped below [`STALL_FACTOR`] times its
    /// start. The merit `½|Φ|²` after every iteration is appended to `history`.
    fn newton<E: PathEnergy, M: FrameMap>(
        &self,
        step: &mut Step<'_, '_, E, M>,
        z: &mut Vec<f64>,
        tolerance: f64,
        (stall_after, max_iterations): (usize, usize),
        counts: &mut Counts,
    ) -> &'static str {
        let n = z.len();
        let mut r = vec![0.0; n];
        step.residual(z, &mut r);
        counts.evaluations += 1;
        let mut size = norm(&r);
        counts.history.push(0.5 * size * size);
        counts.size = size;
        counts.last = r.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let (mut trial, mut trial_r) = (vec![0.0; n], vec![0.0; n]);
        let mut factor = None;
        let mut iterations = 0;
        let initial = size;
        while iterations < max_iterations {
            if size <= tolerance {
                break;
            }
            if iterations >= stall_after && size > STALL_FACTOR * initial {
                return "stalled";
            }
            if !size.is_finite() {
                return "non_finite";
            }
            let fresh = factor.is_none();
            let lu = match factor.take() {
                Some(lu) => lu,
                None => {
                    counts.factorisations += 1;
                    match self.pattern.factor(&self.jacobian(&step.current, z)) {
                        Ok(lu) => lu,
                        Err(_) => return "singular_system",
                    }
                }
            };
            let mut d: Vec<f64> = r.iter().map(|v| -v).collect();
            if lu.solve_in_place(&mut d).is_err() {
                return "singular_system";
            }
            counts.iterations += 1;
            iterations += 1;
            let mut t = 1.0;
            let accepted = loop {
                for ((x, z), d) in trial.iter_mut().zip(z.iter()).zip(&d) {
                    *x = z + t * d;
                }
                step.residual(&trial, &mut trial_r);
                counts.evaluations += 1;
                let trial_size = norm(&trial_r);
                if trial_size.is_finite() && trial_size <= (1.0 - 1e-4 * t) * size {
                    break Some(trial_size);
                }
                t *= 0.5;
                if t < 1e-10 {
                    break None;
                }
            };
            let Some(trial_size) = accepted else {
                if fresh {
                    return "line_search_failed";
                }
                // a kept Jacobian that no longer gives a decrease: refactorise here
                continue;
            };
            if self.reuse && t == 1.0 && trial_size <= CHORD_CONTRACTION * size {
                factor = Some(lu);
            }
            std::mem::swap(z, &mut trial);
            std::mem::swap(&mut r, &mut trial_r);
            size = trial_size;
            counts.history.push(0.5 * size * size);
            counts.size = size;
            counts.last = r.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        }
        if size <= tolerance {
            "residual_tolerance"
        } else {
            "max_iterations"
        }
    }

    /// Solves the step `z^{k−1} = prev → z^k = cur → z`. When Newton's method from the linear
    /// extrapolation stalls (see [`CONTINUATION_ITERATIONS`]) or fails, the step is reached
    /// by continuation in the previous step's length: `Φ_s(z) = ∂_b W(z^k − s(z^k − z^{k−1}),
    /// z^k) + ∂_a W(z^k, z) = 0` is solved for `s` growing from 0 (where `z = z^k`) to 1, each
    /// from the extrapolation of the last two solutions, halving the increment of `s` on a
    /// failure and doubling it on a success.
    fn solve<E: PathEnergy, M: FrameMap>(
        &self,
        w: &StepEnergy<'_, E, M>,
        prev: &[f64],
        cur: &[f64],
        config: &ShootingConfig,
    ) -> (Vec<f64>, StageReport) {
        let velocity: Vec<f64> = cur.iter().zip(prev).map(|(a, b)| a - b).collect();
        let at =
            |s: f64| -> Vec<f64> { cur.iter().zip(&velocity).map(|(c, v)| c - s * v).collect() };
        let mut counts = Counts::default();
        let (mut done, mut solution) = (0.0f64, cur.to_vec());
        let mut increment = 1.0f64;
        let mut continuation = 0;
        let (z, stop, mut scale) = loop {
            let s = (done + increment).min(1.0);
            let (_, c) = w.gradients(&at(s), cur);
            let scale = norm(&c).max(f64::MIN_POSITIVE);
            // the extrapolation of (0, z^k) and (done, solution) to s
            let ratio = if done > 0.0 { s / done } else { s };
            let direction: Vec<f64> = if done > 0.0 {
                solution.iter().zip(cur).map(|(z, c)| z - c).collect()
            } else {
                velocity.clone()
            };
            let mut z: Vec<f64> = cur
                .iter()
                .zip(&direction)
                .map(|(c, d)| c + ratio * d)
                .collect();
            let mut step = Step {
                w,
                current: cur.to_vec(),
                c,
            };
            let last = s >= 1.0;
            let tolerance = if last {
                config.tolerance
            } else {
                CONTINUATION_TOLERANCE
            };
            // the last stage after a continuation runs to the cap; every other attempt gives up
            // (for a shorter continuation step) when it stalls
            let stall = if last && continuation > 0 {
                usize::MAX
            } else {
                CONTINUATION_ITERATIONS
            };
            let cap = (stall, config.max_iterations);
            let stop = self.newton(&mut step, &mut z, tolerance * scale, cap, &mut counts);
            if stop == "residual_tolerance" {
                if last {
                    break (z, stop, scale);
                }
                if counts.iterations >= config.max_iterations {
                    break (z, "max_iterations", scale);
                }
                (done, solution) = (s, z);
                increment *= 2.0;
            } else if last && continuation > 0 {
                break (z, stop, scale);
            } else {
                continuation += 1;
                increment *= 0.5;
                if increment < MIN_CONTINUATION_INCREMENT {
                    break (z, stop, scale);
                }
                if counts.iterations >= config.max_iterations {
                    break (z, "max_iterations", scale);
                }
            }
        };
        if stop != "residual_tolerance" {
            // the last attempt may have been an intermediate stage: report the step's own Φ
            let (_, c) = w.gradients(prev, cur);
            scale = norm(&c).max(f64::MIN_POSITIVE);
            let mut step = Step {
                w,
                current: cur.to_vec(),
                c,
            };
            let mut r = vec![0.0; z.len()];
            step.residual(&z, &mut r);
            counts.evaluations += 1;
            counts.size = norm(&r);
            counts.last = r.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        }
        let residual = counts.size / scale;
        let mut terms = BTreeMap::from([("relative_residual".to_string(), residual)]);
        terms.insert("continuation_failures".to_string(), continuation as f64);
        terms.insert("factorisations".to_string(), counts.factorisations as f64);
        let stage = StageReport {
            stage: String::new(),
            solver: "newton".into(),
            converged: stop == "residual_tolerance",
            stop_reason: stop.into(),
            iterations: counts.iterations,
            evaluations: counts.evaluations,
            objective: 0.5 * counts.size * counts.size,
            gradient_norm: counts.last,
            terms,
            seconds: 0.0,
            history: counts.history,
        };
        (z, stage)
    }
}

/// Newton iterations after which an attempt that has not brought `|Φ|` below [`STALL_FACTOR`]
/// of its start is given up for a shorter continuation step.
const CONTINUATION_ITERATIONS: usize = 10;
/// See [`CONTINUATION_ITERATIONS`].
const STALL_FACTOR: f64 = 1e-3;
/// Relative residual at which an intermediate continuation stage is taken as solved.
const CONTINUATION_TOLERANCE: f64 = 1e-6;
/// The smallest increment of the continuation parameter before the step is given up.
const MIN_CONTINUATION_INCREMENT: f64 = 1.0 / 1024.0;

/// A kept factorisation is used again after a full step that shrank `|Φ|` at least this much.
const CHORD_CONTRACTION: f64 = 0.25;

/// Work done by [`SparseNewtonStep`] within one step.
#[derive(Default)]
struct Counts {
    iterations: usize,
    factorisations: usize,
    evaluations: usize,
    history: Vec<f64>,
    /// `|Φ|` and `‖Φ‖∞` at the last iterate.
    size: f64,
    last: f64,
}

/// The initial velocity (per unit time) of a discrete path with frames at
/// uniform times on `[0, 1]`: `h = (N − 1)(z¹ − z⁰)`.
pub fn initial_velocity(coords: &[Vec<f64>]) -> Vec<f64> {
    let t = (coords.len() - 1) as f64;
    coords[1]
        .iter()
        .zip(&coords[0])
        .map(|(a, b)| t * (a - b))
        .collect()
}
