//! The evaluation of a result against a reference surface, as every latent command reports it
//! (thesis §7.4: Hausdorff, Chamfer, varifold at σ = 0.025 m).
//!
//! Both Chamfer conventions are given, named: `chamfer_mean = (c(A, B) + c(B, A)) / 2` (ours,
//! see [`crate::eval::chamfer`]) and `chamfer_sum = c(A, B) + c(B, A)` (the thesis' sum of the
//! two means).

use serde::Serialize;

use crate::energy::varifold::{VarifoldParams, varifold};
use crate::error::Error;
use crate::eval::{chamfer, hausdorff};
use crate::mesh::Mesh;

/// Distances between a result `A` and a reference `B` (unit of the positions; `varifold` in
/// unit⁴).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// `H(A, B)`, vertices to surfaces both ways.
    pub hausdorff: f64,
    pub hausdorff_a_to_b: f64,
    pub hausdorff_b_to_a: f64,
    /// `(c(A, B) + c(B, A)) / 2`, area-weighted vertex-to-surface means.
    pub chamfer_mean: f64,
    /// `c(A, B) + c(B, A)` (the thesis' convention).
    pub chamfer_sum: f64,
    pub chamfer_a_to_b: f64,
    pub chamfer_b_to_a: f64,
    /// `D(A, B)` at `sigma` with the kernels of `params`.
    pub varifold: f64,
    pub sigma: f64,
}

/// Evaluates `a` against `b`; the varifold distance uses `params` (its σ included).
///
/// # Errors
/// [`Error::InvalidData`] for an invalid mesh (empty, non-finite, all faces of zero area).
pub fn evaluate(a: &Mesh, b: &Mesh, params: &VarifoldParams) -> Result<Evaluation, Error> {
    let c = chamfer(a, b)?;
    let h = hausdorff(a, b)?;
    let (d, _) = varifold(a, b, params)?;
    Ok(Evaluation {
        hausdorff: h.hausdorff,
        hausdorff_a_to_b: h.a_to_b,
        hausdorff_b_to_a: h.b_to_a,
        chamfer_mean: c.chamfer,
        chamfer_sum: c.a_to_b + c.b_to_a,
        chamfer_a_to_b: c.a_to_b,
        chamfer_b_to_a: c.b_to_a,
        varifold: d,
        sigma: params.sigma,
    })
}
