//! Sparse Newton: a line-search Newton method on an exact sparse Hessian, factorised by sparse
//! Cholesky with a Levenberg shift where it is not positive definite (Nocedal & Wright,
//! *Numerical Optimization*, 2nd ed., §3.4, Newton's method with Hessian modification).
//!
//! Each iteration at `x` with `g = ∇f(x)` and `H = ∇²f(x)` on the objective's fixed pattern
//! ([`HessianObjective`]):
//! - factorise `H + μD`, `D = diag(|H_ii|)`, with the smallest `μ` of `0, 10⁻¹⁰, 10⁻⁸, …, 10²`
//!   that has a Cholesky factorisation ([`SymmetricPattern::factor`]), trying first the shift
//!   one step below the previous iterate's (each failed attempt costs a numeric factorisation;
//!   away from a minimiser the shift changes little between iterates);
//! - `d = −(H + μD)⁻¹g`; unless d is finite and `gᵀd < −ε‖g‖₂‖d‖₂` (ε = 10⁻¹², a descent
//!   direction not orthogonal to −g in rounding), refactorise with the next larger `μ`;
//! - strong-Wolfe line search along d from α = 1 ([`crate::line_search`]), so that near a
//!   minimiser with positive definite Hessian the full Newton step is taken and convergence is
//!   quadratic. A failed line search is retried with the next larger `μ`, which turns d towards
//!   `−D⁻¹g` and shortens it.
//!
//! Stops: the [`StopCriteria`](crate::StopCriteria) tests after every accepted step, as the other
//! minimisers; `SingularSystem` when no shift up to 10² gives a descent direction; after a failed
//! line search with the largest shift, `NonFinite` if it met non-finite values, else
//! `LineSearchFailed`; `NonFinite` when the Hessian is unavailable at x
//! ([`HessianObjective::hessian_values`] returns false) or not finite. The report holds the last
//! accepted iterate.
//!
//! Counting: `Report::evaluations` (and `stop.max_evaluations`) counts calls of
//! [`Objective::eval`]; Hessian evaluations (one per iteration) and factorisations (one per
//! attempted shift) are not counted. `options.memory` is not used; bounds are rejected.

use std::ops::ControlFlow::Break;

use crate::line_search::{Failure, LineSearchWork};
use crate::minimizer::{MinimizerError, reject_bounds};
use crate::objective::{Objective, assert_len};
use crate::observer::Observer;
use crate::options::MinimizerOptions;
use crate::report::{Report, StopReason};
use crate::run::Run;
use crate::sparse::{SparseError, SymmetricPattern};
use crate::vector::{all_finite, dot, norm2};

/// ε of the descent test `gᵀd < −ε‖g‖₂‖d‖₂`.
const DESCENT: f64 = 1e-12;
/// Above this previous shift the next iterate starts one shift lower; at or below it, with
/// the plain factorisation.
const SHIFT_WARM_START_MIN: f64 = 1e-10;

/// An objective with an exact sparse Hessian on a fixed lower-triangle pattern.
pub trait HessianObjective: Objective {
    /// The pattern of `∇²f`: lower-triangle entries with every diagonal, of dimension
    /// [`Objective::dim`].
    fn hessian_pattern(&self) -> &SymmetricPattern;

    /// ∇²f(x) values in the order of the pattern's entries (length `pattern.entries()`, repeats
    /// summed); false if unavailable at x.
    fn hessian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool;
}

/// Line-search Newton minimiser on a sparse Hessian (see the module documentation).
///
/// Not in [`crate::minimizer_by_name`]: it needs a [`HessianObjective`], not a plain
/// [`Objective`].
#[derive(Debug, Clone, Default)]
pub struct SparseNewton {
    options: MinimizerOptions,
}

impl SparseNewton {
    /// Validates `options` (bounds are rejected).
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        reject_bounds("sparse-newton", &options)?;
        Ok(Self { options })
    }

    /// The options.
    pub fn options(&self) -> &MinimizerOptions {
        &self.options
    }

    /// Minimises `f` from `x0`, calling `observer` once per iteration (and at x0).
    ///
    /// # Panics
    /// If `x0.len()` or the Hessian pattern's dimension differs from `f.dim()`.
    pub fn minimize<F: HessianObjective>(
        &self,
        f: &mut F,
        x0: &[f64],
        observer: &mut dyn Observer,
    ) -> Report {
        let line_search = &self.options.line_search;
        let n = f.dim();
        assert_len("SparseNewton::minimize", "x0", x0.len(), n);
        assert_len(
            "SparseNewton::minimize",
            "the Hessian pattern",
            f.hessian_pattern().dim(),
            n,
        );
        Run::new(&self.options.stop, observer).execute(|run| {
            run.begin(x0, |x, g| f.eval(x, Some(g)))?;
            let mut hessian = vec![0.0; f.hessian_pattern().entries()];
            let mut d = vec![0.0; n];
            let mut work = LineSearchWork::new(n);
            let mut last_shift = 0.0;
            loop {
                if !f.hessian_values(&run.x, &mut hessian) || !all_finite(&hessian) {
                    return Break(StopReason::NonFinite);
                }
                // The shift of the last attempt at this iterate, and its line-search failure.
                let mut above = (last_shift > SHIFT_WARM_START_MIN).then_some(last_shift / 1e3);
                let mut failed: Option<Failure> = None;
                let step = loop {
                    let shift =
                        match direction(f.hessian_pattern(), &hessian, above, &run.g, &mut d) {
                            Ok(shift) => shift,
                            Err(reason) => {
                                return Break(
                                    failed.map_or(reason, |failure| failure.stop_reason()),
                                );
                            }
                        };
                    let slope0 = dot(&run.g, &d);
                    match run.line_search(f, &d, slope0, 1.0, line_search, &mut work)? {
                        Ok(step) => {
                            last_shift = shift;
                            break step;
                        }
                        Err(failure) => {
                            above = Some(shift);
                            failed = Some(failure);
                        }
                    }
                };
                run.accept(&work.x, step.value, &work.g, step.alpha * norm2(&d), false)?;
            }
        })
    }
}

/// Writes the Newton direction `d = −(H + μD)⁻¹g` for the smallest shift `μ` (above `above`
/// when given) whose factorisation exists and gives a descent direction, and returns `μ`;
/// `SingularSystem` when no shift up to the largest does.
fn direction(
    pattern: &SymmetricPattern,
    hessian: &[f64],
    mut above: Option<f64>,
    g: &[f64],
    d: &mut [f64],
) -> Result<f64, StopReason> {
    loop {
        let factor = match above {
            None => pattern.factor(hessian),
            Some(shift) => pattern.factor_shift_above(hessian, shift),
        };
        let factor = match factor {
            Ok(factor) => factor,
            Err(SparseError::NonFinite { .. }) => return Err(StopReason::NonFinite),
            Err(_) => return Err(StopReason::SingularSystem),
        };
        for (di, gi) in d.iter_mut().zip(g) {
            *di = -gi;
        }
        factor.solve_in_place(d);
        // false for a non-finite d
        if dot(g, d) < -DESCENT * norm2(g) * norm2(d) {
            return Ok(factor.shift());
        }
        above = Some(factor.shift());
    }
}
