//! L-BFGS-B (feature `lbfgsb`): bound-constrained minimisers on a bound, KKT conditions,
//! infeasible starts, unconstrained use and concurrent solves.
#![cfg(feature = "lbfgsb")]

use solvers::testing::{Counting, Rosenbrock};
use solvers::{
    Bounds, History, Lbfgsb, Minimizer, MinimizerOptions, NoObserver, Objective, StopReason,
};

/// Rosenbrock on x₁ ≤ 0.5 (pairs (x₁, x₂) of the extended function): the constrained minimiser
/// is x₁ = 0.5 on the bound, x₂ = x₁² = 0.25, f = 0.25 per pair, with ∂f/∂x₁ = −1 < 0 there —
/// the KKT sign for an active upper bound (multiplier 1).
fn bounded(n: usize) -> Bounds {
    let lower = vec![-2.0; n];
    let upper = (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 2.0 }).collect();
    Bounds::new(lower, upper).unwrap()
}

fn check_kkt(f: &mut dyn Objective, bounds: &Bounds, x: &[f64]) {
    let mut g = vec![0.0; x.len()];
    f.eval(x, Some(&mut g));
    assert!(bounds.projected_gradient_norm(x, &g) <= 1e-5);
    for (i, &xi) in x.iter().enumerate() {
        assert!(
            bounds.lower()[i] <= xi && xi <= bounds.upper()[i],
            "feasible"
        );
        if i % 2 == 0 {
            assert_eq!(xi, 0.5, "x{i} sits exactly on its bound");
            assert!((g[i] + 1.0).abs() < 1e-4, "multiplier {}", -g[i]);
        } else {
            assert!(g[i].abs() <= 1e-5);
        }
    }
}

#[test]
fn bounded_rosenbrock_2d_minimiser_on_the_bound() {
    let bounds = bounded(2);
    let solver = Lbfgsb::with_bounds(bounds.clone());
    let mut f = Counting::new(Rosenbrock::new(2));
    let mut history = History::new();
    let r = solver.minimize(&mut f, &[-1.2, 1.0], &mut history);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!(
        (r.x[0] - 0.5).abs() < 1e-12 && (r.x[1] - 0.25).abs() < 1e-5,
        "{:?}",
        r.x
    );
    assert!((r.value - 0.25).abs() < 1e-9);
    check_kkt(&mut f.inner, &bounds, &r.x);
    assert_eq!(r.evaluations, f.evaluations);
    assert!(r.evaluations <= 36, "{} evaluations", r.evaluations); // measured 30
    assert_eq!(history.records.len(), r.iterations + 1);
    for w in history.records.windows(2) {
        assert!(w[1].value <= w[0].value);
    }
}

#[test]
fn bounded_extended_rosenbrock_100d() {
    let bounds = bounded(100);
    let mut f = Rosenbrock::new(100);
    let x0 = f.start();
    let r = Lbfgsb::with_bounds(bounds.clone()).minimize(&mut f, &x0, &mut NoObserver);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance, "{r}");
    assert!((r.value - 12.5).abs() < 1e-7, "{}", r.value);
    check_kkt(&mut f, &bounds, &r.x);
    assert!(r.evaluations <= 36, "{} evaluations", r.evaluations); // measured 30
}

#[test]
fn infeasible_start_is_projected() {
    let bounds = Bounds::uniform(2, 2.0, 3.0).unwrap();
    let mut history = History::new();
    let r = Lbfgsb::with_bounds(bounds.clone()).minimize(
        &mut Rosenbrock::new(2),
        &[-1.2, 1.0],
        &mut history,
    );
    assert_eq!(
        history.records[0].value,
        Rosenbrock::new(2).eval(&[2.0, 2.0], None)
    );
    // Minimum of the box: x₁ = 2 on its bound, x₂ = 3 on its bound (x₁² = 4 is outside).
    assert!(r.stop_reason.is_converged(), "{r}");
    assert_eq!(r.x, vec![2.0, 3.0]);
}

#[test]
fn unconstrained_matches_scipy_defaults() {
    let mut f = Counting::new(Rosenbrock::new(1000));
    let x0 = f.inner.start();
    let r = Lbfgsb::default().minimize(&mut f, &x0, &mut NoObserver);
    assert!(r.stop_reason.is_converged(), "{r}");
    assert!(r.x.iter().all(|v| (v - 1.0).abs() < 1e-3));
    assert_eq!(r.evaluations, f.evaluations);
    assert!(r.evaluations <= 55, "{} evaluations", r.evaluations); // measured 44
}

#[test]
fn memory_option_is_honoured() {
    let mut f = Rosenbrock::new(2);
    let run = |memory| {
        let options = MinimizerOptions {
            memory,
            ..Default::default()
        };
        Lbfgsb::new(options).unwrap().minimize(
            &mut Rosenbrock::new(2),
            &[-1.2, 1.0],
            &mut NoObserver,
        )
    };
    let (m1, m10) = (run(1), run(10));
    assert!(m1.stop_reason.is_converged() && m10.stop_reason.is_converged());
    assert_ne!(m1.evaluations, m10.evaluations, "m changes the iterates");
    assert!(f.eval(&m10.x, None) < 1e-8);
}

#[test]
fn concurrent_solves_are_serialised_and_deterministic() {
    let solve = || {
        let mut f = Rosenbrock::new(200);
        let x0 = f.start();
        Lbfgsb::with_bounds(bounded(200)).minimize(&mut f, &x0, &mut NoObserver)
    };
    let reference = solve();
    let results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|_| s.spawn(solve)).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for r in results {
        assert_eq!(r.x, reference.x);
        assert_eq!(r.evaluations, reference.evaluations);
        assert_eq!(r.stop_reason, reference.stop_reason);
    }
}

#[test]
#[should_panic(expected = "Lbfgsb::minimize: bounds has length 3, expected 2")]
fn bounds_length_must_match() {
    Lbfgsb::with_bounds(Bounds::uniform(3, 0.0, 1.0).unwrap()).minimize(
        &mut Rosenbrock::new(2),
        &[0.5, 0.5],
        &mut NoObserver,
    );
}

#[test]
fn a_panicking_objective_does_not_block_later_solves() {
    let result = std::panic::catch_unwind(|| {
        let mut f = solvers::FnObjective::new(2, |_: &[f64], _: Option<&mut [f64]>| -> f64 {
            panic!("objective failed")
        });
        Lbfgsb::default().minimize(&mut f, &[0.0, 0.0], &mut NoObserver)
    });
    assert!(result.is_err());
    let r = Lbfgsb::default().minimize(&mut Rosenbrock::new(2), &[-1.2, 1.0], &mut NoObserver);
    assert!(r.stop_reason.is_converged(), "{r}");
}
