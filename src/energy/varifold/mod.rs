//! Varifold and current fidelity between meshes of any connectivity.
//!
//! A mesh is the measure `Σ_f a_f δ_(c_f, n_f)` (centre `c_f`, area `a_f = |N_f|`, unit normal
//! `n_f = N_f / a_f`). The inner product of two meshes is
//!
//! `⟨S, T⟩ = Σ_{f∈S} Σ_{g∈T} a_f a_g k(c_f, c_g) ζ(n_f·n_g)`
//!
//! with a spatial kernel `k` ([`SpatialKernel`]: Gaussian `exp(−|x−y|²/σ²)` or Cauchy
//! `1/(1 + |x−y|²/σ²)`) and an orientation kernel `ζ` ([`OrientationKernel`]), and the squared
//! distance is `D(S, T) = ⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩` (unit⁴ when `ζ` is dimensionless: areas are
//! unit², σ is a length in the mesh's unit).
//!
//! [`VarifoldTarget`] caches the target's faces and `⟨T,T⟩` for one parameter set;
//! [`varifold_distance`] records `D` on the tape as one fused op (value and gradient formed in
//! one pass over the face pairs, see `op`), so it runs on `f64` and, for Hessian-vector
//! products, on dual numbers. [`varifold`] is the plain convenience on two meshes.
//!
//! Zero-area faces are allowed: they contribute nothing (their `1/a` and area slope are taken
//! as 0). In [`Discretization::Reference`](crate::energy::Discretization::Reference) areas are clamped below at `10⁻³` as in the
//! published code (`a = √max(|N|², 10⁻⁶)`, `n = N/a`), for the source and the target alike.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod clusters;
mod kernels;
mod lanes;
mod layout;
mod op;
mod pairs;
mod params;
mod symmetric;

use std::sync::Arc;

use autodiff::{Scalar, Tape, Var};

use crate::error::Error;
use crate::mesh::Mesh;
use crate::mesh::geometry::FaceIndex;

use layout::{Frame, Prepared, prepare};
use op::{Terms, VarifoldOp};
pub use params::{OrientationKernel, OrientationKind, Precision, SpatialKernel, VarifoldParams};

/// What the fused op needs of the target: its faces in both precisions (centres relative to
/// `origin`, the mean face centre), `⟨T,T⟩` and the parameters.
struct TargetData {
    params: VarifoldParams,
    origin: [f64; 3],
    f64: Prepared<f64>,
    f32: Prepared<f32>,
    self_term: f64,
}

impl TargetData {
    /// Prepares `mesh`; `⟨T,T⟩` only when `with_self`.
    fn new(mesh: &Mesh, params: VarifoldParams, with_self: bool) -> Result<Self, Error> {
        params.validate()?;
        let (centres, normals) = mesh_rows(mesh)?;
        let n = (centres.len() / 3).max(1) as f64;
        let origin: [f64; 3] =
            std::array::from_fn(|i| centres.iter().skip(i).step_by(3).sum::<f64>() / n);
        let frame = Frame::new(&params, origin);
        let mut data = TargetData {
            params,
            origin,
            f64: prepare(&centres, &normals, &frame, |x| x),
            f32: prepare(&centres, &normals, &frame, |x| x as f32),
            self_term: 0.0,
        };
        if with_self {
            let (value, _) = op::evaluate(Terms {
                params: &params,
                centres: &centres,
                normals: &normals,
                origin,
                self_weights: Some((1.0, 0.0)),
                target: None,
                want_grad: false,
            });
            data.self_term = value;
        }
        Ok(data)
    }
}

/// A target mesh prepared for one parameter set: its faces as structure-of-arrays in spatial
/// order and its self term `⟨T,T⟩`, computed once. Cheap to clone.
#[derive(Clone)]
pub struct VarifoldTarget {
    data: Arc<TargetData>,
}

impl VarifoldTarget {
    /// Validates `params` and `mesh` and prepares the target.
    pub fn new(mesh: &Mesh, params: VarifoldParams) -> Result<Self, Error> {
        Ok(VarifoldTarget {
            data: Arc::new(TargetData::new(mesh, params, true)?),
        })
    }

    pub fn params(&self) -> &VarifoldParams {
        &self.data.params
    }

    /// `⟨T, T⟩`.
    pub fn self_term(&self) -> f64 {
        self.data.self_term
    }

    pub fn n_faces(&self) -> usize {
        self.data.f64.clusters.n_faces
    }
}

/// Row-major face centres and area-normals of a valid mesh.
fn mesh_rows(mesh: &Mesh) -> Result<(Vec<f64>, Vec<f64>), Error> {
    mesh.validate()?;
    let centres = mesh.face_centres().into_iter().flatten().collect();
    let normals = mesh.face_area_normals().into_iter().flatten().collect();
    Ok((centres, normals))
}

/// The inner product `⟨A, B⟩` of two meshes (symmetric; `‖A‖² = ⟨A, A⟩`).
pub fn inner_product(a: &Mesh, b: &Mesh, params: &VarifoldParams) -> Result<f64, Error> {
    let target = TargetData::new(b, *params, false)?;
    let (centres, normals) = mesh_rows(a)?;
    let (value, _) = op::evaluate(Terms {
        params,
        centres: &centres,
        normals: &normals,
        origin: target.origin,
        self_weights: None,
        target: Some((&target, (1.0, 0.0))),
        want_grad: false,
    });
    Ok(value)
}

/// The face pairs one evaluation of `D(S, T)` visits (`⟨S,S⟩` and `⟨S,T⟩`; `⟨T,T⟩` is cached
/// by [`VarifoldTarget`]) and the certified bound on what the truncation drops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairStats {
    /// `|S| (|S| + |T|)`.
    pub total: u64,
    /// Kernel evaluations: a pair of the self term `⟨S,S⟩` is evaluated once for both orders.
    pub evaluated: u64,
    /// Ordered pairs whose kernel values are summed (`total` less what the truncation drops).
    pub covered: u64,
    /// Bound on `|D_truncated − D|` (unit⁴): `Σ |w| k(d_min²) M_P M_Q` over the skipped block
    /// pairs of `⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩`.
    pub dropped_bound: f64,
}

/// The [`PairStats`] of `D(source, target)` under `params` (no kernel is evaluated).
pub fn pair_stats(
    source: &Mesh,
    target: &Mesh,
    params: &VarifoldParams,
) -> Result<PairStats, Error> {
    let target = TargetData::new(target, *params, false)?;
    let (centres, normals) = mesh_rows(source)?;
    let frame = Frame::new(params, target.origin);
    let src = prepare(&centres, &normals, &frame, |x| x);
    let work = op::work(params, &src, Some(1.0), &[(&target.f64, -2.0)]);
    let target_self = op::work(params, &target.f64, Some(1.0), &[]);
    let (s, t) = (
        source.faces.len() as u64,
        target.f64.clusters.n_faces as u64,
    );
    Ok(PairStats {
        total: s * (s + t),
        evaluated: work.pairs,
        covered: work.covered,
        dropped_bound: work.dropped_bound + target_self.dropped_bound,
    })
}

/// `D(S, T)` (`1 × 1`) from the source's face centres and area-normals (both `F × 3`, unit and
/// unit²), differentiable in both.
///
/// # Panics
/// If the two inputs are not both `F × 3` (a programming error).
pub fn varifold_distance<'t, T: Scalar>(
    centres: Var<'t, T>,
    area_normals: Var<'t, T>,
    target: &VarifoldTarget,
) -> Var<'t, T> {
    let op = VarifoldOp {
        target: target.data.clone(),
    };
    centres
        .tape()
        .custom(Arc::new(op), &[centres, area_normals])
}

/// `D(S, T)` from the source's vertex positions (`n × 3`) and connectivity.
///
/// # Panics
/// If `positions` does not have one row per vertex of `faces`.
pub fn varifold_distance_from_positions<'t, T: Scalar>(
    positions: Var<'t, T>,
    faces: &FaceIndex,
    target: &VarifoldTarget,
) -> Var<'t, T> {
    let geometry = faces.geometry(positions);
    varifold_distance(geometry.centres(), geometry.area_normals(), target)
}

/// `D(source, target)` and its gradient with respect to the source's vertex positions
/// (row-major `n × 3`, unit³ for dimensionless ζ).
pub fn varifold(
    source: &Mesh,
    target: &Mesh,
    params: &VarifoldParams,
) -> Result<(f64, Vec<f64>), Error> {
    let target = VarifoldTarget::new(target, *params)?;
    source.validate()?;
    let faces = FaceIndex::new(&source.faces, source.n_vertices())?;
    let tape = Tape::<f64>::new();
    let q = tape.var(source.n_vertices(), 3, &source.positions_flat());
    let d = varifold_distance_from_positions(q, &faces, &target);
    tape.backward(d);
    Ok((d.item(), tape.grad(q)))
}
