//! The terminal progress spinner of a stage: an [`Observer`] of the solvers, kept out of the
//! numerical `solvers` crate.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use solvers::{Control, IterRecord, Observer};

/// A spinner on stderr showing iteration, f, ‖g‖∞ and evaluations; hidden automatically when
/// stderr is not a terminal (CI, pipes). Cleared when dropped.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A progress spinner with a label (e.g. the problem name).
    pub fn new(label: &str) -> Self {
        Self::with_target(label, ProgressDrawTarget::stderr())
    }

    /// Draws to `target` (e.g. `ProgressDrawTarget::hidden()` in tests).
    pub fn with_target(label: &str, target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(None, target);
        bar.set_style(
            ProgressStyle::with_template("{spinner} {prefix} [{elapsed_precise}] {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_prefix(label.to_owned());
        Self { bar }
    }

    /// True when nothing is drawn (stderr not a terminal, or a hidden target).
    pub fn is_hidden(&self) -> bool {
        self.bar.is_hidden()
    }
}

impl Observer for Progress {
    fn observe(&mut self, r: &IterRecord) -> Control {
        self.bar.set_position(r.iteration as u64);
        self.bar.set_message(format!(
            "iter {}  f {:.6e}  |g|inf {:.2e}  evals {}",
            r.iteration, r.value, r.gradient_norm, r.evaluations
        ));
        Control::Continue
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use solvers::testing::Rosenbrock;
    use solvers::{MinimizerOptions, StopReason, minimizer_by_name};

    #[test]
    fn a_hidden_spinner_observes_a_solve() {
        let mut progress = Progress::with_target("test", ProgressDrawTarget::hidden());
        assert!(progress.is_hidden());
        let m = minimizer_by_name("lbfgs", MinimizerOptions::default()).unwrap();
        let r = m.minimize(&mut Rosenbrock::new(2), &[-1.2, 1.0], &mut progress);
        assert_eq!(r.stop_reason, StopReason::GradientTolerance);
    }
}
