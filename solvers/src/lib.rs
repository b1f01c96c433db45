//! Numerical optimisation for elastica: one problem interface, several algorithms, honest reports.
//!
//! - Problems: [`Objective`] (f and ∇f in one call, optional Hessian-vector product) and
//!   [`LeastSquares`] (residual, `J·v`, `Jᵀ·w`, optional dense J); [`LeastSquaresObjective`]
//!   turns the latter into the former (`½‖r‖²`).
//! - First-order minimisers behind one [`Minimizer`] trait, constructible by name
//!   ([`minimizer_by_name`]): [`Lbfgs`] (`lbfgs`), [`GradientDescent`] (`gd`), `Lbfgsb`
//!   (`lbfgsb`, feature `lbfgsb`), `ArgminLbfgs` / `ArgminCg` (`argmin-lbfgs`, `argmin-cg`,
//!   feature `argmin`, on by default); and the second-order [`NewtonCg`] (`newton-cg`,
//!   trust-region Newton with Steihaug–Toint CG on Hessian-vector products).
//! - [`SparseNewton`]: line-search Newton on an exact sparse Hessian ([`HessianObjective`]),
//!   sparse Cholesky with a Levenberg shift; not constructible by name (it needs the Hessian).
//! - Sparse linear algebra ([`sparse`]): Cholesky on a symmetric pattern, LU on a general one.
//! - Least squares behind [`LeastSquaresMinimizer`]: [`GaussNewton`], [`LevenbergMarquardt`]
//!   (dense Cholesky or matrix-free CGLS).
//! - [`Observer`]s see every iteration and may stop the solve; every solve returns a [`Report`]
//!   with a [`StopReason`].
//!
//! ```
//! use solvers::{Minimizer, MinimizerOptions, NoObserver, StopReason, minimizer_by_name};
//! use solvers::testing::Rosenbrock;
//!
//! let mut f = Rosenbrock::new(2);
//! let x0 = f.start(); // (−1.2, 1)
//! let solver = minimizer_by_name("lbfgs", MinimizerOptions::default()).unwrap();
//! let report = solver.minimize(&mut f, &x0, &mut NoObserver);
//! assert_eq!(report.stop_reason, StopReason::GradientTolerance);
//! assert!((report.x[0] - 1.0).abs() < 1e-4);
//! ```

mod descent;
mod gauss_newton;
mod gradient_descent;
mod lbfgs;
pub mod line_search;
mod minimizer;
mod newton;
mod newton_cg;
mod objective;
mod observer;
mod options;
mod registry;
mod report;
mod run;
pub mod sparse;
pub mod testing;
mod vector;

#[cfg(feature = "argmin")]
pub mod argmin_adapter;
#[cfg(feature = "lbfgsb")]
mod lbfgsb;

pub use gauss_newton::{GaussNewton, LeastSquaresMinimizer, LevenbergMarquardt};
pub use gradient_descent::GradientDescent;
pub use lbfgs::Lbfgs;
#[cfg(feature = "lbfgsb")]
pub use lbfgsb::Lbfgsb;
pub use minimizer::{Minimizer, MinimizerError};
pub use newton::{HessianObjective, SparseNewton};
pub use newton_cg::NewtonCg;
pub use objective::{FnObjective, LeastSquares, LeastSquaresObjective, Objective, Preconditioner};
pub use observer::{
    Control, FnObserver, History, IterRecord, Log, NoObserver, Observer, Observers,
};
pub use options::{
    Bounds, DEFAULT_FTOL, LeastSquaresOptions, LineSearchOptions, LinearSolver, MinimizerOptions,
    OptionError, StopCriteria,
};
pub use registry::{MINIMIZER_NAMES, minimizer_by_name};
pub use report::{Report, StopReason};
