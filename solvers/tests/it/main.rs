//! The integration tests of the `solvers` crate, one module per area, compiled as one crate.

mod lbfgsb;
mod least_squares;
mod newton_cg;
mod sparse_newton;
mod stopping;
mod unconstrained;
