//! Strong-Wolfe line search: bracketing then zoom with safeguarded cubic interpolation
//! (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithms 3.5 and 3.6).
//!
//! Along `φ(α) = f(x + α·d)` with `φ'(0) < 0`, find α with
//! `φ(α) ≤ φ(0) + c1·α·φ'(0)` (sufficient decrease) and `|φ'(α)| ≤ c2·|φ'(0)|` (curvature).
//!
//! Trial steps: while bracketing, the minimiser of the cubic through the last two trials
//! (values and slopes), clamped to `[1.1·α, 4·α]` (4·α when the cubic has no minimiser beyond α);
//! while zooming on `[α_lo, α_hi]`, the cubic through both ends (N&W eq. 3.59), clamped to the
//! middle 80 % of the interval.
//!
//! Rounding: where `|φ(α) − φ(0)| ≤ flat·|φ(0)|` the values no longer tell whether f decreased,
//! and a trial that meets the curvature condition is accepted on it alone (the approximate Wolfe
//! conditions of Hager & Zhang 2005, §4, with `c2 < 1 − 2c1`). Without it, a solve near a
//! minimum of an ill-conditioned f fails its line search before the gradient is small.
//!
//! Non-finite values: a trial where f or ∇f is not finite is taken as "too far": it becomes the
//! upper end of the bracket and the next trial bisects towards the last good step. The failure
//! then records that non-finite values were seen, so the caller can report
//! `StopReason::NonFinite` rather than a plain line-search failure.

use crate::objective::Objective;
use crate::options::LineSearchOptions;
use crate::report::StopReason;
use crate::vector::dot;

/// Scratch space: the trial point `x + α·d` and the gradient there. After a successful search
/// they hold the accepted point and its gradient.
#[derive(Debug, Clone)]
pub struct LineSearchWork {
    /// Trial (after success: accepted) point.
    pub x: Vec<f64>,
    /// Gradient at [`x`](Self::x).
    pub g: Vec<f64>,
}

impl LineSearchWork {
    /// Buffers for `n` variables.
    pub fn new(n: usize) -> Self {
        Self {
            x: vec![0.0; n],
            g: vec![0.0; n],
        }
    }
}

/// An accepted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Step length α.
    pub alpha: f64,
    /// φ(α) = f(x + α·d).
    pub value: f64,
    /// φ'(α) = ∇f(x + α·d)ᵀd.
    pub slope: f64,
    /// Evaluations used.
    pub evaluations: usize,
}

/// Why a line search failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailureKind {
    /// `φ'(0) ≥ 0` (or not finite): d is not a descent direction.
    NotDescent,
    /// The evaluation budget ran out.
    MaxEvaluations,
    /// The bracket shrank to rounding level without an acceptable step.
    IntervalTooSmall,
}

/// A failed line search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Failure {
    /// Why.
    pub kind: FailureKind,
    /// Evaluations used.
    pub evaluations: usize,
    /// Whether any trial gave a non-finite value or gradient.
    pub saw_non_finite: bool,
}

impl Failure {
    /// How a solve that cannot retry ends: `NonFinite` if the search met non-finite values,
    /// else `LineSearchFailed`.
    pub(crate) fn stop_reason(&self) -> StopReason {
        if self.saw_non_finite {
            StopReason::NonFinite
        } else {
            StopReason::LineSearchFailed
        }
    }
}

/// One end of the bracket: step, value, slope; `finite == false` for a non-finite trial.
#[derive(Debug, Clone, Copy)]
struct Point {
    alpha: f64,
    value: f64,
    slope: f64,
    finite: bool,
}

/// Searches along `d` from `x` (where `f(x) = f0` and `∇f(x)ᵀd = slope0 < 0`), starting with step
/// `alpha0 > 0` and using at most `max_evaluations` evaluations (the caller passes
/// `min(options.max_evaluations, evaluations left overall)`).
#[allow(clippy::too_many_arguments)]
pub fn strong_wolfe(
    obj: &mut dyn Objective,
    x: &[f64],
    f0: f64,
    d: &[f64],
    slope0: f64,
    alpha0: f64,
    max_evaluations: usize,
    options: &LineSearchOptions,
    work: &mut LineSearchWork,
) -> Result<Step, Failure> {
    let mut search = Search {
        obj,
        x,
        d,
        f0,
        slope0,
        options,
        work,
        max_evaluations,
        evaluations: 0,
        saw_non_finite: false,
    };
    if !(slope0 < 0.0 && slope0.is_finite()) {
        return Err(search.fail(FailureKind::NotDescent));
    }
    search.run(alpha0)
}

struct Search<'a> {
    obj: &'a mut dyn Objective,
    x: &'a [f64],
    d: &'a [f64],
    f0: f64,
    slope0: f64,
    options: &'a LineSearchOptions,
    work: &'a mut LineSearchWork,
    max_evaluations: usize,
    evaluations: usize,
    saw_non_finite: bool,
}

impl Search<'_> {
    fn fail(&self, kind: FailureKind) -> Failure {
        Failure {
            kind,
            evaluations: self.evaluations,
            saw_non_finite: self.saw_non_finite,
        }
    }

    fn accept(&self, p: Point) -> Step {
        Step {
            alpha: p.alpha,
            value: p.value,
            slope: p.slope,
            evaluations: self.evaluations,
        }
    }

    /// φ and φ' at α; writes the trial point and gradient into `work`.
    fn eval(&mut self, alpha: f64) -> Result<Point, Failure> {
        if self.evaluations >= self.max_evaluations {
            return Err(self.fail(FailureKind::MaxEvaluations));
        }
        for ((t, &xi), &di) in self.work.x.iter_mut().zip(self.x).zip(self.d) {
            *t = xi + alpha * di;
        }
        let value = self.obj.eval(&self.work.x, Some(&mut self.work.g));
        self.evaluations += 1;
        // A finite slope means every gradient entry is finite (∞·0 and ∞ − ∞ are NaN).
        let slope = dot(&self.work.g, self.d);
        let finite = value.is_finite() && slope.is_finite();
        self.saw_non_finite |= !finite;
        Ok(Point {
            alpha,
            value,
            slope,
            finite,
        })
    }

    fn sufficient_decrease(&self, p: &Point) -> bool {
        p.value <= self.f0 + self.options.c1 * p.alpha * self.slope0
    }

    fn curvature(&self, p: &Point) -> bool {
        p.slope.abs() <= -self.options.c2 * self.slope0
    }

    /// The approximate Wolfe conditions: φ(α) within rounding of φ(0), and curvature.
    fn approximate_wolfe(&self, p: &Point) -> bool {
        p.finite
            && (p.value - self.f0).abs() <= self.options.flat * self.f0.abs()
            && self.curvature(p)
    }

    /// Bracketing phase (N&W Algorithm 3.5).
    fn run(&mut self, alpha0: f64) -> Result<Step, Failure> {
        let mut prev = Point {
            alpha: 0.0,
            value: self.f0,
            slope: self.slope0,
            finite: true,
        };
        let mut alpha = alpha0;
        let mut first = true;
        loop {
            let p = self.eval(alpha)?;
            if self.approximate_wolfe(&p) {
                return Ok(self.accept(p));
            }
            if !p.finite || !self.sufficient_decrease(&p) || (!first && p.value >= prev.value) {
                return self.zoom(prev, p);
            }
            if self.curvature(&p) {
                return Ok(self.accept(p));
            }
            if p.slope >= 0.0 {
                return self.zoom(p, prev);
            }
            let next = cubic_minimizer(&prev, &p)
                .filter(|c| *c > p.alpha)
                .unwrap_or(4.0 * p.alpha);
            alpha = next.clamp(1.1 * p.alpha, 4.0 * p.alpha);
            prev = p;
            first = false;
        }
    }

    /// Zoom phase (N&W Algorithm 3.6). Invariants: `lo` is finite, satisfies sufficient decrease
    /// and has the lowest value among such trials; `lo.slope·(hi.alpha − lo.alpha) < 0`.
    fn zoom(&mut self, mut lo: Point, mut hi: Point) -> Result<Step, Failure> {
        loop {
            let (a, b) = (lo.alpha.min(hi.alpha), lo.alpha.max(hi.alpha));
            let width = b - a;
            if width <= 4.0 * f64::EPSILON * b {
                return Err(self.fail(FailureKind::IntervalTooSmall));
            }
            let mid = 0.5 * (a + b);
            let alpha = if hi.finite {
                cubic_minimizer(&lo, &hi)
                    .map(|c| c.clamp(a + 0.1 * width, b - 0.1 * width))
                    .unwrap_or(mid)
            } else {
                mid
            };
            let p = self.eval(alpha)?;
            if self.approximate_wolfe(&p) {
                return Ok(self.accept(p));
            }
            if !p.finite || !self.sufficient_decrease(&p) || p.value >= lo.value {
                hi = p;
                continue;
            }
            if self.curvature(&p) {
                return Ok(self.accept(p));
            }
            if p.slope * (hi.alpha - lo.alpha) >= 0.0 {
                hi = lo;
            }
            lo = p;
        }
    }
}

/// Minimiser of the cubic interpolating values and slopes at `p` and `q` (N&W eq. 3.59);
/// `None` when it does not exist or is not finite.
fn cubic_minimizer(p: &Point, q: &Point) -> Option<f64> {
    let (a, b) = (p.alpha, q.alpha);
    if a == b {
        return None;
    }
    let d1 = p.slope + q.slope - 3.0 * (p.value - q.value) / (a - b);
    let disc = d1 * d1 - p.slope * q.slope;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let d2 = (b - a).signum() * disc.sqrt();
    let c = b - (b - a) * (q.slope + d2 - d1) / (q.slope - p.slope + 2.0 * d2);
    c.is_finite().then_some(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::FnObjective;

    fn point(alpha: f64, value: f64, slope: f64) -> Point {
        Point {
            alpha,
            value,
            slope,
            finite: true,
        }
    }

    /// `f(x) = 1 + a(x − 1)²` plus a rounding-sized bias `2a` away from `x = 0`: at the exact
    /// minimiser along the search the value is above `f(0)` by `a` (about 1e-14 relative) while
    /// the slope is zero. Only the approximate Wolfe test accepts it.
    #[test]
    fn approximate_wolfe_accepts_a_step_at_rounding_level() {
        let a = 1e-14;
        let search = |flat: f64| {
            let mut f = FnObjective::new(1, |x: &[f64], g: Option<&mut [f64]>| {
                if let Some(g) = g {
                    g[0] = 2.0 * a * (x[0] - 1.0);
                }
                let bias = if x[0] == 0.0 { 0.0 } else { 2.0 * a };
                1.0 + a * (x[0] - 1.0).powi(2) + bias
            });
            let options = LineSearchOptions {
                flat,
                ..LineSearchOptions::default()
            };
            let (x, d) = ([0.0], [2.0 * a]);
            let mut work = LineSearchWork::new(1);
            let f0 = 1.0 + a;
            let slope0 = -4.0 * a * a;
            strong_wolfe(&mut f, &x, f0, &d, slope0, 0.5 / a, 20, &options, &mut work)
        };
        let step = search(1e-11).expect("accepted on curvature");
        assert!(
            (step.alpha - 0.5 / a).abs() <= 1e-6 / a,
            "α = {}",
            step.alpha
        );
        assert!(
            search(0.0).is_err(),
            "strong Wolfe alone cannot decide at rounding level"
        );
    }

    #[test]
    fn cubic_is_exact_on_a_cubic() {
        // φ(α) = α³ − 3α (minimiser at α = 1), sampled at 0 and 2.
        let phi = |a: f64| a * a * a - 3.0 * a;
        let dphi = |a: f64| 3.0 * a * a - 3.0;
        let c = cubic_minimizer(
            &point(0.0, phi(0.0), dphi(0.0)),
            &point(2.0, phi(2.0), dphi(2.0)),
        );
        assert!((c.unwrap() - 1.0).abs() < 1e-12);
        let c = cubic_minimizer(
            &point(2.0, phi(2.0), dphi(2.0)),
            &point(0.5, phi(0.5), dphi(0.5)),
        );
        assert!((c.unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn quadratic_accepts_exact_step() {
        // f(x) = (x − 3)², from 0 along d = 1: the exact minimiser α = 3 is found quickly.
        let mut f = FnObjective::new(1, |x: &[f64], g: Option<&mut [f64]>| {
            if let Some(g) = g {
                g[0] = 2.0 * (x[0] - 3.0);
            }
            (x[0] - 3.0).powi(2)
        });
        let mut work = LineSearchWork::new(1);
        let opts = LineSearchOptions::default();
        let step = strong_wolfe(&mut f, &[0.0], 9.0, &[1.0], -6.0, 1.0, 20, &opts, &mut work)
            .expect("line search");
        assert!(step.value <= 9.0 + opts.c1 * step.alpha * -6.0);
        assert!(step.slope.abs() <= opts.c2 * 6.0);
        assert_eq!(work.x[0], step.alpha);
        assert!(step.evaluations <= 3);
    }

    #[test]
    fn rejects_ascent_direction() {
        let mut f = FnObjective::new(1, |x: &[f64], _: Option<&mut [f64]>| x[0]);
        let mut work = LineSearchWork::new(1);
        let err = strong_wolfe(
            &mut f,
            &[0.0],
            0.0,
            &[1.0],
            1.0,
            1.0,
            20,
            &LineSearchOptions::default(),
            &mut work,
        )
        .unwrap_err();
        assert_eq!(err.kind, FailureKind::NotDescent);
        assert_eq!(err.evaluations, 0);
    }

    #[test]
    fn steps_back_from_non_finite_values() {
        // (x − 1)² but NaN beyond x = 2; a first trial at 100 must be pulled back.
        let mut f = FnObjective::new(1, |x: &[f64], g: Option<&mut [f64]>| {
            if x[0] > 2.0 {
                return f64::NAN;
            }
            if let Some(g) = g {
                g[0] = 2.0 * (x[0] - 1.0);
            }
            (x[0] - 1.0).powi(2)
        });
        let mut work = LineSearchWork::new(1);
        let opts = LineSearchOptions::default();
        let step = strong_wolfe(
            &mut f,
            &[0.0],
            1.0,
            &[1.0],
            -2.0,
            100.0,
            20,
            &opts,
            &mut work,
        )
        .expect("line search");
        assert!(step.value < 1.0 && step.value.is_finite());
        assert!(step.slope.abs() <= opts.c2 * 2.0);
    }

    #[test]
    fn budget_exhaustion_is_reported() {
        // Linear and unbounded below: curvature never holds, extrapolation uses up the budget.
        let mut f = FnObjective::new(1, |x: &[f64], g: Option<&mut [f64]>| {
            if let Some(g) = g {
                g[0] = -1.0;
            }
            -x[0]
        });
        let mut work = LineSearchWork::new(1);
        let err = strong_wolfe(
            &mut f,
            &[0.0],
            0.0,
            &[1.0],
            -1.0,
            1.0,
            7,
            &LineSearchOptions::default(),
            &mut work,
        )
        .unwrap_err();
        assert_eq!(err.kind, FailureKind::MaxEvaluations);
        assert_eq!(err.evaluations, 7);
        assert!(!err.saw_non_finite);
    }
}
