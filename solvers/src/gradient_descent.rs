//! Steepest descent `d = −∇f` with the strong-Wolfe line search: the baseline.
//!
//! First trial step `1/‖∇f₀‖₂`, then `α_{k−1}·‖∇f_{k−1}‖² / ‖∇f_k‖²` — the first-order change
//! of the previous iteration repeated (N&W eq. 3.60).

use crate::descent::{self, AcceptedStep, DirectionRule, Precondition};
use crate::minimizer::{Minimizer, MinimizerError, reject_bounds};
use crate::objective::Objective;
use crate::observer::Observer;
use crate::options::MinimizerOptions;
use crate::report::Report;
use crate::vector::dot;

/// Gradient-descent minimiser (`options.memory` is unused).
#[derive(Debug, Clone, Default)]
pub struct GradientDescent {
    options: MinimizerOptions,
}

impl GradientDescent {
    /// Validates `options` (bounds are rejected).
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        reject_bounds("gd", &options)?;
        Ok(Self { options })
    }

    /// The options.
    pub fn options(&self) -> &MinimizerOptions {
        &self.options
    }
}

impl Minimizer for GradientDescent {
    fn name(&self) -> &'static str {
        "gd"
    }

    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report {
        descent::minimize(
            "GradientDescent::minimize",
            &mut SteepestDescent { previous: None },
            obj,
            x0,
            observer,
            &self.options.stop,
            &self.options.line_search,
        )
    }
}

/// Remembers `α_{k−1}·∇f_{k−1}ᵀd_{k−1}` for the initial-step rule.
struct SteepestDescent {
    previous: Option<f64>,
}

impl DirectionRule for SteepestDescent {
    fn direction(&mut self, g: &[f64], d: &mut [f64], _: &mut Precondition<'_>) -> f64 {
        for (di, gi) in d.iter_mut().zip(g) {
            *di = -gi;
        }
        let gg = dot(g, g);
        match self.previous {
            Some(change) => change / -gg,
            None => 1.0 / gg.sqrt(),
        }
    }

    fn accepted(&mut self, step: &AcceptedStep<'_>) {
        self.previous = Some(step.alpha * step.slope0);
    }

    fn reset(&mut self) -> bool {
        self.previous.take().is_some()
    }
}
