//! Karcher mean (thesis Algorithm 2): minimise `Σ_i E(path μ → f_i)` jointly
//! over the mean `μ` and the interior frames of every path. All frames are
//! seen through a frame map (free vertices, or a latent model / basis).
//! Registered samples are fixed end frames; unregistered samples (any
//! connectivity) enter through varifold end terms `λ·D(q_i^{N−1}, f_i)`,
//! the mean living in the template's connectivity.
//!
//! In vertex space under the H2 metric the solve is preconditioned by the assembled metric
//! model of the whole star of paths ([`PathPreconditioner::star`]); an unregistered sample's
//! end frame is free and carries its fidelity's curvature along translations.

use serde::{Deserialize, Serialize};

use autodiff::{Function, Scalar, Var};

use crate::energy::h2::H2Terms;
use crate::energy::latent::FrameMap;
use crate::energy::varifold::{
    VarifoldParams, VarifoldTarget, varifold, varifold_distance_from_positions,
};
use crate::error::Error;
use crate::mesh::geometry::FaceIndex;
use crate::mesh::path::mesh_of;
use crate::mesh::{Frames, Mesh};
use crate::problem::matching::FidelityStage;
use crate::problem::path::{PathEnergy, h2_terms};
use crate::problem::precondition::{PathPreconditioner, translation_curvature};
use crate::problem::solve::{
    Fidelity, SolveContext, SolverConfig, StageAids, StageReport, run_stage_with,
};

/// Settings of [`karcher_mean`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeanConfig {
    /// Frames per path (mean and sample included), ≥ 2.
    pub frames: usize,
    /// `(σ, λ)` schedule for unregistered samples (unused for registered ones),
    /// in the data's units.
    pub stages: Vec<FidelityStage>,
    /// Kernels, discretisation, precision and truncation of the varifold end terms (σ is set
    /// per stage). Not a key of this section: [`crate::config::Config::mean`] fills it from
    /// `[varifold]` and `discretization`, as [`crate::config::Config::matching`] does for
    /// matching; `None` (settings built in code) is [`VarifoldParams::new`], exact.
    #[serde(skip)]
    pub varifold: Option<VarifoldParams>,
    pub solver: SolverConfig,
}

impl Default for MeanConfig {
    fn default() -> Self {
        MeanConfig {
            frames: 3,
            stages: vec![
                FidelityStage {
                    sigma: 0.1,
                    lambda: 1e4,
                },
                FidelityStage {
                    sigma: 0.025,
                    lambda: 1e8,
                },
            ],
            varifold: None,
            solver: SolverConfig::default(),
        }
    }
}

impl MeanConfig {
    /// At least 2 frames, a valid `(σ, λ)` schedule (see [`FidelityStage::validate_schedule`])
    /// and a valid solver; the error names the key, e.g. `mean.frames`.
    pub fn validate(&self) -> Result<(), Error> {
        if self.frames < 2 {
            return Err(Error::BadParameter {
                name: "mean.frames".into(),
                message: format!("{} (need at least 2)", self.frames),
            });
        }
        FidelityStage::validate_schedule("mean.stages", &self.stages)?;
        self.solver.validate()
    }
}

/// The samples whose mean is sought.
pub enum Samples<'a> {
    /// Flat coordinates in the template's connectivity.
    Registered(&'a [Vec<f64>]),
    /// Meshes of any connectivity, compared with the varifold of [`MeanConfig::varifold`] (σ
    /// set per stage).
    Unregistered(&'a [Mesh]),
}

struct Mean<'a, E, M> {
    energy: &'a E,
    map: &'a M,
    n_frames: usize,
    /// Registered: fixed end frames.
    ends: &'a [Vec<f64>],
    /// Unregistered: end targets, faces of the template, weight.
    fidelity: Option<(Vec<VarifoldTarget>, &'a FaceIndex, f64)>,
}

impl<E: PathEnergy, M: FrameMap> Mean<'_, E, M> {
    fn n_paths(&self) -> usize {
        self.fidelity
            .as_ref()
            .map_or(self.ends.len(), |f| f.0.len())
    }
    /// Free frames per path after the shared mean.
    fn free_per_path(&self) -> usize {
        self.n_frames - 1 - usize::from(self.fidelity.is_none())
    }
    fn z<'t, T: Scalar>(&self, x: Var<'t, T>, k: usize) -> Var<'t, T> {
        let d = self.map.dim();
        self.map.frame(x.rows(k * d, d))
    }
    /// `(Σ energies, Σ fidelities)`.
    fn parts<'t, T: Scalar>(&self, x: Var<'t, T>) -> (Var<'t, T>, Option<Var<'t, T>>) {
        let tape = x.tape();
        let mu = self.z(x, 0);
        let n = self.map.n_vertices();
        let (mut energy, mut fid): (Option<Var<'t, T>>, Option<Var<'t, T>>) = (None, None);
        for i in 0..self.n_paths() {
            let mut frames = vec![mu];
            for j in 0..self.free_per_path() {
                frames.push(self.z(x, 1 + i * self.free_per_path() + j));
            }
            match &self.fidelity {
                None => frames.push(tape.constant_f64(n, 3, &self.ends[i])),
                Some((targets, faces, _)) => {
                    let d = varifold_distance_from_positions(
                        frames[frames.len() - 1],
                        faces,
                        &targets[i],
                    );
                    fid = Some(fid.map_or(d, |f| f + d));
                }
            }
            let e = self.energy.path_energy(&frames);
            energy = Some(energy.map_or(e, |a| a + e));
        }
        (energy.expect("at least one sample"), fid)
    }
}

impl<E: PathEnergy, M: FrameMap> Function for Mean<'_, E, M> {
    fn dim(&self) -> usize {
        self.map.dim() * (1 + self.n_paths() * self.free_per_path())
    }
    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        match self.parts(x) {
            (e, Some(f)) => e + f * self.fidelity.as_ref().map_or(0.0, |f| f.2),
            (e, None) => e,
        }
    }
}

/// Result of [`karcher_mean`].
pub struct MeanResult {
    /// The mean in the map's coordinates (vertices, or a latent code).
    pub coordinates: Vec<f64>,
    /// The mean's vertex positions (flat `n × 3`).
    pub mean: Vec<f64>,
    /// Every path's frames as vertex positions, mean first.
    pub paths: Vec<Frames>,
    pub reports: Vec<StageReport>,
    /// The six H2 terms summed over the paths, when the energy is an H2 metric.
    pub energy_terms: Option<H2Terms>,
    /// Unregistered samples: `Σ_i D(q_i, f_i)` at the last stage's σ, from the initial mean to
    /// every sample (initial) and of every path's last frame (final).
    pub fidelity: Option<Fidelity>,
}

/// Computes the Karcher mean of `samples` starting from the mean guess `init`
/// (coordinates of `map`); `template_faces` is the connectivity of the frames.
pub fn karcher_mean<E: PathEnergy, M: FrameMap>(
    energy: &E,
    map: &M,
    template_faces: &FaceIndex,
    init: &[f64],
    samples: &Samples<'_>,
    config: &MeanConfig,
    ctx: &SolveContext,
) -> Result<MeanResult, Error> {
    if config.frames < 2 {
        return Err(Error::BadParameter {
            name: "mean.frames".into(),
            message: format!("{} (need >= 2)", config.frames),
        });
    }
    config.solver.validate()?;
    let d = map.dim();
    if init.len() != d {
        return Err(Error::BadParameter {
            name: "mean".into(),
            message: format!("initial mean has {} coordinates, expected {d}", init.len()),
        });
    }
    let n3 = 3 * map.n_vertices();
    let (n_paths, stages): (usize, Vec<Option<FidelityStage>>) = match samples {
        Samples::Registered(ends) => {
            if let Some((i, e)) = ends.iter().enumerate().find(|(_, e)| e.len() != n3) {
                return Err(Error::BadParameter {
                    name: format!("sample {i}"),
                    message: format!("has {} coordinates, expected {n3}", e.len()),
                });
            }
            (ends.len(), vec![None])
        }
        Samples::Unregistered(meshes) => (
            meshes.len(),
            config.stages.iter().copied().map(Some).collect(),
        ),
    };
    if n_paths == 0 || stages.is_empty() {
        return Err(Error::BadParameter {
            name: "mean".into(),
            message: "need at least one sample and one stage".into(),
        });
    }
    // Initial paths: constant at the initial mean.
    let free = config.frames - 1 - usize::from(matches!(samples, Samples::Registered(_)));
    let mut x: Vec<f64> = std::iter::repeat_n(init, 1 + n_paths * free)
        .flatten()
        .copied()
        .collect();
    let mut reports = Vec::new();
    let mut last = None;
    ctx.plan_stages(stages.len());
    for (k, stage) in stages.iter().enumerate() {
        let (ends, fidelity): (&[Vec<f64>], _) = match (samples, stage) {
            (Samples::Registered(ends), _) => (ends, None),
            (Samples::Unregistered(meshes), Some(st)) => {
                let p = VarifoldParams {
                    sigma: st.sigma,
                    ..config.varifold.unwrap_or_else(|| VarifoldParams::new(1.0))
                };
                let targets = meshes
                    .iter()
                    .map(|m| VarifoldTarget::new(m, p))
                    .collect::<Result<Vec<_>, _>>()?;
                (&[][..], Some((targets, template_faces, st.lambda)))
            }
            (Samples::Unregistered(_), None) => unreachable!("unregistered stages are Some"),
        };
        let problem = Mean {
            energy,
            map,
            n_frames: config.frames,
            ends,
            fidelity,
        };
        let label = match stage {
            Some(st) => format!(
                "mean stage {k}: sigma {} lambda {:.1e}",
                st.sigma, st.lambda
            ),
            None => "mean".to_string(),
        };
        let mut aids = StageAids::default();
        if let (true, Some(metric)) = (
            config.solver.precondition && map.is_vertex_space(),
            energy.h2_metric(),
        ) {
            let free_ends = problem.fidelity.is_some();
            let mut p = PathPreconditioner::star(metric, config.frames, n_paths, free_ends)?;
            if free_ends {
                // each path's last frame carries its sample's fidelity term
                let per_path = problem.free_per_path();
                for i in 0..n_paths {
                    let end = (i + 1) * per_path;
                    let frame = end * d..(end + 1) * d;
                    let curvature = translation_curvature(&problem, &x, frame.clone());
                    p = p.with_end_curvature(end, curvature, &x[frame])?;
                }
            }
            aids.preconditioner = Some(Box::new(p));
        }
        let (xs, mut report) = run_stage_with(&label, &problem, aids, &x, &config.solver, ctx)?;
        let tape = autodiff::Tape::<f64>::new();
        let (e, f) = problem.parts(tape.constant(xs.len(), 1, &xs));
        report.terms.energy = Some(e.item());
        report.terms.fidelity = f.map(|f| f.item());
        reports.push(report);
        x = xs;
        last = Some((problem.n_paths(), problem.free_per_path()));
    }
    let (n_paths, free) = last.expect("at least one stage ran");
    let frame = |k: usize| map.frame_f64(&x[k * d..(k + 1) * d]);
    let mean = frame(0);
    let paths = (0..n_paths)
        .map(|i| {
            let mut p = vec![mean.clone()];
            p.extend((0..free).map(|j| frame(1 + i * free + j)));
            if let Samples::Registered(ends) = samples {
                p.push(ends[i].clone());
            }
            p
        })
        .collect::<Vec<Frames>>();
    let mut energy_terms: Option<H2Terms> = None;
    for path in &paths {
        if let Some(terms) = h2_terms(energy, path)? {
            energy_terms = Some(energy_terms.map_or(terms, |sum| sum.zip(terms, |a, b| a + b)));
        }
    }
    let fidelity = match (samples, stages.last()) {
        (Samples::Unregistered(meshes), Some(Some(st))) => {
            let p = VarifoldParams {
                sigma: st.sigma,
                ..config.varifold.unwrap_or_else(|| VarifoldParams::new(1.0))
            };
            let start = mesh_of(&template_faces.faces(), &map.frame_f64(init));
            let mut initial = 0.0;
            for sample in meshes.iter() {
                initial += varifold(&start, sample, &p)?.0;
            }
            let last = reports.last().and_then(|r| r.terms.fidelity);
            Some(Fidelity::new(st.sigma, initial, last.unwrap_or(f64::NAN)))
        }
        _ => None,
    };
    Ok(MeanResult {
        coordinates: x[..d].to_vec(),
        mean,
        paths,
        reports,
        energy_terms,
        fidelity,
    })
}
