//! Registered geodesic boundary problem: both endpoints fixed (same
//! connectivity), interior frames free — either every vertex of every frame,
//! or restricted to a deformation basis `D` (thesis Algorithm 1):
//! `q(t_i) = (1 − t_i) q⁰ + t_i q¹ + Σ_j β_ij D_j`, variables `β`.
//! Solved with time refinement: a few frames first, then resampled to more.

use std::sync::Arc;

use autodiff::{DenseMatrix, Function, Scalar, Var};
use serde::{Deserialize, Serialize};

use crate::energy::h2::H2Terms;
use crate::energy::latent::{FrameMap, LatentModel};
use crate::error::Error;
use crate::mesh::Frames;
use crate::problem::path::{PathEnergy, assemble_frames, h2_terms, lerp, linear_path, resample};
use crate::problem::path_hessian::PathHessian;
use crate::problem::precondition::PathPreconditioner;
use crate::problem::solve::{
    NEWTON, SolveContext, SolverConfig, StageAids, StageReport, run_stage_with,
};

/// How the interior frames are parameterised.
#[derive(Clone, Debug)]
pub enum Parameterization {
    /// Every coordinate of every interior frame is a variable.
    Vertices,
    /// `q(t_i) = (1 − t_i) q⁰ + t_i q¹ + D β_i` with a constant basis `D`
    /// (`3n × m`, column j = deformation `D_j` flattened row-major `n × 3`).
    Basis(Arc<DenseMatrix>),
    /// Every frame is `F(α) = f̄ + Bα` of a latent model (the pullback
    /// metric); the endpoints are replaced by `F` of their least-squares codes.
    Latent(LatentModel),
}

/// The registered geodesic objective for a fixed number of frames.
pub struct RegisteredGeodesic<'e, E> {
    energy: &'e E,
    start: Vec<f64>,
    end: Vec<f64>,
    n_frames: usize,
    param: Parameterization,
    /// Endpoint coordinates in the variables' space (latent codes, or the
    /// zero coefficients of a basis, or the vertices).
    ends: (Vec<f64>, Vec<f64>),
}

impl<'e, E: PathEnergy> RegisteredGeodesic<'e, E> {
    /// Checks that both endpoints have `energy.n_vertices()` vertices and that
    /// the basis (if any) has `3n` rows.
    pub fn new(
        energy: &'e E,
        start: &[f64],
        end: &[f64],
        n_frames: usize,
        param: Parameterization,
    ) -> Result<Self, Error> {
        let n3 = 3 * energy.n_vertices();
        for (name, q) in [("start", start), ("end", end)] {
            if q.len() != n3 {
                return Err(Error::BadParameter {
                    name: format!("{name} frame"),
                    message: format!(
                        "has {} coordinates, the energy's connectivity needs {n3}",
                        q.len()
                    ),
                });
            }
        }
        if n_frames < 2 {
            return Err(Error::BadParameter {
                name: "frames".into(),
                message: format!("{n_frames} (need at least 2)"),
            });
        }
        let (start, end, ends) = match &param {
            Parameterization::Basis(b) if b.rows != n3 => {
                return Err(Error::BadParameter {
                    name: "basis".into(),
                    message: format!(
                        "has {} rows, the mesh needs 3·{} = {n3}",
                        b.rows,
                        energy.n_vertices()
                    ),
                });
            }
            Parameterization::Latent(m) => {
                if m.n_vertices() != energy.n_vertices() {
                    return Err(Error::BadParameter {
                        name: "latent model".into(),
                        message: format!(
                            "has {} vertices, the energy {}",
                            m.n_vertices(),
                            energy.n_vertices()
                        ),
                    });
                }
                let (a, b) = (m.project(start)?, m.project(end)?);
                (m.frame_f64(&a), m.frame_f64(&b), (a, b))
            }
            Parameterization::Basis(b) => (
                start.to_vec(),
                end.to_vec(),
                (vec![0.0; b.cols], vec![0.0; b.cols]),
            ),
            Parameterization::Vertices => {
                (start.to_vec(), end.to_vec(), (start.to_vec(), end.to_vec()))
            }
        };
        Ok(RegisteredGeodesic {
            energy,
            start,
            end,
            n_frames,
            param,
            ends,
        })
    }

    fn per_frame(&self) -> usize {
        match &self.param {
            Parameterization::Vertices => 3 * self.energy.n_vertices(),
            Parameterization::Basis(b) => b.cols,
            Parameterization::Latent(m) => m.dim(),
        }
    }

    /// The endpoint frames used (for a latent model: `F` of their codes).
    pub fn endpoints(&self) -> (&[f64], &[f64]) {
        (&self.start, &self.end)
    }

    fn time(&self, i: usize) -> f64 {
        i as f64 / (self.n_frames - 1) as f64
    }

    /// The variables of the linear path between the endpoints' coordinates.
    pub fn initial(&self) -> Vec<f64> {
        linear_path(&self.ends.0, &self.ends.1, self.n_frames)[1..self.n_frames - 1].concat()
    }

    /// The frames (including the endpoints) for variables `x`.
    pub fn frames(&self, x: &[f64]) -> Frames {
        let k = self.per_frame();
        let mut out = vec![self.start.clone()];
        for i in 1..self.n_frames - 1 {
            let xi = &x[(i - 1) * k..i * k];
            out.push(match &self.param {
                Parameterization::Vertices => xi.to_vec(),
                Parameterization::Basis(b) => {
                    let mut q = lerp(&self.start, &self.end, self.time(i));
                    for (r, qr) in q.iter_mut().enumerate() {
                        *qr += b
                            .row(r)
                            .iter()
                            .zip(xi)
                            .map(|(d, beta)| d * beta)
                            .sum::<f64>();
                    }
                    q
                }
                Parameterization::Latent(m) => m.frame_f64(xi),
            });
        }
        out.push(self.end.clone());
        out
    }

    /// Variables of this problem for a path of `self.n_frames` frames obtained by
    /// resampling `coarse` (a solution of the same problem with fewer frames).
    fn refine_from(&self, coarse: &RegisteredGeodesic<'e, E>, x: &[f64]) -> Vec<f64> {
        let mut coords = vec![coarse.ends.0.clone()];
        coords.extend(x.chunks_exact(coarse.per_frame()).map(<[f64]>::to_vec));
        coords.push(coarse.ends.1.clone());
        resample(&coords, self.n_frames)[1..self.n_frames - 1].concat()
    }
}

impl<E: PathEnergy> Function for RegisteredGeodesic<'_, E> {
    fn dim(&self) -> usize {
        self.per_frame() * (self.n_frames - 2)
    }

    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let n = self.energy.n_vertices();
        let frames = match &self.param {
            Parameterization::Vertices => {
                let mut fixed: Vec<Option<&[f64]>> = vec![None; self.n_frames];
                fixed[0] = Some(&self.start);
                fixed[self.n_frames - 1] = Some(&self.end);
                assemble_frames(x, n, &fixed)
            }
            Parameterization::Basis(b) => {
                let tape = x.tape();
                let m = b.cols;
                let mut frames = vec![tape.constant_f64(n, 3, &self.start)];
                for i in 1..self.n_frames - 1 {
                    let base = tape.constant_f64(n, 3, &lerp(&self.start, &self.end, self.time(i)));
                    let offset = x.rows((i - 1) * m, m).dense_matmul(b).reshape(n, 3);
                    frames.push(base + offset);
                }
                frames.push(tape.constant_f64(n, 3, &self.end));
                frames
            }
            Parameterization::Latent(m) => {
                let tape = x.tape();
                let d = m.dim();
                let mut frames = vec![tape.constant_f64(n, 3, &self.start)];
                frames.extend((1..self.n_frames - 1).map(|i| m.frame(x.rows((i - 1) * d, d))));
                frames.push(tape.constant_f64(n, 3, &self.end));
                frames
            }
        };
        self.energy.path_energy(&frames)
    }
}

/// Settings of the registered geodesic solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeodesicConfig {
    /// Frame counts of the time-refinement schedule, increasing (each ≥ 3).
    pub frames: Vec<usize>,
    /// Relative-decrease tolerance (`solver.ftol`) of the stages before the last, when larger:
    /// their minimiser only starts the next stage, whose time-refined start is itself a few
    /// per cent above that stage's minimum, so resolving it to rounding level is wasted work.
    pub coarse_ftol: f64,
    pub solver: SolverConfig,
}

impl Default for GeodesicConfig {
    fn default() -> Self {
        GeodesicConfig {
            frames: vec![3, 5, 10],
            coarse_ftol: 1e-9,
            // With the metric preconditioner the gradient test is reachable: stop on it, not on
            // a small relative decrease (the interior gradient is the optimality measure). A
            // path far from the linear one takes longer: the held-out t-pose → twist torso
            // pair grid s08_p01 → s08_p05 needs 940 iterations in its 10-frame stage.
            solver: SolverConfig {
                ftol: 1e-15,
                max_iterations: 2000,
                max_evaluations: 4000,
                ..SolverConfig::default()
            },
        }
    }
}

impl GeodesicConfig {
    pub fn validate(&self) -> Result<(), Error> {
        if self.frames.is_empty()
            || self.frames.iter().any(|&f| f < 3)
            || self.frames.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(Error::BadParameter {
                name: "geodesic.frames".into(),
                message: format!(
                    "{:?}: need an increasing list of frame counts, each at least 3",
                    self.frames
                ),
            });
        }
        if !(self.coarse_ftol >= 0.0 && self.coarse_ftol < 1.0) {
            return Err(Error::BadParameter {
                name: "geodesic.coarse_ftol".into(),
                message: format!("{}: need a tolerance in [0, 1)", self.coarse_ftol),
            });
        }
        self.solver.validate()
    }

    /// The solver settings of stage `stage` (0-based) of the schedule.
    fn stage_solver(&self, stage: usize) -> SolverConfig {
        let mut solver = self.solver.clone();
        if stage + 1 < self.frames.len() {
            solver.ftol = solver.ftol.max(self.coarse_ftol);
        }
        solver
    }
}

/// Result of [`registered_geodesic`]: the frames (vertex positions), one report per stage, and
/// the six H2 terms of the path when the energy is an H2 metric.
#[derive(Clone, Debug)]
pub struct GeodesicResult {
    pub frames: Frames,
    pub reports: Vec<StageReport>,
    pub energy_terms: Option<H2Terms>,
}

/// Solves the registered geodesic between `start` and `end` through the
/// time-refinement schedule.
pub fn registered_geodesic<E: PathEnergy>(
    energy: &E,
    start: &[f64],
    end: &[f64],
    param: Parameterization,
    config: &GeodesicConfig,
    ctx: &SolveContext,
) -> Result<GeodesicResult, Error> {
    config.validate()?;
    ctx.plan_stages(config.frames.len());
    let mut reports = Vec::new();
    let mut previous: Option<(RegisteredGeodesic<'_, E>, Vec<f64>)> = None;
    for (stage, &n_frames) in config.frames.iter().enumerate() {
        let problem = RegisteredGeodesic::new(energy, start, end, n_frames, param.clone())?;
        let x0 = match &previous {
            Some((coarse, x)) => problem.refine_from(coarse, x),
            None => problem.initial(),
        };
        let label = format!("geodesic {n_frames} frames");
        let mut aids = StageAids::default();
        if let (Parameterization::Vertices, Some(metric)) = (&param, energy.h2_metric()) {
            if config.solver.name == NEWTON {
                let hessian = PathHessian::new(metric, start, end, n_frames)?;
                aids.hessian = Some(Box::new(hessian));
            } else if config.solver.precondition {
                let free = (1..n_frames - 1).collect();
                let p = PathPreconditioner::new(metric, n_frames, free)?;
                aids.preconditioner = Some(Box::new(p));
            }
        }
        let solver = config.stage_solver(stage);
        let (x, mut report) = run_stage_with(&label, &problem, aids, &x0, &solver, ctx)?;
        report.terms.energy = Some(report.objective);
        reports.push(report);
        previous = Some((problem, x));
    }
    let (problem, x) = previous.expect("the schedule has at least one stage");
    let frames = problem.frames(&x);
    Ok(GeodesicResult {
        energy_terms: h2_terms(energy, &frames)?,
        frames,
        reports,
    })
}
