//! The progress of a stage on stderr: an [`Observer`] of the solvers, kept out of the numerical
//! `solvers` crate. On a terminal a spinner shows the stage (`i/n`), the iteration out of the
//! budget, f, ‖g‖∞ and an upper estimate of the time left (the budget at the current pace).
//! Elsewhere (CI, pipes, logs) it prints a line when the stage starts, one every
//! [`LINE_EVERY`] while it runs, and one when it stops.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use solvers::{Control, IterRecord, Observer};

/// Interval of the progress lines without a terminal.
pub const LINE_EVERY: Duration = Duration::from_secs(10);

enum Display {
    Spinner(ProgressBar),
    Lines { last: Instant },
}

/// The progress display of one stage.
pub struct Progress {
    label: String,
    budget: usize,
    start: Instant,
    display: Display,
}

impl Progress {
    /// The display of stage `label` (e.g. `stage 2/4 geodesic 5 frames`) with an iteration
    /// budget: a spinner when stderr is a terminal, lines otherwise.
    pub fn new(label: &str, budget: usize) -> Self {
        match std::io::stderr().is_terminal() {
            true => Self::spinner(label, budget, ProgressDrawTarget::stderr()),
            false => {
                eprintln!("{label}: started (at most {budget} iterations)");
                Self::with(
                    label,
                    budget,
                    Display::Lines {
                        last: Instant::now(),
                    },
                )
            }
        }
    }

    /// A spinner drawing to `target` (e.g. `ProgressDrawTarget::hidden()` in tests).
    pub fn spinner(label: &str, budget: usize, target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(None, target);
        bar.set_style(
            ProgressStyle::with_template("{spinner} {prefix} [{elapsed_precise}] {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_prefix(label.to_owned());
        Self::with(label, budget, Display::Spinner(bar))
    }

    fn with(label: &str, budget: usize, display: Display) -> Self {
        Progress {
            label: label.to_owned(),
            budget,
            start: Instant::now(),
            display,
        }
    }

    /// Ends the display: clears the spinner, or prints the closing line.
    pub fn finish(self, stop_reason: &str, iterations: usize, value: f64) {
        match &self.display {
            Display::Spinner(bar) => bar.finish_and_clear(),
            Display::Lines { .. } => eprintln!(
                "{}: {stop_reason} after {iterations} iterations, f {value:.6e}, {:.1} s",
                self.label,
                self.start.elapsed().as_secs_f64()
            ),
        }
    }

    /// `iter k/budget  f …  |g|inf …  evals …  left ≤ …`.
    fn status(&self, r: &IterRecord) -> String {
        let left = match r.iteration {
            0 => String::new(),
            k => {
                let pace = r.seconds / k as f64;
                let rest = pace * self.budget.saturating_sub(k) as f64;
                format!("  left <= {}", duration(rest))
            }
        };
        format!(
            "iter {}/{}  f {:.6e}  |g|inf {:.2e}  evals {}{left}",
            r.iteration, self.budget, r.value, r.gradient_norm, r.evaluations
        )
    }
}

/// `s` seconds as `42 s`, `3 min 5 s` or `2 h 10 min`.
fn duration(s: f64) -> String {
    let s = s.round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, s % 3600 / 60),
    }
}

impl Observer for Progress {
    fn observe(&mut self, r: &IterRecord) -> Control {
        let status = self.status(r);
        match &mut self.display {
            Display::Spinner(bar) => {
                bar.set_position(r.iteration as u64);
                bar.set_message(status);
            }
            Display::Lines { last } if last.elapsed() >= LINE_EVERY => {
                *last = Instant::now();
                eprintln!("{}: {status}", self.label);
            }
            Display::Lines { .. } => {}
        }
        Control::Continue
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use solvers::testing::Rosenbrock;
    use solvers::{MinimizerOptions, StopReason, minimizer_by_name};

    #[test]
    fn a_hidden_spinner_observes_a_solve() {
        let mut progress = Progress::spinner("test", 100, ProgressDrawTarget::hidden());
        let m = minimizer_by_name("lbfgs", MinimizerOptions::default()).unwrap();
        let r = m.minimize(&mut Rosenbrock::new(2), &[-1.2, 1.0], &mut progress);
        assert_eq!(r.stop_reason, StopReason::GradientTolerance);
        let status = progress.status(&IterRecord {
            iteration: 10,
            value: 1.5,
            gradient_norm: 0.25,
            step_length: 1.0,
            evaluations: 12,
            seconds: 2.0,
        });
        assert_eq!(
            status,
            "iter 10/100  f 1.500000e0  |g|inf 2.50e-1  evals 12  left <= 18 s"
        );
        progress.finish("converged", 10, 1.5);
    }

    #[test]
    fn durations_read_as_seconds_minutes_hours() {
        assert_eq!(duration(42.4), "42 s");
        assert_eq!(duration(185.0), "3 min 5 s");
        assert_eq!(duration(7800.0), "2 h 10 min");
    }
}
