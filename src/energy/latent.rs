//! Latent model `F(α) = f̄ + B α` (thesis: pose columns first, then shape
//! columns) and the frame maps through which every problem sees its
//! variables. A path energy of `F(α(·))` is the pullback metric on the latent
//! space.

use std::sync::Arc;

use autodiff::{DenseMatrix, Scalar, Var};

use crate::error::Error;

/// How a flat coordinate vector `z` becomes an `n × 3` frame.
pub trait FrameMap: Sync {
    /// Length of `z`.
    fn dim(&self) -> usize;
    /// Vertices per frame.
    fn n_vertices(&self) -> usize;
    /// The frame of `z` (a `dim × 1` variable) as an `n × 3` variable.
    fn frame<'t, T: Scalar>(&self, z: Var<'t, T>) -> Var<'t, T>;
    /// The frame of `z` as plain flat coordinates.
    fn frame_f64(&self, z: &[f64]) -> Vec<f64> {
        let tape = autodiff::Tape::<f64>::new();
        self.frame(tape.constant(z.len(), 1, z)).value()
    }
    /// True when `z` is the frame's flat vertex coordinates (the identity map).
    fn is_vertex_space(&self) -> bool {
        false
    }
}

/// Vertex coordinates are the variables.
#[derive(Clone, Copy, Debug)]
pub struct VertexSpace {
    pub n_vertices: usize,
}

impl FrameMap for VertexSpace {
    fn dim(&self) -> usize {
        3 * self.n_vertices
    }
    fn is_vertex_space(&self) -> bool {
        true
    }
    fn n_vertices(&self) -> usize {
        self.n_vertices
    }
    fn frame<'t, T: Scalar>(&self, z: Var<'t, T>) -> Var<'t, T> {
        z.reshape(self.n_vertices, 3)
    }
    fn frame_f64(&self, z: &[f64]) -> Vec<f64> {
        z.to_vec()
    }
}

/// `F(α) = f̄ + B α` with a mean shape `f̄` (`3n`, row-major `n × 3`) and a
/// basis `B` (`3n × m`, column j a deformation in the same layout).
#[derive(Clone, Debug)]
pub struct LatentModel {
    pub mean: Vec<f64>,
    pub basis: Arc<DenseMatrix>,
}

impl LatentModel {
    /// Checks that the basis has `3n` rows for a mean of `n` vertices.
    pub fn new(mean: Vec<f64>, basis: DenseMatrix) -> Result<Self, Error> {
        if !mean.len().is_multiple_of(3) || basis.rows != mean.len() || basis.cols == 0 {
            return Err(Error::BadParameter {
                name: "latent basis".into(),
                message: format!(
                    "basis is {}x{}, the mean has {} coordinates (need 3n rows and at least one column)",
                    basis.rows,
                    basis.cols,
                    mean.len()
                ),
            });
        }
        Ok(LatentModel {
            mean,
            basis: Arc::new(basis),
        })
    }

    /// Least-squares latent code of a frame `q` in the model's connectivity:
    /// `argmin_α |f̄ + Bα − q|²`, via the normal equations (Cholesky; SVD if
    /// the basis is rank-deficient).
    pub fn project(&self, q: &[f64]) -> Result<Vec<f64>, Error> {
        let b =
            nalgebra::DMatrix::from_row_slice(self.basis.rows, self.basis.cols, &self.basis.data);
        if q.len() != self.mean.len() {
            return Err(Error::BadParameter {
                name: "latent projection".into(),
                message: format!(
                    "frame has {} coordinates, the model {}",
                    q.len(),
                    self.mean.len()
                ),
            });
        }
        let r =
            nalgebra::DVector::from_iterator(q.len(), q.iter().zip(&self.mean).map(|(a, m)| a - m));
        let svd = b.svd(true, true);
        let alpha = svd.solve(&r, 1e-12).map_err(|e| Error::BadParameter {
            name: "latent projection".into(),
            message: e.to_string(),
        })?;
        Ok(alpha.iter().copied().collect())
    }
}

impl FrameMap for LatentModel {
    fn dim(&self) -> usize {
        self.basis.cols
    }
    fn n_vertices(&self) -> usize {
        self.mean.len() / 3
    }
    fn frame<'t, T: Scalar>(&self, z: Var<'t, T>) -> Var<'t, T> {
        let n = self.n_vertices();
        let mean = z.tape().constant_f64(n, 3, &self.mean);
        mean + z.dense_matmul(&self.basis).reshape(n, 3)
    }
}
