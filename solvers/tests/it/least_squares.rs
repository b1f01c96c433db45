//! Gauss–Newton and Levenberg–Marquardt: the exponential fit `y = a·exp(−b·t) + c` to seeded
//! noisy data (dense and matrix-free paths must agree), Powell's singular function, and failure
//! handling.

use solvers::testing::{ExpFit, PowellSingular};
use solvers::{
    GaussNewton, History, LeastSquares, LeastSquaresMinimizer, LeastSquaresObjective,
    LeastSquaresOptions, LevenbergMarquardt, LineSearchOptions, LinearSolver, Minimizer,
    MinimizerOptions, NoObserver, Objective, Report, StopReason, minimizer_by_name,
};

const TRUTH: [f64; 3] = [2.5, 1.3, 0.5];
const X0: [f64; 3] = [1.0, 1.0, 0.0];

fn fit() -> ExpFit {
    ExpFit::synthetic(50, TRUTH, 0.01, 42)
}

fn options(linear_solver: LinearSolver) -> LeastSquaresOptions {
    LeastSquaresOptions {
        linear_solver,
        ..Default::default()
    }
}

fn solvers(linear_solver: LinearSolver) -> Vec<Box<dyn LeastSquaresMinimizer>> {
    vec![
        Box::new(GaussNewton::new(options(linear_solver), LineSearchOptions::default()).unwrap()),
        Box::new(LevenbergMarquardt::new(options(linear_solver), 1e-3).unwrap()),
    ]
}

/// ‖Jᵀr‖∞ recomputed independently of the solver.
fn gradient_norm(problem: &mut dyn LeastSquares, x: &[f64]) -> f64 {
    let (m, n) = problem.dims();
    let mut r = vec![0.0; m];
    let mut g = vec![0.0; n];
    problem.residual(x, &mut r);
    problem.vjp(x, &r, &mut g);
    g.iter().fold(0.0, |a, v| a.max(v.abs()))
}

fn check_history(history: &History, report: &Report) {
    assert_eq!(history.records.len(), report.iterations + 1);
    for w in history.records.windows(2) {
        assert!(w[1].value < w[0].value, "F must decrease on accepted steps");
    }
    assert_eq!(history.records.last().unwrap().value, report.value);
}

#[test]
fn exponential_fit_converges_near_truth() {
    for solver in solvers(LinearSolver::Auto) {
        let mut problem = fit();
        let mut history = History::new();
        let r = solver.minimize(&mut problem, &X0, &mut history);
        check_history(&history, &r);
        assert_eq!(
            r.stop_reason,
            StopReason::GradientTolerance,
            "{}: {r}",
            solver.name()
        );
        assert!(
            gradient_norm(&mut problem, &r.x) <= 1e-8,
            "{}",
            solver.name()
        );
        assert!((r.gradient_norm - gradient_norm(&mut problem, &r.x)).abs() < 1e-12);
        // 50 points with σ = 0.01: the estimates are within a few standard errors of the truth.
        for (p, t) in r.x.iter().zip(TRUTH) {
            assert!((p - t).abs() < 0.02, "{}: {:?}", solver.name(), r.x);
        }
        // Residual RMS ≈ σ.
        let rms = (2.0 * r.value / 50.0).sqrt();
        assert!((0.005..0.015).contains(&rms), "rms {rms}");
        // Measured 7 residual evaluations for both.
        assert!(
            r.evaluations <= 12,
            "{}: {} evaluations",
            solver.name(),
            r.evaluations
        );
    }
}

#[test]
fn dense_and_matrix_free_paths_agree() {
    for (dense, free) in solvers(LinearSolver::Dense)
        .into_iter()
        .zip(solvers(LinearSolver::MatrixFree))
    {
        let a = dense.minimize(&mut fit(), &X0, &mut NoObserver);
        let b = free.minimize(&mut fit(), &X0, &mut NoObserver);
        // Without a dense Jacobian the dense path builds J from n products J·eⱼ.
        let mut by_columns = fit();
        by_columns.dense_jacobian = false;
        let c = dense.minimize(&mut by_columns, &X0, &mut NoObserver);
        assert_eq!(a.iterations, b.iterations, "{}", dense.name());
        assert_eq!(a.evaluations, b.evaluations, "{}", dense.name());
        for i in 0..3 {
            assert!(
                (a.x[i] - b.x[i]).abs() < 1e-10,
                "{}: {:?} vs {:?}",
                dense.name(),
                a.x,
                b.x
            );
            assert!((a.x[i] - c.x[i]).abs() < 1e-12, "{}", dense.name());
        }
    }
}

#[test]
fn gauss_newton_and_levenberg_marquardt_agree() {
    let s = solvers(LinearSolver::Auto);
    let a = s[0].minimize(&mut fit(), &X0, &mut NoObserver);
    let b = s[1].minimize(&mut fit(), &X0, &mut NoObserver);
    for i in 0..3 {
        assert!((a.x[i] - b.x[i]).abs() < 1e-8);
    }
}

#[test]
fn least_squares_objective_matches_and_lbfgs_finds_the_same_fit() {
    let lm = LevenbergMarquardt::default().minimize(&mut fit(), &X0, &mut NoObserver);
    let mut obj = LeastSquaresObjective::new(fit());
    let mut g = [0.0; 3];
    let f = obj.eval(&lm.x, Some(&mut g));
    assert!((f - lm.value).abs() < 1e-15);
    assert_eq!(obj.last_residual().len(), 50);
    // gtol 1e-7: below ~1e-8 the predicted decrease of f ≈ 1.9e-3 is under its rounding noise
    // and any value-based line search fails.
    let mut options = MinimizerOptions::default();
    options.stop.gtol = 1e-7;
    options.stop.ftol = 0.0;
    let lbfgs = minimizer_by_name("lbfgs", options).unwrap();
    let r = lbfgs.minimize(&mut obj, &X0, &mut NoObserver);
    assert!(r.stop_reason.is_converged(), "{r}");
    for i in 0..3 {
        assert!((r.x[i] - lm.x[i]).abs() < 1e-6, "{:?} vs {:?}", r.x, lm.x);
    }
    // A first-order method needs many more evaluations than GN/LM here.
    assert!(r.evaluations > lm.evaluations);
}

#[test]
fn powell_singular_least_squares() {
    for solver in solvers(LinearSolver::Auto) {
        let mut history = History::new();
        let r = solver.minimize(&mut PowellSingular, &PowellSingular.start(), &mut history);
        check_history(&history, &r);
        assert_eq!(
            r.stop_reason,
            StopReason::GradientTolerance,
            "{}: {r}",
            solver.name()
        );
        assert!(r.value < 1e-11, "{}: {r}", solver.name());
        assert!(
            r.x.iter().all(|v| v.abs() < 2e-3),
            "{}: {:?}",
            solver.name(),
            r.x
        );
        assert!(r.evaluations <= 20, "{}: {}", solver.name(), r.evaluations); // measured 13
    }
}

#[test]
fn levenberg_marquardt_rejects_non_finite_trials() {
    // The exponential fit with residuals NaN when b < 0 (growing exponentials): LM treats such
    // trials as rejected steps, raises μ, and still converges.
    struct Guarded(ExpFit, usize);
    impl LeastSquares for Guarded {
        fn dims(&self) -> (usize, usize) {
            self.0.dims()
        }
        fn residual(&mut self, x: &[f64], r: &mut [f64]) {
            if x[1] < 0.0 {
                self.1 += 1;
                r.fill(f64::NAN);
            } else {
                self.0.residual(x, r);
            }
        }
        fn jvp(&mut self, x: &[f64], v: &[f64], jv: &mut [f64]) {
            self.0.jvp(x, v, jv)
        }
        fn vjp(&mut self, x: &[f64], w: &[f64], jtw: &mut [f64]) {
            self.0.vjp(x, w, jtw)
        }
    }
    let mut problem = Guarded(fit(), 0);
    // From b = 5 the first (lightly damped) steps overshoot to b ≈ −12.
    let r = LevenbergMarquardt::new(LeastSquaresOptions::default(), 1e-6)
        .unwrap()
        .minimize(&mut problem, &[1.0, 5.0, 2.0], &mut NoObserver);
    assert!(problem.1 > 0, "the test must reach the NaN region");
    assert!(r.stop_reason.is_converged(), "{r}");
    for (p, t) in r.x.iter().zip(TRUTH) {
        assert!((p - t).abs() < 0.02, "{:?}", r.x);
    }
}

#[test]
fn least_squares_limits_and_validation() {
    let mut o = LeastSquaresOptions::default();
    o.stop.max_iterations = 2;
    for solver in [
        Box::new(GaussNewton::new(o.clone(), LineSearchOptions::default()).unwrap())
            as Box<dyn LeastSquaresMinimizer>,
        Box::new(LevenbergMarquardt::new(o.clone(), 1e-3).unwrap()),
    ] {
        let r = solver.minimize(&mut fit(), &X0, &mut NoObserver);
        assert_eq!(
            r.stop_reason,
            StopReason::MaxIterations,
            "{}",
            solver.name()
        );
        assert_eq!(r.iterations, 2);
    }
    let err = LevenbergMarquardt::new(LeastSquaresOptions::default(), 0.0).unwrap_err();
    assert_eq!(err.field, "tau");
    let bad = LeastSquaresOptions {
        xtol: -1.0,
        ..Default::default()
    };
    assert_eq!(bad.validate().unwrap_err().field, "xtol");
    let bad = LeastSquaresOptions {
        cg_max_iterations: Some(0),
        ..Default::default()
    };
    assert_eq!(
        GaussNewton::new(bad, LineSearchOptions::default())
            .unwrap_err()
            .field,
        "cg_max_iterations"
    );
    let bad = LeastSquaresOptions {
        cg_rtol: 0.0,
        ..Default::default()
    };
    assert_eq!(bad.validate().unwrap_err().field, "cg_rtol");
}

#[test]
fn least_squares_non_finite_start_and_length_check() {
    struct Nan;
    impl LeastSquares for Nan {
        fn dims(&self) -> (usize, usize) {
            (2, 1)
        }
        fn residual(&mut self, _: &[f64], r: &mut [f64]) {
            r.fill(f64::NAN);
        }
        fn jvp(&mut self, _: &[f64], _: &[f64], jv: &mut [f64]) {
            jv.fill(0.0);
        }
        fn vjp(&mut self, _: &[f64], _: &[f64], jtw: &mut [f64]) {
            jtw.fill(0.0);
        }
    }
    for solver in solvers(LinearSolver::Auto) {
        let r = solver.minimize(&mut Nan, &[1.0], &mut NoObserver);
        assert_eq!(r.stop_reason, StopReason::NonFinite, "{}", solver.name());
        assert_eq!((r.iterations, r.evaluations), (0, 1));
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            solver.minimize(&mut fit(), &[1.0], &mut NoObserver)
        }));
        let message = *result.unwrap_err().downcast::<String>().unwrap();
        assert!(message.contains("x0 has length 1, expected 3"), "{message}");
    }
}

#[test]
fn least_squares_objective_works_with_every_minimizer() {
    // The adapter makes a least-squares problem usable by any first-order minimiser.
    let m: Box<dyn Minimizer> = minimizer_by_name("gd", MinimizerOptions::default()).unwrap();
    let r = m.minimize(
        &mut LeastSquaresObjective::new(PowellSingular),
        &PowellSingular.start(),
        &mut NoObserver,
    );
    assert!(r.value < 1e-4, "{r}");
}
