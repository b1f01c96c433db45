//! The two discretisations and the small [`Scheme`] in which they differ.

use std::fmt;
use std::str::FromStr;

use crate::error::Error;
use crate::mesh::geometry::{CotLaplacian, VertexAreas};

/// Which discretisation of the metric and of the path energy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Discretization {
    /// `τ = T` steps; barycentric vertex areas `(1/3)Σ a_f` at the midpoint; the symmetric
    /// cotangent Laplacian; no clamp (degenerate faces are an input error); `b′ < 0` is kept;
    /// the inner product uses the exact linearisations of `g` and `N`, so it is bilinear.
    #[default]
    Standard,
    /// The published code: `τ = N` frames; vertex areas `(2/3)Σ` clamped Heron areas at the
    /// start `q^s` of each step (for a0 and a2); the one-sided Laplacian at the midpoint; terms
    /// with an effective coefficient ≤ 0 skipped; in `G_q(h, k)`, `δg = g(q + h) − g(q)` and
    /// `δN = N(q + h) − N(q)` (one-sided differences, not bilinear). One published quirk is not
    /// reproduced: its inner product drops the d1 term whenever a1, b′ and c1 are all ≤ 0.
    Reference,
}

impl Discretization {
    pub(super) const fn scheme(self) -> Scheme {
        match self {
            Discretization::Standard => Scheme {
                tau_counts_frames: false,
                vertex_areas: VertexAreas::Barycentric,
                areas_at_step_start: false,
                laplacian: CotLaplacian::Symmetric,
                skip_nonpositive: false,
                one_sided_variation: false,
            },
            Discretization::Reference => Scheme {
                tau_counts_frames: true,
                vertex_areas: VertexAreas::Reference,
                areas_at_step_start: true,
                laplacian: CotLaplacian::OneSided,
                skip_nonpositive: true,
                one_sided_variation: true,
            },
        }
    }
}

impl FromStr for Discretization {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "standard" => Ok(Discretization::Standard),
            "reference" => Ok(Discretization::Reference),
            _ => Err(Error::BadParameter {
                name: "discretization".to_string(),
                message: format!("{s:?} (expected standard or reference)"),
            }),
        }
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

/// Everything in which the two discretisations differ.
#[derive(Clone, Copy, Debug)]
pub(super) struct Scheme {
    /// Path energy: `τ = N` (frames) instead of `T = N − 1` (steps).
    pub tau_counts_frames: bool,
    pub vertex_areas: VertexAreas,
    /// Path energy: vertex areas at the start `q^s` of a step instead of its midpoint.
    pub areas_at_step_start: bool,
    pub laplacian: CotLaplacian,
    /// Skip terms with an effective coefficient ≤ 0 (otherwise only those equal to 0).
    pub skip_nonpositive: bool,
    /// Inner product: `δg`, `δN` as differences `g(q + h) − g(q)`, `N(q + h) − N(q)` instead of
    /// their linearisations at `q` (they differ by `ξᵀξ` and `½ ξ1×ξ2`).
    pub one_sided_variation: bool,
}
