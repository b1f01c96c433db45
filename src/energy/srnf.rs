//! Square-root normal fields (SRNF) of registered meshes.
//!
//! Per face, `q_f = N_f / √|N_f|` (unit: length, since `N_f` is an area-normal in unit²), so
//! `|q_f|² = a_f`; the SRNF distance of two meshes with one connectivity is
//! `d² = Σ_f |q_f − q′_f|²` (unit²). A zero-area face has `q_f = 0`, but `q` is not
//! differentiable there.

use autodiff::{Scalar, Tape, Var};

use crate::error::{Defect, Error};
use crate::mesh::geometry::FaceIndex;
use crate::mesh::{Mesh, degenerate_faces};

/// A face is numerically degenerate when `2 a_f ≤ DEGENERATE_TOL · ℓ_max²` (`ℓ_max` its longest
/// edge; see [`degenerate_faces`]).
pub const DEGENERATE_TOL: f64 = 1e-12;

/// `q = N / √|N|` (`F × 3`) from area-normals `N` (`F × 3`) on the tape.
pub fn srnf<'t, T: Scalar>(area_normals: Var<'t, T>) -> Var<'t, T> {
    area_normals / area_normals.row_norm().sqrt()
}

/// The SRNF `q_f` of every face of `mesh` (0 for a zero-area face).
pub fn srnf_values(mesh: &Mesh) -> Vec<[f64; 3]> {
    mesh.face_area_normals()
        .into_iter()
        .map(|n| {
            let root = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().sqrt();
            if root > 0.0 {
                n.map(|c| c / root)
            } else {
                [0.0; 3]
            }
        })
        .collect()
}

/// A target shape for SRNF distances: its connectivity and SRNF.
#[derive(Clone, Debug)]
pub struct SrnfTarget {
    faces: FaceIndex,
    q: Vec<f64>,
}

impl SrnfTarget {
    /// Validates `mesh` and computes its SRNF.
    pub fn new(mesh: &Mesh) -> Result<Self, Error> {
        let invalid = |defect| Error::InvalidData { at: None, defect };
        mesh.validate().map_err(invalid)?;
        let faces = FaceIndex::new(&mesh.faces, mesh.n_vertices()).map_err(invalid)?;
        Ok(SrnfTarget {
            faces,
            q: srnf_values(mesh).into_iter().flatten().collect(),
        })
    }

    /// The shared connectivity.
    pub fn faces(&self) -> &FaceIndex {
        &self.faces
    }
}

/// `Σ_f |q_f − q′_f|²` (`1 × 1`) for vertex positions (`n × 3`) on the target's connectivity.
///
/// # Panics
/// If `positions` does not have one row per vertex of the target.
pub fn srnf_distance<'t, T: Scalar>(positions: Var<'t, T>, target: &SrnfTarget) -> Var<'t, T> {
    let q = srnf(target.faces.geometry(positions).area_normals());
    let diff = q - q.tape().constant_f64(target.faces.n_faces(), 3, &target.q);
    (diff * diff).sum()
}

/// `Err` unless `b` has the vertex count and face list of `a` (the first frame).
pub(crate) fn ensure_registered(a: &Mesh, b: &Mesh) -> Result<(), Error> {
    let defect = if a.n_vertices() != b.n_vertices() {
        Defect::FrameVertexCount {
            frame: 1,
            expected: a.n_vertices(),
            found: b.n_vertices(),
        }
    } else if let Some(face) =
        (0..a.n_faces().max(b.n_faces())).find(|&f| a.faces.get(f) != b.faces.get(f))
    {
        Defect::FrameFaces { frame: 1, face }
    } else {
        return Ok(());
    };
    Err(Error::InvalidData { at: None, defect })
}

/// `d²(a, b)` of two registered meshes and its gradient with respect to `a`'s vertex positions
/// (row-major `n × 3`). A (numerically) zero-area face of `a` is an error: the gradient is
/// singular there (see [`DEGENERATE_TOL`]).
pub fn srnf_distance2(a: &Mesh, b: &Mesh) -> Result<(f64, Vec<f64>), Error> {
    let target = SrnfTarget::new(b)?;
    a.validate()?;
    ensure_registered(a, b)?;
    if let Some(&face) = degenerate_faces(a, DEGENERATE_TOL).first() {
        return Err(Error::InvalidData {
            at: None,
            defect: Defect::DegenerateFace { face },
        });
    }
    let tape = Tape::<f64>::new();
    let q = tape.var(a.n_vertices(), 3, &a.positions_flat());
    let d = srnf_distance(q, &target);
    tape.backward(d);
    Ok((d.item(), tape.grad(q)))
}
