//! Newton–CG (trust region, Steihaug–Toint CG): standard problems with exact Hessian-vector
//! products and with the finite-difference fallback, negative curvature, non-finite values and
//! limits. Evaluation bounds are the measured counts plus a margin.

use std::cell::Cell;

use solvers::testing::{Beale, Counting, PowellSingular, Rosenbrock};
use solvers::{
    FnObjective, History, IterRecord, MinimizerError, MinimizerOptions, NewtonCg, Objective,
    Report, StopReason, minimizer_by_name,
};

/// Counts the calls of `hvp` reaching the wrapped objective, and those it answered.
struct Hvps<O> {
    inner: Counting<O>,
    calls: usize,
    answered: usize,
}

impl<O> Hvps<O> {
    fn new(inner: O) -> Self {
        Self {
            inner: Counting::new(inner),
            calls: 0,
            answered: 0,
        }
    }
}

impl<O: Objective> Objective for Hvps<O> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        self.inner.eval(x, grad)
    }
    fn hvp(&mut self, x: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        self.calls += 1;
        let answered = self.inner.hvp(x, v, hv);
        self.answered += usize::from(answered);
        answered
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// One record per accepted step plus x0, strictly decreasing values, matching the report.
fn check_history(history: &History, report: &Report) {
    let records: &[IterRecord] = &history.records;
    assert_eq!(records.len(), report.iterations + 1);
    for (k, r) in records.iter().enumerate() {
        assert_eq!(r.iteration, k);
    }
    for w in records.windows(2) {
        assert!(
            w[1].value < w[0].value,
            "accepted values must decrease: {} -> {} at iteration {}",
            w[0].value,
            w[1].value,
            w[1].iteration
        );
        assert!(w[1].evaluations > w[0].evaluations);
        assert!(w[1].step_length > 0.0);
    }
    let last = records.last().unwrap();
    assert_eq!(
        (last.value, last.gradient_norm),
        (report.value, report.gradient_norm)
    );
    // Rejected trials after the last accepted step count too.
    if report.stop_reason.is_converged() {
        assert_eq!(last.evaluations, report.evaluations);
    } else {
        assert!(last.evaluations <= report.evaluations);
    }
    assert_eq!(records[0].step_length, 0.0);
}

fn solve(options: MinimizerOptions, obj: &mut dyn Objective, x0: &[f64]) -> (Report, History) {
    let solver = minimizer_by_name("newton-cg", options).unwrap();
    let mut history = History::new();
    let report = solver.minimize(obj, x0, &mut history);
    check_history(&history, &report);
    (report, history)
}

/// Rosenbrock's value and gradient only: no Hessian-vector products.
fn rosenbrock_without_hvp(n: usize) -> FnObjective<impl FnMut(&[f64], Option<&mut [f64]>) -> f64> {
    let mut f = Rosenbrock::new(n);
    FnObjective::new(n, move |x: &[f64], g: Option<&mut [f64]>| f.eval(x, g))
}

#[test]
fn rosenbrock_2d_with_exact_hvp() {
    let mut f = Hvps::new(Rosenbrock::new(2));
    let (r, _) = solve(MinimizerOptions::default(), &mut f, &[-1.2, 1.0]);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(max_abs_diff(&r.x, &[1.0, 1.0]) < 1e-5, "{:?}", r.x);
    assert_eq!(
        r.evaluations, f.inner.evaluations,
        "every evaluation is counted"
    );
    assert_eq!(f.answered, f.calls, "only exact products");
    // Measured 26 iterations, 30 evaluations, 44 products.
    assert!(r.evaluations <= 36, "{r}");
    assert!(f.calls <= 55, "{} products", f.calls);
}

#[test]
fn fewer_iterations_than_lbfgs_on_rosenbrock_2d() {
    let x0 = [-1.2, 1.0];
    let (newton, _) = solve(MinimizerOptions::default(), &mut Rosenbrock::new(2), &x0);
    let lbfgs = minimizer_by_name("lbfgs", MinimizerOptions::default())
        .unwrap()
        .minimize(&mut Rosenbrock::new(2), &x0, &mut History::new());
    assert!(newton.stop_reason.is_converged() && lbfgs.stop_reason.is_converged());
    // Measured 26 against 36.
    assert!(
        newton.iterations < lbfgs.iterations,
        "newton-cg {} vs lbfgs {} iterations",
        newton.iterations,
        lbfgs.iterations
    );
}

#[test]
fn extended_rosenbrock_1000d_with_exact_hvp() {
    let mut f = Hvps::new(Rosenbrock::new(1000));
    let x0 = f.inner.inner.start();
    let (r, _) = solve(MinimizerOptions::default(), &mut f, &x0);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(max_abs_diff(&r.x, &f.inner.inner.minimizer()) < 1e-5);
    assert!(r.value < 1e-10, "{r}");
    assert_eq!(r.evaluations, f.inner.evaluations);
    // 500 identical blocks: CG needs at most 2 products per iteration. Measured 46 iterations,
    // 52 evaluations, 65 products.
    assert!(r.evaluations <= 62, "{r}");
    assert!(f.calls <= 2 * r.iterations, "{} products", f.calls);
}

#[test]
fn beale_with_finite_differences() {
    let mut f = Hvps::new(Beale);
    let (r, _) = solve(MinimizerOptions::default(), &mut f, &Beale.start());
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(max_abs_diff(&r.x, &Beale.minimizer()) < 1e-5, "{:?}", r.x);
    assert_eq!(f.calls, 1, "asked once, then differences");
    assert_eq!(r.evaluations, f.inner.evaluations);
    assert_eq!(f.inner.gradient_evaluations, f.inner.evaluations);
    // Measured 11 iterations, 29 evaluations (18 of them for products).
    assert!(r.evaluations <= 36, "{r}");
}

#[test]
fn powell_singular_with_finite_differences() {
    // Singular Hessian at the minimiser: Newton converges only linearly there.
    let mut f = Counting::new(PowellSingular);
    let (r, _) = solve(MinimizerOptions::default(), &mut f, &PowellSingular.start());
    assert!(r.stop_reason.is_converged(), "{r}");
    assert!(r.value < 1e-7, "{r}");
    assert!(max_abs_diff(&r.x, &[0.0; 4]) < 0.02, "{:?}", r.x);
    assert_eq!(r.evaluations, f.evaluations);
    // Measured 19 iterations, 77 evaluations.
    assert!(r.evaluations <= 95, "{r}");
}

#[test]
fn finite_difference_fallback_follows_the_exact_path() {
    let x0 = [-1.2, 1.0];
    let (exact, _) = solve(MinimizerOptions::default(), &mut Rosenbrock::new(2), &x0);
    let mut f = Hvps::new(rosenbrock_without_hvp(2));
    let (fd, _) = solve(MinimizerOptions::default(), &mut f, &x0);
    assert_eq!(fd.stop_reason, StopReason::GradientTolerance, "{fd}");
    assert!(max_abs_diff(&fd.x, &[1.0, 1.0]) < 1e-5, "{:?}", fd.x);
    assert_eq!((f.calls, f.answered), (1, 0));
    // Each product is one gradient evaluation, and it is counted.
    assert_eq!(fd.evaluations, f.inner.evaluations);
    assert!(fd.evaluations >= 2 * fd.iterations, "{fd}");
    assert!(
        fd.iterations.abs_diff(exact.iterations) <= 3,
        "differences {} vs exact {} iterations",
        fd.iterations,
        exact.iterations
    );
}

#[test]
fn negative_curvature_steps_to_the_boundary() {
    // f = x₁⁴/4 − x₁²/2 + x₂²: at (0.1, 0) the curvature along −∇f is 3x₁² − 1 < 0, so the
    // first step goes to the boundary of the initial region (Δ₀ = 1); minima at (±1, 0).
    let mut f = FnObjective::new(2, |x: &[f64], g: Option<&mut [f64]>| {
        if let Some(g) = g {
            g[0] = x[0].powi(3) - x[0];
            g[1] = 2.0 * x[1];
        }
        0.25 * x[0].powi(4) - 0.5 * x[0] * x[0] + x[1] * x[1]
    });
    let (r, history) = solve(MinimizerOptions::default(), &mut f, &[0.1, 0.0]);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(max_abs_diff(&r.x, &[1.0, 0.0]) < 1e-5, "{:?}", r.x);
    assert!((r.value + 0.25).abs() < 1e-10);
    assert!((history.records[1].step_length - 1.0).abs() < 1e-12);
}

/// `f(x) = x − ln x` (x > 0, minimum at 1) with `f'' = 1/x²`; NaN for x < 0 and +∞ at 0.
/// Counts the trial points outside the domain.
struct LogBarrier<'a> {
    outside: &'a Cell<usize>,
}

impl Objective for LogBarrier<'_> {
    fn dim(&self) -> usize {
        1
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        if x[0] <= 0.0 {
            self.outside.set(self.outside.get() + 1);
        }
        if let Some(g) = grad {
            g[0] = 1.0 - 1.0 / x[0];
        }
        x[0] - x[0].ln()
    }
    fn hvp(&mut self, x: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        hv[0] = v[0] / (x[0] * x[0]);
        true
    }
}

#[test]
fn non_finite_trials_shrink_the_region() {
    // From 5 the region doubles to 4 while the model (curvature 1/x²) keeps pointing far left;
    // the trial x = 0 (f = +∞) is rejected, the region shrinks and the solve converges.
    let outside = Cell::new(0);
    let (r, _) = solve(
        MinimizerOptions::default(),
        &mut LogBarrier { outside: &outside },
        &[5.0],
    );
    assert!(
        outside.get() > 0,
        "the test must reach the non-finite region"
    );
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!((r.x[0] - 1.0).abs() < 1e-5, "{:?}", r.x);
}

/// `Σ (xᵢ − 2)²` for `x₀ < 1`, NaN beyond (the minimiser lies in the NaN region), with exact
/// Hessian-vector products `2v`.
struct NanWall;

impl Objective for NanWall {
    fn dim(&self) -> usize {
        2
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        if x[0] >= 1.0 {
            return f64::NAN;
        }
        if let Some(g) = grad {
            for i in 0..2 {
                g[i] = 2.0 * (x[i] - 2.0);
            }
        }
        x.iter().map(|v| (v - 2.0).powi(2)).sum()
    }
    fn hvp(&mut self, _: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        for (h, vi) in hv.iter_mut().zip(v) {
            *h = 2.0 * vi;
        }
        true
    }
}

#[test]
fn a_wall_of_non_finite_values_ends_with_the_last_finite_iterate() {
    // H = 2I keeps every step on the diagonal towards (2, 2): the iterates approach the wall
    // x₀ = 1 until the region that avoids it promises no decrease above ftol.
    let (r, _) = solve(MinimizerOptions::default(), &mut NanWall, &[0.0, 0.0]);
    assert_eq!(r.stop_reason, StopReason::NonFinite, "{r}");
    assert!(r.x[0] < 1.0 && r.x[0] > 1.0 - 1e-6, "{:?}", r.x);
    assert!(r.iterations > 0 && r.value < 8.0, "{r}");
    assert_eq!(NanWall.eval(&r.x, None), r.value);
}

#[test]
fn a_non_finite_hessian_product_ends_the_solve() {
    struct BadHessian;
    impl Objective for BadHessian {
        fn dim(&self) -> usize {
            2
        }
        fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
            Rosenbrock::new(2).eval(x, grad)
        }
        fn hvp(&mut self, _: &[f64], _: &[f64], hv: &mut [f64]) -> bool {
            hv.fill(f64::NAN);
            true
        }
    }
    let (r, _) = solve(MinimizerOptions::default(), &mut BadHessian, &[-1.2, 1.0]);
    assert_eq!(r.stop_reason, StopReason::NonFinite, "{r}");
    assert_eq!((r.iterations, r.evaluations), (0, 1));
    assert_eq!(r.x, vec![-1.2, 1.0]);
}

#[test]
fn iteration_and_evaluation_limits() {
    let mut options = MinimizerOptions::default();
    options.stop.max_iterations = 3;
    let (r, _) = solve(options, &mut Rosenbrock::new(2), &[-1.2, 1.0]);
    assert_eq!(
        (r.stop_reason, r.iterations),
        (StopReason::MaxIterations, 3)
    );

    // The budget covers the evaluations of the difference fallback too.
    let mut options = MinimizerOptions::default();
    options.stop.max_evaluations = 7;
    let mut f = Counting::new(rosenbrock_without_hvp(2));
    let (r, _) = solve(options, &mut f, &[-1.2, 1.0]);
    assert_eq!(r.stop_reason, StopReason::MaxEvaluations, "{r}");
    assert_eq!((r.evaluations, f.evaluations), (7, 7));
    assert_eq!(Rosenbrock::new(2).eval(&r.x, None), r.value);
}

#[test]
fn construction() {
    let bounded = MinimizerOptions {
        bounds: Some(solvers::Bounds::uniform(2, 0.0, 1.0).unwrap()),
        ..Default::default()
    };
    assert_eq!(
        NewtonCg::new(bounded).err(),
        Some(MinimizerError::BoundsUnsupported { name: "newton-cg" })
    );
    let unknown = minimizer_by_name("newton", MinimizerOptions::default()).err();
    assert!(unknown.unwrap().to_string().contains("newton-cg"));
    assert_eq!(NewtonCg::default().options(), &MinimizerOptions::default());
}
