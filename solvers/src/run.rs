//! The bookkeeping of a solve, written once for every solver (in the manner of argmin's
//! `Executor`): the current iterate, the counters, the observer, the [`StopCriteria`] tests and
//! the [`Report`]. A solver only computes its steps and its own stops.
//!
//! - [`Run::begin`] evaluates f and ∇f at x0 (one evaluation); [`Run::accept`] takes over a
//!   point the solver has evaluated and accepted. Both then run the same sequence:
//!   1. the point becomes the current iterate, with its gradient norm (`‖∇f‖∞`, or `‖P∇f‖∞`
//!      with bounds);
//!   2. non-finite check: f or ∇f not finite → `NonFinite`, and the step is not counted as an
//!      iteration (the report holds these values: at x0 there is no other point; after x0 only
//!      Levenberg–Marquardt, which computes ∇f after accepting, can get here, as line searches
//!      and trust regions accept finite points only);
//!   3. the iteration is counted (x0 is iteration 0) and the observer sees its [`IterRecord`];
//!   4. the [`StopCriteria`] tests in their documented order, with the relative decrease from
//!      the previous iterate (none at x0) and the caller's step test.
//! - Every other evaluation is counted in [`Run::budget`] (a strong-Wolfe search through
//!   [`Run::line_search`] counts its own), so the report and the observer see them all.
//! - A stop is `Break(reason)`, from these tests or from the solver (a failed line search, a
//!   singular system, …); [`Run::execute`] reports the first one, at the current iterate.
//!
//! [`StopCriteria`]: crate::options::StopCriteria

use std::convert::Infallible;
use std::ops::ControlFlow::{self, Break, Continue};
use std::time::Instant;

use crate::line_search::{Failure, FailureKind, LineSearchWork, Step, strong_wolfe};
use crate::objective::Objective;
use crate::observer::{IterRecord, Observer};
use crate::options::{Bounds, LineSearchOptions, StopCriteria, relative_decrease};
use crate::report::{Report, StopReason};
use crate::vector::{all_finite, norm_inf};

/// Evaluations used against `stop.max_evaluations`.
#[derive(Debug)]
pub(crate) struct Budget {
    used: usize,
    max: usize,
}

impl Budget {
    /// Evaluations so far.
    pub(crate) fn used(&self) -> usize {
        self.used
    }

    /// Evaluations left.
    pub(crate) fn left(&self) -> usize {
        self.max - self.used
    }

    /// Counts `evaluations` made within the budget.
    pub(crate) fn count(&mut self, evaluations: usize) {
        self.used += evaluations;
    }

    /// `Break(MaxEvaluations)` when no evaluation is left.
    pub(crate) fn check(&self) -> ControlFlow<StopReason> {
        if self.used >= self.max {
            Break(StopReason::MaxEvaluations)
        } else {
            Continue(())
        }
    }

    /// Counts the evaluation about to be made, or `Break(MaxEvaluations)` when none is left.
    pub(crate) fn spend(&mut self) -> ControlFlow<StopReason> {
        self.check()?;
        self.used += 1;
        Continue(())
    }
}

/// The state of one solve: see the module documentation for what it guarantees.
pub(crate) struct Run<'a> {
    stop: &'a StopCriteria,
    observer: &'a mut dyn Observer,
    /// Present for bound-constrained solves: the gradient norm is then the projected one.
    bounds: Option<&'a Bounds>,
    /// The relative decrease `(f_prev, f) ↦ …` compared with `stop.ftol`.
    decrease: fn(f64, f64) -> f64,
    start: Instant,
    /// The current iterate (read-only for solvers: [`Run::begin`] and [`Run::accept`] set it).
    pub(crate) x: Vec<f64>,
    /// f at [`x`](Self::x).
    pub(crate) value: f64,
    /// ∇f at [`x`](Self::x).
    pub(crate) g: Vec<f64>,
    gradient_norm: f64,
    iterations: usize,
    /// Every evaluation of the solve.
    pub(crate) budget: Budget,
}

impl<'a> Run<'a> {
    /// A run of a minimiser: decrease `(f_k − f_{k+1}) / max(|f_k|, |f_{k+1}|, 1)`. The clock
    /// starts now.
    pub(crate) fn new(stop: &'a StopCriteria, observer: &'a mut dyn Observer) -> Self {
        Self {
            stop,
            observer,
            bounds: None,
            decrease: relative_decrease,
            start: Instant::now(),
            x: Vec::new(),
            value: f64::NAN,
            g: Vec::new(),
            gradient_norm: f64::NAN,
            iterations: 0,
            budget: Budget {
                used: 0,
                max: stop.max_evaluations,
            },
        }
    }

    /// A run of a least-squares solver (F = ½‖r‖²): decrease `(F_k − F_{k+1}) / F_k`.
    pub(crate) fn least_squares(stop: &'a StopCriteria, observer: &'a mut dyn Observer) -> Self {
        Self {
            decrease: |f_prev, f| (f_prev - f) / f_prev,
            ..Self::new(stop, observer)
        }
    }

    /// Measures the gradient by `‖P∇f‖∞`, projected onto the feasible directions of `bounds`.
    #[cfg(feature = "lbfgsb")]
    pub(crate) fn with_bounds(self, bounds: &'a Bounds) -> Self {
        Self {
            bounds: Some(bounds),
            ..self
        }
    }

    /// Runs `body`, the solver's iterations on this run, and reports its first `Break`.
    pub(crate) fn execute(
        mut self,
        body: impl FnOnce(&mut Self) -> ControlFlow<StopReason, Infallible>,
    ) -> Report {
        let Break(reason) = body(&mut self);
        self.finish(reason)
    }

    /// The report of a run that stopped for `reason`, at the current iterate.
    pub(crate) fn finish(self, reason: StopReason) -> Report {
        Report {
            stop_reason: reason,
            iterations: self.iterations,
            evaluations: self.budget.used(),
            value: self.value,
            gradient_norm: self.gradient_norm,
            seconds: self.start.elapsed().as_secs_f64(),
            x: self.x,
        }
    }

    /// Starts at `x0` with `value = evaluate(x0, g)` (one evaluation; `g` starts zeroed), then
    /// the non-finite check, the observer (iteration 0) and the stop tests.
    pub(crate) fn begin(
        &mut self,
        x0: &[f64],
        evaluate: impl FnOnce(&[f64], &mut [f64]) -> f64,
    ) -> ControlFlow<StopReason> {
        self.x = x0.to_vec();
        self.g = vec![0.0; x0.len()];
        self.budget.count(1);
        let value = evaluate(&self.x, &mut self.g);
        self.arrive(value, None, false)
    }

    /// Moves to the accepted point `x` with f(x) = `value` and ∇f(x) = `g`, a step of Euclidean
    /// length `step_length` from the current iterate; then the non-finite check, the observer
    /// and the stop tests. `step_converged` is the caller's step test (least squares only).
    pub(crate) fn accept(
        &mut self,
        x: &[f64],
        value: f64,
        g: &[f64],
        step_length: f64,
        step_converged: bool,
    ) -> ControlFlow<StopReason> {
        let previous = self.value;
        self.x.copy_from_slice(x);
        self.g.copy_from_slice(g);
        self.arrive(value, Some((previous, step_length)), step_converged)
    }

    /// The checks at a new iterate (x and g set), `from` = (previous value, step length).
    fn arrive(
        &mut self,
        value: f64,
        from: Option<(f64, f64)>,
        step_converged: bool,
    ) -> ControlFlow<StopReason> {
        self.value = value;
        self.gradient_norm = match self.bounds {
            Some(bounds) => bounds.projected_gradient_norm(&self.x, &self.g),
            None => norm_inf(&self.g),
        };
        if !value.is_finite() || !all_finite(&self.g) {
            return Break(StopReason::NonFinite);
        }
        if from.is_some() {
            self.iterations += 1;
        }
        let control = self.observer.observe(&IterRecord {
            iteration: self.iterations,
            value,
            gradient_norm: self.gradient_norm,
            step_length: from.map_or(0.0, |(_, length)| length),
            evaluations: self.budget.used(),
            seconds: self.start.elapsed().as_secs_f64(),
        });
        match self.stop.test(
            from.map(|(previous, _)| (self.decrease)(previous, value)),
            self.gradient_norm,
            step_converged,
            control,
            self.iterations,
            self.budget.used(),
        ) {
            Some(reason) => Break(reason),
            None => Continue(()),
        }
    }

    /// The strong-Wolfe search ([`strong_wolfe`]) along `d` from the current iterate, with
    /// `∇fᵀd = slope0` and first trial `alpha0`, on at most `options.max_evaluations` of the
    /// evaluations left; they are counted. `Break(MaxEvaluations)` when it failed for want of
    /// evaluations and none is left overall; else its outcome (an accepted step is in `work`).
    pub(crate) fn line_search(
        &mut self,
        obj: &mut dyn Objective,
        d: &[f64],
        slope0: f64,
        alpha0: f64,
        options: &LineSearchOptions,
        work: &mut LineSearchWork,
    ) -> ControlFlow<StopReason, Result<Step, Failure>> {
        let budget = options.max_evaluations.min(self.budget.left());
        let result = strong_wolfe(
            obj, &self.x, self.value, d, slope0, alpha0, budget, options, work,
        );
        match result {
            Ok(step) => self.budget.count(step.evaluations),
            Err(failure) => {
                self.budget.count(failure.evaluations);
                if failure.kind == FailureKind::MaxEvaluations {
                    self.budget.check()?;
                }
            }
        }
        Continue(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observer::{Control, FnObserver, History};

    /// f(x) = x², ∇f = 2x.
    fn square(x: &[f64], g: &mut [f64]) -> f64 {
        g[0] = 2.0 * x[0];
        x[0] * x[0]
    }

    #[test]
    fn begin_evaluates_once_and_observes_iteration_zero() {
        let stop = StopCriteria::default();
        let mut history = History::new();
        let mut run = Run::new(&stop, &mut history);
        assert_eq!(run.begin(&[3.0], square), Continue(()));
        assert_eq!((run.x[0], run.value, run.g[0]), (3.0, 9.0, 6.0));
        let report = run.finish(StopReason::UserStop);
        assert_eq!((report.iterations, report.evaluations), (0, 1));
        assert_eq!(
            (report.value, report.gradient_norm, report.x),
            (9.0, 6.0, vec![3.0])
        );
        let r = history.records[0];
        assert_eq!(
            (r.iteration, r.value, r.step_length, r.evaluations),
            (0, 9.0, 0.0, 1)
        );
    }

    #[test]
    fn a_non_finite_start_stops_before_the_observer() {
        let stop = StopCriteria::default();
        let mut history = History::new();
        let report = Run::new(&stop, &mut history).execute(|run| {
            run.begin(&[1.0], |_, g| {
                g[0] = f64::NAN;
                1.0
            })?;
            unreachable!("a NaN gradient stops the run")
        });
        assert_eq!(report.stop_reason, StopReason::NonFinite);
        assert_eq!(
            (report.iterations, report.evaluations, report.value),
            (0, 1, 1.0)
        );
        assert!(history.records.is_empty());
    }

    #[test]
    fn accept_counts_observes_then_tests_in_order() {
        let stop = StopCriteria::default();
        let mut seen = Vec::new();
        // Stops at iteration 2, where the gradient test also holds: that test comes first.
        let mut observer = FnObserver(|r: &IterRecord| {
            seen.push((r.iteration, r.value, r.step_length, r.evaluations));
            if r.iteration == 2 {
                Control::Stop
            } else {
                Control::Continue
            }
        });
        let report = Run::new(&stop, &mut observer).execute(|run| {
            run.begin(&[3.0], square)?;
            run.budget.count(2);
            run.accept(&[1.0], 1.0, &[2.0], 2.0, false)?;
            run.accept(&[0.0], 0.0, &[0.0], 1.0, false)?;
            unreachable!("the gradient test holds at 0")
        });
        assert_eq!(report.stop_reason, StopReason::GradientTolerance);
        assert_eq!(
            (report.iterations, report.evaluations, report.x),
            (2, 3, vec![0.0])
        );
        assert_eq!(seen, [(0, 9.0, 0.0, 1), (1, 1.0, 2.0, 3), (2, 0.0, 1.0, 3)]);
    }

    #[test]
    fn the_decrease_test_precedes_the_step_test() {
        // f: 0.5 → 0.25. Minimisers: 0.25 / max(0.5, 0.25, 1) = 0.25 ≤ ftol; least squares:
        // 0.25 / 0.5 = 0.5 > ftol, so the step test decides.
        let stop = StopCriteria {
            ftol: 0.3,
            ..StopCriteria::default()
        };
        let cases = [
            (false, StopReason::RelativeDecrease),
            (true, StopReason::StepTolerance),
        ];
        for (least_squares, reason) in cases {
            let mut observer = crate::observer::NoObserver;
            let mut run = if least_squares {
                Run::least_squares(&stop, &mut observer)
            } else {
                Run::new(&stop, &mut observer)
            };
            let start = run.begin(&[2.0], |_, g| {
                g[0] = 1.0;
                0.5
            });
            assert_eq!(start, Continue(()));
            assert_eq!(run.accept(&[1.0], 0.25, &[1.0], 1.0, true), Break(reason));
        }
    }

    #[test]
    #[cfg(feature = "lbfgsb")]
    fn bounds_project_the_gradient_norm() {
        let stop = StopCriteria::default();
        let bounds = Bounds::uniform(1, 0.0, 1.0).unwrap();
        let mut observer = crate::observer::NoObserver;
        let mut run = Run::new(&stop, &mut observer).with_bounds(&bounds);
        // At the lower bound a positive gradient points out of the box: optimal.
        assert_eq!(
            run.begin(&[0.0], |_, g| {
                g[0] = 5.0;
                1.0
            }),
            Break(StopReason::GradientTolerance)
        );
    }

    #[test]
    fn line_search_counts_and_stops_when_no_evaluation_is_left() {
        let stop = StopCriteria {
            max_evaluations: 3,
            ..StopCriteria::default()
        };
        // The gradient points the wrong way: every trial goes uphill, so the search needs more
        // than the two evaluations left.
        let mut obj = crate::FnObjective::new(1, |x: &[f64], g: Option<&mut [f64]>| {
            if let Some(g) = g {
                g[0] = -2.0 * x[0];
            }
            x[0] * x[0]
        });
        let mut observer = crate::observer::NoObserver;
        let report = Run::new(&stop, &mut observer).execute(|run| {
            run.begin(&[1.0], |x, g| obj.eval(x, Some(g)))?;
            let mut work = LineSearchWork::new(1);
            let options = LineSearchOptions::default();
            let outcome = run.line_search(&mut obj, &[2.0], -4.0, 1.0, &options, &mut work)?;
            unreachable!("the search cannot succeed: {outcome:?}")
        });
        assert_eq!(report.stop_reason, StopReason::MaxEvaluations);
        assert_eq!((report.evaluations, report.x), (3, vec![1.0]));
    }
}
