//! Elastic shape analysis of triangulated surfaces: H2 Sobolev metrics, varifolds, geodesics.

pub mod atomic;
pub mod bench;
pub mod config;
pub mod energy;
pub mod error;
pub mod eval;
pub mod memory;
pub mod mesh;
pub mod model;
pub mod npy;
pub mod objective;
pub mod problem;
pub mod render;
pub mod retrieval;

pub use error::{Defect, Error};

/// The README's code examples, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
