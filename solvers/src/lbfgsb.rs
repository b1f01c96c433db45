//! L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995; v3.0 of Morales & Nocedal 2011) for box constraints,
//! through the C translation in the `lbfgsb` crate.
//!
//! We drive the crate's reverse-communication entry point `setulb` ourselves rather than its
//! `LbfgsbState::minimize` loop, because only between calls (`task = NEW_X`) can we count
//! iterations, call the observer and enforce `max_iterations` / `max_evaluations` (the C code has
//! no iteration cap, and the crate's default memory is 5; ours is 10 like scipy).
//!
//! Mapping: `pgtol = stop.gtol` (on `‖P∇f‖∞`), `factr = stop.ftol / ε`. The C core fixes its
//! line search (More–Thuente `dcsrch` with c1 = 1e-3, c2 = 0.9, at most 20 evaluations, scipy's
//! `maxls` default), so `options.line_search` is not used. That line search cannot step back
//! from a non-finite value, so the first non-finite f or ∇f ends the solve with `NonFinite`,
//! reporting the last iterate.
//!
//! The C core keeps state in `static` locals, so solves are serialised by a process-wide mutex:
//! concurrent solves wait for each other, and an objective must not itself start an L-BFGS-B
//! solve (that would deadlock).

use std::ops::ControlFlow::Break;
use std::sync::Mutex;

use crate::minimizer::{Minimizer, MinimizerError};
use crate::objective::{Objective, assert_len};
use crate::observer::Observer;
use crate::options::{Bounds, MinimizerOptions};
use crate::report::{Report, StopReason};
use crate::run::Run;
use crate::vector::{all_finite, distance};

/// Serialises calls into the C core (its `static` locals are shared by all callers).
static CORE: Mutex<()> = Mutex::new(());

// `task` codes of L-BFGS-B-C (lbfgsb.h).
const START: i64 = 1;
const NEW_X: i64 = 2;
const ABNORMAL: i64 = 3;
const FG_FIRST: i64 = 10;
const FG_LAST: i64 = 15;
const CONV_GRAD: i64 = 21;
const CONV_F: i64 = 22;

/// L-BFGS-B minimiser (feature `lbfgsb`).
#[derive(Debug, Clone, Default)]
pub struct Lbfgsb {
    options: MinimizerOptions,
}

impl Lbfgsb {
    /// Validates `options`; `options.bounds = None` means unconstrained.
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        Ok(Self { options })
    }

    /// Options with the given bounds and defaults otherwise.
    pub fn with_bounds(bounds: Bounds) -> Self {
        Self {
            options: MinimizerOptions {
                bounds: Some(bounds),
                ..MinimizerOptions::default()
            },
        }
    }

    /// The options.
    pub fn options(&self) -> &MinimizerOptions {
        &self.options
    }
}

/// `nbd` code per variable: 0 free, 1 lower only, 2 both, 3 upper only.
fn bound_codes(bounds: &Bounds) -> Vec<i64> {
    bounds
        .lower()
        .iter()
        .zip(bounds.upper())
        .map(|(l, u)| match (l.is_finite(), u.is_finite()) {
            (false, false) => 0,
            (true, false) => 1,
            (true, true) => 2,
            (false, true) => 3,
        })
        .collect()
}

impl Minimizer for Lbfgsb {
    fn name(&self) -> &'static str {
        "lbfgsb"
    }

    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report {
        let n = obj.dim();
        assert_len("Lbfgsb::minimize", "x0", x0.len(), n);
        assert!(
            n > 0,
            "Lbfgsb::minimize: the objective has no variables (dim() = 0)"
        );
        let free;
        let bounds = match &self.options.bounds {
            Some(b) => {
                assert_len("Lbfgsb::minimize", "bounds", b.len(), n);
                b
            }
            None => {
                free = Bounds::uniform(n, f64::NEG_INFINITY, f64::INFINITY)
                    .expect("infinite bounds are valid");
                &free
            }
        };
        let stop = &self.options.stop;
        let m = self.options.memory;
        let nbd = bound_codes(bounds);
        // Finite placeholders where a side is unbounded (the C code ignores them, nbd says so).
        let lower: Vec<f64> = bounds.lower().iter().map(|v| v.max(-f64::MAX)).collect();
        let upper: Vec<f64> = bounds.upper().iter().map(|v| v.min(f64::MAX)).collect();
        let factr = stop.ftol / f64::EPSILON;
        let pgtol = stop.gtol;
        let iprint: i64 = -1;
        let (n_c, m_c) = (n as i64, m as i64);

        let mut x = x0.to_vec();
        let mut g = vec![0.0; n];
        let mut f = 0.0;
        let mut wa = vec![0.0; 2 * m * n + 5 * n + 11 * m * m + 8 * m];
        let mut iwa = vec![0_i64; 3 * n];
        let mut task = START;
        let mut csave = [0_i64; 60];
        let mut lsave = [0_i64; 4];
        let mut isave = [0_i64; 44];
        let mut dsave = [0.0_f64; 29];

        // Its iterate is the last accepted one (the projected x0 until the first NEW_X).
        let run = Run::new(stop, observer).with_bounds(bounds);
        let _core = CORE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        run.execute(|run| {
            loop {
                // `integer` in L-BFGS-B-C is a C `long`: i64 on the LP64 targets we build for (a
                // target where it differs fails to compile here rather than misbehave).
                // SAFETY: every array has the length L-BFGS-B 3.0 requires for these n and m
                // (x, l, u, nbd, g: n; wa: (2m + 5)n + 11m² + 8m; iwa: 3n; csave: 60; lsave: 4;
                // isave: 44; dsave: 29), all stay alive and unaliased for the call, and the
                // scalar pointers point at live locals. The static state of the C code is guarded
                // by CORE.
                unsafe {
                    lbfgsb::setulb(
                        &n_c,
                        &m_c,
                        x.as_mut_ptr(),
                        lower.as_ptr(),
                        upper.as_ptr(),
                        nbd.as_ptr(),
                        &mut f,
                        g.as_mut_ptr(),
                        &factr,
                        &pgtol,
                        wa.as_mut_ptr(),
                        iwa.as_mut_ptr(),
                        &mut task,
                        &iprint,
                        csave.as_mut_ptr(),
                        lsave.as_mut_ptr(),
                        isave.as_mut_ptr(),
                        dsave.as_mut_ptr(),
                    );
                }
                match task {
                    // The first evaluation is at the (projected) starting point.
                    FG_FIRST..=FG_LAST if run.budget.used() == 0 => {
                        run.begin(&x, |x, g| obj.eval(x, Some(g)))?;
                        f = run.value;
                        g.copy_from_slice(&run.g);
                    }
                    FG_FIRST..=FG_LAST => {
                        run.budget.spend()?;
                        f = obj.eval(&x, Some(&mut g));
                        if !f.is_finite() || !all_finite(&g) {
                            return Break(StopReason::NonFinite);
                        }
                    }
                    NEW_X => run.accept(&x, f, &g, distance(&x, &run.x), false)?,
                    // Our tests at NEW_X normally fire first; the core's own (same formulas) can
                    // win by rounding. ABNORMAL: the line search failed twice, the second time
                    // from a fresh memory.
                    CONV_GRAD => return Break(StopReason::GradientTolerance),
                    CONV_F => return Break(StopReason::RelativeDecrease),
                    ABNORMAL => return Break(StopReason::LineSearchFailed),
                    other => panic!(
                        "Lbfgsb::minimize: L-BFGS-B stopped with task code {other} \
                         (n = {n}, m = {m}); the inputs were validated, so this is a bug"
                    ),
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_codes_follow_the_fortran_convention() {
        let b = Bounds::new(
            vec![f64::NEG_INFINITY, 0.0, 0.0, f64::NEG_INFINITY],
            vec![f64::INFINITY, f64::INFINITY, 1.0, 1.0],
        )
        .unwrap();
        assert_eq!(bound_codes(&b), vec![0, 1, 2, 3]);
    }
}
