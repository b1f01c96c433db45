//! The second-order Sobolev (H2) metric on triangulated surfaces and its discrete path energy:
//! the split metric and its simplicial discretisation of Hartman, Sukurdeep, Klassen, Charon &
//! Bauer, *Elastic shape analysis of surfaces with second-order Sobolev metrics: a
//! comprehensive numerical framework*, IJCV 2023, doi:10.1007/s11263-022-01743-0.
//!
//! For a tangent vector `h` at a shape `q`, per face (one-form `α = [e1 e2]`, metric `g = αᵀα`,
//! `ξ = α(h)`, `δg = αᵀξ + ξᵀα`, `δN = ½(e1×ξ2 + ξ1×e2)`, `S = g⁻¹δg`):
//!
//! ```text
//! ‖h‖²_q = a0 · Σ_v A_v |h_v|²
//!        + a1 · Σ_f tr(S²) √det g  +  b′ · Σ_f (tr S)² √det g        b′ = (b1 − a1)/8
//!        + c1 · Σ_f |δN|² √det g
//!        + d1 · Σ_f tr(ξ₀ g⁻¹ ξ₀ᵀ) √det g  =  d1 · Σ_f 2 (ξ1·e2 − ξ2·e1)² / √det g
//!        + a2 · Σ_v |(L h)_v|² / A_v
//! ```
//! with `ξ₀ = α g⁻¹ (ξᵀα − αᵀξ)`, vertex areas `A_v` and a cotangent Laplacian `L`; `G_q(h, k)`
//! is its polarisation. A path of frames `q⁰ … q^{N−1}` (steps `Δ_s = q^{s+1} − q^s`, midpoints
//! `m_s`) has energy `E = τ Σ_s ‖Δ_s‖²_{m_s}`: at the midpoint, `δg` and `δN` are exactly
//! `g(q^{s+1}) − g(q^s)` and `N(q^{s+1}) − N(q^s)` (both are quadratic in `q`).
//!
//! Units, for positions and displacements of length unit `L`: the a1, b1, d1 terms scale like L²,
//! a0 like L⁴, c1 like L⁶ and a2 like L⁰, so a coefficient set is tied to the unit of the data.
//!
//! Two discretisations share one code path, parameterised by a small `Scheme`:
//! [`Discretization::Reference`] reproduces the published implementation (H2_SurfaceMatch /
//! BaRe-ESA) and [`Discretization::Standard`] fixes its defects.
//!
//! Two evaluations of the same formulas ([`Kernel`]): by default one fused tape op per step
//! (module `op`, per-face math in `kernel`), and the composition of generic tape ops (module
//! `tape`) that states them plainly and that the fused op is tested against.

mod coefficients;
mod hessian;
mod incidence;
mod kernel;
mod matrix;
mod op;
mod scheme;
mod tape;

use std::sync::Arc;

use autodiff::{Function, Scalar, Tape, Var};
use serde::Serialize;

pub use coefficients::{H2Coefficients, H2Terms};
pub use hessian::{PairPattern, StepHessian};
pub use matrix::MetricPattern;
use op::{Form, Plan};
use scheme::Scheme;

use crate::energy::Discretization;
use crate::error::{Defect, Error, PathPoint};
use crate::mesh::geometry::FaceIndex;
use crate::mesh::{Mesh, MeshPath, degenerate_face_defect, degenerate_faces};

/// In `standard` mode a face with `2 a_f ≤ DEGENERATE_TOL · ℓ_max²` (`ℓ_max` its longest edge) in
/// a frame or a midpoint is an input error; the test is unit-free (see [`degenerate_faces`]).
pub const DEGENERATE_TOL: f64 = 1e-12;

/// How path energies and squared norms are put on the tape. Both give the same values and
/// derivatives (to rounding, ≤ 1e-12 relative; `tests/h2_fused.rs`), on every scalar type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernel {
    /// One fused op per step of a path, or per squared norm `‖h‖²_q`: a single pass over faces
    /// and one over vertices forms the six sums, and a hand-written adjoint their gradient,
    /// rayon-parallel over fixed blocks (bit-identical for any thread count). The inner product
    /// `G_q(h, k)` of two different fields is always composed.
    #[default]
    Fused,
    /// The composition of generic tape ops (about 94 nodes per step): the plain statement of
    /// the formulas, kept as the reference the fused op is checked against.
    Tape,
}

/// Terms on the tape; `None` for a term that is not evaluated.
type Parts<'t, T> = H2Terms<Option<Var<'t, T>>>;

/// The sum of the evaluated parts (a zero constant when none is).
fn total<'t, T: Scalar>(tape: &'t Tape<T>, parts: Parts<'t, T>) -> Var<'t, T> {
    parts
        .into_array()
        .into_iter()
        .flatten()
        .reduce(|a, b| a + b)
        .unwrap_or_else(|| tape.scalar(0.0))
}

/// The H2 metric of one connectivity: coefficients, discretisation, kernel and the face index
/// arrays, built once and reused by every evaluation.
#[derive(Clone, Debug)]
pub struct H2Metric {
    index: FaceIndex,
    coefficients: H2Coefficients,
    discretization: Discretization,
    kernel: Kernel,
    plan: Arc<Plan>,
}

impl H2Metric {
    /// The metric on meshes with these faces and `n_vertices` vertices.
    pub fn new(
        faces: &[[u32; 3]],
        n_vertices: usize,
        coefficients: H2Coefficients,
        discretization: Discretization,
    ) -> Result<Self, Error> {
        let index = FaceIndex::new(faces, n_vertices)?;
        Self::with_index(index, coefficients, discretization)
    }

    /// The first vertex of `0..n_vertices` that no face of `faces` uses (the vertex terms
    /// divide by its area, so the metric refuses it).
    pub fn unreferenced_vertex(faces: &[[u32; 3]], n_vertices: usize) -> Option<usize> {
        let mut used = vec![false; n_vertices];
        for &v in faces.iter().flatten() {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
        used.iter().position(|&u| !u)
    }

    /// The metric on an existing face index.
    pub fn with_index(
        index: FaceIndex,
        coefficients: H2Coefficients,
        discretization: Discretization,
    ) -> Result<Self, Error> {
        coefficients.validate(discretization)?;
        if let Some(vertex) = Self::unreferenced_vertex(&index.faces(), index.n_vertices()) {
            return Err(Defect::UnreferencedVertex { vertex }.into());
        }
        let scheme = discretization.scheme();
        let on = active(coefficients, scheme);
        let plan = Arc::new(Plan::new(&index, on));
        Ok(H2Metric {
            index,
            coefficients,
            discretization,
            kernel: Kernel::default(),
            plan,
        })
    }

    /// The same metric evaluated with `kernel`.
    pub fn with_kernel(self, kernel: Kernel) -> Self {
        H2Metric { kernel, ..self }
    }

    pub fn index(&self) -> &FaceIndex {
        &self.index
    }

    pub fn coefficients(&self) -> H2Coefficients {
        self.coefficients
    }

    pub fn discretization(&self) -> Discretization {
        self.discretization
    }

    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// `E = τ Σ_s ‖Δ_s‖²` of the path whose frames (`n × 3` each, one tape) are `frames`.
    ///
    /// # Panics
    /// Without frames, or with frames of the wrong shape (programming errors).
    pub fn path_energy<'t, T: Scalar>(&self, frames: &[Var<'t, T>]) -> Var<'t, T> {
        total(first(frames).tape(), self.path_parts(frames))
    }

    /// The six terms of [`H2Metric::path_energy`] (a term that is skipped is a zero constant).
    pub fn path_terms<'t, T: Scalar>(&self, frames: &[Var<'t, T>]) -> H2Terms<Var<'t, T>> {
        let tape = first(frames).tape();
        self.path_parts(frames)
            .map(|p| p.unwrap_or_else(|| tape.scalar(0.0)))
    }

    /// `G_q(h, k)` (all `n × 3`, one tape); fused when `h` and `k` are the same node.
    pub fn inner_product<'t, T: Scalar>(
        &self,
        q: Var<'t, T>,
        h: Var<'t, T>,
        k: Var<'t, T>,
    ) -> Var<'t, T> {
        total(q.tape(), self.inner_parts(q, h, k))
    }

    /// The six terms of [`H2Metric::inner_product`].
    pub fn inner_product_terms<'t, T: Scalar>(
        &self,
        q: Var<'t, T>,
        h: Var<'t, T>,
        k: Var<'t, T>,
    ) -> H2Terms<Var<'t, T>> {
        self.inner_parts(q, h, k)
            .map(|p| p.unwrap_or_else(|| q.tape().scalar(0.0)))
    }

    /// `‖h‖²_q = G_q(h, h)`; the one-step energy of shooting is `W(a, b) = ‖b − a‖²_a`.
    pub fn squared_norm<'t, T: Scalar>(&self, q: Var<'t, T>, h: Var<'t, T>) -> Var<'t, T> {
        self.inner_product(q, h, h)
    }

    /// The factor `τ` of the path energy `E = τ Σ_s ‖Δ_s‖²_{m_s}` of `n_frames` frames: the
    /// number of steps (standard) or of frames (reference).
    pub fn tau(&self, n_frames: usize) -> f64 {
        if self.discretization.scheme().tau_counts_frames {
            n_frames as f64
        } else {
            n_frames.saturating_sub(1) as f64
        }
    }

    /// Checks plain frames (row-major `n × 3` each) before a tape is built: at least one frame,
    /// the connectivity's vertex count, finite coordinates, and in `standard` mode no
    /// degenerate face (see [`DEGENERATE_TOL`]) in a frame or a midpoint.
    pub fn check_path(&self, frames: &[Vec<f64>]) -> Result<(), Error> {
        let invalid = |at, defect| Error::InvalidData { at, defect };
        if frames.is_empty() {
            return Err(invalid(None, Defect::NoFrames));
        }
        let n = self.index.n_vertices();
        for (s, frame) in frames.iter().enumerate() {
            if frame.len() != 3 * n {
                return Err(Error::BadParameter {
                    name: format!("frame {s}"),
                    message: format!(
                        "{} coordinates, the connectivity needs {} ({n} vertices × 3)",
                        frame.len(),
                        3 * n
                    ),
                });
            }
            if let Some(i) = frame.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    Some(PathPoint::Frame(s)),
                    Defect::NonFiniteVertex { vertex: i / 3 },
                ));
            }
        }
        if self.discretization == Discretization::Reference {
            return Ok(());
        }
        let mut mesh = Mesh {
            vertices: Vec::with_capacity(n),
            faces: self.index.faces(),
        };
        let mut check = |at: PathPoint, vertices: &mut dyn Iterator<Item = [f64; 3]>| {
            mesh.vertices.clear();
            mesh.vertices.extend(vertices);
            match degenerate_faces(&mesh, DEGENERATE_TOL).first() {
                Some(&face) => Err(invalid(Some(at), degenerate_face_defect(&mesh, face))),
                None => Ok(()),
            }
        };
        for (s, frame) in frames.iter().enumerate() {
            check(
                PathPoint::Frame(s),
                &mut frame.as_chunks::<3>().0.iter().copied(),
            )?;
        }
        for (s, pair) in frames.windows(2).enumerate() {
            let (a, b) = (pair[0].as_chunks::<3>().0, pair[1].as_chunks::<3>().0);
            let mut midpoint = a
                .iter()
                .zip(b)
                .map(|(p, q)| std::array::from_fn(|c| 0.5 * (p[c] + q[c])));
            check(PathPoint::Midpoint(s), &mut midpoint)?;
        }
        Ok(())
    }

    /// The path energy of plain `frames` (row-major `n × 3` each), its terms and its gradient
    /// with respect to all frames, in one reverse pass, after [`H2Metric::check_path`].
    pub fn evaluate_path(&self, frames: &[Vec<f64>]) -> Result<H2Evaluation, Error> {
        self.check_path(frames)?;
        let tape = Tape::<f64>::new();
        let n = self.index.n_vertices();
        let vars: Vec<Var<'_, f64>> = frames.iter().map(|f| tape.var(n, 3, f)).collect();
        let parts = self.path_parts(&vars);
        let energy = total(&tape, parts);
        tape.backward(energy);
        Ok(H2Evaluation {
            energy: energy.item(),
            terms: parts.map(|p| p.map_or(0.0, |v| v.item())),
            gradient: vars.iter().flat_map(|&v| tape.grad(v)).collect(),
        })
    }

    /// The path terms, each multiplied by its coefficient and `τ`.
    fn path_parts<'t, T: Scalar>(&self, frames: &[Var<'t, T>]) -> Parts<'t, T> {
        let scheme = self.discretization.scheme();
        assert!(!frames.is_empty(), "H2 path: no frames");
        let tau = self.tau(frames.len());
        let steps = frames.windows(2).map(|pair| (pair[0], pair[1]));
        let sums = match self.kernel {
            Kernel::Fused => steps
                .map(|(start, end)| self.fused(Form::Step, start, end))
                .reduce(|a, b| a + b)
                .map_or_else(Parts::default, |sums| self.columns(sums)),
            Kernel::Tape => steps.fold(Parts::default(), |sums, (start, end)| {
                let delta = end - start;
                let midpoint = self.index.geometry(start + delta * 0.5);
                let start = scheme
                    .areas_at_step_start
                    .then(|| self.index.geometry(start));
                let area_site = start.as_ref().unwrap_or(&midpoint);
                let step = tape::form(
                    scheme,
                    self.plan.on(),
                    &midpoint,
                    area_site,
                    delta,
                    delta,
                    false,
                );
                sums.zip(step, |a, b| match (a, b) {
                    (Some(a), Some(b)) => Some(a + b),
                    (a, b) => a.or(b),
                })
            }),
        };
        self.scale(sums, tau)
    }

    /// The inner-product terms, each multiplied by its coefficient.
    fn inner_parts<'t, T: Scalar>(
        &self,
        q: Var<'t, T>,
        h: Var<'t, T>,
        k: Var<'t, T>,
    ) -> Parts<'t, T> {
        let scheme = self.discretization.scheme();
        let one_sided = scheme.one_sided_variation;
        let sums = if self.kernel == Kernel::Fused && h.index() == k.index() {
            self.columns(self.fused(Form::Tangent, q, h))
        } else {
            let base = self.index.geometry(q);
            tape::form(scheme, self.plan.on(), &base, &base, h, k, one_sided)
        };
        self.scale(sums, 1.0)
    }

    /// The fused op's `1 × 6` unweighted sums for inputs `x`, `y` (see [`Form`]).
    fn fused<'t, T: Scalar>(&self, form: Form, x: Var<'t, T>, y: Var<'t, T>) -> Var<'t, T> {
        let op = op::op(self.plan.clone(), self.discretization, form);
        x.tape().custom(op, &[x, y])
    }

    /// The evaluated terms of a `1 × 6` row of sums.
    fn columns<'t, T: Scalar>(&self, sums: Var<'t, T>) -> Parts<'t, T> {
        let on = self.plan.on().into_array();
        H2Terms::from_array(std::array::from_fn(|t| {
            on[t].then(|| sums.slice(0, t, 1, 1))
        }))
    }

    fn scale<'t, T: Scalar>(&self, sums: Parts<'t, T>, tau: f64) -> Parts<'t, T> {
        sums.zip(self.coefficients.effective(), |sum, c| {
            sum.map(|v| v * (c * tau))
        })
    }
}

/// Which terms are evaluated: effective coefficient `≠ 0` (standard) or `> 0` (reference).
fn active(coefficients: H2Coefficients, scheme: Scheme) -> H2Terms<bool> {
    coefficients.effective().map(|c| {
        if scheme.skip_nonpositive {
            c > 0.0
        } else {
            c != 0.0
        }
    })
}

/// The first frame (paths have at least one).
fn first<'a, 't, T: Scalar>(frames: &'a [Var<'t, T>]) -> &'a Var<'t, T> {
    frames.first().expect("H2 path: no frames")
}

/// The path energy of `n_frames` frames stacked in one vector (row-major `n × 3` each, frame
/// after frame), or only its term `term` (an index into [`H2Terms::NAMES`]), as a [`Function`]
/// of all the frames: the form in which the gradient and Hessian-vector products of a whole
/// path are checked and timed.
#[derive(Clone, Debug)]
pub struct StackedPath {
    pub metric: H2Metric,
    pub n_frames: usize,
    pub term: Option<usize>,
}

impl Function for StackedPath {
    fn dim(&self) -> usize {
        3 * self.metric.index.n_vertices() * self.n_frames
    }

    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let n = self.metric.index.n_vertices();
        let frames: Vec<Var<'t, T>> = (0..self.n_frames)
            .map(|s| x.rows(3 * n * s, 3 * n).reshape(n, 3))
            .collect();
        match self.term {
            None => self.metric.path_energy(&frames),
            Some(t) => self.metric.path_terms(&frames).into_array()[t],
        }
    }
}

/// Value, terms and gradient of a path energy evaluated from plain arrays.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct H2Evaluation {
    pub energy: f64,
    pub terms: H2Terms<f64>,
    /// `∂E/∂q^s` of every frame, frame after frame (row-major `n × 3` each).
    pub gradient: Vec<f64>,
}

/// The path energy of `path`, its terms and its gradient with respect to all frames, in one
/// reverse pass. Inputs are checked first ([`H2Metric::check_path`]).
pub fn h2_path_energy(
    path: &MeshPath,
    coefficients: H2Coefficients,
    discretization: Discretization,
) -> Result<H2Evaluation, Error> {
    if path.frames.is_empty() {
        return Err(Error::InvalidData {
            at: None,
            defect: Defect::NoFrames,
        });
    }
    H2Metric::new(&path.faces, path.n_vertices(), coefficients, discretization)?
        .evaluate_path(&path.frames)
}
