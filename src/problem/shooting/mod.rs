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
//! The thesis' Algorithm 4 takes `W(a, b) = ‖b − a‖²_a` (the metric at the step's start); here
//! `W` is the path energy's own step (metric at the midpoint), so that shooting and the
//! boundary problems share one discretisation and round trips are exact up to solver
//! tolerances instead of `O(1/N)`.

mod newton;

pub use newton::SparseNewtonStep;

use autodiff::{Dual, Scalar, Tape};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use solvers::{
    GaussNewton, History, LeastSquares, LeastSquaresMinimizer, LeastSquaresOptions,
    LevenbergMarquardt, LineSearchOptions, StopCriteria,
};

use crate::energy::h2::H2Terms;
use crate::energy::latent::FrameMap;
use crate::error::Error;
use crate::mesh::Frames;
use crate::problem::interrupt;
use crate::problem::path::{PathEnergy, h2_terms};
use crate::problem::progress::Progress;
use crate::problem::solve::{SolveContext, StageReport, StageStart, StageTerms};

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
        let bad = |name: &str, message: String| Error::bad_key("shooting", name, message);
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

/// Result of [`shoot`].
pub struct Shot {
    /// The coordinates of every frame (in the map's space).
    pub coordinates: Vec<Vec<f64>>,
    /// One report per step.
    pub reports: Vec<StageReport>,
    /// The worst relative residual `|Φ| / |∂_b W|` over the steps.
    pub worst_residual: f64,
    /// The six H2 terms of the shot path's frames, when the energy is an H2 metric.
    pub energy_terms: Option<H2Terms>,
}

/// Shoots from `z0` with initial velocity `h` (per unit time).
pub fn shoot<E: PathEnergy, M: FrameMap>(
    energy: &E,
    map: &M,
    z0: &[f64],
    h: &[f64],
    config: &ShootingConfig,
) -> Result<Shot, Error> {
    shoot_with(energy, map, z0, h, config, &SolveContext::default())
}

/// [`shoot`] within a run: every step is a stage of `ctx` (its progress is shown, its result
/// kept by the stage store, so a resumed run replays the steps it has), and SIGINT stops the
/// shot between steps with [`Error::Interrupted`].
pub fn shoot_with<E: PathEnergy, M: FrameMap>(
    energy: &E,
    map: &M,
    z0: &[f64],
    h: &[f64],
    config: &ShootingConfig,
    ctx: &SolveContext,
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
    ctx.plan_stages(config.steps - 1);
    for k in 1..config.steps {
        let start = std::time::Instant::now();
        let (prev, cur) = (&coords[k - 1], &coords[k]);
        let label = format!("shooting step {k}");
        let shown = ctx.stages.next(&label);
        if interrupt::requested() {
            return Err(Error::Interrupted {
                stage: label,
                iterations: 0,
                checkpoint: None,
            });
        }
        let replayed = match ctx.store.as_ref().map(|s| s.start(&label, map.dim())) {
            Some(Ok(StageStart::Done(x, report))) => Some((x, *report)),
            Some(Err(e)) => return Err(e),
            // a step is not resumed from within: it is solved again (deterministically)
            _ => None,
        };
        let (x, report) = match replayed {
            Some(done) => done,
            None => {
                let progress = ctx
                    .progress
                    .then(|| Progress::new(&shown, config.max_iterations));
                let (x, mut report) = match &newton {
                    Some(newton) => newton.solve(&w, prev, cur, config),
                    None => least_squares_step(&*solver, &w, prev, cur, config),
                };
                report.stage = label.clone();
                report.seconds = start.elapsed().as_secs_f64();
                if let Some(p) = progress {
                    p.finish(&report.stop_reason, report.iterations, report.objective);
                }
                if let Some(store) = &ctx.store {
                    store.finish(&label, &x, &report)?;
                }
                (x, report)
            }
        };
        let residual = report.terms.relative_residual.unwrap_or(f64::INFINITY);
        worst = worst.max(residual);
        reports.push(report);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(Error::BadParameter {
                name: format!("shooting step {k}"),
                message: "the step diverged (non-finite coordinates)".into(),
            });
        }
        coords.push(x);
    }
    let frames: Frames = coords.iter().map(|z| map.frame_f64(z)).collect();
    Ok(Shot {
        energy_terms: h2_terms(energy, &frames)?,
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
        terms: StageTerms {
            relative_residual: Some(residual),
            ..StageTerms::default()
        },
        seconds: 0.0,
        history: history.values(),
    };
    (report.x, stage)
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
