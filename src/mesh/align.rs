//! Rigid alignment of meshes: centring and the Kabsch (orthogonal Procrustes) rotation between
//! registered point sets.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::mesh::types::Mesh;
use crate::mesh::vec3::{self, Vec3};

/// `x ↦ R x + t` with `R` a rotation (`RᵀR = I`, `det R = +1`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RigidMotion {
    /// `R`, row-major.
    pub rotation: [[f64; 3]; 3],
    pub translation: Vec3,
}

impl RigidMotion {
    pub fn identity() -> Self {
        RigidMotion {
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [0.0; 3],
        }
    }

    /// `R x + t`.
    pub fn apply(&self, x: Vec3) -> Vec3 {
        vec3::add(self.rotation.map(|row| vec3::dot(row, x)), self.translation)
    }

    /// The mesh with every vertex moved.
    pub fn apply_to_mesh(&self, mesh: &Mesh) -> Mesh {
        Mesh {
            vertices: mesh.vertices.iter().map(|&x| self.apply(x)).collect(),
            faces: mesh.faces.clone(),
        }
    }

    /// `x ↦ Rᵀ (x − t)`.
    pub fn inverse(&self) -> Self {
        let r = self.rotation;
        let rotation = [0, 1, 2].map(|i| [r[0][i], r[1][i], r[2][i]]);
        let translation = vec3::scale(rotation.map(|row| vec3::dot(row, self.translation)), -1.0);
        RigidMotion {
            rotation,
            translation,
        }
    }
}

/// Where a mesh's centre is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Centring {
    /// `Σ_v q_v / n`.
    VertexMean,
    /// `Σ_f a_f c_f / Σ_f a_f`, the centroid of the surface (independent of the sampling).
    AreaWeighted,
}

/// The centre of `mesh`.
pub fn centre(mesh: &Mesh, centring: Centring) -> Vec3 {
    match centring {
        Centring::VertexMean => weighted_mean(&mesh.vertices, None),
        Centring::AreaWeighted => weighted_mean(&mesh.face_centres(), Some(&mesh.face_areas())),
    }
}

/// The mesh translated so that its centre is at the origin, and that centre.
pub fn centred(mesh: &Mesh, centring: Centring) -> (Mesh, Vec3) {
    let c = centre(mesh, centring);
    let moved = Mesh {
        vertices: mesh.vertices.iter().map(|&x| vec3::sub(x, c)).collect(),
        faces: mesh.faces.clone(),
    };
    (moved, c)
}

/// The rigid motion minimising `Σ_v w_v |R s_v + t − x_v|²` for corresponding points
/// (Kabsch): with `H = Σ w (s − s̄)(x − x̄)ᵀ = U Σ Vᵀ`, `R = V diag(1, 1, det(V Uᵀ)) Uᵀ` and
/// `t = x̄ − R s̄` (weighted means). Uniform weights when `weights` is `None`.
///
/// # Panics
/// If the slices differ in length, are empty, or hold non-finite values.
pub fn kabsch(source: &[Vec3], target: &[Vec3], weights: Option<&[f64]>) -> RigidMotion {
    assert_eq!(
        source.len(),
        target.len(),
        "kabsch: point sets differ in length"
    );
    assert!(!source.is_empty(), "kabsch: no points");
    if let Some(w) = weights {
        assert_eq!(w.len(), source.len(), "kabsch: one weight per point");
    }
    let (s_mean, x_mean) = (
        weighted_mean(source, weights),
        weighted_mean(target, weights),
    );
    let mut h = Matrix3::zeros();
    for (v, (&s, &x)) in source.iter().zip(target).enumerate() {
        let w = weights.map_or(1.0, |w| w[v]);
        let ds = Vector3::from(vec3::sub(s, s_mean));
        let dx = Vector3::from(vec3::sub(x, x_mean));
        h += ds * dx.transpose() * w;
    }
    let svd = h
        .try_svd(true, true, f64::EPSILON, 10_000)
        .expect("kabsch: SVD did not converge (non-finite points?)");
    let (u, v_t) = (
        svd.u.expect("U was requested"),
        svd.v_t.expect("Vᵀ was requested"),
    );
    let d = (v_t.transpose() * u.transpose()).determinant().signum();
    let r = v_t.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]);
    let moved_mean = rotation.map(|row| vec3::dot(row, s_mean));
    RigidMotion {
        rotation,
        translation: vec3::sub(x_mean, moved_mean),
    }
}

/// `Σ w_i p_i / Σ w_i` (uniform weights when `None`).
fn weighted_mean(points: &[Vec3], weights: Option<&[f64]>) -> Vec3 {
    let mut sum = [0.0; 3];
    let mut total = 0.0;
    for (i, &p) in points.iter().enumerate() {
        let w = weights.map_or(1.0, |w| w[i]);
        sum = vec3::add(sum, vec3::scale(p, w));
        total += w;
    }
    vec3::scale(sum, 1.0 / total)
}
