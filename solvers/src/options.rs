//! Options with validated defaults.
//!
//! Defaults follow scipy where scipy has an equivalent: L-BFGS-B's `m = 10`, `pgtol = 1e-5`,
//! `factr = 1e7` (so `ftol = factr·ε ≈ 2.2e-9`), `maxls = 20`, `maxiter = maxfun = 15000`; and
//! `least_squares`' `ftol = xtol = gtol = 1e-8`.

use crate::observer::Control;
use crate::report::StopReason;
use crate::vector::max_abs;

/// An option outside its valid range; names the field (with its path, e.g. `stop.gtol`), the value
/// and the requirement.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid option `{field}` = {value}: must be {requirement}")]
pub struct OptionError {
    /// Field path, e.g. `line_search.c2`.
    pub field: &'static str,
    /// The rejected value, formatted.
    pub value: String,
    /// What the value must satisfy.
    pub requirement: &'static str,
}

fn check(
    ok: bool,
    field: &'static str,
    value: impl std::fmt::Display,
    requirement: &'static str,
) -> Result<(), OptionError> {
    if ok {
        Ok(())
    } else {
        Err(OptionError {
            field,
            value: value.to_string(),
            requirement,
        })
    }
}

/// `factr·ε` for scipy's default `factr = 1e7`: ≈ 2.22e-9.
pub const DEFAULT_FTOL: f64 = 1e7 * f64::EPSILON;

/// When to stop a minimiser.
///
/// Tested after every iteration k → k+1, in this order:
/// 1. `‖P∇f(x_{k+1})‖∞ ≤ gtol` (P projects onto the feasible directions; identity without bounds)
///    → `GradientTolerance`;
/// 2. `(f_k − f_{k+1}) / max(|f_k|, |f_{k+1}|, 1) ≤ ftol` → `RelativeDecrease` (least squares use
///    `(F_k − F_{k+1}) / F_k`, see [`LeastSquaresOptions`]);
/// 3. the step test, least squares only → `StepTolerance`;
/// 4. the observer asked to stop → `UserStop`;
/// 5. `iterations ≥ max_iterations` → `MaxIterations`;
/// 6. no evaluation left (`evaluations ≥ max_evaluations`) → `MaxEvaluations`.
///
/// At `x0` all but the decrease and step tests apply (so `max_iterations = 0` evaluates x0 only).
#[derive(Debug, Clone, PartialEq)]
pub struct StopCriteria {
    /// Tolerance on the infinity norm of the (projected) gradient; scipy's `pgtol`/`gtol`.
    /// Default 1e-5.
    pub gtol: f64,
    /// Tolerance on the relative decrease of f; equals scipy's `factr·ε`. Default ≈ 2.22e-9.
    pub ftol: f64,
    /// Maximum number of iterations (accepted steps). Default 15000. Zero evaluates `x0` only.
    pub max_iterations: usize,
    /// Maximum number of objective evaluations (each computes f and, where needed, ∇f).
    /// Default 15000; must be ≥ 1.
    pub max_evaluations: usize,
}

impl Default for StopCriteria {
    fn default() -> Self {
        Self {
            gtol: 1e-5,
            ftol: DEFAULT_FTOL,
            max_iterations: 15_000,
            max_evaluations: 15_000,
        }
    }
}

impl StopCriteria {
    /// Checks ranges: tolerances finite and ≥ 0, `max_evaluations ≥ 1`.
    pub fn validate(&self) -> Result<(), OptionError> {
        check(
            self.gtol.is_finite() && self.gtol >= 0.0,
            "stop.gtol",
            self.gtol,
            "finite and >= 0",
        )?;
        check(
            self.ftol.is_finite() && self.ftol >= 0.0,
            "stop.ftol",
            self.ftol,
            "finite and >= 0",
        )?;
        check(
            self.max_evaluations >= 1,
            "stop.max_evaluations",
            self.max_evaluations,
            ">= 1",
        )
    }

    /// Applies the tests after an accepted step (at `x0`: `decrease = None`). `decrease` is the
    /// caller's relative decrease ([`relative_decrease`] for minimisers, `ΔF/F` for least
    /// squares); `step_converged` its step test, checked after the decrease test.
    pub(crate) fn test(
        &self,
        decrease: Option<f64>,
        gradient_norm: f64,
        step_converged: bool,
        control: Control,
        iterations: usize,
        evaluations: usize,
    ) -> Option<StopReason> {
        if gradient_norm <= self.gtol {
            return Some(StopReason::GradientTolerance);
        }
        if decrease.is_some_and(|d| d <= self.ftol) {
            return Some(StopReason::RelativeDecrease);
        }
        if step_converged {
            return Some(StopReason::StepTolerance);
        }
        if control == Control::Stop {
            return Some(StopReason::UserStop);
        }
        if iterations >= self.max_iterations {
            return Some(StopReason::MaxIterations);
        }
        if evaluations >= self.max_evaluations {
            return Some(StopReason::MaxEvaluations);
        }
        None
    }
}

/// `(f_k − f_{k+1}) / max(|f_k|, |f_{k+1}|, 1)`, the quantity L-BFGS-B compares with `factr·ε`.
pub(crate) fn relative_decrease(f_prev: f64, f: f64) -> f64 {
    (f_prev - f) / f_prev.abs().max(f.abs()).max(1.0)
}

/// Strong-Wolfe line search parameters: accept α when
/// `φ(α) ≤ φ(0) + c1·α·φ'(0)` and `|φ'(α)| ≤ c2·|φ'(0)|`, with `φ(α) = f(x + α·d)`.
#[derive(Debug, Clone, PartialEq)]
pub struct LineSearchOptions {
    /// Sufficient-decrease (Armijo) constant, `0 < c1 < c2`. Default 1e-4.
    pub c1: f64,
    /// Curvature constant, `c1 < c2 < 1`. Default 0.9 (right for quasi-Newton; 0.1 suits CG).
    pub c2: f64,
    /// Maximum evaluations per line search (scipy's `maxls`). Default 20.
    pub max_evaluations: usize,
    /// Hager–Zhang's approximate Wolfe test: a trial whose value is within `flat·|φ(0)|` of
    /// `φ(0)` (where differences of f are at rounding level and the sufficient-decrease test
    /// cannot decide) is accepted on the curvature condition alone. Default 1e-11; 0 turns it
    /// off. Values may then rise by at most this fraction in one step.
    pub flat: f64,
}

impl Default for LineSearchOptions {
    fn default() -> Self {
        Self {
            c1: 1e-4,
            c2: 0.9,
            max_evaluations: 20,
            flat: 1e-11,
        }
    }
}

impl LineSearchOptions {
    /// Checks `0 < c1 < c2 < 1` and `max_evaluations ≥ 1`.
    pub fn validate(&self) -> Result<(), OptionError> {
        check(
            self.c1 > 0.0 && self.c1 < 1.0,
            "line_search.c1",
            self.c1,
            "in (0, 1)",
        )?;
        check(
            self.c2 > self.c1 && self.c2 < 1.0,
            "line_search.c2",
            self.c2,
            "in (c1, 1)",
        )?;
        check(
            (0.0..1e-3).contains(&self.flat),
            "line_search.flat",
            self.flat,
            "in [0, 1e-3)",
        )?;
        check(
            self.max_evaluations >= 1,
            "line_search.max_evaluations",
            self.max_evaluations,
            ">= 1",
        )
    }
}

/// Box constraints `lower ≤ x ≤ upper`; ±∞ marks an unbounded side.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Bounds {
    /// Bounds from per-variable lower and upper limits (use `f64::NEG_INFINITY` / `f64::INFINITY`
    /// for none). Rejects NaN, `lower > upper`, `lower = +∞`, `upper = −∞` and unequal lengths.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, OptionError> {
        check(
            lower.len() == upper.len(),
            "bounds",
            format!("{} lower / {} upper", lower.len(), upper.len()),
            "lower and upper of equal length",
        )?;
        for (l, u) in lower.iter().zip(&upper) {
            check(
                !l.is_nan() && *l != f64::INFINITY,
                "bounds.lower",
                l,
                "a number below +inf",
            )?;
            check(
                !u.is_nan() && *u != f64::NEG_INFINITY,
                "bounds.upper",
                u,
                "a number above -inf",
            )?;
            check(l <= u, "bounds", format!("[{l}, {u}]"), "lower <= upper")?;
        }
        Ok(Self { lower, upper })
    }

    /// The same interval `[lower, upper]` for all `n` variables.
    pub fn uniform(n: usize, lower: f64, upper: f64) -> Result<Self, OptionError> {
        Self::new(vec![lower; n], vec![upper; n])
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.lower.len()
    }

    /// True for zero variables.
    pub fn is_empty(&self) -> bool {
        self.lower.is_empty()
    }

    /// Lower limits.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper limits.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// `‖P(x − ∇f) − x‖∞` with P the projection onto the box: the first-order (KKT) measure that
    /// L-BFGS-B compares with `pgtol`. Component i is gᵢ clipped to `[xᵢ − uᵢ, xᵢ − lᵢ]`;
    /// NaN if any gᵢ is NaN.
    pub fn projected_gradient_norm(&self, x: &[f64], g: &[f64]) -> f64 {
        max_abs(x.iter().zip(g).zip(self.lower.iter().zip(&self.upper)).map(
            |((&xi, &gi), (&l, &u))| {
                if gi.is_nan() {
                    gi
                } else if gi < 0.0 {
                    gi.max(xi - u)
                } else {
                    gi.min(xi - l)
                }
            },
        ))
    }
}

/// Options shared by the first-order minimisers ([`crate::Minimizer`]); each uses the fields
/// that apply to it, so a caller can swap algorithms by name with one options value.
#[derive(Debug, Clone, PartialEq)]
pub struct MinimizerOptions {
    /// L-BFGS memory m, the number of stored (s, y) pairs; default 10 (scipy's). Unused by
    /// gradient descent and CG.
    pub memory: usize,
    /// Stopping criteria.
    pub stop: StopCriteria,
    /// Line search. L-BFGS-B ignores it: its C core fixes c1 = 1e-3, c2 = 0.9, 20 evaluations.
    pub line_search: LineSearchOptions,
    /// Box constraints; only L-BFGS-B accepts them (the others reject `Some`).
    pub bounds: Option<Bounds>,
}

impl Default for MinimizerOptions {
    fn default() -> Self {
        Self {
            memory: 10,
            stop: StopCriteria::default(),
            line_search: LineSearchOptions::default(),
            bounds: None,
        }
    }
}

impl MinimizerOptions {
    /// Validates every field.
    pub fn validate(&self) -> Result<(), OptionError> {
        check(self.memory >= 1, "memory", self.memory, ">= 1")?;
        self.stop.validate()?;
        self.line_search.validate()
    }
}

/// How Gauss–Newton and Levenberg–Marquardt solve `(JᵀJ + μI)·p = −Jᵀr`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// `Dense` when n ≤ [`LeastSquaresOptions::dense_max_n`], else `MatrixFree`.
    #[default]
    Auto,
    /// Form J (from `jacobian`, or column by column from n `jvp`s), then JᵀJ + μI, and solve by
    /// Cholesky; if that fails (rank-deficient J with μ = 0) use the SVD minimum-norm solution.
    Dense,
    /// CGLS on the damped least-squares system `min ‖J·p + r‖² + μ‖p‖²` (conjugate gradients on
    /// the normal equations in the numerically stable form), one `jvp` and one `vjp` per iteration.
    MatrixFree,
}

/// Options shared by [`crate::GaussNewton`] and [`crate::LevenbergMarquardt`].
///
/// Tests (F = ½‖r‖², g = Jᵀr): `‖g‖∞ ≤ stop.gtol` → GradientTolerance;
/// `F_k − F_{k+1} ≤ stop.ftol·F_k` → RelativeDecrease (scipy `least_squares`' form: purely
/// relative, so zero-residual problems are not stopped early by a small absolute decrease);
/// `‖Δx‖₂ ≤ xtol·(xtol + ‖x‖₂)` → StepTolerance. An evaluation is one residual evaluation
/// (Jacobian products are not counted).
#[derive(Debug, Clone, PartialEq)]
pub struct LeastSquaresOptions {
    /// Stopping criteria; defaults gtol = ftol = 1e-8 (scipy `least_squares`), 1000 iterations,
    /// 10000 evaluations.
    pub stop: StopCriteria,
    /// Step tolerance (scipy's `xtol`), default 1e-8.
    pub xtol: f64,
    /// Linear solver for the (damped) normal equations.
    pub linear_solver: LinearSolver,
    /// Largest n that `LinearSolver::Auto` solves densely. Default 200.
    pub dense_max_n: usize,
    /// CGLS stops when `‖Jᵀ(J·p + r) + μp‖₂ ≤ cg_rtol·‖Jᵀr‖₂`. Default 1e-10.
    pub cg_rtol: f64,
    /// CGLS iteration cap; `None` means n (exact in exact arithmetic). Must be ≥ 1 when set.
    pub cg_max_iterations: Option<usize>,
}

impl Default for LeastSquaresOptions {
    fn default() -> Self {
        Self {
            stop: StopCriteria {
                gtol: 1e-8,
                ftol: 1e-8,
                max_iterations: 1000,
                max_evaluations: 10_000,
            },
            xtol: 1e-8,
            linear_solver: LinearSolver::Auto,
            dense_max_n: 200,
            cg_rtol: 1e-10,
            cg_max_iterations: None,
        }
    }
}

impl LeastSquaresOptions {
    /// Validates every field.
    pub fn validate(&self) -> Result<(), OptionError> {
        self.stop.validate()?;
        check(
            self.xtol.is_finite() && self.xtol >= 0.0,
            "xtol",
            self.xtol,
            "finite and >= 0",
        )?;
        check(
            self.cg_rtol.is_finite() && self.cg_rtol > 0.0 && self.cg_rtol < 1.0,
            "cg_rtol",
            self.cg_rtol,
            "in (0, 1)",
        )?;
        if let Some(k) = self.cg_max_iterations {
            check(k >= 1, "cg_max_iterations", k, ">= 1")?;
        }
        Ok(())
    }
}
