//! Shape energies, all built on the autodiff tape and generic over the scalar:
//! the H2 Sobolev path energy, varifold/current fidelity, SRNF and the
//! closed-form elastic distance of registered shapes.

mod discretization;
pub mod elastic_distance;
pub mod h2;
pub mod latent;
pub mod srnf;
pub mod varifold;

pub use discretization::Discretization;
