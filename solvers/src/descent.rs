//! The line-search descent loop shared by L-BFGS and gradient descent; they differ only in their
//! [`DirectionRule`].
//!
//! Each iteration: d = rule's direction (must satisfy ∇fᵀd < 0, else the rule is reset to
//! steepest descent), strong-Wolfe search along d, accept, test the [`StopCriteria`].
//! On a line-search failure the rule is reset and the iteration retried from the same point;
//! a failure right after a reset ends the solve (`NonFinite` if the search met non-finite values,
//! else `LineSearchFailed`), keeping the last accepted iterate.
//!
//! [`StopCriteria`]: crate::options::StopCriteria

use std::time::Instant;

use crate::line_search::{FailureKind, LineSearchWork, strong_wolfe};
use crate::objective::{Objective, assert_len};
use crate::observer::{IterRecord, Observer};
use crate::options::{LineSearchOptions, StopCriteria, relative_decrease};
use crate::report::{Report, StopReason};
use crate::vector::{all_finite, dot, norm_inf, norm2};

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
    let start = Instant::now();
    let n = obj.dim();
    assert_len(name, "x0", x0.len(), n);
    let mut x = x0.to_vec();
    let mut g = vec![0.0; n];
    let mut f = obj.eval(&x, Some(&mut g));
    let mut evaluations = 1;
    let mut iterations = 0;
    let mut gnorm = norm_inf(&g);
    let report = |stop_reason, iterations, evaluations, value, gradient_norm, x: Vec<f64>| Report {
        stop_reason,
        iterations,
        evaluations,
        value,
        gradient_norm,
        seconds: start.elapsed().as_secs_f64(),
        x,
    };
    if !f.is_finite() || !all_finite(&g) {
        return report(StopReason::NonFinite, 0, evaluations, f, gnorm, x);
    }
    let control = observer.observe(&IterRecord {
        iteration: 0,
        value: f,
        gradient_norm: gnorm,
        step_length: 0.0,
        evaluations,
        seconds: start.elapsed().as_secs_f64(),
    });
    if let Some(reason) = stop.test(None, gnorm, false, control, iterations, evaluations) {
        return report(reason, iterations, evaluations, f, gnorm, x);
    }

    let mut d = vec![0.0; n];
    let mut s = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut work = LineSearchWork::new(n);
    loop {
        let mut alpha0 = rule.direction(&g, &mut d, &mut |r, z| obj.precondition(&x, r, z));
        let mut slope0 = dot(&g, &d);
        if !(slope0 < 0.0 && slope0.is_finite() && alpha0 > 0.0 && alpha0.is_finite()) {
            rule.reset();
            alpha0 = rule.direction(&g, &mut d, &mut |_, _| false);
            slope0 = dot(&g, &d);
        }
        let budget = line_search
            .max_evaluations
            .min(stop.max_evaluations - evaluations);
        match strong_wolfe(
            obj,
            &x,
            f,
            &d,
            slope0,
            alpha0,
            budget,
            line_search,
            &mut work,
        ) {
            Ok(step) => {
                evaluations += step.evaluations;
                for i in 0..n {
                    s[i] = work.x[i] - x[i];
                    y[i] = work.g[i] - g[i];
                }
                rule.accepted(&AcceptedStep {
                    s: &s,
                    y: &y,
                    alpha: step.alpha,
                    slope0,
                });
                std::mem::swap(&mut x, &mut work.x);
                std::mem::swap(&mut g, &mut work.g);
                let f_prev = f;
                f = step.value;
                gnorm = norm_inf(&g);
                iterations += 1;
                let control = observer.observe(&IterRecord {
                    iteration: iterations,
                    value: f,
                    gradient_norm: gnorm,
                    step_length: norm2(&s),
                    evaluations,
                    seconds: start.elapsed().as_secs_f64(),
                });
                let decrease = relative_decrease(f_prev, f);
                if let Some(reason) = stop.test(
                    Some(decrease),
                    gnorm,
                    false,
                    control,
                    iterations,
                    evaluations,
                ) {
                    return report(reason, iterations, evaluations, f, gnorm, x);
                }
            }
            Err(failure) => {
                evaluations += failure.evaluations;
                let reason = if failure.kind == FailureKind::MaxEvaluations
                    && evaluations >= stop.max_evaluations
                {
                    StopReason::MaxEvaluations
                } else if rule.reset() {
                    continue;
                } else if failure.saw_non_finite {
                    StopReason::NonFinite
                } else {
                    StopReason::LineSearchFailed
                };
                return report(reason, iterations, evaluations, f, gnorm, x);
            }
        }
    }
}
