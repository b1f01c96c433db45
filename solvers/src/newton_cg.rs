//! Newton–CG: truncated Newton in a trust region, the step from Steihaug–Toint conjugate gradients
//! (Steihaug 1983; Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithms 4.1 and 7.2).
//!
//! Each iteration approximately minimises the model `m(p) = f + ∇fᵀp + ½ pᵀH p` over
//! `‖p‖₂ ≤ Δ` by CG from p = 0 (H = ∇²f(x), used only through products H·v), stopping at
//! - the residual `‖∇f + H p‖₂ ≤ η_k = min(0.5, √‖∇f‖₂)·‖∇f‖₂` (superlinear local convergence),
//! - negative or zero curvature `dᵀH d ≤ 0` along the CG direction d, or a CG step that leaves
//!   the region: then p moves along d to the boundary `‖p‖₂ = Δ`,
//! - n CG iterations.
//!
//! The trial `x + p` is accepted when `ρ = (f(x) − f(x + p)) / (m(0) − m(p)) > 0.15`; then
//! `Δ ← ¼‖p‖₂` if ρ < ¼ (of the step, not of Δ, so a rejected interior step is not recomputed),
//! `Δ ← min(2Δ, 1000)` if ρ > ¾ and p is on the boundary; Δ₀ = 1 (scipy's `trust-ncg` values).
//! With a preconditioner `P` offered by the objective ([`Objective::precondition`]) the CG runs
//! on the preconditioned system and the region is `‖p‖_P ≤ Δ`, with `Δ₀ = ‖P⁻¹∇f‖_P`.
//! Accepted values therefore decrease strictly.
//!
//! Hessian-vector products come from [`Objective::hvp`]. Once it returns false, the solve uses
//! forward differences of the gradient instead, `H v ≈ (∇f(x + h v) − ∇f(x)) / h` with
//! `h = √ε·(1 + ‖x‖₂) / ‖v‖₂` (error O(h)), one gradient evaluation per product.
//!
//! Counting: `Report::evaluations` (and `stop.max_evaluations`) counts calls of
//! [`Objective::eval`]: one per trial point plus those of the difference fallback. Exact
//! Hessian-vector products are not counted there (as Jacobian products are not for least
//! squares); at most n per iteration, each costing about 1.5–2.5 gradients on the `autodiff`
//! tape (`benches/tape.rs`), so count them in the objective when comparing costs.
//!
//! Non-finite values: a trial point with non-finite f or ∇f is rejected like a poor step (Δ
//! shrinks). After a rejection the solve ends when the next model step cannot move x or promises
//! a relative decrease `(m(0) − m(p)) / max(|f|, |m(p)|, 1) ≤ stop.ftol` (no acceptable step is
//! left): `NonFinite` if the rejected trial was non-finite, else `LineSearchFailed`. A non-finite
//! Hessian-vector product ends the solve with `NonFinite`. The report holds the last accepted
//! iterate. `options.memory` and `options.line_search` are not used.

use std::ops::ControlFlow::{self, Break, Continue};

use crate::minimizer::{Minimizer, MinimizerError, reject_bounds};
use crate::objective::{Objective, assert_len};
use crate::observer::Observer;
use crate::options::{MinimizerOptions, relative_decrease};
use crate::report::{Report, StopReason};
use crate::run::{Budget, Run};
use crate::vector::{all_finite, axpy, dot, norm2};

/// Δ₀.
const INITIAL_RADIUS: f64 = 1.0;
/// Upper limit of Δ.
const MAX_RADIUS: f64 = 1000.0;
/// Steps with ρ above this are accepted.
const ACCEPT: f64 = 0.15;

/// Newton–CG trust-region minimiser (`newton-cg`).
#[derive(Debug, Clone, Default)]
pub struct NewtonCg {
    options: MinimizerOptions,
}

impl NewtonCg {
    /// Validates `options` (bounds are rejected).
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        reject_bounds("newton-cg", &options)?;
        Ok(Self { options })
    }

    /// The options.
    pub fn options(&self) -> &MinimizerOptions {
        &self.options
    }
}

/// Source of Hessian-vector products at the current iterate.
#[derive(Default)]
struct Hessian {
    /// `Objective::hvp` returned false: use differences of the gradient from now on.
    differences: bool,
    /// The point `x + h·v` of a difference (allocated on first use).
    point: Vec<f64>,
}

impl Hessian {
    /// Writes `H(x)·v` into `hv` (`g = ∇f(x)`); a difference uses an evaluation from the budget.
    fn product(
        &mut self,
        obj: &mut dyn Objective,
        x: &[f64],
        g: &[f64],
        v: &[f64],
        hv: &mut [f64],
        budget: &mut Budget,
    ) -> ControlFlow<StopReason> {
        if !self.differences {
            if obj.hvp(x, v, hv) {
                return finite(all_finite(hv));
            }
            self.differences = true;
        }
        budget.spend()?;
        let h = f64::EPSILON.sqrt() * (1.0 + norm2(x)) / norm2(v);
        self.point.clear();
        self.point
            .extend(x.iter().zip(v).map(|(xi, vi)| xi + h * vi));
        let f = obj.eval(&self.point, Some(hv));
        for (hvi, gi) in hv.iter_mut().zip(g) {
            *hvi = (*hvi - gi) / h;
        }
        finite(f.is_finite() && all_finite(hv))
    }
}

/// `Break(NonFinite)` unless `finite`.
fn finite(finite: bool) -> ControlFlow<StopReason> {
    if finite {
        Continue(())
    } else {
        Break(StopReason::NonFinite)
    }
}

/// Buffers of the CG solve: step p, residual `r = ∇f + H p`, preconditioned residual
/// `z = M⁻¹r` (`z = r` without a preconditioner), direction d and `H d`.
struct Cg {
    p: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    d: Vec<f64>,
    hd: Vec<f64>,
    /// The objective offered a preconditioner at the last solve.
    preconditioned: bool,
}

/// The outcome of a CG solve (the step itself is in `Cg::p`).
struct ModelStep {
    /// `m(0) − m(p)`.
    decrease: f64,
    /// `‖p‖_M = Δ`.
    on_boundary: bool,
    /// `‖p‖_M`.
    length: f64,
}

/// `τ ≥ 0` with `‖p + τ d‖₂ = Δ` for `‖p‖₂ ≤ Δ`: the positive root of
/// `dᵀd τ² + 2 pᵀd τ + pᵀp − Δ² = 0`, in the form without cancellation.
fn to_boundary(pp: f64, pd: f64, dd: f64, radius: f64) -> f64 {
    let c = (radius * radius - pp).max(0.0);
    let s = (pd * pd + dd * c).sqrt();
    if pd >= 0.0 {
        c / (pd + s)
    } else {
        (s - pd) / dd
    }
}

impl Cg {
    fn new(n: usize) -> Self {
        Self {
            p: vec![0.0; n],
            r: vec![0.0; n],
            z: vec![0.0; n],
            d: vec![0.0; n],
            hd: vec![0.0; n],
            preconditioned: false,
        }
    }

    /// `z = M⁻¹r` with the objective's preconditioner at `x`, else `z = r`.
    fn precondition(&mut self, obj: &mut dyn Objective, x: &[f64]) {
        self.preconditioned = obj.precondition(x, &self.r, &mut self.z);
        if !self.preconditioned {
            self.z.copy_from_slice(&self.r);
        }
    }

    /// Steihaug–Toint CG for `min m(p)` over `‖p‖_M ≤ Δ` at `x` (`g = ∇f(x) ≠ 0`), with
    /// `M = I` or the objective's preconditioner `P` (N&W Algorithm 7.2 on the preconditioned
    /// system; the M-norms of p and d follow from the recurrences `pᵀMd ← β(pᵀMd + α dᵀMd)`,
    /// `dᵀMd ← rᵀz + β² dᵀMd`, Conn, Gould & Toint, *Trust-Region Methods*, §7.5.1). Tracks
    /// `m(p) − f` through `m(p + τd) = m(p) + τ rᵀd + ½ τ² dᵀH d`.
    fn solve(
        &mut self,
        obj: &mut dyn Objective,
        x: &[f64],
        g: &[f64],
        radius: f64,
        hessian: &mut Hessian,
        budget: &mut Budget,
    ) -> ControlFlow<StopReason, ModelStep> {
        self.p.fill(0.0);
        self.r.copy_from_slice(g);
        self.precondition(obj, x);
        for (di, zi) in self.d.iter_mut().zip(&self.z) {
            *di = -zi;
        }
        let mut rz = dot(&self.r, &self.z);
        let rr = dot(&self.r, &self.r);
        let tolerance = rr.sqrt().sqrt().min(0.5) * rr.sqrt();
        let (mut pp, mut pd, mut dd) = (0.0, 0.0, rz);
        let mut model = 0.0;
        for _ in 0..g.len() {
            hessian.product(obj, x, g, &self.d, &mut self.hd, budget)?;
            let curvature = dot(&self.d, &self.hd);
            let rd = dot(&self.r, &self.d);
            let alpha = rz / curvature;
            if curvature <= 0.0 || pp + alpha * (2.0 * pd + alpha * dd) >= radius * radius {
                let tau = to_boundary(pp, pd, dd, radius);
                axpy(tau, &self.d, &mut self.p);
                model += tau * rd + 0.5 * tau * tau * curvature;
                return Continue(ModelStep {
                    decrease: -model,
                    on_boundary: true,
                    length: radius,
                });
            }
            axpy(alpha, &self.d, &mut self.p);
            model += alpha * rd + 0.5 * alpha * alpha * curvature;
            pp += alpha * (2.0 * pd + alpha * dd);
            axpy(alpha, &self.hd, &mut self.r);
            if norm2(&self.r) <= tolerance {
                break;
            }
            self.precondition(obj, x);
            let rz_next = dot(&self.r, &self.z);
            let beta = rz_next / rz;
            rz = rz_next;
            pd = beta * (pd + alpha * dd);
            dd = rz + beta * beta * dd;
            for (di, zi) in self.d.iter_mut().zip(&self.z) {
                *di = beta * *di - zi;
            }
        }
        Continue(ModelStep {
            decrease: -model,
            on_boundary: false,
            length: pp.sqrt(),
        })
    }

    /// `Δ₀`: `‖M⁻¹g‖_M = √(gᵀM⁻¹g)` (the preconditioned steepest-descent step) with a
    /// preconditioner, else [`INITIAL_RADIUS`].
    fn initial_radius(&mut self, obj: &mut dyn Objective, x: &[f64], g: &[f64]) -> f64 {
        self.r.copy_from_slice(g);
        self.precondition(obj, x);
        let gz = dot(g, &self.z);
        if self.preconditioned && gz.is_finite() && gz > 0.0 {
            gz.sqrt().min(MAX_RADIUS)
        } else {
            INITIAL_RADIUS
        }
    }
}

impl Minimizer for NewtonCg {
    fn name(&self) -> &'static str {
        "newton-cg"
    }

    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report {
        let stop = &self.options.stop;
        let n = obj.dim();
        assert_len("NewtonCg::minimize", "x0", x0.len(), n);
        Run::new(stop, observer).execute(|run| {
            run.begin(x0, |x, g| obj.eval(x, Some(g)))?;
            let mut cg = Cg::new(n);
            let mut hessian = Hessian::default();
            let mut trial = vec![0.0; n];
            let mut g_trial = vec![0.0; n];
            let mut radius = cg.initial_radius(obj, &run.x, &run.g);
            // After a rejected trial: whether its f or ∇f was non-finite.
            let mut rejected: Option<bool> = None;
            loop {
                let step = cg.solve(obj, &run.x, &run.g, radius, &mut hessian, &mut run.budget)?;
                for ((t, xi), pi) in trial.iter_mut().zip(&run.x).zip(&cg.p) {
                    *t = xi + pi;
                }
                if let Some(non_finite) = rejected
                    && (trial == run.x
                        || relative_decrease(run.value, run.value - step.decrease) <= stop.ftol)
                {
                    return Break(if non_finite {
                        StopReason::NonFinite
                    } else {
                        StopReason::LineSearchFailed
                    });
                }
                run.budget.spend()?;
                let f_trial = obj.eval(&trial, Some(&mut g_trial));
                let finite = f_trial.is_finite() && all_finite(&g_trial);
                // ρ, or −∞ (reject) for a non-finite trial or 0/0.
                let rho = match (run.value - f_trial) / step.decrease {
                    rho if finite && !rho.is_nan() => rho,
                    _ => f64::NEG_INFINITY,
                };
                if rho < 0.25 {
                    radius = 0.25 * step.length;
                } else if rho > 0.75 && step.on_boundary {
                    radius = (2.0 * radius).min(MAX_RADIUS);
                }
                if rho <= ACCEPT {
                    rejected = Some(!finite);
                    continue;
                }
                rejected = None;
                run.accept(&trial, f_trial, &g_trial, norm2(&cg.p), false)?;
            }
        })
    }
}
