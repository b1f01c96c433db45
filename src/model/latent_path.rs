//! Paths of latent codes `α⁰ … α^{N−1}` of a [`Model`], measured by the H2 path energy of
//! their surfaces `F(α^i)` (the pullback metric, thesis §7.3), with optional varifold
//! fidelity terms on chosen frames (thesis eq. 7.3):
//!
//! ```text
//! J(α) = E(F(α⁰), …, F(α^{N−1})) + λ Σ_k D(F(α^{i_k}), T_k)
//! ```
//!
//! Frames are either fixed codes or variables. Registration ([`super::encode`]) frees the last
//! frame under a fidelity to the scan; interpolation between unregistered meshes frees both
//! ends under fidelities to them; between codes it fixes both ends (a latent geodesic).

use autodiff::{Function, Scalar, Var};

use crate::energy::latent::FrameMap;
use crate::energy::varifold::{VarifoldTarget, varifold_distance_from_positions};
use crate::mesh::Frames;
use crate::mesh::geometry::FaceIndex;
use crate::problem::path::PathEnergy;

use super::Model;

/// One frame of a latent path: a fixed code, or a variable.
#[derive(Clone, Debug)]
pub enum LatentFrame {
    Fixed(Vec<f64>),
    Free,
}

/// The objective `J` above over the free frames' codes (concatenated in frame order).
pub struct LatentPath<'a, E> {
    pub energy: &'a E,
    pub model: &'a Model,
    pub faces: &'a FaceIndex,
    pub frames: Vec<LatentFrame>,
    /// `(frame index, target)` of every fidelity term.
    pub fidelities: Vec<(usize, VarifoldTarget)>,
    /// `λ` (unit⁻⁴ of the distance's unit times the energy's).
    pub lambda: f64,
}

impl<E: PathEnergy> LatentPath<'_, E> {
    fn free(&self) -> usize {
        self.frames
            .iter()
            .filter(|f| matches!(f, LatentFrame::Free))
            .count()
    }

    /// Every frame's code, the free ones read from `x`.
    pub fn codes(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let m = self.model.dim();
        let mut free = x.chunks_exact(m);
        self.frames
            .iter()
            .map(|f| match f {
                LatentFrame::Fixed(c) => c.clone(),
                LatentFrame::Free => free.next().expect("one chunk per free frame").to_vec(),
            })
            .collect()
    }

    /// The variables of a path of codes (its free frames', concatenated).
    pub fn variables(&self, codes: &[Vec<f64>]) -> Vec<f64> {
        self.frames
            .iter()
            .zip(codes)
            .filter(|(f, _)| matches!(f, LatentFrame::Free))
            .flat_map(|(_, c)| c.iter().copied())
            .collect()
    }

    /// The surfaces `F(α^i)` of every frame.
    pub fn positions(&self, x: &[f64]) -> Frames {
        self.codes(x)
            .iter()
            .map(|c| self.model.positions(c))
            .collect()
    }

    /// `(E, Σ_k D_k)` at `x`.
    pub fn parts(&self, x: &[f64]) -> (f64, f64) {
        let tape = autodiff::Tape::<f64>::new();
        let (e, d) = self.nodes(tape.constant(x.len(), 1, x));
        (e.item(), d.map_or(0.0, |d| d.item()))
    }

    fn nodes<'t, T: Scalar>(&self, x: Var<'t, T>) -> (Var<'t, T>, Option<Var<'t, T>>) {
        let tape = x.tape();
        let latent = &self.model.latent;
        let (m, n) = (self.model.dim(), self.model.n_vertices());
        let mut offset = 0;
        let frames: Vec<Var<'t, T>> = self
            .frames
            .iter()
            .map(|f| match f {
                LatentFrame::Fixed(c) => tape.constant_f64(n, 3, &self.model.positions(c)),
                LatentFrame::Free => {
                    let z = latent.frame(x.rows(offset, m));
                    offset += m;
                    z
                }
            })
            .collect();
        let energy = self.energy.path_energy(&frames);
        let fidelity = self
            .fidelities
            .iter()
            .map(|(i, target)| varifold_distance_from_positions(frames[*i], self.faces, target))
            .reduce(|a, b| a + b);
        (energy, fidelity)
    }
}

impl<E: PathEnergy> Function for LatentPath<'_, E> {
    fn dim(&self) -> usize {
        self.model.dim() * self.free()
    }
    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let (e, d) = self.nodes(x);
        match d {
            Some(d) => e + d * self.lambda,
            None => e,
        }
    }
}

/// `λ D(F(α), T)` of one fidelity term as a function of its frame's code.
struct FrameFidelity<'a> {
    model: &'a Model,
    faces: &'a FaceIndex,
    target: &'a VarifoldTarget,
    lambda: f64,
}

impl Function for FrameFidelity<'_> {
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        varifold_distance_from_positions(self.model.latent.frame(x), self.faces, self.target)
            * self.lambda
    }
}

/// A fixed preconditioner of [`LatentPath`] formed at a point `x`: the model Hessian
///
/// ```text
/// P = 2τ (T ⊗ K) + Σ_k e_{i_k} e_{i_k}ᵀ ⊗ [λ ∇²_α D(F(α^{i_k}), T_k)]₊
/// ```
///
/// with `K = Bᵀ G B` the pullback of the H2 metric matrix `G` at the mean free frame, `T = DᵀD`
/// the time matrix restricted to the free frames (`D` the `(N−1) × N` difference), and the
/// fidelity Hessians (by forward differences of `m + 1` gradients each) projected onto the
/// positive semidefinite cone. `P` is dense (`free·m` square, a few hundred) and factorised once.
pub struct LatentPreconditioner {
    factor: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

impl LatentPreconditioner {
    /// Forms and factorises `P` at `x`; `None` when the path energy is not an H2 metric.
    pub fn new<E: PathEnergy>(problem: &LatentPath<'_, E>, x: &[f64]) -> Option<Self> {
        use nalgebra::{DMatrix, SymmetricEigen};
        let metric = problem.energy.h2_metric()?;
        let m = problem.model.dim();
        let n_frames = problem.frames.len();
        let free: Vec<usize> = (0..n_frames)
            .filter(|&i| matches!(problem.frames[i], LatentFrame::Free))
            .collect();
        let slot = |frame: usize| free.iter().position(|&f| f == frame);
        let codes = problem.codes(x);
        let mut mean = vec![0.0; m];
        for &f in &free {
            mean.iter_mut()
                .zip(&codes[f])
                .for_each(|(a, c)| *a += c / free.len() as f64);
        }
        let pattern = metric.matrix_pattern().ok()?;
        let values = metric.matrix_values(&pattern, &problem.model.positions(&mean));
        let basis = &problem.model.latent.basis;
        let n3 = basis.rows;
        let mut k = DMatrix::<f64>::zeros(m, m);
        let (mut column, mut g_column) = (vec![0.0; n3], vec![0.0; n3]);
        for j in 0..m {
            column
                .iter_mut()
                .enumerate()
                .for_each(|(r, v)| *v = basis.data[r * m + j]);
            pattern.multiply(&values, &column, &mut g_column);
            for i in 0..m {
                k[(i, j)] = (0..n3).map(|r| basis.data[r * m + i] * g_column[r]).sum();
            }
        }
        let size = free.len() * m;
        let mut p = DMatrix::<f64>::zeros(size, size);
        let two_tau = 2.0 * metric.tau(n_frames);
        // T = DᵀD: each step s (frames s, s+1) adds [1 −1; −1 1] on its free frames.
        for s in 0..n_frames - 1 {
            let ends = [slot(s), slot(s + 1)];
            for (a, sa) in ends.iter().enumerate() {
                for (b, sb) in ends.iter().enumerate() {
                    if let (Some(sa), Some(sb)) = (sa, sb) {
                        let sign = if a == b { 1.0 } else { -1.0 };
                        let mut block = p.view_mut((sa * m, sb * m), (m, m));
                        block += &k * (sign * two_tau);
                    }
                }
            }
        }
        let mut tape = autodiff::Tape::new();
        for (frame, target) in &problem.fidelities {
            let Some(sf) = slot(*frame) else { continue };
            let fidelity = FrameFidelity {
                model: problem.model,
                faces: problem.faces,
                target,
                lambda: problem.lambda,
            };
            // Column j by a forward difference of the gradient, (∇f(α + h e_j) − ∇f(α)) / h with
            // the step h = 10⁻⁵ (1 + |α|∞), then symmetrised: the fidelity's gradient runs the
            // vectorised varifold kernel, an exact Hessian-vector product its scalar dual-number
            // version, several times slower per direction. The O(h) truncation and O(ε/h) rounding
            // errors are far below what a preconditioner needs: it only steers the solver, the
            // objective and its gradient stay exact.
            let alpha = &codes[*frame];
            let step = 1e-5 * (1.0 + alpha.iter().fold(0.0f64, |a, v| a.max(v.abs())));
            let mut at = vec![0.0; m];
            autodiff::gradient(&fidelity, &mut tape, alpha, &mut at);
            let mut point = alpha.clone();
            let mut moved = vec![0.0; m];
            let mut h = DMatrix::<f64>::zeros(m, m);
            for j in 0..m {
                point[j] = alpha[j] + step;
                autodiff::gradient(&fidelity, &mut tape, &point, &mut moved);
                point[j] = alpha[j];
                for (i, (a, b)) in moved.iter().zip(&at).enumerate() {
                    h[(i, j)] = (a - b) / step;
                }
            }
            let h = (&h + h.transpose()) * 0.5;
            let eig = SymmetricEigen::new(h);
            let clamped = eig.eigenvalues.map(|l| l.max(0.0));
            let h =
                &eig.eigenvectors * DMatrix::from_diagonal(&clamped) * eig.eigenvectors.transpose();
            let mut block = p.view_mut((sf * m, sf * m), (m, m));
            block += &h;
        }
        let scale = p
            .diagonal()
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        for shift in [0.0, 1e-12, 1e-9, 1e-6] {
            let mut shifted = p.clone();
            for i in 0..size {
                shifted[(i, i)] += shift * scale;
            }
            if let Some(factor) = shifted.cholesky() {
                return Some(LatentPreconditioner { factor });
            }
        }
        None
    }
}

impl solvers::Preconditioner for LatentPreconditioner {
    fn apply(&mut self, _x: &[f64], r: &[f64], z: &mut [f64]) -> bool {
        let solved = self.factor.solve(&nalgebra::DVector::from_column_slice(r));
        z.copy_from_slice(solved.as_slice());
        true
    }
}
