//! Stop reasons other than convergence, observers, option validation and programming errors,
//! for every minimiser available under the enabled features.

use solvers::testing::{Counting, Rosenbrock};
use solvers::{
    Bounds, Control, FnObjective, FnObserver, History, IterRecord, Log, MINIMIZER_NAMES, Minimizer,
    MinimizerError, MinimizerOptions, NoObserver, Objective, Observers, OptionError, StopReason,
    minimizer_by_name,
};

/// The minimisers compiled in.
fn available() -> Vec<Box<dyn Minimizer>> {
    MINIMIZER_NAMES
        .iter()
        .filter_map(|name| minimizer_by_name(name, MinimizerOptions::default()).ok())
        .collect()
}

fn with_options(name: &str, edit: impl FnOnce(&mut MinimizerOptions)) -> Box<dyn Minimizer> {
    let mut options = MinimizerOptions::default();
    edit(&mut options);
    minimizer_by_name(name, options).unwrap()
}

/// `f(x) = Σ (xᵢ − 2)²` for `x₀ < 1`, NaN beyond: the minimiser lies in the NaN region, so every
/// solver runs into the wall.
fn nan_wall() -> FnObjective<impl FnMut(&[f64], Option<&mut [f64]>) -> f64> {
    FnObjective::new(2, |x: &[f64], g: Option<&mut [f64]>| {
        if x[0] >= 1.0 {
            return f64::NAN;
        }
        if let Some(g) = g {
            for i in 0..2 {
                g[i] = 2.0 * (x[i] - 2.0);
            }
        }
        x.iter().map(|v| (v - 2.0).powi(2)).sum()
    })
}

#[test]
fn non_finite_values_end_with_the_last_finite_iterate() {
    for m in available() {
        let mut f = nan_wall();
        let mut history = History::new();
        let r = m.minimize(&mut f, &[0.0, 0.0], &mut history);
        assert_eq!(r.stop_reason, StopReason::NonFinite, "{}: {r}", m.name());
        assert!(r.value.is_finite() && r.x[0] < 1.0, "{}: {r}", m.name());
        let last = history.records.last().unwrap();
        assert_eq!(last.value, r.value, "{}", m.name());
        assert_eq!(last.iteration, r.iterations, "{}", m.name());
        // The report's x is the iterate its value belongs to.
        assert_eq!(f.eval(&r.x, None), r.value, "{}", m.name());
        if matches!(m.name(), "lbfgs" | "gd" | "lbfgsb") {
            // These made progress towards the wall before giving up (f(x0) = 8).
            assert!(r.iterations > 0 && r.value < 8.0, "{}: {r}", m.name());
        }
    }
}

#[test]
fn non_finite_start_is_reported_at_once() {
    for m in available() {
        let mut f = FnObjective::new(2, |_: &[f64], _: Option<&mut [f64]>| f64::NAN);
        let r = m.minimize(&mut f, &[0.5, 0.5], &mut NoObserver);
        assert_eq!(r.stop_reason, StopReason::NonFinite, "{}", m.name());
        assert_eq!((r.iterations, r.evaluations), (0, 1), "{}", m.name());
        assert_eq!(r.x, vec![0.5, 0.5]);
    }
}

#[test]
fn line_search_steps_back_from_a_non_finite_region() {
    // Σ cᵢ(xᵢ − 1)², c = (1, 100), defined only on the box |xᵢ − 1| ≤ 0.4 (+∞ outside). From
    // (0.7, 0.7) the first trial step (unit length, nearly along x₂) leaves the box; the line
    // search bisects back, and the solve converges.
    for name in ["lbfgs", "gd"] {
        let outside = std::cell::Cell::new(0);
        let mut f = FnObjective::new(2, |x: &[f64], g: Option<&mut [f64]>| {
            if x.iter().any(|v| (v - 1.0).abs() > 0.4) {
                outside.set(outside.get() + 1);
                return f64::INFINITY;
            }
            let c = [1.0, 100.0];
            if let Some(g) = g {
                for i in 0..2 {
                    g[i] = 2.0 * c[i] * (x[i] - 1.0);
                }
            }
            (0..2).map(|i| c[i] * (x[i] - 1.0).powi(2)).sum()
        });
        let m = minimizer_by_name(name, MinimizerOptions::default()).unwrap();
        let r = m.minimize(&mut f, &[0.7, 0.7], &mut NoObserver);
        assert!(
            outside.get() > 0,
            "{name}: the test must reach the non-finite region"
        );
        assert!(r.stop_reason.is_converged(), "{name}: {r}");
        assert!(
            (r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] - 1.0).abs() < 1e-4,
            "{name}: {r}"
        );
    }
}

#[test]
fn observer_can_stop() {
    for m in available() {
        let mut f = Rosenbrock::new(2);
        let mut seen = Vec::new();
        let mut stop_at_5 = FnObserver(|r: &IterRecord| {
            seen.push(r.iteration);
            if r.iteration == 5 {
                Control::Stop
            } else {
                Control::Continue
            }
        });
        let r = m.minimize(&mut f, &[-1.2, 1.0], &mut stop_at_5);
        assert_eq!(r.stop_reason, StopReason::UserStop, "{}", m.name());
        assert_eq!(r.iterations, 5, "{}", m.name());
        assert_eq!(seen, vec![0, 1, 2, 3, 4, 5], "{}", m.name());
        assert_eq!(f.eval(&r.x, None), r.value, "{}", m.name());
    }
}

#[test]
fn iteration_and_evaluation_limits() {
    for name in MINIMIZER_NAMES {
        if minimizer_by_name(name, MinimizerOptions::default()).is_err() {
            continue; // feature off
        }
        let m = with_options(name, |o| o.stop.max_iterations = 3);
        let mut f = Counting::new(Rosenbrock::new(2));
        let r = m.minimize(&mut f, &[-1.2, 1.0], &mut NoObserver);
        assert_eq!(r.stop_reason, StopReason::MaxIterations, "{name}");
        assert_eq!(r.iterations, 3, "{name}");
        assert_eq!(r.evaluations, f.evaluations, "{name}");

        let m = with_options(name, |o| o.stop.max_iterations = 0);
        let r = m.minimize(&mut Rosenbrock::new(2), &[-1.2, 1.0], &mut NoObserver);
        assert_eq!(r.stop_reason, StopReason::MaxIterations, "{name}");
        assert_eq!((r.iterations, r.evaluations), (0, 1), "{name}");
        assert_eq!(r.x, vec![-1.2, 1.0]);

        let m = with_options(name, |o| o.stop.max_evaluations = 10);
        let mut f = Counting::new(Rosenbrock::new(2));
        let r = m.minimize(&mut f, &[-1.2, 1.0], &mut NoObserver);
        assert_eq!(r.stop_reason, StopReason::MaxEvaluations, "{name}");
        assert!(r.evaluations <= 10, "{name}: {}", r.evaluations);
        assert_eq!(r.evaluations, f.evaluations, "{name}");
        assert_eq!(f.eval(&r.x, None), r.value, "{name}");
    }
}

#[test]
fn inconsistent_gradient_fails_the_line_search() {
    // The gradient has the wrong sign: every "descent" direction goes uphill.
    for name in ["lbfgs", "gd"] {
        let mut f = FnObjective::new(1, |x: &[f64], g: Option<&mut [f64]>| {
            if let Some(g) = g {
                g[0] = -2.0 * x[0];
            }
            x[0] * x[0]
        });
        let m = minimizer_by_name(name, MinimizerOptions::default()).unwrap();
        let r = m.minimize(&mut f, &[1.0], &mut NoObserver);
        assert_eq!(r.stop_reason, StopReason::LineSearchFailed, "{name}");
        assert_eq!(r.x, vec![1.0]);
        assert!(r.evaluations <= 21);
    }
}

#[test]
#[should_panic(expected = "Lbfgs::minimize: x0 has length 3, expected 2")]
fn wrong_x0_length_panics_with_both_lengths() {
    let m = minimizer_by_name("lbfgs", MinimizerOptions::default()).unwrap();
    m.minimize(&mut Rosenbrock::new(2), &[0.0, 0.0, 0.0], &mut NoObserver);
}

#[test]
fn every_available_minimizer_checks_x0_length() {
    for m in available() {
        let name = m.name();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            m.minimize(&mut Rosenbrock::new(2), &[0.0], &mut NoObserver)
        }));
        let message = *result.unwrap_err().downcast::<String>().unwrap();
        assert!(
            message.contains("x0 has length 1, expected 2"),
            "{name}: {message}"
        );
    }
}

#[test]
fn option_validation_names_field_and_value() {
    type Edit = Box<dyn Fn(&mut MinimizerOptions)>;
    let cases: Vec<(Edit, &str, &str)> = vec![
        (Box::new(|o| o.memory = 0), "memory", "0"),
        (Box::new(|o| o.stop.gtol = -1.0), "stop.gtol", "-1"),
        (Box::new(|o| o.stop.ftol = f64::NAN), "stop.ftol", "NaN"),
        (
            Box::new(|o| o.stop.max_evaluations = 0),
            "stop.max_evaluations",
            "0",
        ),
        (Box::new(|o| o.line_search.c1 = 0.0), "line_search.c1", "0"),
        (
            Box::new(|o| o.line_search.c2 = 1e-5),
            "line_search.c2",
            "0.00001",
        ),
        (Box::new(|o| o.line_search.c2 = 1.0), "line_search.c2", "1"),
        (
            Box::new(|o| o.line_search.max_evaluations = 0),
            "line_search.max_evaluations",
            "0",
        ),
    ];
    for (edit, field, value) in cases {
        let mut options = MinimizerOptions::default();
        edit(&mut options);
        let err = options.validate().unwrap_err();
        assert_eq!((err.field, err.value.as_str()), (field, value));
        assert!(
            err.to_string().contains(field) && err.to_string().contains(value),
            "{err}"
        );
        let by_name = minimizer_by_name("lbfgs", options).err().unwrap();
        assert_eq!(by_name, MinimizerError::InvalidOption(err));
    }
    assert!(MinimizerOptions::default().validate().is_ok());
}

#[test]
fn bounds_validation() {
    let err = Bounds::new(vec![0.0, 2.0], vec![1.0, 1.0]).unwrap_err();
    assert_eq!(err.field, "bounds");
    assert!(err.value.contains("[2, 1]"), "{err}");
    let err = Bounds::new(vec![0.0], vec![1.0, 2.0]).unwrap_err();
    assert!(err.value.contains("1 lower / 2 upper"), "{err}");
    let err = Bounds::new(vec![f64::NAN], vec![1.0]).unwrap_err();
    assert_eq!(err.field, "bounds.lower");
    assert!(Bounds::uniform(3, f64::NEG_INFINITY, f64::INFINITY).is_ok());
    // KKT measure: at an upper bound a negative gradient component is optimal.
    let b = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    assert_eq!(b.projected_gradient_norm(&[1.0, 0.5], &[-3.0, 0.0]), 0.0);
    assert_eq!(b.projected_gradient_norm(&[1.0, 0.5], &[3.0, 0.0]), 1.0);
    assert_eq!(b.projected_gradient_norm(&[0.5, 0.5], &[0.1, -0.2]), 0.2);
    assert!(
        b.projected_gradient_norm(&[0.5, 0.5], &[f64::NAN, 0.0])
            .is_nan()
    );
}

#[test]
fn construction_by_name_errors() {
    let err = minimizer_by_name("newton", MinimizerOptions::default())
        .err()
        .unwrap();
    assert_eq!(
        err,
        MinimizerError::Unknown {
            name: "newton".into()
        }
    );
    assert!(err.to_string().contains("newton") && err.to_string().contains("lbfgs"));

    let bounded = MinimizerOptions {
        bounds: Some(Bounds::uniform(2, 0.0, 1.0).unwrap()),
        ..Default::default()
    };
    for name in ["lbfgs", "gd"] {
        let err = minimizer_by_name(name, bounded.clone()).err().unwrap();
        assert!(
            matches!(err, MinimizerError::BoundsUnsupported { .. }),
            "{err}"
        );
    }
    #[cfg(not(feature = "lbfgsb"))]
    assert_eq!(
        minimizer_by_name("lbfgsb", MinimizerOptions::default())
            .err()
            .unwrap(),
        MinimizerError::FeatureDisabled {
            name: "lbfgsb",
            feature: "lbfgsb"
        }
    );
    #[cfg(feature = "lbfgsb")]
    assert_eq!(
        minimizer_by_name("lbfgsb", bounded).unwrap().name(),
        "lbfgsb"
    );
    #[cfg(not(feature = "argmin"))]
    assert!(matches!(
        minimizer_by_name("argmin-cg", MinimizerOptions::default())
            .err()
            .unwrap(),
        MinimizerError::FeatureDisabled {
            feature: "argmin",
            ..
        }
    ));
    for m in available() {
        assert!(MINIMIZER_NAMES.contains(&m.name()));
    }
}

#[test]
fn stop_reason_names_are_distinct() {
    let names: std::collections::HashSet<_> = StopReason::ALL.iter().map(|r| r.as_str()).collect();
    assert_eq!(names.len(), StopReason::ALL.len());
    assert_eq!(StopReason::NonFinite.as_str(), "non_finite");
    assert_eq!(StopReason::SingularSystem.as_str(), "singular_system");
    assert!(!StopReason::SingularSystem.is_converged());
    assert!(
        StopReason::GradientTolerance
            .to_string()
            .contains("gradient")
    );
    assert!(StopReason::RelativeDecrease.is_converged());
    assert!(!StopReason::UserStop.is_converged());
}

#[test]
fn observers_combine() {
    let mut history = History::new();
    let mut log = Log::new(Vec::new(), 10);
    let mut count = 0;
    let mut counter = FnObserver(|_: &IterRecord| {
        count += 1;
        Control::Continue
    });
    let mut all = Observers::new()
        .with(&mut history)
        .with(&mut log)
        .with(&mut counter);
    let m = minimizer_by_name("lbfgs", MinimizerOptions::default()).unwrap();
    let r = m.minimize(&mut Rosenbrock::new(2), &[-1.2, 1.0], &mut all);
    drop(all);
    assert_eq!(history.records.len(), r.iterations + 1);
    assert_eq!(count, r.iterations + 1);
    let text = String::from_utf8(log.into_inner()).unwrap();
    assert_eq!(text.lines().count(), r.iterations / 10 + 1);
    assert!(text.starts_with("iter      0"), "{text}");
}

#[test]
fn any_observer_stopping_stops_all() {
    let mut history = History::new();
    let mut stopper = FnObserver(|r: &IterRecord| {
        if r.iteration == 2 {
            Control::Stop
        } else {
            Control::Continue
        }
    });
    let mut all = Observers::new().with(&mut stopper).with(&mut history);
    let m = minimizer_by_name("gd", MinimizerOptions::default()).unwrap();
    let r = m.minimize(&mut Rosenbrock::new(2), &[-1.2, 1.0], &mut all);
    drop(all);
    assert_eq!(r.stop_reason, StopReason::UserStop);
    assert_eq!(
        history.records.len(),
        3,
        "later observers still see the last record"
    );
}

#[test]
fn option_error_display() {
    let e = OptionError {
        field: "stop.gtol",
        value: "-1".into(),
        requirement: "finite and >= 0",
    };
    assert_eq!(
        e.to_string(),
        "invalid option `stop.gtol` = -1: must be finite and >= 0"
    );
}
