//! The integration tests of the `autodiff` crate, one module per area, compiled as one crate.

mod ops;
mod tape;
