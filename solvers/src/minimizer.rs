//! The common minimiser interface and its construction errors.

use crate::objective::Objective;
use crate::observer::Observer;
use crate::options::{MinimizerOptions, OptionError};
use crate::registry::MINIMIZER_NAMES;
use crate::report::Report;

/// A minimiser of an [`Objective`]; all minimisers here implement it, so a caller can
/// swap algorithms by name ([`minimizer_by_name`]).
pub trait Minimizer {
    /// The name accepted by [`minimizer_by_name`].
    fn name(&self) -> &'static str;

    /// Minimises `obj` from `x0`, calling `observer` once per iteration.
    ///
    /// # Panics
    /// If `x0.len() != obj.dim()` (or differs from the bounds' length).
    fn minimize(&self, obj: &mut dyn Objective, x0: &[f64], observer: &mut dyn Observer) -> Report;
}

/// Why a minimiser could not be constructed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MinimizerError {
    /// No minimiser has this name.
    #[error("unknown minimizer `{name}`; known: {}", MINIMIZER_NAMES.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
    },
    /// The minimiser exists but its cargo feature is off.
    #[error("minimizer `{name}` needs cargo feature `{feature}` of the `solvers` crate")]
    FeatureDisabled {
        /// Minimiser name.
        name: &'static str,
        /// Feature to enable.
        feature: &'static str,
    },
    /// Bounds were given to a minimiser that cannot honour them.
    #[error("minimizer `{name}` does not support bounds; use `lbfgsb`")]
    BoundsUnsupported {
        /// Minimiser name.
        name: &'static str,
    },
    /// An option is out of range.
    #[error(transparent)]
    InvalidOption(#[from] OptionError),
}

/// Errors with `BoundsUnsupported` when `options.bounds` is set.
pub(crate) fn reject_bounds(
    name: &'static str,
    options: &MinimizerOptions,
) -> Result<(), MinimizerError> {
    match options.bounds {
        Some(_) => Err(MinimizerError::BoundsUnsupported { name }),
        None => Ok(()),
    }
}
