//! Problems built from the energies: each is a set of variables, an energy on
//! the tape over them, and a solve by any solver of `solvers`.

pub mod geodesic;
pub mod interrupt;
pub mod matching;
pub mod mean;
pub mod path;
pub mod path_hessian;
pub mod prealign;
pub mod precondition;
pub mod progress;
pub mod shooting;
pub mod solve;
