//! Which discretisation of the energies: the H2 metric and its path energy, and the varifold
//! areas (see [`crate::energy::h2`] and [`crate::energy::varifold`] for what each one changes).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, parse_name};

/// Which discretisation of the metric, the path energy and the varifold areas; named
/// `standard` / `reference` in configuration files and on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Discretization {
    /// Exact areas and linearisations, no clamp (default).
    ///
    /// `τ = T` steps; barycentric vertex areas `(1/3)Σ a_f` at the midpoint; the symmetric
    /// cotangent Laplacian; no clamp (degenerate faces are an input error); `b′ < 0` is kept;
    /// the inner product uses the exact linearisations of `g` and `N`, so it is bilinear.
    #[default]
    Standard,
    /// The published code's conventions (clamped areas, one-sided differences).
    ///
    /// `τ = N` frames; vertex areas `(2/3)Σ` clamped Heron areas at the
    /// start `q^s` of each step (for a0 and a2); the one-sided Laplacian at the midpoint; terms
    /// with an effective coefficient ≤ 0 skipped; in `G_q(h, k)`, `δg = g(q + h) − g(q)` and
    /// `δN = N(q + h) − N(q)` (one-sided differences, not bilinear). One published quirk is not
    /// reproduced: its inner product drops the d1 term whenever a1, b′ and c1 are all ≤ 0. The
    /// varifold clamps face areas below at `10⁻³`.
    Reference,
}

impl FromStr for Discretization {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        parse_name("discretization", s)
    }
}

impl fmt::Display for Discretization {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Discretization::Standard => "standard",
            Discretization::Reference => "reference",
        })
    }
}
