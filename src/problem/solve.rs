//! Running one solve ("stage") of a problem: the solver chosen by name, its
//! options, progress and history observers, checkpoints, and a serialisable
//! report of what happened.

use std::borrow::Cow;
use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use autodiff::Function;
use serde::{Deserialize, Serialize};
use solvers::sparse::SymmetricPattern;
use solvers::{
    Control, HessianObjective, History, IterRecord, MinimizerOptions, Objective, Observer,
    Observers, Preconditioner, SparseNewton, StopCriteria, minimizer_by_name,
};

use crate::error::Error;
use crate::objective::TapeObjective;
use crate::problem::interrupt::{self, Watch};
use crate::problem::progress::Progress;

/// Which solver runs a stage and when it stops (defaults: L-BFGS, m = 10,
/// scipy-like tolerances, at most 500 iterations per stage).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverConfig {
    /// `lbfgs`, `lbfgsb`, `gd`, `newton-cg`, `argmin-lbfgs`, `argmin-cg`, or `newton` (sparse
    /// Newton on the exact Hessian, for the problems that assemble one: registered geodesics
    /// in vertex space under the H2 metric).
    pub name: String,
    /// L-BFGS memory.
    pub memory: usize,
    /// Stop when `‖∇f‖∞ ≤ gtol · max(1, |f|)` (relative, so one setting serves
    /// energies of any scale).
    pub gtol: f64,
    /// Stop when the relative decrease of f is below this.
    pub ftol: f64,
    pub max_iterations: usize,
    pub max_evaluations: usize,
    /// Precondition with the problem's metric matrix where it has one (registered paths of
    /// vertices under the H2 metric): L-BFGS then starts its recursion from `H⁰ = P⁻¹`.
    pub precondition: bool,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            name: "lbfgs".into(),
            memory: 10,
            gtol: 1e-6,
            ftol: solvers::DEFAULT_FTOL,
            max_iterations: 500,
            max_evaluations: 2000,
            precondition: true,
        }
    }
}

/// Where and how often a stage writes its current iterate.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub path: PathBuf,
    pub every: usize,
}

/// What the caller wants to see while solving.
#[derive(Clone, Debug, Default)]
pub struct SolveContext {
    /// Show the progress of every stage on stderr ([`Progress`]).
    pub progress: bool,
    /// Write the iterate every few iterations.
    pub checkpoint: Option<Checkpoint>,
    /// Replays stages completed by an earlier run and resumes an interrupted one.
    pub store: Option<Arc<dyn StageStore>>,
    /// Numbers the stages for the progress display.
    pub stages: Arc<StageCount>,
}

impl SolveContext {
    /// Announces `n` more stages (a problem, before it runs its schedule), so that the progress
    /// display shows `stage i/n`.
    pub fn plan_stages(&self, n: usize) {
        self.stages.planned.fetch_add(n, Ordering::Relaxed);
    }

    /// Prints `what` (a long step outside the solvers) on stderr when progress is shown.
    pub fn note(&self, what: &str) {
        if self.progress {
            eprintln!("{what}");
        }
    }
}

/// The stages started so far and those announced by [`SolveContext::plan_stages`].
#[derive(Debug, Default)]
pub struct StageCount {
    started: AtomicUsize,
    planned: AtomicUsize,
}

impl StageCount {
    /// Counts a stage that starts and names it `stage i/n label` (`stage i label` when the
    /// count was not announced).
    pub(crate) fn next(&self, label: &str) -> String {
        let i = self.started.fetch_add(1, Ordering::Relaxed) + 1;
        match self.planned.load(Ordering::Relaxed) {
            n if n >= i => format!("stage {i}/{n} {label}"),
            _ => format!("stage {i} {label}"),
        }
    }
}

/// How [`run_stage`] starts a stage, as a [`StageStore`] decides.
pub enum StageStart {
    /// Solve from the problem's own starting point.
    Fresh,
    /// Solve from this point instead (the checkpoint of an interrupted run).
    From(Vec<f64>),
    /// The stage was completed earlier: return this result without solving.
    Done(Vec<f64>, Box<StageReport>),
}

/// Keeps stage results across runs, so that a multi-stage solve can be resumed:
/// [`run_stage`] asks it before every stage and hands it every result. Problems are
/// deterministic, so replaying completed stages rebuilds the interrupted stage's input.
pub trait StageStore: std::fmt::Debug + Send + Sync {
    /// Called before stage `stage` (its label) with `dim` variables runs.
    fn start(&self, stage: &str, dim: usize) -> Result<StageStart, Error>;
    /// Called with the result of a stage that was solved (not of a replayed one).
    fn finish(&self, stage: &str, x: &[f64], report: &StageReport) -> Result<(), Error>;
}

/// The record of one stage, as written to `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub stage: String,
    pub solver: String,
    pub stop_reason: String,
    pub converged: bool,
    pub iterations: usize,
    pub evaluations: usize,
    /// Final objective value.
    pub objective: f64,
    /// Final `‖∇f‖∞`.
    pub gradient_norm: f64,
    /// The parts of the final objective, filled by the problem.
    pub terms: StageTerms,
    pub seconds: f64,
    /// Objective value at every iteration (iteration 0 = start).
    pub history: Vec<f64>,
}

/// The parts of a stage's final objective that its problem knows (`terms` in `report.json`;
/// absent parts are omitted). Matching objectives are `E + λ·D(q^{N−1}, T)` (+ `λ·D(q⁰, S)`
/// when symmetric); shooting steps report the residual instead.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTerms {
    /// Newton shooting: attempts given up for a shorter continuation step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuation_failures: Option<usize>,
    /// The path energy `E` (unit² for positions in unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<f64>,
    /// Newton shooting: numeric factorisations of the step Jacobian.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factorisations: Option<usize>,
    /// The end fidelity `D(q^{N−1}, T)` (varifold, unit⁴).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fidelity: Option<f64>,
    /// The start fidelity `D(q⁰, S)` of a symmetric matching (unit⁴).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fidelity_start: Option<f64>,
    /// The fidelity weight `λ` (unit⁻²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// A shooting step's `|Φ(z)| / |Φ(z₀)|` (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_residual: Option<f64>,
    /// The kernel scale `σ` of the fidelity (unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
}

/// The fidelity of a result to its target(s) at the last stage's kernel scale, before the
/// solve (at the path's start) and after it (unit⁴ for the varifold).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Fidelity {
    pub sigma: f64,
    pub initial: f64,
    pub r#final: f64,
    /// `final / initial`.
    pub relative: f64,
}

impl Fidelity {
    /// The record of a fidelity from `initial` to `final`. A squared distance is never
    /// negative: a value below 0 is rounding in `⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩` and is taken as 0;
    /// `relative` is 0 when both are 0 (an exact match from the start).
    pub fn new(sigma: f64, initial: f64, r#final: f64) -> Self {
        let (initial, r#final) = (initial.max(0.0), r#final.max(0.0));
        Fidelity {
            sigma,
            initial,
            r#final,
            relative: if r#final == 0.0 {
                0.0
            } else {
                r#final / initial
            },
        }
    }
}

/// Remembers the last point evaluated with a gradient (for L-BFGS-type
/// solvers that is the accepted iterate when the observer runs).
struct Recording<O> {
    inner: O,
    last: Rc<RefCell<Vec<f64>>>,
}

impl<O: Objective> Objective for Recording<O> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        if grad.is_some() {
            self.last.borrow_mut().clone_from_slice(x);
        }
        self.inner.eval(x, grad)
    }
    fn hvp(&mut self, x: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        self.inner.hvp(x, v, hv)
    }
    fn precondition(&mut self, x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        self.inner.precondition(x, r, z)
    }
}

/// Writes the last recorded iterate every `every` iterations.
struct CheckpointWriter {
    checkpoint: Checkpoint,
    last: Rc<RefCell<Vec<f64>>>,
    error: Option<Error>,
}

impl CheckpointWriter {
    /// Writes the last evaluated point as the checkpoint after `iteration` iterations.
    fn write(&self, iteration: usize) -> Result<(), Error> {
        write_checkpoint(&self.checkpoint.path, iteration, &self.last.borrow())
    }
}

impl Observer for CheckpointWriter {
    fn observe(&mut self, r: &IterRecord) -> Control {
        if r.iteration == 0 || !r.iteration.is_multiple_of(self.checkpoint.every) {
            return Control::Continue;
        }
        match self.write(r.iteration) {
            Ok(()) => Control::Continue,
            Err(e) => {
                self.error = Some(e);
                Control::Stop
            }
        }
    }
}

/// A stage's saved iterate.
#[derive(Serialize, Deserialize)]
pub struct SavedIterate {
    pub iteration: usize,
    pub x: Vec<f64>,
}

fn write_checkpoint(path: &std::path::Path, iteration: usize, x: &[f64]) -> Result<(), Error> {
    let text = serde_json::to_string(&SavedIterate {
        iteration,
        x: x.to_vec(),
    })
    .map_err(|source| Error::Json {
        context: format!("checkpoint {}", path.display()),
        source,
    })?;
    crate::atomic::write_bytes_whole(path, text.as_bytes())
}

/// Reads a checkpoint written during a stage.
pub fn read_checkpoint(path: &std::path::Path) -> Result<SavedIterate, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|source| Error::Json {
        context: format!("checkpoint {}", path.display()),
        source,
    })
}

impl SolverConfig {
    fn options(&self, scale: f64) -> MinimizerOptions {
        MinimizerOptions {
            memory: self.memory,
            stop: StopCriteria {
                gtol: self.gtol * scale.max(1.0),
                ftol: self.ftol,
                max_iterations: self.max_iterations,
                max_evaluations: self.max_evaluations,
            },
            ..MinimizerOptions::default()
        }
    }

    /// Checks the name and the ranges.
    pub fn validate(&self) -> Result<(), Error> {
        let checked = if self.name == NEWTON {
            SparseNewton::new(self.options(1.0)).map(|_| ())
        } else {
            minimizer_by_name(&self.name, self.options(1.0)).map(|_| ())
        };
        checked.map_err(|e| Error::BadParameter {
            name: "solver".into(),
            message: e.to_string(),
        })
    }
}

/// The solver name of [`SparseNewton`], which needs the problem's [`ExactHessian`].
pub const NEWTON: &str = "newton";

/// The exact Hessian of a stage's objective on a fixed sparse pattern.
pub trait ExactHessian {
    /// The lower-triangle pattern (with every diagonal entry).
    fn pattern(&self) -> &SymmetricPattern;
    /// `∇²f(x)` in the order of the pattern's entries; false when it is not available at `x`.
    fn values(&mut self, x: &[f64], values: &mut [f64]) -> bool;
}

/// What a problem offers a stage's solver beyond value and gradient.
#[derive(Default)]
pub struct StageAids<'a> {
    /// `P⁻¹ ≈ (∇²f)⁻¹`, used when `config.precondition`.
    pub preconditioner: Option<Box<dyn Preconditioner>>,
    /// The exact Hessian, needed by the `newton` solver.
    pub hessian: Option<Box<dyn ExactHessian + 'a>>,
}

/// An objective with an [`ExactHessian`] beside it.
struct WithHessian<'h, O> {
    objective: O,
    hessian: Box<dyn ExactHessian + 'h>,
}

impl<O: Objective> Objective for WithHessian<'_, O> {
    fn dim(&self) -> usize {
        self.objective.dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        self.objective.eval(x, grad)
    }
}

impl<O: Objective> HessianObjective for WithHessian<'_, O> {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        self.hessian.pattern()
    }
    fn hessian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        self.hessian.values(x, values)
    }
}

/// Minimises `f` from `x0` with the configured solver; returns the final
/// point and the stage report (terms left empty for the caller to fill).
pub fn run_stage<F: Function>(
    stage: &str,
    f: F,
    x0: &[f64],
    config: &SolverConfig,
    ctx: &SolveContext,
) -> Result<(Vec<f64>, StageReport), Error> {
    run_preconditioned_stage(stage, f, None, x0, config, ctx)
}

/// [`run_stage`] with a preconditioner offered to the solver (when `config.precondition`).
pub fn run_preconditioned_stage<F: Function>(
    stage: &str,
    f: F,
    preconditioner: Option<Box<dyn Preconditioner>>,
    x0: &[f64],
    config: &SolverConfig,
    ctx: &SolveContext,
) -> Result<(Vec<f64>, StageReport), Error> {
    let aids = StageAids {
        preconditioner,
        hessian: None,
    };
    run_stage_with(stage, f, aids, x0, config, ctx)
}

/// [`run_stage`] with the problem's [`StageAids`]: the `newton` solver needs its Hessian.
pub fn run_stage_with<F: Function>(
    stage: &str,
    f: F,
    aids: StageAids<'_>,
    x0: &[f64],
    config: &SolverConfig,
    ctx: &SolveContext,
) -> Result<(Vec<f64>, StageReport), Error> {
    let StageAids {
        preconditioner,
        hessian,
    } = aids;
    let start = Instant::now();
    let shown = ctx.stages.next(stage);
    let x0: Cow<[f64]> = match ctx.store.as_ref().map(|s| s.start(stage, f.dim())) {
        Some(Err(e)) => return Err(e),
        Some(Ok(StageStart::Done(x, report))) => return Ok((x, *report)),
        Some(Ok(StageStart::From(x))) => Cow::Owned(x),
        Some(Ok(StageStart::Fresh)) | None => Cow::Borrowed(x0),
    };
    let x0 = x0.as_ref();
    let last = Rc::new(RefCell::new(x0.to_vec()));
    let mut inner = TapeObjective::new(f);
    if let Some(p) = preconditioner.filter(|_| config.precondition) {
        inner = inner.with_preconditioner(p);
    }
    let mut objective = Recording {
        inner,
        last: last.clone(),
    };
    let scale = objective.eval(x0, None).abs();
    if !scale.is_finite() {
        return Err(Error::BadParameter {
            name: format!("starting point of {stage:?}"),
            message: "the objective is not finite there".into(),
        });
    }
    let bad_solver = |message: String| Error::BadParameter {
        name: "solver".into(),
        message,
    };
    let newton = match (config.name == NEWTON, hessian) {
        (false, _) => None,
        (true, Some(hessian)) => Some((
            SparseNewton::new(config.options(scale)).map_err(|e| bad_solver(e.to_string()))?,
            hessian,
        )),
        (true, None) => {
            return Err(bad_solver(format!(
                "{NEWTON} needs an exact sparse Hessian, which stage {stage} does not assemble \
                 (registered geodesics in vertex space under the H2 metric do)"
            )));
        }
    };
    let solver = match newton {
        Some(_) => None,
        None => Some(
            minimizer_by_name(&config.name, config.options(scale))
                .map_err(|e| bad_solver(e.to_string()))?,
        ),
    };
    let mut history = History::new();
    let mut progress = ctx
        .progress
        .then(|| Progress::new(&shown, config.max_iterations));
    let mut writer = ctx.checkpoint.clone().map(|checkpoint| CheckpointWriter {
        checkpoint,
        last,
        error: None,
    });
    let report = {
        let mut watch = Watch;
        let mut observers = Observers::new().with(&mut history).with(&mut watch);
        if let Some(p) = progress.as_mut() {
            observers = observers.with(p);
        }
        if let Some(w) = writer.as_mut() {
            observers = observers.with(w);
        }
        match (&solver, newton) {
            (Some(solver), _) => solver.minimize(&mut objective, x0, &mut observers),
            (None, Some((newton, hessian))) => {
                let mut with = WithHessian {
                    objective: &mut objective,
                    hessian,
                };
                newton.minimize(&mut with, x0, &mut observers)
            }
            (None, None) => unreachable!("a stage has a solver"),
        }
    };
    if let Some(p) = progress {
        p.finish(report.stop_reason.as_str(), report.iterations, report.value);
    }
    if let Some(mut w) = writer {
        if let Some(e) = w.error.take() {
            return Err(e);
        }
        if interrupt::requested() {
            w.write(report.iterations)?;
        }
    }
    if interrupt::requested() {
        return Err(Error::Interrupted {
            stage: stage.to_string(),
            iterations: report.iterations,
            checkpoint: ctx.checkpoint.as_ref().map(|c| c.path.clone()),
        });
    }
    let result = (
        report.x.clone(),
        StageReport {
            stage: stage.to_string(),
            solver: solver.as_ref().map_or(NEWTON, |s| s.name()).to_string(),
            stop_reason: report.stop_reason.as_str().to_string(),
            converged: report.stop_reason.is_converged(),
            iterations: report.iterations,
            evaluations: report.evaluations + 1,
            objective: report.value,
            gradient_norm: report.gradient_norm,
            terms: Default::default(),
            seconds: start.elapsed().as_secs_f64(),
            history: history.values(),
        },
    );
    if let Some(store) = &ctx.store {
        store.finish(stage, &result.0, &result.1)?;
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::Fidelity;

    /// Self-matching leaves only rounding in `⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩`: it is 0, and so is the
    /// relative fidelity (no "NaN % of the initial").
    #[test]
    fn fidelity_clamps_cancellation_and_reports_exact_matches() {
        let exact = Fidelity::new(0.1, -1e-18, -3e-19);
        assert_eq!(
            (exact.initial, exact.r#final, exact.relative),
            (0.0, 0.0, 0.0)
        );
        let half = Fidelity::new(0.1, 2.0, 1.0);
        assert_eq!((half.initial, half.r#final, half.relative), (2.0, 1.0, 0.5));
    }
}
