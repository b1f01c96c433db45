//! The glue between the tape and the solvers: any [`autodiff::Function`]
//! becomes a [`solvers::Objective`] whose value and gradient come from one
//! reverse pass and whose Hessian-vector products come from one
//! forward-over-reverse pass on dual numbers.

use autodiff::{Dual, Function, Tape};

/// A tape-built function seen as a solver objective. The tapes are kept and
/// reused, so repeated evaluations do not allocate.
pub struct TapeObjective<F> {
    function: F,
    tape: Tape<f64>,
    dual_tape: Tape<Dual<f64>>,
    preconditioner: Option<Box<dyn solvers::Preconditioner>>,
}

impl<F: Function> TapeObjective<F> {
    pub fn new(function: F) -> Self {
        TapeObjective {
            function,
            tape: Tape::new(),
            dual_tape: Tape::new(),
            preconditioner: None,
        }
    }

    /// The same objective offering `preconditioner` to the solvers
    /// ([`solvers::Objective::precondition`]).
    pub fn with_preconditioner(self, preconditioner: Box<dyn solvers::Preconditioner>) -> Self {
        TapeObjective {
            preconditioner: Some(preconditioner),
            ..self
        }
    }

    /// The wrapped function.
    pub fn function(&self) -> &F {
        &self.function
    }

    /// Unwraps the function.
    pub fn into_inner(self) -> F {
        self.function
    }
}

impl<F: Function> solvers::Objective for TapeObjective<F> {
    fn dim(&self) -> usize {
        self.function.dim()
    }

    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        match grad {
            Some(g) => autodiff::gradient(&self.function, &mut self.tape, x, g),
            None => autodiff::value(&self.function, &mut self.tape, x),
        }
    }

    fn hvp(&mut self, x: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        autodiff::hvp(&self.function, &mut self.dual_tape, x, v, hv, None);
        true
    }

    fn precondition(&mut self, x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        self.preconditioner
            .as_mut()
            .is_some_and(|p| p.apply(x, r, z))
    }
}
