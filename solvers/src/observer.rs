//! Per-iteration observers: history, callbacks, logging, a progress bar, and combinations.

use std::io::Write;

/// State after an iteration, handed to an [`Observer`].
///
/// Iteration 0 is the starting point (after its first evaluation); iteration k is the state after
/// k accepted steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterRecord {
    /// Accepted steps so far.
    pub iteration: usize,
    /// f at the current iterate.
    pub value: f64,
    /// `‖P∇f‖∞` at the current iterate (projected for bound-constrained solves).
    pub gradient_norm: f64,
    /// Euclidean length of the last step, `‖x_k − x_{k−1}‖₂` (0 at iteration 0).
    pub step_length: f64,
    /// Evaluations so far.
    pub evaluations: usize,
    /// Seconds since the solve started.
    pub seconds: f64,
}

/// What an observer wants the solver to do next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop now; the solver reports `StopReason::UserStop` (unless the iterate also converged).
    Stop,
}

/// Called once per iteration (and once at the start, iteration 0).
pub trait Observer {
    /// Sees the record; returns whether to continue.
    fn observe(&mut self, record: &IterRecord) -> Control;
}

impl<T: Observer + ?Sized> Observer for &mut T {
    fn observe(&mut self, record: &IterRecord) -> Control {
        (**self).observe(record)
    }
}

/// Observes nothing, never stops.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _: &IterRecord) -> Control {
        Control::Continue
    }
}

/// Records every [`IterRecord`].
#[derive(Debug, Clone, Default)]
pub struct History {
    /// Records in order; `records[k].iteration == k`.
    pub records: Vec<IterRecord>,
}

impl History {
    /// An empty history.
    pub fn new() -> Self {
        Self::default()
    }

    /// The recorded values f_0, f_1, ….
    pub fn values(&self) -> Vec<f64> {
        self.records.iter().map(|r| r.value).collect()
    }
}

impl Observer for History {
    fn observe(&mut self, record: &IterRecord) -> Control {
        self.records.push(*record);
        Control::Continue
    }
}

/// A closure as observer.
pub struct FnObserver<F>(pub F);

impl<F: FnMut(&IterRecord) -> Control> Observer for FnObserver<F> {
    fn observe(&mut self, record: &IterRecord) -> Control {
        (self.0)(record)
    }
}

/// Writes one line per `every` iterations (and iteration 0) to a writer; write errors are ignored
/// (logging must not abort a solve).
pub struct Log<W> {
    writer: W,
    every: usize,
}

impl<W: Write> Log<W> {
    /// Logs to `writer` every `every` iterations (`every = 0` is treated as 1).
    pub fn new(writer: W, every: usize) -> Self {
        Self {
            writer,
            every: every.max(1),
        }
    }

    /// The writer, e.g. to inspect a `Vec<u8>`.
    pub fn into_inner(self) -> W {
        self.writer
    }
}

impl<W: Write> Observer for Log<W> {
    fn observe(&mut self, r: &IterRecord) -> Control {
        if r.iteration.is_multiple_of(self.every) {
            let _ = writeln!(
                self.writer,
                "iter {:>6}  f {:>14.8e}  |g|inf {:>10.3e}  step {:>10.3e}  evals {:>6}  {:>8.3}s",
                r.iteration, r.value, r.gradient_norm, r.step_length, r.evaluations, r.seconds
            );
        }
        Control::Continue
    }
}

/// Runs several observers; every one sees every record, and the solve stops if any asks to.
#[derive(Default)]
pub struct Observers<'a> {
    list: Vec<&'a mut dyn Observer>,
}

impl<'a> Observers<'a> {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an observer (builder style).
    pub fn with(mut self, observer: &'a mut dyn Observer) -> Self {
        self.list.push(observer);
        self
    }
}

impl Observer for Observers<'_> {
    fn observe(&mut self, record: &IterRecord) -> Control {
        let mut control = Control::Continue;
        for o in &mut self.list {
            if o.observe(record) == Control::Stop {
                control = Control::Stop;
            }
        }
        control
    }
}
