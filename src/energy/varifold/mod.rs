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
//! [`VarifoldTarget`] caches the target's faces and `⟨T,T⟩` for one parameter set, and
//! [`VarifoldSurfaces`] the faces of many meshes for their pairwise inner products;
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

use std::borrow::Borrow;
use std::sync::Arc;

use autodiff::{Scalar, Tape, Var};
use rayon::prelude::*;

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
    /// Prepares `mesh` relative to its mean face centre; `⟨T,T⟩` only when `with_self`.
    fn new(mesh: &Mesh, params: VarifoldParams, with_self: bool) -> Result<Self, Error> {
        params.validate()?;
        let (centres, normals) = mesh_rows(mesh)?;
        let origin = mean_centre(&[&centres]);
        let mut data = TargetData::at(&centres, &normals, params, origin);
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

    /// The faces of row-major `centres` and area-normals `normals` in both precisions, centres
    /// relative to `origin` (unit); no self term (0).
    fn at(centres: &[f64], normals: &[f64], params: VarifoldParams, origin: [f64; 3]) -> Self {
        let frame = Frame::new(&params, origin);
        TargetData {
            params,
            origin,
            f64: prepare(centres, normals, &frame, |x| x),
            f32: prepare(centres, normals, &frame, |x| x as f32),
            self_term: 0.0,
        }
    }
}

/// The mean of the row-major face centres of all `sets` (unit; the origin for an empty input).
fn mean_centre(sets: &[&[f64]]) -> [f64; 3] {
    let n = (sets.iter().map(|c| c.len() / 3).sum::<usize>()).max(1) as f64;
    std::array::from_fn(|i| {
        sets.iter()
            .map(|c| c.iter().skip(i).step_by(3).sum::<f64>())
            .sum::<f64>()
            / n
    })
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

/// Meshes prepared once for many inner products `⟨S_a, S_b⟩` under one parameter set, e.g. the
/// Gram matrix `J_ab` of the frames of a motion. Each mesh is validated and its faces are laid
/// out once in their clusters, in both precisions, centres relative to one origin shared by all
/// (the mean face centre over all the meshes, unit), so that
/// [`VarifoldSurfaces::inner_product`] is only the pair loop of [`inner_product`] (the same
/// kernels and truncation): equal to it up to rounding (the origin differs).
pub struct VarifoldSurfaces {
    params: VarifoldParams,
    surfaces: Vec<TargetData>,
}

impl VarifoldSurfaces {
    /// Validates `params` and every mesh, and prepares them (in parallel, in order).
    pub fn new<M: Borrow<Mesh> + Sync>(
        meshes: &[M],
        params: VarifoldParams,
    ) -> Result<Self, Error> {
        params.validate()?;
        let rows = meshes
            .par_iter()
            .map(|m| mesh_rows(m.borrow()))
            .collect::<Result<Vec<_>, Error>>()?;
        let centres: Vec<&[f64]> = rows.iter().map(|(c, _)| c.as_slice()).collect();
        let origin = mean_centre(&centres);
        let surfaces = rows
            .par_iter()
            .map(|(c, n)| TargetData::at(c, n, params, origin))
            .collect();
        Ok(VarifoldSurfaces { params, surfaces })
    }

    /// The number of meshes.
    pub fn len(&self) -> usize {
        self.surfaces.len()
    }

    pub fn is_empty(&self) -> bool {
        self.surfaces.is_empty()
    }

    /// `⟨S_a, S_b⟩` (unit⁴ for dimensionless ζ), `S_a` the source of the pair loop; the pair
    /// loop runs its leaves in parallel and is bit-identical for any number of threads.
    ///
    /// # Panics
    /// If `a` or `b` is not below [`VarifoldSurfaces::len`].
    pub fn inner_product(&self, a: usize, b: usize) -> f64 {
        op::cross(&self.params, &self.surfaces[a], &self.surfaces[b])
    }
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
