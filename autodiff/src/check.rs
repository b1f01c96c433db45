//! Gradient checker: compares the tape's gradient and Hessian-vector products
//! with finite differences along random directions.
//!
//! Differences use the fourth-order central stencil
//! `D_h φ = [8(φ(h) − φ(−h)) − (φ(2h) − φ(−2h))] / (12h)`, error `O(h⁴)`.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::{Dual, Function, Tape, gradient, hvp, value};

/// Settings of [`check`].
#[derive(Clone, Debug)]
pub struct CheckOptions {
    /// Number of random unit directions.
    pub directions: usize,
    /// Step `h` relative to `max(1, ‖x‖∞)`.
    pub step: f64,
    /// Also check Hessian-vector products and their symmetry.
    pub hessian: bool,
    /// Seed of the direction generator.
    pub seed: u64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            directions: 6,
            step: 1e-4,
            hessian: true,
            seed: 7,
        }
    }
}

/// Worst relative errors found by [`check`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CheckReport {
    /// `max_u |∇f·u − D_h f(x+·u)| / max(|∇f·u|, |D_h|)`.
    pub gradient: f64,
    /// `max_u ‖H u − D_h ∇f(x+·u)‖ / max(‖H u‖, ‖D_h‖)` (0 when not checked).
    pub hessian: f64,
    /// `max_{u,v} |⟨u, H v⟩ − ⟨v, H u⟩| / max(|⟨u, H v⟩|, |⟨v, H u⟩|)` (0 when not checked).
    pub symmetry: f64,
    /// Worst absolute error of the directional derivative (for `f` whose
    /// derivative vanishes, where relative errors mean nothing).
    pub gradient_abs: f64,
}

impl CheckReport {
    /// The largest of the three relative errors.
    pub fn worst(&self) -> f64 {
        self.gradient.max(self.hessian).max(self.symmetry)
    }

    /// Panics with the report when [`CheckReport::worst`] exceeds `tol`.
    pub fn assert_below(&self, tol: f64, what: &str) {
        assert!(
            self.worst() <= tol,
            "{what}: derivative check failed (tolerance {tol:e}): {self:?}"
        );
    }
}

/// `d / scale`, 0 when `d` is (two equal values or vectors).
fn ratio(d: f64, scale: f64) -> f64 {
    if d == 0.0 { 0.0 } else { d / scale }
}

/// `|a − b| / max(|a|, |b|)`.
fn rel(a: f64, b: f64) -> f64 {
    ratio((a - b).abs(), a.abs().max(b.abs()))
}

fn stencil(h: f64, mut phi: impl FnMut(f64) -> f64) -> f64 {
    (8.0 * (phi(h) - phi(-h)) - (phi(2.0 * h) - phi(-2.0 * h))) / (12.0 * h)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

fn unit_direction(rng: &mut StdRng, n: usize) -> Vec<f64> {
    let mut u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let len = norm(&u).max(f64::MIN_POSITIVE);
    u.iter_mut().for_each(|x| *x /= len);
    u
}

fn axpy(x: &[f64], t: f64, u: &[f64]) -> Vec<f64> {
    x.iter().zip(u).map(|(a, b)| a + t * b).collect()
}

/// Checks `f`'s gradient (and, if asked, Hessian-vector products) at `x`.
pub fn check<F: Function + ?Sized>(f: &F, x: &[f64], opts: &CheckOptions) -> CheckReport {
    let n = f.dim();
    assert!(
        x.len() == n,
        "check: x has {} values, the function's dim is {n}",
        x.len()
    );
    let h = opts.step * x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut tape = Tape::<f64>::new();
    let mut dtape = Tape::<Dual<f64>>::new();
    let mut g = vec![0.0; n];
    gradient(f, &mut tape, x, &mut g);

    let mut report = CheckReport::default();
    let dirs: Vec<Vec<f64>> = (0..opts.directions)
        .map(|_| unit_direction(&mut rng, n))
        .collect();
    let mut hu: Vec<Vec<f64>> = Vec::new();
    for u in &dirs {
        let an = dot(&g, u);
        let fd = stencil(h, |t| value(f, &mut tape, &axpy(x, t, u)));
        report.gradient = report.gradient.max(rel(an, fd));
        report.gradient_abs = report.gradient_abs.max((an - fd).abs());
        if opts.hessian {
            let mut hv = vec![0.0; n];
            hvp(f, &mut dtape, x, u, &mut hv, None);
            // the stencil applied to the gradient, term by term
            let (mut gt, mut fd) = (vec![0.0; n], vec![0.0; n]);
            for (t, w) in [(h, 8.0), (-h, -8.0), (2.0 * h, -1.0), (-2.0 * h, 1.0)] {
                gradient(f, &mut tape, &axpy(x, t, u), &mut gt);
                fd.iter_mut()
                    .zip(&gt)
                    .for_each(|(a, b)| *a += w * b / (12.0 * h));
            }
            let diff: Vec<f64> = hv.iter().zip(&fd).map(|(a, b)| a - b).collect();
            let err = ratio(norm(&diff), norm(&hv).max(norm(&fd)));
            report.hessian = report.hessian.max(err);
            hu.push(hv);
        }
    }
    for i in 0..hu.len() {
        for j in i + 1..hu.len() {
            let (a, b) = (dot(&dirs[i], &hu[j]), dot(&dirs[j], &hu[i]));
            report.symmetry = report.symmetry.max(rel(a, b));
        }
    }
    report
}
