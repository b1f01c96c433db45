//! The result of a solve: why it stopped, what it cost and where it ended.

use std::fmt;

/// Why a solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// `‖P∇f‖∞ ≤ gtol`.
    GradientTolerance,
    /// `(f_k − f_{k+1}) / max(|f_k|, |f_{k+1}|, 1) ≤ ftol`.
    RelativeDecrease,
    /// `‖Δx‖₂ ≤ xtol·(xtol + ‖x‖₂)` (Gauss–Newton / Levenberg–Marquardt).
    StepTolerance,
    /// The iteration limit was reached.
    MaxIterations,
    /// The evaluation limit was reached.
    MaxEvaluations,
    /// No step satisfying the line-search conditions was found, even along steepest descent.
    LineSearchFailed,
    /// The objective returned non-finite values that the solver could not step around; the
    /// report holds the last finite iterate.
    NonFinite,
    /// The observer asked to stop.
    UserStop,
    /// No diagonal shift up to the largest tried made the Newton system solvable with a descent
    /// direction (sparse Newton); the report holds the last iterate.
    SingularSystem,
}

impl StopReason {
    /// Every reason, in declaration order.
    pub const ALL: [StopReason; 9] = [
        StopReason::GradientTolerance,
        StopReason::RelativeDecrease,
        StopReason::StepTolerance,
        StopReason::MaxIterations,
        StopReason::MaxEvaluations,
        StopReason::LineSearchFailed,
        StopReason::NonFinite,
        StopReason::UserStop,
        StopReason::SingularSystem,
    ];

    /// Stable snake_case name for machine-readable output (JSON reports).
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::GradientTolerance => "gradient_tolerance",
            StopReason::RelativeDecrease => "relative_decrease",
            StopReason::StepTolerance => "step_tolerance",
            StopReason::MaxIterations => "max_iterations",
            StopReason::MaxEvaluations => "max_evaluations",
            StopReason::LineSearchFailed => "line_search_failed",
            StopReason::NonFinite => "non_finite",
            StopReason::UserStop => "user_stop",
            StopReason::SingularSystem => "singular_system",
        }
    }

    /// True for the three convergence tests (gradient, decrease, step).
    pub fn is_converged(self) -> bool {
        matches!(
            self,
            StopReason::GradientTolerance
                | StopReason::RelativeDecrease
                | StopReason::StepTolerance
        )
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            StopReason::GradientTolerance => "converged: gradient norm below tolerance",
            StopReason::RelativeDecrease => "converged: relative decrease of f below tolerance",
            StopReason::StepTolerance => "converged: step below tolerance",
            StopReason::MaxIterations => "stopped: maximum number of iterations reached",
            StopReason::MaxEvaluations => "stopped: maximum number of evaluations reached",
            StopReason::LineSearchFailed => "failed: line search found no acceptable step",
            StopReason::NonFinite => "failed: objective returned a non-finite value",
            StopReason::UserStop => "stopped by the observer",
            StopReason::SingularSystem => {
                "failed: singular or indefinite Hessian, no shift gave a descent direction"
            }
        })
    }
}

/// Outcome of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Why the solver stopped.
    pub stop_reason: StopReason,
    /// Accepted steps.
    pub iterations: usize,
    /// Objective (or residual) evaluations, including rejected trial points.
    pub evaluations: usize,
    /// f at `x` (for least squares ½‖r‖²).
    pub value: f64,
    /// `‖P∇f(x)‖∞` at `x` (projected for bound-constrained solves).
    pub gradient_norm: f64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Final iterate: the last accepted, finite one.
    pub x: Vec<f64>,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} after {} iterations, {} evaluations, {:.3} s: f = {:.6e}, |g|inf = {:.3e}",
            self.stop_reason,
            self.iterations,
            self.evaluations,
            self.seconds,
            self.value,
            self.gradient_norm
        )
    }
}
