//! L-BFGS, gradient descent and the argmin adapter on standard problems (Moré–Garbow–Hillstrom):
//! minimiser, evaluation budget (measured, plus margin; scipy's L-BFGS-B needs about the same),
//! stop reason and the iteration record.

use solvers::testing::{Beale, ChainedRosenbrock, Counting, PowellSingular, Rosenbrock};
use solvers::{
    GradientDescent, History, IterRecord, Lbfgs, Minimizer, MinimizerOptions, NoObserver,
    Objective, Report, StopReason, minimizer_by_name,
};

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// The record matches the report and, for line-search methods, f decreases strictly.
fn check_history(history: &History, report: &Report) {
    let records: &[IterRecord] = &history.records;
    assert_eq!(
        records.len(),
        report.iterations + 1,
        "one record per iteration plus x0"
    );
    for (k, r) in records.iter().enumerate() {
        assert_eq!(r.iteration, k);
    }
    for w in records.windows(2) {
        assert!(
            w[1].value < w[0].value,
            "f must decrease: {} -> {} at iteration {}",
            w[0].value,
            w[1].value,
            w[1].iteration
        );
        assert!(w[1].evaluations > w[0].evaluations);
        assert!(w[1].step_length > 0.0);
    }
    let last = records.last().unwrap();
    assert_eq!(last.value, report.value);
    assert_eq!(last.gradient_norm, report.gradient_norm);
    assert_eq!(last.evaluations, report.evaluations);
    assert_eq!(records[0].step_length, 0.0);
}

fn solve(
    name: &str,
    options: MinimizerOptions,
    obj: &mut dyn Objective,
    x0: &[f64],
) -> (Report, History) {
    let solver = minimizer_by_name(name, options).unwrap();
    let mut history = History::new();
    let report = solver.minimize(obj, x0, &mut history);
    check_history(&history, &report);
    (report, history)
}

#[test]
fn lbfgs_rosenbrock_2d() {
    let mut f = Counting::new(Rosenbrock::new(2));
    let (r, _) = solve("lbfgs", MinimizerOptions::default(), &mut f, &[-1.2, 1.0]);
    assert_eq!(r.evaluations, f.evaluations, "every evaluation is counted");
    assert_eq!(f.gradient_evaluations, f.evaluations);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance);
    assert!(r.gradient_norm <= 1e-5);
    assert!(max_abs_diff(&r.x, &[1.0, 1.0]) < 1e-5, "{:?}", r.x);
    // Measured 45 (36 iterations); scipy's L-BFGS-B takes about the same.
    assert!(r.evaluations <= 55, "{} evaluations", r.evaluations);
}

#[test]
fn lbfgs_extended_rosenbrock_1000d() {
    let mut f = Rosenbrock::new(1000);
    let x0 = f.start();
    let (r, _) = solve("lbfgs", MinimizerOptions::default(), &mut f, &x0);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance);
    assert!(max_abs_diff(&r.x, &f.minimizer()) < 1e-4);
    assert!(r.value < 1e-9);
    // Measured 46.
    assert!(r.evaluations <= 60, "{} evaluations", r.evaluations);
}

#[test]
fn lbfgs_chained_rosenbrock_1000d() {
    // Coupled terms: harder than the extended function, and the count grows with n.
    let mut f = ChainedRosenbrock::new(1000);
    let x0 = f.start();
    let (r, _) = solve("lbfgs", MinimizerOptions::default(), &mut f, &x0);
    assert!(r.stop_reason.is_converged(), "{r}");
    assert!(r.value < 1e-8, "{r}");
    assert!(max_abs_diff(&r.x, &[1.0; 1000]) < 1e-3);
    assert!(r.evaluations <= 7000, "{} evaluations", r.evaluations);
}

#[test]
fn lbfgs_beale() {
    let (r, _) = solve(
        "lbfgs",
        MinimizerOptions::default(),
        &mut Beale,
        &Beale.start(),
    );
    assert_eq!(r.stop_reason, StopReason::GradientTolerance);
    assert!(max_abs_diff(&r.x, &Beale.minimizer()) < 1e-5, "{:?}", r.x);
    // Measured 16.
    assert!(r.evaluations <= 25, "{} evaluations", r.evaluations);
}

#[test]
fn lbfgs_powell_singular() {
    // Singular Hessian at the minimiser: convergence is only linear, and with scipy's defaults
    // the relative-decrease test ends the run (f ≈ 2e-8, as in scipy).
    let x0 = PowellSingular.start();
    let (r, _) = solve(
        "lbfgs",
        MinimizerOptions::default(),
        &mut PowellSingular,
        &x0,
    );
    assert!(r.stop_reason.is_converged(), "{}", r.stop_reason);
    assert!(r.value < 1e-6);
    assert!(max_abs_diff(&r.x, &[0.0; 4]) < 0.05, "{:?}", r.x);
    assert!(r.evaluations <= 40, "{} evaluations", r.evaluations); // measured 30
    // Tighter tolerances get closer to the origin.
    let mut options = MinimizerOptions::default();
    options.stop.ftol = 0.0;
    options.stop.gtol = 1e-10;
    let (r, _) = solve("lbfgs", options, &mut PowellSingular, &x0);
    assert!(r.stop_reason.is_converged(), "{}", r.stop_reason);
    assert!(r.value < 1e-14, "{}", r.value);
    assert!(max_abs_diff(&r.x, &[0.0; 4]) < 5e-3, "{:?}", r.x);
}

#[test]
fn lbfgs_with_small_memory_still_converges() {
    let options = MinimizerOptions {
        memory: 1,
        ..Default::default()
    };
    let mut f = Rosenbrock::new(2);
    let (r, _) = solve("lbfgs", options, &mut f, &[-1.2, 1.0]);
    assert!(r.stop_reason.is_converged(), "{}", r.stop_reason);
    assert!(max_abs_diff(&r.x, &[1.0, 1.0]) < 1e-3);
}

#[test]
fn gradient_descent_baseline() {
    // Rosenbrock's curved valley makes steepest descent crawl: thousands of evaluations where
    // L-BFGS needs 45.
    let mut f = Rosenbrock::new(2);
    let (r, _) = solve("gd", MinimizerOptions::default(), &mut f, &[-1.2, 1.0]);
    assert!(r.stop_reason.is_converged(), "{}", r.stop_reason);
    assert!(max_abs_diff(&r.x, &[1.0, 1.0]) < 0.01, "{:?}", r.x);
    assert!(r.evaluations <= 4500, "{} evaluations", r.evaluations); // measured 3783
    assert!(r.evaluations > 1000);

    // A well-conditioned quadratic converges quickly to the gradient tolerance (with the default
    // ftol the absolute-decrease test would fire first, since f* = 0 < 1).
    let mut q = solvers::FnObjective::new(3, |x: &[f64], g: Option<&mut [f64]>| {
        let c = [1.0, 2.0, 4.0];
        if let Some(g) = g {
            for i in 0..3 {
                g[i] = 2.0 * c[i] * (x[i] - 1.0);
            }
        }
        (0..3).map(|i| c[i] * (x[i] - 1.0).powi(2)).sum()
    });
    let mut options = MinimizerOptions::default();
    options.stop.ftol = 0.0;
    let (r, _) = solve("gd", options, &mut q, &[0.0, 0.0, 0.0]);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance);
    assert!(max_abs_diff(&r.x, &[1.0; 3]) < 1e-5);
    assert!(r.evaluations <= 60, "{} evaluations", r.evaluations);
}

#[test]
fn gradient_descent_and_lbfgs_are_deterministic() {
    let run = |m: &dyn Minimizer| {
        let mut f = Rosenbrock::new(4);
        let x0 = f.start();
        m.minimize(&mut f, &x0, &mut NoObserver)
    };
    for m in [
        Box::new(Lbfgs::default()) as Box<dyn Minimizer>,
        Box::new(GradientDescent::default()),
    ] {
        let (a, b) = (run(m.as_ref()), run(m.as_ref()));
        assert_eq!(a.x, b.x);
        assert_eq!(a.evaluations, b.evaluations);
    }
}

#[test]
#[cfg(feature = "argmin")]
fn argmin_lbfgs_rosenbrock_and_memoisation() {
    let mut f = Counting::new(Rosenbrock::new(2));
    let (r, _) = solve(
        "argmin-lbfgs",
        MinimizerOptions::default(),
        &mut f,
        &[-1.2, 1.0],
    );
    assert!(r.stop_reason.is_converged(), "{}", r.stop_reason);
    assert!(max_abs_diff(&r.x, &[1.0, 1.0]) < 1e-4, "{:?}", r.x);
    // Every evaluation reaching the objective is counted, and each computed value and gradient
    // together: argmin asks for cost and gradient at every trial point and for the gradient again
    // at the accepted one, so without the memo there would be ≥ 2 calls per iteration.
    assert_eq!(f.evaluations, r.evaluations);
    assert_eq!(f.gradient_evaluations, f.evaluations);
    assert!(
        r.evaluations < 2 * r.iterations,
        "{} evaluations",
        r.evaluations
    );
    assert!(r.evaluations <= 55, "{} evaluations", r.evaluations); // measured 46
}

#[test]
#[cfg(feature = "argmin")]
fn argmin_cg_rosenbrock() {
    let mut options = MinimizerOptions::default();
    options.line_search.c2 = 0.1;
    let mut f = Counting::new(Rosenbrock::new(2));
    let (r, _) = solve("argmin-cg", options, &mut f, &[-1.2, 1.0]);
    assert!(r.stop_reason.is_converged(), "{}", r.stop_reason);
    assert!(max_abs_diff(&r.x, &[1.0, 1.0]) < 0.05, "{:?}", r.x);
    assert_eq!(f.evaluations, r.evaluations);
    assert!(r.evaluations <= 150, "{} evaluations", r.evaluations); // measured 115
}

#[test]
#[cfg(feature = "argmin")]
fn argmin_lbfgs_rosenbrock_1000d() {
    let mut f = Rosenbrock::new(1000);
    let x0 = f.start();
    let (r, _) = solve("argmin-lbfgs", MinimizerOptions::default(), &mut f, &x0);
    assert_eq!(r.stop_reason, StopReason::GradientTolerance);
    assert!(max_abs_diff(&r.x, &f.minimizer()) < 1e-4);
    assert!(r.evaluations <= 60, "{} evaluations", r.evaluations); // measured 47
}

/// Central differences of the gradient and of the gradient along v (for the HVP).
#[test]
fn test_problems_have_correct_derivatives() {
    fn check(obj: &mut dyn Objective, x: &[f64]) {
        let n = obj.dim();
        let mut g = vec![0.0; n];
        obj.eval(x, Some(&mut g));
        let h = 1e-6;
        for i in 0..n {
            let mut xp = x.to_vec();
            let mut xm = x.to_vec();
            xp[i] += h;
            xm[i] -= h;
            let fd = (obj.eval(&xp, None) - obj.eval(&xm, None)) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() <= 1e-6 * (1.0 + g[i].abs()),
                "∂{i}: {fd} vs {}",
                g[i]
            );
        }
    }
    check(&mut Rosenbrock::new(4), &[-1.2, 1.0, 0.3, -0.7]);
    check(&mut ChainedRosenbrock::new(5), &[-1.2, 1.0, 0.3, -0.7, 0.9]);
    check(&mut Beale, &[1.1, 0.4]);
    check(&mut PowellSingular, &[3.0, -1.0, 0.2, 1.0]);

    fn check_hvp(f: &mut dyn Objective) {
        let x = [-1.2, 1.0, 0.3, -0.7];
        let v = [0.3, -0.5, 1.0, 0.2];
        let mut hv = [0.0; 4];
        assert!(f.hvp(&x, &v, &mut hv));
        let h = 1e-6;
        let (mut gp, mut gm) = ([0.0; 4], [0.0; 4]);
        let xp: Vec<f64> = x.iter().zip(&v).map(|(a, b)| a + h * b).collect();
        let xm: Vec<f64> = x.iter().zip(&v).map(|(a, b)| a - h * b).collect();
        f.eval(&xp, Some(&mut gp));
        f.eval(&xm, Some(&mut gm));
        for i in 0..4 {
            let fd = (gp[i] - gm[i]) / (2.0 * h);
            assert!((fd - hv[i]).abs() <= 1e-5 * (1.0 + hv[i].abs()));
        }
    }
    check_hvp(&mut Rosenbrock::new(4));
    check_hvp(&mut ChainedRosenbrock::new(4));
    assert!(
        !Beale.hvp(&[1.0, 1.0], &[1.0, 0.0], &mut [0.0; 2]),
        "Beale has no HVP"
    );
}

/// `f = ½ Σ aᵢ xᵢ²` (condition number 10⁴) with a preconditioner whose model is off by a
/// constant factor `c` and, entry by entry, by up to 2× either way: `P = diag(aᵢ/(c·wᵢ))`,
/// `wᵢ ∈ [½, 2]`.
struct ScaledModel {
    a: Vec<f64>,
    w: Vec<f64>,
    c: f64,
}

impl Objective for ScaledModel {
    fn dim(&self) -> usize {
        self.a.len()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        if let Some(g) = grad {
            for ((gi, ai), xi) in g.iter_mut().zip(&self.a).zip(x) {
                *gi = ai * xi;
            }
        }
        0.5 * self.a.iter().zip(x).map(|(a, x)| a * x * x).sum::<f64>()
    }
    fn precondition(&mut self, _x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        for (i, (zi, ri)) in z.iter_mut().zip(r).enumerate() {
            *zi = self.c * self.w[i] * ri / self.a[i];
        }
        true
    }
}

/// Preconditioned L-BFGS learns the scale of its model from the steps: with a model 4× too
/// soft or 4× too stiff, the full step is accepted at almost every iteration (one evaluation
/// each), where an unscaled `H⁰ = P⁻¹` needs two or more.
#[test]
fn lbfgs_learns_the_scale_of_its_preconditioner() {
    let n = 200;
    let a: Vec<f64> = (0..n)
        .map(|i| 10f64.powf(4.0 * i as f64 / (n - 1) as f64))
        .collect();
    let w: Vec<f64> = (0..n)
        .map(|i| 2f64.powf(((i * 37 % 101) as f64 / 50.0) - 1.0))
        .collect();
    let x0: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64 * 0.1).collect();
    for c in [4.0, 0.25] {
        let mut f = ScaledModel {
            a: a.clone(),
            w: w.clone(),
            c,
        };
        let mut options = MinimizerOptions::default();
        options.stop.ftol = 0.0;
        let (r, _) = solve("lbfgs", options, &mut f, &x0);
        println!(
            "c = {c}: {} iterations, {} evaluations",
            r.iterations, r.evaluations
        );
        assert_eq!(r.stop_reason, StopReason::GradientTolerance, "c = {c}");
        assert!(
            r.evaluations * 4 <= r.iterations * 5 + 8,
            "c = {c}: {} iterations, {} evaluations",
            r.iterations,
            r.evaluations
        );
    }
}
