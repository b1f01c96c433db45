//! L-BFGS (Nocedal 1980; Liu & Nocedal 1989) with a strong-Wolfe line search.
//!
//! Direction `d = −H_k·∇f_k` by the two-loop recursion over the last m pairs
//! `s_i = x_{i+1} − x_i`, `y_i = ∇f_{i+1} − ∇f_i`, `ρ_i = 1/(y_iᵀs_i)`, with `H⁰ = γI`,
//! `γ = sᵀy / yᵀy` of the newest pair (N&W eq. 7.20). A pair is stored only if
//! `sᵀy > ε·(−∇f_kᵀs)` (L-BFGS-B's test), which keeps H positive definite.
//! First trial step: `1/‖∇f₀‖₂` in the first iteration, else 1 — also after a memory reset, where
//! the direction is −∇f (both as L-BFGS-B).
//! With a preconditioner `P ≈ ∇²f` offered by the objective ([`Objective::precondition`]),
//! `H⁰ = θ·P⁻¹` (N&W §7.2: any symmetric positive definite initial matrix), and the first
//! direction `−P⁻¹∇f` is tried at full length. The scale θ (1 at the start) corrects a model
//! whose curvature is off by a constant factor: after each step, θ is multiplied by the ratio of
//! the curvature `H_k` assumed along the step to the curvature measured,
//! `(sᵀH_k⁻¹s)/(sᵀy) = α²(−∇f_kᵀd_k)/(sᵀy)` (the ratio is known without another solve since
//! `H_k⁻¹d_k = −∇f_k`), bounded to `[1/8, 8]` per step. Where the stored pairs do not span the
//! step this is the unpreconditioned scaling `sᵀy/yᵀy` of the model `P`; where they do, the
//! ratio is 1 and θ stays.

use std::collections::VecDeque;

use crate::descent::{self, AcceptedStep, DirectionRule, Precondition};
use crate::minimizer::{Minimizer, MinimizerError, reject_bounds};
use crate::objective::Objective;
use crate::observer::Observer;
use crate::options::MinimizerOptions;
use crate::report::Report;
use crate::vector::{axpy, dot, norm2};

/// L-BFGS minimiser.
#[derive(Debug, Clone, Default)]
pub struct Lbfgs {
    options: MinimizerOptions,
}

impl Lbfgs {
    /// Validates `options` (bounds are rejected: use L-BFGS-B).
    pub fn new(options: MinimizerOptions) -> Result<Self, MinimizerError> {
        options.validate()?;
        reject_bounds("lbfgs", &options)?;
        Ok(Self { options })
    }

    /// The options.
    pub fn options(&self) -> &MinimizerOptions {
        &self.options
    }
}

impl Minimizer for Lbfgs {
    fn name(&self) -> &'static str {
        "lbfgs"
    }

    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report {
        let mut rule = TwoLoop::new(self.options.memory);
        descent::minimize(
            "Lbfgs::minimize",
            &mut rule,
            obj,
            x0,
            observer,
            &self.options.stop,
            &self.options.line_search,
        )
    }
}

/// One stored correction pair.
struct Pair {
    s: Vec<f64>,
    y: Vec<f64>,
    rho: f64,
}

/// The L-BFGS memory and two-loop recursion.
struct TwoLoop {
    memory: usize,
    /// No step accepted yet.
    first: bool,
    pairs: VecDeque<Pair>,
    alpha: Vec<f64>,
    /// `P⁻¹q` of a preconditioned direction.
    work: Vec<f64>,
    /// The scale θ of `H⁰ = θ·P⁻¹`.
    theta: f64,
    /// The last direction was preconditioned.
    preconditioned: bool,
}

impl TwoLoop {
    fn new(memory: usize) -> Self {
        Self {
            memory,
            first: true,
            pairs: VecDeque::with_capacity(memory),
            alpha: Vec::with_capacity(memory),
            work: Vec::new(),
            theta: 1.0,
            preconditioned: false,
        }
    }
}

impl DirectionRule for TwoLoop {
    fn direction(&mut self, g: &[f64], d: &mut [f64], precondition: &mut Precondition<'_>) -> f64 {
        let Some(newest) = self.pairs.back() else {
            self.preconditioned = precondition(g, d);
            if self.preconditioned {
                // d = −θ·P⁻¹g: a Newton-like step of the scaled model, tried at full length
                let theta = self.theta;
                d.iter_mut().for_each(|di| *di *= -theta);
                return 1.0;
            }
            for (di, gi) in d.iter_mut().zip(g) {
                *di = -gi;
            }
            return if self.first { 1.0 / norm2(g) } else { 1.0 };
        };
        let gamma = dot(&newest.s, &newest.y) / dot(&newest.y, &newest.y);
        // q ← g; newest to oldest: aᵢ = ρᵢ sᵢᵀq, q ← q − aᵢ yᵢ.
        d.copy_from_slice(g);
        self.alpha.clear();
        for p in self.pairs.iter().rev() {
            let a = p.rho * dot(&p.s, d);
            axpy(-a, &p.y, d);
            self.alpha.push(a);
        }
        // r ← H⁰q: P⁻¹q with a preconditioner, else γq.
        self.work.resize(d.len(), 0.0);
        self.preconditioned = precondition(d, &mut self.work);
        if self.preconditioned {
            for (di, wi) in d.iter_mut().zip(&self.work) {
                *di = self.theta * wi;
            }
        } else {
            for di in d.iter_mut() {
                *di *= gamma;
            }
        }
        // oldest to newest: b = ρᵢ yᵢᵀr, r ← r + (aᵢ − b) sᵢ.
        for (p, &a) in self.pairs.iter().zip(self.alpha.iter().rev()) {
            let b = p.rho * dot(&p.y, d);
            axpy(a - b, &p.s, d);
        }
        for di in d.iter_mut() {
            *di = -*di;
        }
        1.0
    }

    fn accepted(&mut self, step: &AcceptedStep<'_>) {
        self.first = false;
        let sy = dot(step.s, step.y);
        let gs = step.alpha * step.slope0;
        if !sy.is_finite() || sy <= f64::EPSILON * -gs {
            return;
        }
        if self.preconditioned {
            // sᵀH_k⁻¹s = α²(−∇f_kᵀd_k) = −α·gs
            self.theta *= (-step.alpha * gs / sy).clamp(0.125, 8.0);
        }
        let mut pair = if self.pairs.len() == self.memory {
            self.pairs.pop_front().expect("memory >= 1")
        } else {
            Pair {
                s: vec![0.0; step.s.len()],
                y: vec![0.0; step.y.len()],
                rho: 0.0,
            }
        };
        pair.s.copy_from_slice(step.s);
        pair.y.copy_from_slice(step.y);
        pair.rho = 1.0 / sy;
        self.pairs.push_back(pair);
    }

    fn reset(&mut self) -> bool {
        let had = !self.pairs.is_empty() || self.theta != 1.0;
        self.pairs.clear();
        self.theta = 1.0;
        had
    }
}
