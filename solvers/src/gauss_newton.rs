//! Gauss–Newton and Levenberg–Marquardt for `min F(x) = ½‖r(x)‖²`, `g = Jᵀr`.
//!
//! Both solve the (damped) normal equations `(JᵀJ + μI)·p = −g` with one shared routine
//! ([`LinearSolver`]: dense Cholesky, or matrix-free CGLS):
//! - **Gauss–Newton**: μ = 0 (a rank-deficient dense J gets the SVD minimum-norm step; CGLS
//!   started at 0 converges to the same), then the strong-Wolfe line search on F along p with
//!   first trial α = 1. If p is not a descent direction (an inexact solve), −g is used.
//! - **Levenberg–Marquardt** (Levenberg damping μI, Nielsen's update; Madsen, Nielsen &
//!   Tingleff, *Methods for non-linear least squares problems*, 2004, Alg. 3.16): trial
//!   `x + p`, gain ratio `ρ = (F(x) − F(x+p)) / (L(0) − L(p))` with the model decrease
//!   `L(0) − L(p) = −gᵀp − ½‖Jp‖²` computed exactly (robust to inexact solves). If ρ > 0 the step
//!   is accepted and `μ ← μ·max(1/3, 1 − (2ρ − 1)³)`, `ν ← 2`; else `μ ← μ·ν`, `ν ← 2ν`.
//!   A non-finite F(x+p) counts as a rejection. `μ₀ = τ·λ̂`, where λ̂ ≈ λ_max(JᵀJ) from 10 power
//!   iterations started at g: Nielsen's `τ·max (JᵀJ)ᵢᵢ` needs the diagonal, which a matrix-free
//!   problem cannot give cheaply; with λ̂ both paths take the same steps up to the linear-solve
//!   tolerance.
//!
//! An iteration is an accepted step; rejected LM trials cost evaluations only. The step test
//! (`‖p‖₂ ≤ xtol·(xtol + ‖x‖₂)`) applies to the accepted step (GN) or the proposed one (LM).
//!
//! [`LinearSolver`]: crate::options::LinearSolver

use std::ops::ControlFlow::Break;

use nalgebra::{DMatrix, DVector};

use crate::line_search::LineSearchWork;
use crate::objective::{LeastSquares, LeastSquaresObjective, Objective, assert_len};
use crate::observer::Observer;
use crate::options::{LeastSquaresOptions, LineSearchOptions, LinearSolver, OptionError};
use crate::report::{Report, StopReason};
use crate::run::Run;
use crate::vector::{all_finite, axpy, dot, norm2};

/// A minimiser of a [`LeastSquares`] problem.
pub trait LeastSquaresMinimizer {
    /// Short name (`gauss-newton`, `levenberg-marquardt`).
    fn name(&self) -> &'static str;

    /// Minimises `½‖r(x)‖²` from `x0`, calling `observer` once per iteration.
    ///
    /// # Panics
    /// If `x0.len()` differs from the problem's n.
    fn minimize(
        &self,
        problem: &mut dyn LeastSquares,
        x0: &[f64],
        observer: &mut dyn Observer,
    ) -> Report;
}

/// Gauss–Newton with a strong-Wolfe line search.
#[derive(Debug, Clone, Default)]
pub struct GaussNewton {
    options: LeastSquaresOptions,
    line_search: LineSearchOptions,
}

impl GaussNewton {
    /// Validates the options.
    pub fn new(
        options: LeastSquaresOptions,
        line_search: LineSearchOptions,
    ) -> Result<Self, OptionError> {
        options.validate()?;
        line_search.validate()?;
        Ok(Self {
            options,
            line_search,
        })
    }
}

/// Levenberg–Marquardt with Nielsen's damping update.
#[derive(Debug, Clone)]
pub struct LevenbergMarquardt {
    options: LeastSquaresOptions,
    tau: f64,
}

impl LevenbergMarquardt {
    /// Default τ in `μ₀ = τ·λ̂` (Nielsen's 1e-3).
    pub const DEFAULT_TAU: f64 = 1e-3;

    /// Validates the options; `tau` must be finite and > 0.
    pub fn new(options: LeastSquaresOptions, tau: f64) -> Result<Self, OptionError> {
        options.validate()?;
        if !(tau.is_finite() && tau > 0.0) {
            return Err(OptionError {
                field: "tau",
                value: tau.to_string(),
                requirement: "finite and > 0",
            });
        }
        Ok(Self { options, tau })
    }
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            options: LeastSquaresOptions::default(),
            tau: Self::DEFAULT_TAU,
        }
    }
}

/// J at the current point, in the form the linear solver uses.
enum Jacobian {
    /// J (m×n) and JᵀJ (n×n).
    Dense { j: DMatrix<f64>, jtj: DMatrix<f64> },
    /// Products through the problem.
    MatrixFree,
}

/// The linear algebra shared by GN and LM.
struct Normal<'o> {
    options: &'o LeastSquaresOptions,
    m: usize,
    n: usize,
    dense: bool,
    buffer: Vec<f64>,
}

impl<'o> Normal<'o> {
    fn new(options: &'o LeastSquaresOptions, m: usize, n: usize) -> Self {
        let dense = match options.linear_solver {
            LinearSolver::Dense => true,
            LinearSolver::MatrixFree => false,
            LinearSolver::Auto => n <= options.dense_max_n,
        };
        Self {
            options,
            m,
            n,
            dense,
            buffer: Vec::new(),
        }
    }

    /// J at x: the problem's dense Jacobian, or n columns `J·eⱼ`; or nothing when matrix-free.
    fn linearize(&mut self, problem: &mut dyn LeastSquares, x: &[f64]) -> Jacobian {
        if !self.dense {
            return Jacobian::MatrixFree;
        }
        let (m, n) = (self.m, self.n);
        self.buffer.resize(m * n, 0.0);
        let j = if problem.jacobian(x, &mut self.buffer) {
            DMatrix::from_row_slice(m, n, &self.buffer)
        } else {
            let mut j = DMatrix::zeros(m, n);
            let mut e = vec![0.0; n];
            let mut col = vec![0.0; m];
            for c in 0..n {
                e[c] = 1.0;
                problem.jvp(x, &e, &mut col);
                e[c] = 0.0;
                j.column_mut(c).copy_from_slice(&col);
            }
            j
        };
        let jtj = j.tr_mul(&j);
        Jacobian::Dense { j, jtj }
    }

    /// `J·v` into `out` (length m).
    fn jv(problem: &mut dyn LeastSquares, jac: &Jacobian, x: &[f64], v: &[f64], out: &mut [f64]) {
        match jac {
            Jacobian::Dense { j, .. } => {
                let jv = j * DVector::from_column_slice(v);
                out.copy_from_slice(jv.as_slice());
            }
            Jacobian::MatrixFree => problem.jvp(x, v, out),
        }
    }

    /// `JᵀJ·v` into `out` (length n).
    fn jtjv(
        &self,
        problem: &mut dyn LeastSquares,
        jac: &Jacobian,
        x: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) {
        match jac {
            Jacobian::Dense { jtj, .. } => {
                let w = jtj * DVector::from_column_slice(v);
                out.copy_from_slice(w.as_slice());
            }
            Jacobian::MatrixFree => {
                let mut u = vec![0.0; self.m];
                problem.jvp(x, v, &mut u);
                problem.vjp(x, &u, out);
            }
        }
    }

    /// λ̂ ≈ λ_max(JᵀJ) by 10 power iterations from g.
    fn largest_eigenvalue(
        &self,
        problem: &mut dyn LeastSquares,
        jac: &Jacobian,
        x: &[f64],
        g: &[f64],
    ) -> f64 {
        let norm = norm2(g);
        let mut v: Vec<f64> = g.iter().map(|gi| gi / norm).collect();
        let mut w = vec![0.0; self.n];
        let mut lambda = 0.0;
        for _ in 0..10 {
            self.jtjv(problem, jac, x, &v, &mut w);
            lambda = norm2(&w);
            if !(lambda > 0.0 && lambda.is_finite()) {
                break;
            }
            for (vi, wi) in v.iter_mut().zip(&w) {
                *vi = wi / lambda;
            }
        }
        lambda
    }

    /// Solves `(JᵀJ + μI)·p = −g` into `p`.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &self,
        problem: &mut dyn LeastSquares,
        jac: &Jacobian,
        x: &[f64],
        r: &[f64],
        g: &[f64],
        mu: f64,
        p: &mut [f64],
    ) {
        match jac {
            Jacobian::Dense { jtj, .. } => {
                let mut a = jtj.clone();
                for i in 0..self.n {
                    a[(i, i)] += mu;
                }
                let b = -DVector::from_column_slice(g);
                let sol = match a.clone().cholesky() {
                    Some(chol) => chol.solve(&b),
                    None => {
                        let svd = a.svd(true, true);
                        let cutoff = self.n as f64 * f64::EPSILON * svd.singular_values.max();
                        svd.solve(&b, cutoff)
                            .expect("SVD with both factors computed")
                    }
                };
                p.copy_from_slice(sol.as_slice());
            }
            Jacobian::MatrixFree => self.cgls(problem, x, r, g, mu, p),
        }
    }

    /// CGLS for `min ‖J·p + r‖² + μ‖p‖²` from p = 0; stops when the normal-equation residual
    /// `q = −(Jᵀ(J·p + r) + μp)` has `‖q‖ ≤ cg_rtol·‖g‖`.
    #[allow(clippy::too_many_arguments)]
    fn cgls(
        &self,
        problem: &mut dyn LeastSquares,
        x: &[f64],
        r: &[f64],
        g: &[f64],
        mu: f64,
        p: &mut [f64],
    ) {
        p.fill(0.0);
        // s = −r − J·p (the data residual of the linear problem); q = Jᵀs − μp.
        let mut s: Vec<f64> = r.iter().map(|ri| -ri).collect();
        let mut q: Vec<f64> = g.iter().map(|gi| -gi).collect();
        let mut d = q.clone();
        let mut u = vec![0.0; self.m];
        let mut gamma = dot(&q, &q);
        let target = self.options.cg_rtol * gamma.sqrt();
        let max_iterations = self.options.cg_max_iterations.unwrap_or(self.n);
        for _ in 0..max_iterations {
            problem.jvp(x, &d, &mut u);
            let delta = dot(&u, &u) + mu * dot(&d, &d);
            if delta.is_nan() || delta <= 0.0 {
                break;
            }
            let alpha = gamma / delta;
            axpy(alpha, &d, p);
            axpy(-alpha, &u, &mut s);
            problem.vjp(x, &s, &mut q);
            axpy(-mu, p, &mut q);
            let gamma_new = dot(&q, &q);
            if gamma_new.sqrt() <= target {
                break;
            }
            let beta = gamma_new / gamma;
            for (di, qi) in d.iter_mut().zip(&q) {
                *di = qi + beta * *di;
            }
            gamma = gamma_new;
        }
    }
}

/// `‖Δx‖₂ ≤ xtol·(xtol + ‖x‖₂)`.
fn small_step(xtol: f64, step: f64, x: &[f64]) -> bool {
    step <= xtol * (xtol + norm2(x))
}

impl LeastSquaresMinimizer for GaussNewton {
    fn name(&self) -> &'static str {
        "gauss-newton"
    }

    fn minimize(
        &self,
        problem: &mut dyn LeastSquares,
        x0: &[f64],
        observer: &mut dyn Observer,
    ) -> Report {
        let (m, n) = problem.dims();
        assert_len("GaussNewton::minimize", "x0", x0.len(), n);
        let mut normal = Normal::new(&self.options, m, n);
        let mut obj = LeastSquaresObjective::new(problem);
        Run::least_squares(&self.options.stop, observer).execute(|run| {
            run.begin(x0, |x, g| obj.eval(x, Some(g)))?;
            let mut r = obj.last_residual().to_vec();
            let mut p = vec![0.0; n];
            let mut work = LineSearchWork::new(n);
            loop {
                let jac = normal.linearize(obj.problem_mut(), &run.x);
                normal.solve(obj.problem_mut(), &jac, &run.x, &r, &run.g, 0.0, &mut p);
                let mut slope0 = dot(&run.g, &p);
                if !(slope0 < 0.0 && slope0.is_finite()) {
                    for (pi, gi) in p.iter_mut().zip(&run.g) {
                        *pi = -gi;
                    }
                    slope0 = -dot(&run.g, &run.g);
                }
                let step = match run.line_search(
                    &mut obj,
                    &p,
                    slope0,
                    1.0,
                    &self.line_search,
                    &mut work,
                )? {
                    Ok(step) => step,
                    Err(failure) => return Break(failure.stop_reason()),
                };
                let step_length = step.alpha * norm2(&p);
                r.copy_from_slice(obj.last_residual());
                let converged = small_step(self.options.xtol, step_length, &work.x);
                run.accept(&work.x, step.value, &work.g, step_length, converged)?;
            }
        })
    }
}

impl LeastSquaresMinimizer for LevenbergMarquardt {
    fn name(&self) -> &'static str {
        "levenberg-marquardt"
    }

    fn minimize(
        &self,
        problem: &mut dyn LeastSquares,
        x0: &[f64],
        observer: &mut dyn Observer,
    ) -> Report {
        let (m, n) = problem.dims();
        assert_len("LevenbergMarquardt::minimize", "x0", x0.len(), n);
        let mut normal = Normal::new(&self.options, m, n);
        let mut r = vec![0.0; m];
        Run::least_squares(&self.options.stop, observer).execute(|run| {
            run.begin(x0, |x, g| {
                problem.residual(x, &mut r);
                let f = 0.5 * dot(&r, &r);
                if f.is_finite() {
                    problem.vjp(x, &r, g);
                }
                f
            })?;
            let mut jac = normal.linearize(problem, &run.x);
            let mut mu = self.tau * normal.largest_eigenvalue(problem, &jac, &run.x, &run.g);
            let mut nu = 2.0;
            let mut p = vec![0.0; n];
            let mut jp = vec![0.0; m];
            let mut x_new = vec![0.0; n];
            let mut r_new = vec![0.0; m];
            let mut g_new = vec![0.0; n];
            loop {
                normal.solve(problem, &jac, &run.x, &r, &run.g, mu, &mut p);
                if !all_finite(&p) {
                    return Break(StopReason::NonFinite);
                }
                let step_length = norm2(&p);
                if small_step(self.options.xtol, step_length, &run.x) {
                    return Break(StopReason::StepTolerance);
                }
                for ((xn, xi), pi) in x_new.iter_mut().zip(&run.x).zip(&p) {
                    *xn = xi + pi;
                }
                problem.residual(&x_new, &mut r_new);
                run.budget.count(1);
                let f_new = 0.5 * dot(&r_new, &r_new);
                Normal::jv(problem, &jac, &run.x, &p, &mut jp);
                let predicted = -dot(&run.g, &p) - 0.5 * dot(&jp, &jp);
                let rho = if f_new.is_finite() && predicted > 0.0 {
                    (run.value - f_new) / predicted
                } else {
                    f64::NEG_INFINITY
                };
                if rho > 0.0 {
                    std::mem::swap(&mut r, &mut r_new);
                    problem.vjp(&x_new, &r, &mut g_new);
                    run.accept(&x_new, f_new, &g_new, step_length, false)?;
                    mu *= (1.0 / 3.0_f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    jac = normal.linearize(problem, &run.x);
                } else {
                    mu *= nu;
                    nu *= 2.0;
                    run.budget.check()?;
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r(x) = A·x − b with a fixed 3×2 A: GN must solve it in one step.
    struct Linear;

    const A: [[f64; 2]; 3] = [[1.0, 2.0], [3.0, 4.0], [5.0, 7.0]];
    const B: [f64; 3] = [1.0, 0.0, 2.0];

    impl LeastSquares for Linear {
        fn dims(&self) -> (usize, usize) {
            (3, 2)
        }
        fn residual(&mut self, x: &[f64], r: &mut [f64]) {
            for i in 0..3 {
                r[i] = A[i][0] * x[0] + A[i][1] * x[1] - B[i];
            }
        }
        fn jvp(&mut self, _: &[f64], v: &[f64], jv: &mut [f64]) {
            for i in 0..3 {
                jv[i] = A[i][0] * v[0] + A[i][1] * v[1];
            }
        }
        fn vjp(&mut self, _: &[f64], w: &[f64], jtw: &mut [f64]) {
            for j in 0..2 {
                jtw[j] = (0..3).map(|i| A[i][j] * w[i]).sum();
            }
        }
    }

    #[test]
    fn dense_and_cgls_solve_the_same_normal_equations() {
        let x = [0.3, -0.2];
        let mut r = [0.0; 3];
        let mut g = [0.0; 2];
        Linear.residual(&x, &mut r);
        Linear.vjp(&x, &r, &mut g);
        for mu in [0.0, 0.5] {
            let mut sols = Vec::new();
            for solver in [LinearSolver::Dense, LinearSolver::MatrixFree] {
                let options = LeastSquaresOptions {
                    linear_solver: solver,
                    ..Default::default()
                };
                let mut normal = Normal::new(&options, 3, 2);
                let jac = normal.linearize(&mut Linear, &x);
                let mut p = [0.0; 2];
                normal.solve(&mut Linear, &jac, &x, &r, &g, mu, &mut p);
                // (JᵀJ + μI)p + g = 0
                let mut jtjp = [0.0; 2];
                normal.jtjv(&mut Linear, &jac, &x, &p, &mut jtjp);
                for i in 0..2 {
                    assert!((jtjp[i] + mu * p[i] + g[i]).abs() < 1e-10);
                }
                sols.push(p);
            }
            assert!((sols[0][0] - sols[1][0]).abs() < 1e-10);
            assert!((sols[0][1] - sols[1][1]).abs() < 1e-10);
        }
    }

    #[test]
    fn power_iteration_bounds_the_diagonal() {
        let x = [0.0, 0.0];
        let options = LeastSquaresOptions::default();
        let mut normal = Normal::new(&options, 3, 2);
        let jac = normal.linearize(&mut Linear, &x);
        let lambda = normal.largest_eigenvalue(&mut Linear, &jac, &x, &[1.0, 1.0]);
        // JᵀJ = [[35, 49], [49, 69]]: λ_max = 52 + √(17² + 49²).
        let exact = 52.0 + (17.0_f64.powi(2) + 49.0_f64.powi(2)).sqrt();
        assert!((lambda - exact).abs() < 1e-9 * exact);
    }

    #[test]
    fn gauss_newton_solves_a_linear_problem_in_one_step() {
        let report =
            GaussNewton::default().minimize(&mut Linear, &[0.0, 0.0], &mut crate::NoObserver);
        assert_eq!(report.iterations, 1);
        assert_eq!(report.stop_reason, StopReason::GradientTolerance);
        assert!(report.gradient_norm < 1e-12);
    }
}
