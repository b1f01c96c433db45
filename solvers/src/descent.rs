//! The line-search descent loop shared by L-BFGS and gradient descent; they differ only in their
//! [`DirectionRule`].
//!
//! Each iteration: d = rule's direction (must satisfy ∇fᵀd < 0, else the rule is reset to
//! steepest descent), strong-Wolfe search along d, accept (the [`Run`] observes and tests the
//! [`StopCriteria`]).
//! On a line-search failure the rule is reset and the iteration retried from the same point;
//! a failure right after a reset ends the solve (`NonFinite` if the search met non-finite values,
//! else `LineSearchFailed`), keeping the last accepted iterate.
//!
//! [`StopCriteria`]: crate::options::StopCriteria

use std::ops::ControlFlow::Break;

use crate::line_search::LineSearchWork;
use crate::objective::{Objective, assert_len};
use crate::observer::Observer;
use crate::options::{LineSearchOptions, StopCriteria};
use crate::report::Report;
use crate::run::Run;
use crate::vector::{dot, norm2};

/// Data of an accepted step handed to [`DirectionRule::accepted`].
pub(crate) struct AcceptedStep<'a> {
    /// `s = x_{k+1} − x_k`.
    pub s: &'a [f64],
    /// `y = ∇f_{k+1} − ∇f_k`.
    pub y: &'a [f64],
    /// Line-search step α.
    pub alpha: f64,
    /// `∇f_kᵀd_k` (negative).
    pub slope0: f64,
}

/// `z = P⁻¹ r` at the current iterate; false without a preconditioner.
pub(crate) type Precondition<'a> = dyn FnMut(&[f64], &mut [f64]) -> bool + 'a;

/// How a descent method picks its direction and first trial step.
pub(crate) trait DirectionRule {
    /// Writes the direction at a point with gradient `g` into `d`; returns the first trial step.
    /// `precondition(r, z)` applies the objective's preconditioner at that point, if it has one
    /// (see [`Objective::precondition`]).
    fn direction(&mut self, g: &[f64], d: &mut [f64], precondition: &mut Precondition<'_>) -> f64;
    /// Learns from an accepted step.
    fn accepted(&mut self, step: &AcceptedStep<'_>);
    /// Forgets what was learned; returns false if already in the initial state.
    fn reset(&mut self) -> bool;
}

/// Runs the descent loop; `name` prefixes panic messages.
pub(crate) fn minimize(
    name: &str,
    rule: &mut dyn DirectionRule,
    obj: &mut dyn Objective,
    x0: &[f64],
    observer: &mut dyn Observer,
    stop: &StopCriteria,
    line_search: &LineSearchOptions,
) -> Report {
    let n = obj.dim();
    assert_len(name, "x0", x0.len(), n);
    Run::new(stop, observer).execute(|run| {
        run.begin(x0, |x, g| obj.eval(x, Some(g)))?;
        let mut d = vec![0.0; n];
        let mut s = vec![0.0; n];
        let mut y = vec![0.0; n];
        let mut work = LineSearchWork::new(n);
        loop {
            let mut alpha0 =
                rule.direction(&run.g, &mut d, &mut |r, z| obj.precondition(&run.x, r, z));
            let mut slope0 = dot(&run.g, &d);
            if !(slope0 < 0.0 && slope0.is_finite() && alpha0 > 0.0 && alpha0.is_finite()) {
                rule.reset();
                alpha0 = rule.direction(&run.g, &mut d, &mut |_, _| false);
                slope0 = dot(&run.g, &d);
            }
            let step = match run.line_search(obj, &d, slope0, alpha0, line_search, &mut work)? {
                Ok(step) => step,
                Err(_) if rule.reset() => continue,
                Err(failure) => return Break(failure.stop_reason()),
            };
            for i in 0..n {
                s[i] = work.x[i] - run.x[i];
                y[i] = work.g[i] - run.g[i];
            }
            rule.accepted(&AcceptedStep {
                s: &s,
                y: &y,
                alpha: step.alpha,
                slope0,
            });
            run.accept(&work.x, step.value, &work.g, norm2(&s), false)?;
        }
    })
}
