//! The closed-form DeWitt distance on 2×2 SPD matrices against numerically computed geodesics:
//! the discretised path energy `N Σ_s (tr((g⁻¹Δ)²) + λ (tr g⁻¹Δ)²) √det g` (g at step
//! midpoints, Δ the step) minimised by L-BFGS over the interior points of the path, which are
//! parametrised by log-Cholesky factors so that they stay positive definite.

use autodiff::{Function, Scalar, Var, concat_rows};
use elastica::energy::elastic_distance::{Sym2, dewitt_distance2};
use elastica::objective::TapeObjective;
use solvers::{Lbfgs, Minimizer, MinimizerOptions, NoObserver, StopCriteria};

/// Path energy between fixed ends over `steps` steps; variables `(p, q, r)` per interior point
/// with `L = [[e^p, 0], [q, e^r]]`, `g = L Lᵀ`.
struct PathEnergy {
    ends: [Sym2; 2],
    lambda: f64,
    steps: usize,
}

fn cholesky_params(g: &Sym2) -> [f64; 3] {
    let l00 = g.xx.sqrt();
    let l10 = g.xy / l00;
    [l00.ln(), l10, (g.yy - l10 * l10).sqrt().ln()]
}

impl Function for PathEnergy {
    fn dim(&self) -> usize {
        3 * (self.steps - 1)
    }

    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let tape = x.tape();
        let n = self.steps - 1;
        let x = x.reshape(n, 3);
        let (l00, q, l11) = (x.cols(0, 1).exp(), x.cols(1, 1), x.cols(2, 1).exp());
        let interior = [l00.square(), l00 * q, q.square() + l11.square()];
        let [a, b] = self.ends;
        let full = |k: usize, inner: Var<'t, T>| {
            let end = |g: Sym2| tape.scalar([g.xx, g.xy, g.yy][k]);
            concat_rows(&[end(a), inner, end(b)])
        };
        let [xx, xy, yy] = [0, 1, 2].map(|k| full(k, interior[k]));
        let (s, m) = (self.steps, self.steps);
        let mid = |v: Var<'t, T>| (v.rows(0, m) + v.rows(1, m)) * 0.5;
        let step = |v: Var<'t, T>| v.rows(1, s) - v.rows(0, s);
        let (gxx, gxy, gyy) = (mid(xx), mid(xy), mid(yy));
        let (dxx, dxy, dyy) = (step(xx), step(xy), step(yy));
        let det = gxx * gyy - gxy * gxy;
        // t = tr(g⁻¹Δ); tr((g⁻¹Δ)²) = t² − 2 det Δ / det g (2×2)
        let t = (gyy * dxx + gxx * dyy - gxy * dxy * 2.0) / det;
        let tr_sq = t * t - (dxx * dyy - dxy * dxy) * 2.0 / det;
        ((tr_sq + t * t * self.lambda) * det.sqrt()).sum() * self.steps as f64
    }
}

/// The minimal discrete path energy (≈ d² for a constant-speed geodesic).
fn numerical_distance2(g0: Sym2, g1: Sym2, lambda: f64, steps: usize) -> f64 {
    let energy = PathEnergy {
        ends: [g0, g1],
        lambda,
        steps,
    };
    let (p0, p1) = (cholesky_params(&g0), cholesky_params(&g1));
    // start from the straight line in the Cholesky parameters
    let x0: Vec<f64> = (1..steps)
        .flat_map(|s| {
            let t = s as f64 / steps as f64;
            (0..3).map(move |k| (1.0 - t) * p0[k] + t * p1[k])
        })
        .collect();
    let options = MinimizerOptions {
        memory: 20,
        stop: StopCriteria {
            gtol: 1e-11,
            ftol: 0.0,
            max_iterations: 20_000,
            max_evaluations: 40_000,
        },
        ..MinimizerOptions::default()
    };
    let report = Lbfgs::new(options).unwrap().minimize(
        &mut TapeObjective::new(energy),
        &x0,
        &mut NoObserver,
    );
    report.value
}

fn sym(xx: f64, xy: f64, yy: f64) -> Sym2 {
    Sym2 { xx, xy, yy }
}

#[test]
fn closed_form_matches_numerical_geodesics() {
    let cases = [
        // (g0, g1, λ, label)
        (sym(1.0, 0.3, 2.0), sym(3.0, 0.9, 6.0), 0.0, "conformal"),
        (
            sym(1.0, 0.3, 2.0),
            sym(2.5, -0.4, 0.7),
            0.0,
            "generic λ = 0",
        ),
        (
            sym(1.0, 0.3, 2.0),
            sym(2.5, -0.4, 0.7),
            1.5,
            "generic λ = 1.5",
        ),
        (
            sym(0.5, 0.1, 0.4),
            sym(1.5, 1.2, 1.1),
            -0.3,
            "generic λ = -0.3",
        ),
        (
            sym(1.0, 0.0, 1.0),
            sym(5.8, 0.0, 0.24),
            -0.45,
            "wide angle (θ ≈ 0.8π)",
        ),
    ];
    for (g0, g1, lambda, label) in cases {
        let closed = dewitt_distance2(&g0, &g1, lambda);
        let numerical = numerical_distance2(g0, g1, lambda, 96);
        let rel = (numerical.sqrt() - closed.sqrt()).abs() / closed.sqrt();
        eprintln!(
            "{label}: closed-form d = {:.9}, numerical d = {:.9}, relative difference {rel:.2e}",
            closed.sqrt(),
            numerical.sqrt()
        );
        assert!(
            rel < 1e-3,
            "{label}: closed form {closed} vs numerical {numerical}"
        );
    }
}

#[test]
fn saturates_beyond_the_cone_angle() {
    // θ > π: the closed form is (s0 + s1)², an infimum over paths that approach degenerate
    // metrics. Discrete paths undershoot it near the cone point (the midpoint rule underestimates
    // long steps there) and converge to it from below, at first order in 1/N.
    let (g0, g1, lambda) = (sym(1.0, 0.0, 1.0), sym(6.0, 0.0, 0.05), -0.45);
    let beta = lambda + 0.5;
    let s = |g: &Sym2| 4.0 * (beta * g.det().sqrt()).sqrt();
    let closed = dewitt_distance2(&g0, &g1, lambda).sqrt();
    assert!((closed - (s(&g0) + s(&g1))).abs() <= 1e-12 * closed);
    let gaps: Vec<f64> = [48, 96, 192]
        .map(|n| (closed - numerical_distance2(g0, g1, lambda, n).sqrt()) / closed)
        .to_vec();
    eprintln!(
        "saturated: closed-form d = {closed:.9}, relative gaps of discrete geodesics (N = 48, 96, 192): {:.2e} {:.2e} {:.2e}",
        gaps[0], gaps[1], gaps[2]
    );
    assert!(
        gaps.iter().all(|&g| g > -1e-6),
        "a discrete path beat the infimum: {gaps:?}"
    );
    assert!(
        gaps.windows(2).all(|w| w[1] < 0.6 * w[0]),
        "no convergence: {gaps:?}"
    );
    assert!(gaps[2] < 5e-3, "gaps {gaps:?}");
}
