//! Sparse Newton (line search on an exact sparse Hessian, Levenberg-shifted Cholesky): quadratic
//! convergence on a convex chain, Rosenbrock, an indefinite start, a Hessian that fails, and the
//! limits. Iteration bounds are the measured counts plus a margin.

use solvers::sparse::SymmetricPattern;
use solvers::testing::Rosenbrock;
use solvers::{
    Control, FnObserver, HessianObjective, History, MinimizerError, MinimizerOptions, Objective,
    Report, SparseNewton, StopReason,
};

/// The tridiagonal lower-triangle pattern `(i, i)`, `(i + 1, i)` of `n` variables.
fn tridiagonal(n: usize) -> SymmetricPattern {
    let mut entries = Vec::new();
    for i in 0..n {
        entries.push((i, i));
        if i + 1 < n {
            entries.push((i + 1, i));
        }
    }
    SymmetricPattern::new(n, &entries).unwrap()
}

/// Writes the values of a tridiagonal Hessian in the order of [`tridiagonal`]: `diagonal(i)`
/// and `below(i) = H_{i+1,i}`.
fn tridiagonal_values(
    n: usize,
    values: &mut [f64],
    diagonal: impl Fn(usize) -> f64,
    below: impl Fn(usize) -> f64,
) {
    let mut k = 0;
    for i in 0..n {
        values[k] = diagonal(i);
        k += 1;
        if i + 1 < n {
            values[k] = below(i);
            k += 1;
        }
    }
}

/// `f(x) = Σᵢ ½κ(xᵢ − xᵢ₊₁)² + Σᵢ φ(xᵢ)`, a chain of coupled one-dimensional terms with a
/// tridiagonal Hessian `φ''(xᵢ) + κ·(neighbours of i)` on the diagonal, `−κ` below it.
struct Chain<P> {
    n: usize,
    coupling: f64,
    /// `(φ(t), φ'(t), φ''(t))` of variable i.
    term: P,
    pattern: SymmetricPattern,
}

impl<P: Fn(usize, f64) -> (f64, f64, f64)> Chain<P> {
    fn new(n: usize, coupling: f64, term: P) -> Self {
        Self {
            n,
            coupling,
            term,
            pattern: tridiagonal(n),
        }
    }

    fn neighbours(&self, i: usize) -> f64 {
        (usize::from(i > 0) + usize::from(i + 1 < self.n)) as f64
    }
}

impl<P: Fn(usize, f64) -> (f64, f64, f64)> Objective for Chain<P> {
    fn dim(&self) -> usize {
        self.n
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let mut f = 0.0;
        let mut g = vec![0.0; self.n];
        for i in 0..self.n {
            let (phi, dphi, _) = (self.term)(i, x[i]);
            f += phi;
            g[i] += dphi;
            if i + 1 < self.n {
                let t = x[i] - x[i + 1];
                f += 0.5 * self.coupling * t * t;
                g[i] += self.coupling * t;
                g[i + 1] -= self.coupling * t;
            }
        }
        if let Some(grad) = grad {
            grad.copy_from_slice(&g);
        }
        f
    }
}

impl<P: Fn(usize, f64) -> (f64, f64, f64)> HessianObjective for Chain<P> {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        &self.pattern
    }
    fn hessian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        tridiagonal_values(
            self.n,
            values,
            |i| (self.term)(i, x[i]).2 + self.coupling * self.neighbours(i),
            |_| -self.coupling,
        );
        true
    }
}

/// The convex chain `φᵢ(t) = exp(t) − cᵢ t`, `cᵢ = 1 + ½ sin i`, coupling 1.
fn convex_chain(n: usize) -> Chain<impl Fn(usize, f64) -> (f64, f64, f64)> {
    Chain::new(n, 1.0, |i, t: f64| {
        let c = 1.0 + 0.5 * (i as f64).sin();
        (t.exp() - c * t, t.exp() - c, t.exp())
    })
}

/// The double well `φ(t) = ¼t⁴ − ½t²`, coupling 0.1: H is indefinite near 0.
fn double_well_chain(n: usize) -> Chain<impl Fn(usize, f64) -> (f64, f64, f64)> {
    Chain::new(n, 0.1, |_, t: f64| {
        (
            0.25 * t.powi(4) - 0.5 * t * t,
            t.powi(3) - t,
            3.0 * t * t - 1.0,
        )
    })
}

/// Rosenbrock (2-blocks) with its Hessian on the tridiagonal pattern (the entries between blocks
/// are zero).
struct RosenbrockHessian {
    inner: Rosenbrock,
    pattern: SymmetricPattern,
}

impl RosenbrockHessian {
    fn new(n: usize) -> Self {
        Self {
            inner: Rosenbrock::new(n),
            pattern: tridiagonal(n),
        }
    }
}

impl Objective for RosenbrockHessian {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        self.inner.eval(x, grad)
    }
}

impl HessianObjective for RosenbrockHessian {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        &self.pattern
    }
    fn hessian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        tridiagonal_values(
            x.len(),
            values,
            |i| {
                if i % 2 == 0 {
                    1200.0 * x[i] * x[i] - 400.0 * x[i + 1] + 2.0
                } else {
                    200.0
                }
            },
            |i| if i % 2 == 0 { -400.0 * x[i] } else { 0.0 },
        );
        true
    }
}

/// An objective whose Hessian turns NaN (or unavailable) from call `good + 1` on.
struct FailingHessian<O> {
    inner: O,
    good: usize,
    calls: usize,
    available: bool,
}

impl<O: Objective> Objective for FailingHessian<O> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        self.inner.eval(x, grad)
    }
}

impl<O: HessianObjective> HessianObjective for FailingHessian<O> {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        self.inner.hessian_pattern()
    }
    fn hessian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        self.calls += 1;
        if self.calls <= self.good {
            return self.inner.hessian_values(x, values);
        }
        values.fill(f64::NAN);
        self.available
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Options converging on the gradient alone.
fn gtol(gtol: f64) -> MinimizerOptions {
    let mut options = MinimizerOptions::default();
    options.stop.gtol = gtol;
    options.stop.ftol = 0.0;
    options
}

/// Solves with a history; checks one record per accepted step plus x0, values that do not rise
/// (beyond the line search's rounding allowance) and the final record matching the report.
fn solve<F: HessianObjective>(
    options: MinimizerOptions,
    f: &mut F,
    x0: &[f64],
) -> (Report, History) {
    let mut history = History::new();
    let report = SparseNewton::new(options)
        .unwrap()
        .minimize(f, x0, &mut history);
    assert_eq!(history.records.len(), report.iterations + 1);
    for w in history.records.windows(2) {
        assert!(
            w[1].value - w[0].value <= 1e-11 * w[0].value.abs(),
            "values must not rise: {} -> {} at iteration {}",
            w[0].value,
            w[1].value,
            w[1].iteration
        );
        assert!(w[1].step_length > 0.0);
    }
    let last = history.records.last().unwrap();
    assert_eq!(
        (last.value, last.gradient_norm),
        (report.value, report.gradient_norm)
    );
    assert!(report.x.iter().all(|v| v.is_finite()), "{report}");
    assert_eq!(f.eval(&report.x, None), report.value);
    (report, history)
}

#[test]
fn convex_chain_converges_quadratically_from_far() {
    let n = 1000;
    let mut f = convex_chain(n);
    let x0: Vec<f64> = (0..n).map(|i| 5.0 + (i as f64).cos()).collect();
    let (r, history) = solve(gtol(1e-10), &mut f, &x0);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    // Measured: 10 iterations, 11 evaluations (every full step accepted).
    assert!(r.iterations <= 15, "{r}");
    assert_eq!(r.evaluations, r.iterations + 1, "{r}");
    // Quadratic: ‖g_{k+1}‖∞ ≤ C‖g_k‖∞² once ‖g_k‖∞ < 0.1 (measured C ≈ 0.3 for the last two).
    let norms: Vec<f64> = history.records.iter().map(|r| r.gradient_norm).collect();
    let tail: Vec<f64> = norms
        .windows(2)
        .filter(|w| w[0] < 1e-1)
        .map(|w| w[1] / (w[0] * w[0]))
        .collect();
    assert!(tail.len() >= 2, "gradient norms {norms:?}");
    assert!(
        tail.iter().all(|&ratio| ratio <= 1.0),
        "‖g_k+1‖/‖g_k‖² = {tail:?} for ‖g‖ = {norms:?}"
    );
}

#[test]
fn rosenbrock_10d_converges() {
    let mut f = RosenbrockHessian::new(10);
    let x0 = f.inner.start();
    let (r, _) = solve(gtol(1e-10), &mut f, &x0);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(max_abs_diff(&r.x, &f.inner.minimizer()) < 1e-9, "{:?}", r.x);
    // Measured: 22 iterations, 29 evaluations.
    assert!(r.iterations <= 30 && r.evaluations <= 40, "{r}");
}

#[test]
fn indefinite_start_decreases_and_converges_to_a_minimum() {
    let n = 50;
    let mut f = double_well_chain(n);
    let x0: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0).sin()).collect();
    let mut values = vec![0.0; f.hessian_pattern().entries()];
    assert!(f.hessian_values(&x0, &mut values));
    assert!(
        values[0] < 0.0 && f.hessian_pattern().factor(&values).unwrap().shift() > 0.0,
        "H(x0) must be indefinite"
    );
    let (r, history) = solve(gtol(1e-10), &mut f, &x0);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(history.records[1].value < history.records[0].value);
    assert!(r.value < history.records[0].value);
    // A minimum, not a saddle: the Hessian is positive definite there, each |xᵢ| near 1.
    assert!(f.hessian_values(&r.x, &mut values));
    assert_eq!(f.hessian_pattern().factor(&values).unwrap().shift(), 0.0);
    assert!(r.x.iter().all(|v| (v.abs() - 1.0).abs() < 0.2), "{:?}", r.x);
    // Measured: 16 iterations, 51 evaluations.
    assert!(r.iterations <= 25 && r.evaluations <= 70, "{r}");
}

#[test]
fn a_nan_hessian_stops_with_a_finite_iterate() {
    for (good, available) in [(0, true), (3, true), (3, false)] {
        let mut f = FailingHessian {
            inner: convex_chain(20),
            good,
            calls: 0,
            available,
        };
        let x0 = vec![3.0; 20];
        let (r, _) = solve(gtol(1e-10), &mut f, &x0);
        assert_eq!(r.stop_reason, StopReason::NonFinite, "{r}");
        assert!(!r.stop_reason.is_converged());
        assert_eq!(r.iterations, good, "{r}");
        if good == 0 {
            assert_eq!((r.x.as_slice(), r.evaluations), (x0.as_slice(), 1));
        }
    }
}

/// `f(x) = ½xᵀAx − x₀` with `A = [[1, 1000], [1000, 1]]`: even `A + 10²·diag|A|` is indefinite.
struct Saddle {
    pattern: SymmetricPattern,
}

impl Objective for Saddle {
    fn dim(&self) -> usize {
        2
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        if let Some(g) = grad {
            g[0] = x[0] + 1000.0 * x[1] - 1.0;
            g[1] = 1000.0 * x[0] + x[1];
        }
        0.5 * (x[0] * x[0] + x[1] * x[1]) + 1000.0 * x[0] * x[1] - x[0]
    }
}

impl HessianObjective for Saddle {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        &self.pattern
    }
    fn hessian_values(&mut self, _: &[f64], values: &mut [f64]) -> bool {
        values.copy_from_slice(&[1.0, 1000.0, 1.0]);
        true
    }
}

#[test]
fn no_shift_up_to_the_largest_is_a_singular_system() {
    let mut f = Saddle {
        pattern: SymmetricPattern::new(2, &[(0, 0), (1, 0), (1, 1)]).unwrap(),
    };
    let (r, _) = solve(MinimizerOptions::default(), &mut f, &[0.0, 0.0]);
    assert_eq!(r.stop_reason, StopReason::SingularSystem, "{r}");
    assert_eq!((r.iterations, r.evaluations), (0, 1));
    assert_eq!(r.x, vec![0.0, 0.0]);
}

/// `Σ (xᵢ − 2)²` for `x₀ < 1`, NaN beyond (the minimiser lies in the NaN region); `H = 2I`.
struct NanWall {
    pattern: SymmetricPattern,
}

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
}

impl HessianObjective for NanWall {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        &self.pattern
    }
    fn hessian_values(&mut self, _: &[f64], values: &mut [f64]) -> bool {
        values.copy_from_slice(&[2.0, 0.0, 2.0]);
        true
    }
}

#[test]
fn a_wall_of_non_finite_values_ends_with_the_last_finite_iterate() {
    // Every direction points at (2, 2) across the wall x₀ = 1: the line searches step back from
    // it until no step meets the Wolfe conditions, at any shift (measured: 1 iteration to within
    // rounding of the wall, then 7 failed searches, 163 evaluations).
    let mut f = NanWall {
        pattern: tridiagonal(2),
    };
    let (r, _) = solve(MinimizerOptions::default(), &mut f, &[0.0, 0.0]);
    assert_eq!(r.stop_reason, StopReason::NonFinite, "{r}");
    assert!(r.x[0] < 1.0 && r.x[0] > 0.85, "{:?}", r.x);
    assert!(r.iterations > 0 && r.value < 8.0, "{r}");
}

#[test]
fn limits_and_observer_stop() {
    let x0: Vec<f64> = vec![5.0; 30];
    let mut options = gtol(1e-10);
    options.stop.max_iterations = 2;
    let (r, _) = solve(options, &mut convex_chain(30), &x0);
    assert_eq!(
        (r.stop_reason, r.iterations),
        (StopReason::MaxIterations, 2)
    );

    let mut options = gtol(1e-10);
    options.stop.max_evaluations = 3;
    let (r, _) = solve(options, &mut convex_chain(30), &x0);
    assert_eq!(
        (r.stop_reason, r.evaluations),
        (StopReason::MaxEvaluations, 3)
    );

    let mut stop_at_one = FnObserver(|record: &solvers::IterRecord| {
        if record.iteration == 1 {
            Control::Stop
        } else {
            Control::Continue
        }
    });
    let r = SparseNewton::default().minimize(&mut convex_chain(30), &x0, &mut stop_at_one);
    assert_eq!((r.stop_reason, r.iterations), (StopReason::UserStop, 1));
}

#[test]
fn construction() {
    let bounded = MinimizerOptions {
        bounds: Some(solvers::Bounds::uniform(2, 0.0, 1.0).unwrap()),
        ..Default::default()
    };
    assert_eq!(
        SparseNewton::new(bounded).err(),
        Some(MinimizerError::BoundsUnsupported {
            name: "sparse-newton"
        })
    );
    assert_eq!(
        SparseNewton::default().options(),
        &MinimizerOptions::default()
    );
}
