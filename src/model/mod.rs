//! Learned deformation models (thesis chapter 7, BaRe-ESA): a template `f̄` with the
//! connectivity of the training meshes and a basis `B = [R | S]` of pose columns `R` (first
//! `n_pose`) and shape columns `S` (the next `n_shape`), so that every code `α` names the
//! surface `F(α) = f̄ + Bα` (metres). The basis is orthonormal in the template's lumped area
//! inner product `⟨u, v⟩_A = Σ_i A_i u_i · v_i` (`A_i` a third of the area of the faces at
//! vertex `i`, m²), so a code's length is the area-weighted RMS displacement times `√|f̄|`.
//!
//! Paths of codes are measured by the H2 metric pulled back through `F`
//! ([`crate::energy::latent`]); the modules below build models, store them and use them.

pub mod basis;
pub mod build;
pub mod encode;
pub mod gmm;
pub mod interpolate;
pub mod io;
pub mod latent_path;
pub mod sample;
pub mod transfer;

use serde::{Deserialize, Serialize};

use crate::energy::latent::LatentModel;
use crate::error::Error;
use crate::mesh::Mesh;

/// One training mesh of a model: where it came from, its labels and its code.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingShape {
    /// The file it was read from, as given to `model build`.
    pub file: String,
    /// Subject id (`sSS` for Anny), if known.
    pub subject: Option<String>,
    /// Pose id (`pPP`), if the mesh is a grid pose.
    pub pose: Option<String>,
    /// Motion sequence (`<class>_<subject>`), if the mesh is a motion frame.
    pub sequence: Option<String>,
    /// Frame index within its sequence.
    pub frame: Option<usize>,
    /// `argmin_α |F(α) − q|_A`, length `n_pose + n_shape`.
    pub code: Vec<f64>,
}

/// A deformation model `F(α) = f̄ + Bα` with its training set.
#[derive(Clone, Debug)]
pub struct Model {
    /// `f̄` and the connectivity every code's surface has.
    pub template: Mesh,
    /// `f̄` and `B` (`3n × (n_pose + n_shape)`, pose columns first), orthonormal in `⟨·,·⟩_A`.
    pub latent: LatentModel,
    /// Number of pose columns.
    pub n_pose: usize,
    /// Number of shape columns.
    pub n_shape: usize,
    /// The lumped vertex areas `A_i` of the template (m²) of the inner product.
    pub vertex_areas: Vec<f64>,
    /// The meshes the model was built from, with their codes.
    pub training: Vec<TrainingShape>,
    /// How [`build::build`] made it (settings, template pose, explained variance); `None` for a
    /// model assembled otherwise.
    pub build: Option<build::BuildRecord>,
}

impl Model {
    /// `n_pose + n_shape`.
    pub fn dim(&self) -> usize {
        self.n_pose + self.n_shape
    }

    /// Vertices of the template.
    pub fn n_vertices(&self) -> usize {
        self.template.n_vertices()
    }

    /// `F(α)` as flat `n × 3` coordinates.
    pub fn positions(&self, code: &[f64]) -> Vec<f64> {
        let b = &self.latent.basis;
        let mut q = self.latent.mean.clone();
        for (r, qr) in q.iter_mut().enumerate() {
            *qr += b.row(r).iter().zip(code).map(|(x, a)| x * a).sum::<f64>();
        }
        q
    }

    /// `F(α)` as a mesh in the template's connectivity.
    pub fn mesh(&self, code: &[f64]) -> Mesh {
        self.template.with_positions(&self.positions(code))
    }

    /// The code of a mesh in the template's connectivity: `α = Bᵀ A (q − f̄)`, the orthogonal
    /// projection in `⟨·,·⟩_A` (exact because the basis is `A`-orthonormal).
    ///
    /// # Errors
    /// [`Error::BadParameter`] when `q` does not have `3n` coordinates.
    pub fn project(&self, q: &[f64]) -> Result<Vec<f64>, Error> {
        let n3 = self.latent.mean.len();
        if q.len() != n3 {
            return Err(Error::BadParameter {
                name: "model projection".into(),
                message: format!(
                    "the mesh has {} vertices, the model's template {}",
                    q.len() / 3,
                    n3 / 3
                ),
            });
        }
        let b = &self.latent.basis;
        let mut code = vec![0.0; b.cols];
        for (r, (x, m)) in q.iter().zip(&self.latent.mean).enumerate() {
            let w = self.vertex_areas[r / 3] * (x - m);
            for (c, bv) in code.iter_mut().zip(b.row(r)) {
                *c += w * bv;
            }
        }
        Ok(code)
    }

    /// The pose part `α[..n_pose]` and the shape part `α[n_pose..]` of a code.
    pub fn split<'a>(&self, code: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        code.split_at(self.n_pose)
    }
}
