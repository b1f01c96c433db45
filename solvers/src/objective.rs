//! Problem interfaces: a smooth objective `f: Rⁿ → R` and a least-squares problem `r: Rⁿ → Rᵐ`.

/// A smooth objective `f: Rⁿ → R`.
///
/// Value and gradient are computed in one call so an implementation can share work between them
/// (a reverse-mode tape computes the value on the way to the gradient anyway).
pub trait Objective {
    /// Number of variables `n`.
    fn dim(&self) -> usize;

    /// f(x); when `grad` is Some, also writes ∇f(x) into it in the same call.
    ///
    /// A non-finite return value (or gradient entry) tells the solver that `x` lies outside the
    /// domain; the line searches step back from such points (see [`crate::line_search`]).
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64;

    /// Hessian-vector product `H(x)·v` into `hv`; returns false when unsupported.
    fn hvp(&mut self, x: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        let _ = (x, v, hv);
        false
    }

    /// Preconditioner `z = P(x)⁻¹ r` with `P(x)` symmetric positive definite, `P ≈ ∇²f(x)` at
    /// the current iterate `x`; returns false when the objective has none. L-BFGS takes
    /// `H⁰ = θ·P⁻¹` in its two-loop recursion when it is offered (θ learned from the steps).
    fn precondition(&mut self, x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        let _ = (x, r, z);
        false
    }
}

/// A preconditioner that can be attached to an objective (see [`Objective::precondition`]).
pub trait Preconditioner {
    /// `z = P(x)⁻¹ r`; false when it cannot be applied at `x` (the solver then goes on without).
    fn apply(&mut self, x: &[f64], r: &[f64], z: &mut [f64]) -> bool;
}

impl<T: Objective + ?Sized> Objective for &mut T {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        (**self).eval(x, grad)
    }
    fn hvp(&mut self, x: &[f64], v: &[f64], hv: &mut [f64]) -> bool {
        (**self).hvp(x, v, hv)
    }
    fn precondition(&mut self, x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        (**self).precondition(x, r, z)
    }
}

/// An [`Objective`] from a closure `(x, Option<grad>) -> f(x)`.
pub struct FnObjective<F> {
    dim: usize,
    f: F,
}

impl<F: FnMut(&[f64], Option<&mut [f64]>) -> f64> FnObjective<F> {
    /// Wraps `f`, an objective of `dim` variables.
    pub fn new(dim: usize, f: F) -> Self {
        Self { dim, f }
    }
}

impl<F: FnMut(&[f64], Option<&mut [f64]>) -> f64> Objective for FnObjective<F> {
    fn dim(&self) -> usize {
        self.dim
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        (self.f)(x, grad)
    }
}

/// A nonlinear least-squares problem: minimise `½‖r(x)‖²` with `r: Rⁿ → Rᵐ`.
///
/// The Jacobian `J = ∂r/∂x` (m×n) is accessed matrix-free through `J·v` and `Jᵀ·w`; small problems
/// may also provide it densely.
pub trait LeastSquares {
    /// `(m, n)`: number of residuals and number of variables.
    fn dims(&self) -> (usize, usize);

    /// Residual vector `r(x)` (length m) into `r`.
    fn residual(&mut self, x: &[f64], r: &mut [f64]);

    /// Jacobian-vector product `J(x)·v` (v of length n, `jv` of length m).
    fn jvp(&mut self, x: &[f64], v: &[f64], jv: &mut [f64]);

    /// Vector-Jacobian product `J(x)ᵀ·w` (w of length m, `jtw` of length n).
    fn vjp(&mut self, x: &[f64], w: &[f64], jtw: &mut [f64]);

    /// Dense Jacobian, row-major m×n (`jac[i·n + j] = ∂rᵢ/∂xⱼ`); returns false when unsupported.
    fn jacobian(&mut self, x: &[f64], jac_row_major: &mut [f64]) -> bool {
        let _ = (x, jac_row_major);
        false
    }
}

impl<T: LeastSquares + ?Sized> LeastSquares for &mut T {
    fn dims(&self) -> (usize, usize) {
        (**self).dims()
    }
    fn residual(&mut self, x: &[f64], r: &mut [f64]) {
        (**self).residual(x, r)
    }
    fn jvp(&mut self, x: &[f64], v: &[f64], jv: &mut [f64]) {
        (**self).jvp(x, v, jv)
    }
    fn vjp(&mut self, x: &[f64], w: &[f64], jtw: &mut [f64]) {
        (**self).vjp(x, w, jtw)
    }
    fn jacobian(&mut self, x: &[f64], jac_row_major: &mut [f64]) -> bool {
        (**self).jacobian(x, jac_row_major)
    }
}

/// The [`Objective`] `f(x) = ½‖r(x)‖²`, `∇f = Jᵀr`, of a [`LeastSquares`] problem.
///
/// It keeps the residual of the last evaluation ([`last_residual`](Self::last_residual)), so a
/// Gauss–Newton step can reuse it. No Hessian-vector product: the exact Hessian
/// `JᵀJ + Σ rᵢ∇²rᵢ` needs second derivatives that the interface does not provide.
pub struct LeastSquaresObjective<L> {
    problem: L,
    r: Vec<f64>,
}

impl<L: LeastSquares> LeastSquaresObjective<L> {
    /// Wraps `problem`.
    pub fn new(problem: L) -> Self {
        let (m, _) = problem.dims();
        Self {
            problem,
            r: vec![0.0; m],
        }
    }

    /// Residual at the last point passed to [`Objective::eval`].
    pub fn last_residual(&self) -> &[f64] {
        &self.r
    }

    /// The wrapped problem.
    pub fn problem_mut(&mut self) -> &mut L {
        &mut self.problem
    }

    /// Unwraps the problem.
    pub fn into_inner(self) -> L {
        self.problem
    }
}

impl<L: LeastSquares> Objective for LeastSquaresObjective<L> {
    fn dim(&self) -> usize {
        self.problem.dims().1
    }

    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        self.problem.residual(x, &mut self.r);
        if let Some(g) = grad {
            self.problem.vjp(x, &self.r, g);
        }
        0.5 * crate::vector::dot(&self.r, &self.r)
    }
}

/// Panics with a message naming `function`, what was checked and both lengths when they differ.
///
/// Used for programming errors (an `x0` of the wrong length, a bound vector of another size).
#[track_caller]
pub(crate) fn assert_len(function: &str, what: &str, got: usize, expected: usize) {
    assert!(
        got == expected,
        "{function}: {what} has length {got}, expected {expected}"
    );
}
