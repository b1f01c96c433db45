//! Minimisers by name: the one table from which [`minimizer_by_name`], [`MINIMIZER_NAMES`]
//! and the "unknown minimizer" message are derived. [`crate::SparseNewton`] is not listed: it
//! needs a [`crate::HessianObjective`], not a plain [`crate::Objective`].

use crate::minimizer::{Minimizer, MinimizerError};
use crate::options::MinimizerOptions;

type Constructor = fn(MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError>;

/// Every name with its constructor (whether or not its cargo feature is on).
const REGISTRY: [(&str, Constructor); 6] = [
    ("lbfgs", lbfgs),
    ("lbfgsb", lbfgsb),
    ("gd", gradient_descent),
    ("newton-cg", newton_cg),
    ("argmin-lbfgs", argmin_lbfgs),
    ("argmin-cg", argmin_cg),
];

/// Names accepted by [`minimizer_by_name`], in the table's order.
pub const MINIMIZER_NAMES: [&str; REGISTRY.len()] = {
    let mut names = [""; REGISTRY.len()];
    let mut i = 0;
    while i < REGISTRY.len() {
        names[i] = REGISTRY[i].0;
        i += 1;
    }
    names
};

/// Constructs the minimiser called `name` (see [`MINIMIZER_NAMES`]); options are validated.
pub fn minimizer_by_name(
    name: &str,
    options: MinimizerOptions,
) -> Result<Box<dyn Minimizer>, MinimizerError> {
    match REGISTRY.iter().find(|(n, _)| *n == name) {
        Some((_, construct)) => construct(options),
        None => Err(MinimizerError::Unknown {
            name: name.to_owned(),
        }),
    }
}

fn lbfgs(options: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Ok(Box::new(crate::Lbfgs::new(options)?))
}

fn gradient_descent(options: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Ok(Box::new(crate::GradientDescent::new(options)?))
}

fn newton_cg(options: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Ok(Box::new(crate::NewtonCg::new(options)?))
}

#[cfg(feature = "lbfgsb")]
fn lbfgsb(options: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Ok(Box::new(crate::Lbfgsb::new(options)?))
}

#[cfg(not(feature = "lbfgsb"))]
fn lbfgsb(_: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Err(MinimizerError::FeatureDisabled {
        name: "lbfgsb",
        feature: "lbfgsb",
    })
}

#[cfg(feature = "argmin")]
fn argmin_lbfgs(options: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Ok(Box::new(crate::argmin_adapter::ArgminLbfgs::new(options)?))
}

#[cfg(feature = "argmin")]
fn argmin_cg(options: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Ok(Box::new(crate::argmin_adapter::ArgminCg::new(options)?))
}

#[cfg(not(feature = "argmin"))]
fn argmin_lbfgs(_: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Err(MinimizerError::FeatureDisabled {
        name: "argmin-lbfgs",
        feature: "argmin",
    })
}

#[cfg(not(feature = "argmin"))]
fn argmin_cg(_: MinimizerOptions) -> Result<Box<dyn Minimizer>, MinimizerError> {
    Err(MinimizerError::FeatureDisabled {
        name: "argmin-cg",
        feature: "argmin",
    })
}
