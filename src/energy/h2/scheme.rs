//! The small [`Scheme`] in which the two discretisations of the H2 metric differ.

use crate::energy::Discretization;
use crate::mesh::geometry::{CotLaplacian, VertexAreas};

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
