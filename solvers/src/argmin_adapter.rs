//! argmin 0.11's L-BFGS (with its More–Thuente line search) and nonlinear CG (Polak–Ribière+,
//! Powell restarts at `|g_{k+1}ᵀg_k| ≥ 0.1‖g_{k+1}‖²`) on our [`Objective`], with `Vec<f64>`
//! parameters (feature `argmin`).
//!
//! - argmin asks for the cost and the gradient separately; the last point is memoised, and an
//!   evaluation always computes both, so cost + gradient at one x cost one evaluation
//!   (`Report::evaluations` counts calls of [`Objective::eval`]).
//! - Stopping uses our [`StopCriteria`] after every argmin iteration (argmin's own L2-norm and
//!   absolute-change tests are not consulted), so all minimisers stop by the same rules.
//!   `line_search.c1`/`c2` go to More–Thuente; `line_search.max_evaluations` is enforced per
//!   iteration by the memo, as is `stop.max_evaluations` overall.
//! - argmin's line search cannot step back from a non-finite value: the first non-finite f or ∇f
//!   ends the run with `NonFinite`. Line-search errors (budget, not a descent direction) map to
//!   `LineSearchFailed`. The report holds the last accepted iterate.
//!
//! [`StopCriteria`]: crate::options::StopCriteria

use std::cell::RefCell;
use std::ops::ControlFlow::{Break, Continue};

use argmin::core::{
    CostFunction, Error, Executor, Gradient, IterState, KV, Problem, Solver, State,
    TerminationReason,
};
use argmin::solver::conjugategradient::NonlinearConjugateGradient;
use argmin::solver::conjugategradient::beta::PolakRibierePlus;
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

use crate::minimizer::{Minimizer, MinimizerError, reject_bounds};
use crate::objective::{Objective, assert_len};
use crate::observer::Observer;
use crate::options::MinimizerOptions;
use crate::report::{Report, StopReason};
use crate::run::Run;
use crate::vector::{all_finite, distance};

type State64 = IterState<Vec<f64>, Vec<f64>, (), (), (), f64>;
type LineSearch = MoreThuenteLineSearch<Vec<f64>, Vec<f64>, f64>;

/// argmin's L-BFGS with More–Thuente line search.
#[derive(Debug, Clone)]
pub struct ArgminLbfgs {
    options: MinimizerOptions,
}

impl ArgminLbfgs {
    /// Validates `options` (bounds are rejected).
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        reject_bounds("argmin-lbfgs", &options)?;
        Ok(Self { options })
    }
}

/// argmin's nonlinear conjugate gradients (PR+) with More–Thuente line search. CG wants a tighter
/// curvature condition than quasi-Newton: set `line_search.c2 = 0.1`.
#[derive(Debug, Clone)]
pub struct ArgminCg {
    options: MinimizerOptions,
}

impl ArgminCg {
    /// Validates `options` (bounds are rejected).
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        reject_bounds("argmin-cg", &options)?;
        Ok(Self { options })
    }
}

fn line_search(options: &MinimizerOptions) -> LineSearch {
    MoreThuenteLineSearch::new()
        .with_c(options.line_search.c1, options.line_search.c2)
        .expect("validated: 0 < c1 < c2 < 1")
}

impl Minimizer for ArgminLbfgs {
    fn name(&self) -> &'static str {
        "argmin-lbfgs"
    }

    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report {
        assert_len("ArgminLbfgs::minimize", "x0", x0.len(), obj.dim());
        let solver = LBFGS::new(line_search(&self.options), self.options.memory);
        solve(solver, &self.options, obj, x0, observer)
    }
}

impl Minimizer for ArgminCg {
    fn name(&self) -> &'static str {
        "argmin-cg"
    }

    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report {
        assert_len("ArgminCg::minimize", "x0", x0.len(), obj.dim());
        let solver =
            NonlinearConjugateGradient::new(line_search(&self.options), PolakRibierePlus {})
                .restart_orthogonality(0.1);
        solve(solver, &self.options, obj, x0, observer)
    }
}

/// Why the memo refused to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
enum Refusal {
    #[error("objective returned a non-finite value or gradient")]
    NonFinite,
    #[error("evaluation limit reached")]
    MaxEvaluations,
    #[error("line-search evaluation limit reached")]
    LineSearchEvaluations,
}

/// State shared by the memo (moved around inside argmin) and the hook; it outlives the run, so
/// it is still readable when argmin returns an error.
struct Shared<'o> {
    obj: &'o mut dyn Objective,
    /// Memoised point, value and gradient.
    cache: (Vec<f64>, f64, Vec<f64>),
    /// Evaluations allowed in total so far (global limit or end of this line search's budget).
    limit: usize,
    refusal: Option<Refusal>,
    /// The iterate argmin last accepted, the counters and our stop tests.
    run: Run<'o>,
    /// Set when our stop test ended the run.
    decided: Option<StopReason>,
}

impl Shared<'_> {
    /// Makes the cache hold f and ∇f at `x`, evaluating if needed.
    fn ensure(&mut self, x: &[f64]) -> Result<(), Error> {
        let (cx, cf, cg) = &mut self.cache;
        if cx.as_slice() == x {
            return if cf.is_finite() && all_finite(cg) {
                Ok(())
            } else {
                Err(Error::new(Refusal::NonFinite))
            };
        }
        if self.run.budget.used() >= self.limit {
            let refusal = if self.run.budget.left() == 0 {
                Refusal::MaxEvaluations
            } else {
                Refusal::LineSearchEvaluations
            };
            self.refusal = Some(refusal);
            return Err(Error::new(refusal));
        }
        cx.clear();
        cx.extend_from_slice(x);
        *cf = self.obj.eval(x, Some(cg));
        self.run.budget.count(1);
        if cf.is_finite() && all_finite(cg) {
            Ok(())
        } else {
            self.refusal = Some(Refusal::NonFinite);
            Err(Error::new(Refusal::NonFinite))
        }
    }
}

/// The problem argmin sees: memoised cost and gradient.
struct Memo<'s, 'o> {
    shared: &'s RefCell<Shared<'o>>,
}

impl CostFunction for Memo<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
        let mut s = self.shared.borrow_mut();
        s.ensure(x)?;
        Ok(s.cache.1)
    }
}

impl Gradient for Memo<'_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, Error> {
        let mut s = self.shared.borrow_mut();
        s.ensure(x)?;
        Ok(s.cache.2.clone())
    }
}

/// Wraps an argmin solver: after every `next_iter` the run accepts the iterate (observer, stop
/// criteria); before every `next_iter` it sets the line-search evaluation budget.
struct Hook<'s, 'o, 'b, S> {
    inner: S,
    shared: &'s RefCell<Shared<'o>>,
    options: &'b MinimizerOptions,
}

impl<S> Hook<'_, '_, '_, S> {
    /// Accepts the state's iterate; returns it terminated if our criteria say stop.
    fn after(&self, state: State64) -> State64 {
        let (Some(x), Some(g)) = (state.get_param(), state.get_gradient()) else {
            return state;
        };
        let mut s = self.shared.borrow_mut();
        let step_length = distance(&s.run.x, x);
        match s.run.accept(x, state.get_cost(), g, step_length, false) {
            Break(reason) => {
                s.decided = Some(reason);
                state.terminate_with(TerminationReason::SolverExit(reason.as_str().to_owned()))
            }
            Continue(()) => state,
        }
    }
}

impl<'s, 'o, S> Solver<Memo<'s, 'o>, State64> for Hook<'s, 'o, '_, S>
where
    S: Solver<Memo<'s, 'o>, State64>,
{
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn init(
        &mut self,
        problem: &mut Problem<Memo<'s, 'o>>,
        state: State64,
    ) -> Result<(State64, Option<KV>), Error> {
        self.inner.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<Memo<'s, 'o>>,
        state: State64,
    ) -> Result<(State64, Option<KV>), Error> {
        {
            let mut s = self.shared.borrow_mut();
            s.limit = self
                .options
                .stop
                .max_evaluations
                .min(s.run.budget.used() + self.options.line_search.max_evaluations);
        }
        let (state, kv) = self.inner.next_iter(problem, state)?;
        if state.terminated() {
            // argmin's L-BFGS ends itself after a line-search error.
            return Ok((state, kv));
        }
        Ok((self.after(state), kv))
    }
}

/// Runs `solver` through argmin's `Executor` from x0, where our run has begun (so argmin finds
/// x0 in the memo), and reports from the shared record.
fn solve<'o, S>(
    solver: S,
    options: &'o MinimizerOptions,
    obj: &'o mut dyn Objective,
    x0: &[f64],
    observer: &'o mut dyn Observer,
) -> Report
where
    for<'s> S: Solver<Memo<'s, 'o>, State64>,
{
    let mut run = Run::new(&options.stop, observer);
    if let Break(reason) = run.begin(x0, |x, g| obj.eval(x, Some(g))) {
        return run.finish(reason);
    }
    let shared = RefCell::new(Shared {
        obj,
        cache: (run.x.clone(), run.value, run.g.clone()),
        limit: options.stop.max_evaluations,
        refusal: None,
        run,
        decided: None,
    });
    let hook = Hook {
        inner: solver,
        shared: &shared,
        options,
    };
    let memo = Memo { shared: &shared };
    // Ok or Err, the outcome is read from `shared`: argmin drops its state on errors.
    let _ = Executor::new(memo, hook)
        .configure(|state| state.param(x0.to_vec()))
        .ctrlc(false)
        .run();
    let s = shared.into_inner();
    let stop_reason = s
        .decided
        .or(match s.refusal {
            Some(Refusal::NonFinite) => Some(StopReason::NonFinite),
            Some(Refusal::MaxEvaluations) => Some(StopReason::MaxEvaluations),
            Some(Refusal::LineSearchEvaluations) | None => None,
        })
        .unwrap_or(StopReason::LineSearchFailed);
    s.run.finish(stop_reason)
}
