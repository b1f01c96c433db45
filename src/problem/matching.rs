//! Unregistered matching (thesis eq. 7.3): a path that starts at the source
//! (in the source's connectivity) and ends near the target, which may have
//! any connectivity:
//! `min E_H2(q⁰…q^{N−1}) + λ·D(q^{N−1}, T)` over the free frames, with the
//! varifold distance `D` at scale σ. The symmetric variant also frees `q⁰`
//! and adds `λ·D(q⁰, S)`.
//!
//! The source is first moved into the target's frame by a rigid (or similarity) pre-alignment
//! ([`crate::problem::prealign`], [`MatchingConfig::prealign`]), so the path is solved, and its
//! frames are returned, in the target's frame.
//!
//! A solve runs a multiscale schedule of `(σ, λ)` stages (coarse kernels and
//! weak fidelity first), optionally on a decimated source first
//! (multiresolution: solve, subdivide the path, continue), then refines time
//! (more frames) at the last stage. Every stage is one solve with its own report.
//!
//! **Elastic selection of the pre-alignment.** The rigid fit alone cannot always tell a body's
//! orientation when the source and the target are in different poses (a T pose's spread arms
//! fit a lunge's spread legs). The pre-alignment then offers up to
//! [`MatchingConfig::prealign_candidates`] distinct poses
//! ([`crate::problem::prealign::prealign_candidates`]); the first [`SELECTION_STAGES`] stages of
//! the schedule (the coarse, cheap ones) run from each. Then a race: the candidates whose
//! objective `E + λ·D` is within [`SELECTION_MARGIN`] of the lowest run the next stage, and so
//! on; the path of lowest objective when one is left (or the `(σ, λ)` stages are done) goes on
//! through the rest of the schedule.

use serde::{Deserialize, Serialize};

use autodiff::{Function, Scalar, Var};

use crate::energy::h2::H2Terms;
use crate::energy::varifold::{
    VarifoldParams, VarifoldTarget, varifold, varifold_distance_from_positions,
};
use crate::error::Error;
use crate::mesh::geometry::FaceIndex;
use crate::mesh::remesh::{decimate, subdivide_midpoint};
use crate::mesh::{Frames, Mesh, MeshPath};
use crate::problem::path::{PathEnergy, assemble_frames, h2_terms, resample};
use crate::problem::prealign::{
    Prealign, PrealignOptions, Prealignment, prealign_candidates, principal_extents,
};
use crate::problem::precondition::{PathPreconditioner, translation_curvature};
use crate::problem::solve::{
    Fidelity, SolveContext, SolverConfig, StageReport, StageTerms, run_preconditioned_stage,
};

/// One `(σ, λ)` stage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FidelityStage {
    /// Varifold kernel scale (length).
    pub sigma: f64,
    /// Weight of the fidelity term.
    pub lambda: f64,
}

impl FidelityStage {
    /// A schedule has at least one stage, each with σ and λ finite and > 0; the error names the
    /// setting `name` (`matching.stages`, `mean.stages`, `encode.refine`, …).
    pub fn validate_schedule(name: &str, stages: &[FidelityStage]) -> Result<(), Error> {
        let bad = |message: String| {
            Err(Error::BadParameter {
                name: name.to_string(),
                message,
            })
        };
        if stages.is_empty() {
            return bad("at least one (sigma, lambda) stage is needed".into());
        }
        match stages.iter().enumerate().find(|(_, s)| {
            !(s.sigma.is_finite() && s.sigma > 0.0 && s.lambda.is_finite() && s.lambda > 0.0)
        }) {
            Some((i, s)) => bad(format!(
                "stage {i}: sigma {} and lambda {} must be finite and > 0",
                s.sigma, s.lambda
            )),
            None => Ok(()),
        }
    }
}

/// Settings of [`match_meshes`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MatchingConfig {
    /// The multiscale schedule, for a body of [`MatchingConfig::reference_size`]
    /// (metres): σ 0.4, 0.1, 0.05 with λ 1e2, 1e4, 1e6. The thesis' latent matching (eq. 7.3)
    /// goes on to σ = 0.025, λ = 1e8; with free vertices that stage measured worse on the
    /// 1,229-vertex bodies: on s02 arms raised → its T-pose scan it took 1,607 iterations and
    /// stretched a thumb vertex 23 cm out (Hausdorff 0.109 m against 0.042 m without it, Chamfer
    /// 0.0026 against 0.0030 m; issue 10 note).
    pub stages: Vec<FidelityStage>,
    /// Rescale the schedule to the data: with `s` = the target's largest extent along its
    /// principal axes (its bounding box in its own principal frame, so a rotated scan gets the
    /// same schedule; [`principal_extents`]) / `reference_size`, each stage uses `σ·s` and
    /// `λ/s²` (the H2 terms that dominate scale like length², the varifold like length⁴, so
    /// this keeps their balance).
    pub scale_to_data: bool,
    /// Size the schedule is written for (1.7: a standing adult, metres).
    pub reference_size: f64,
    /// Frame counts: the schedule runs with the first; each further count
    /// resamples the path and repeats the last stage.
    pub frames: Vec<usize>,
    /// Also free the first frame under `λ·D(q⁰, source)`.
    pub symmetric: bool,
    /// Multiresolution: number of 1→4 subdivision levels. The source is first
    /// decimated to about `faces / 4^levels` faces; after the schedule, the
    /// path is subdivided (midpoint rule) and the last stage repeated, level by level.
    pub multires_levels: usize,
    /// Pre-alignment of the source to the target before the path is solved: `none`, `rigid`
    /// (default: `x ↦ R x + t`) or `similarity` (`x ↦ s R x + t`), found by
    /// [`crate::problem::prealign::prealign_candidates`] with the varifold kernels below.
    pub prealign: Prealign,
    /// How many distinct pre-alignment poses (rotations more than 20° apart) the first
    /// [`SELECTION_STAGES`] stages are run from before the race of [`SELECTION_MARGIN`] keeps
    /// the path of lowest objective (default 3, at least 1; 1 solves from the best rigid fit alone). Unused with
    /// `prealign = "none"`.
    pub prealign_candidates: usize,
    /// Kernels, discretisation, precision and truncation of the varifold fidelity and of the
    /// pre-alignment (σ is set per stage). Not a key of this section: the one route from a
    /// configuration is [`crate::config::Config::matching`], which fills it from `[varifold]` and
    /// `discretization` (as [`crate::config::Config::mean`] does for means); `None` (settings
    /// built in code) is [`VarifoldParams::new`], exact.
    #[serde(skip)]
    pub varifold: Option<VarifoldParams>,
    pub solver: SolverConfig,
}

impl Default for MatchingConfig {
    fn default() -> Self {
        MatchingConfig {
            stages: vec![
                FidelityStage {
                    sigma: 0.4,
                    lambda: 1e2,
                },
                FidelityStage {
                    sigma: 0.1,
                    lambda: 1e4,
                },
                FidelityStage {
                    sigma: 0.05,
                    lambda: 1e6,
                },
            ],
            scale_to_data: true,
            reference_size: 1.7,
            frames: vec![2, 5],
            symmetric: false,
            multires_levels: 0,
            prealign: Prealign::Rigid,
            prealign_candidates: 3,
            varifold: None,
            solver: SolverConfig::default(),
        }
    }
}

impl MatchingConfig {
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |name: &str, message: String| Error::bad_key("matching", name, message);
        FidelityStage::validate_schedule("matching.stages", &self.stages)?;
        if self.frames.is_empty()
            || self.frames[0] < 2
            || self.frames.windows(2).any(|w| w[1] <= w[0])
        {
            return bad(
                "frames",
                format!(
                    "{:?}: need an increasing list starting at >= 2",
                    self.frames
                ),
            );
        }
        if !(self.reference_size.is_finite() && self.reference_size > 0.0) {
            return bad(
                "reference_size",
                format!("{} must be > 0", self.reference_size),
            );
        }
        if self.prealign_candidates == 0 {
            return bad("prealign_candidates", "must be at least 1".to_string());
        }
        self.solver.validate()
    }
}

/// The matching objective for one connectivity, one frame count and one stage.
struct Matching<'a, E> {
    energy: &'a E,
    faces: &'a FaceIndex,
    n_frames: usize,
    /// `Some(q⁰)` when the first frame is fixed.
    start: Option<&'a [f64]>,
    target: VarifoldTarget,
    /// `D(q⁰, S)` of the symmetric variant.
    source: Option<VarifoldTarget>,
    lambda: f64,
}

impl<E: PathEnergy> Matching<'_, E> {
    fn free_frames(&self) -> usize {
        self.n_frames - usize::from(self.start.is_some())
    }

    /// `(E, D(end, T), D(start, S))` as tape nodes.
    fn parts<'t, T: Scalar>(&self, x: Var<'t, T>) -> (Var<'t, T>, Var<'t, T>, Option<Var<'t, T>>) {
        let n = self.energy.n_vertices();
        let mut fixed: Vec<Option<&[f64]>> = vec![None; self.n_frames];
        fixed[0] = self.start;
        let frames = assemble_frames(x, n, &fixed);
        let energy = self.energy.path_energy(&frames);
        let last = frames[self.n_frames - 1];
        let d_end = varifold_distance_from_positions(last, self.faces, &self.target);
        let d_start = self
            .source
            .as_ref()
            .map(|s| varifold_distance_from_positions(frames[0], self.faces, s));
        (energy, d_end, d_start)
    }

    fn frames(&self, x: &[f64]) -> Frames {
        let n3 = 3 * self.energy.n_vertices();
        let mut out: Frames = self.start.map(|s| vec![s.to_vec()]).unwrap_or_default();
        out.extend(x.chunks_exact(n3).map(<[f64]>::to_vec));
        out
    }

    /// Named parts of the objective at `x`.
    fn terms(&self, x: &[f64]) -> StageTerms {
        let tape = autodiff::Tape::<f64>::new();
        let (e, d_end, d_start) = self.parts(tape.constant(x.len(), 1, x));
        StageTerms {
            energy: Some(e.item()),
            fidelity: Some(d_end.item()),
            fidelity_start: d_start.map(|d| d.item()),
            lambda: Some(self.lambda),
            sigma: Some(self.target.params().sigma),
            ..StageTerms::default()
        }
    }
}

impl<E: PathEnergy> Function for Matching<'_, E> {
    fn dim(&self) -> usize {
        3 * self.energy.n_vertices() * self.free_frames()
    }
    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let (e, d_end, d_start) = self.parts(x);
        let fid = match d_start {
            Some(d) => d_end + d,
            None => d_end,
        };
        e + fid * self.lambda
    }
}

/// Number of leading stages of the schedule run from every pre-alignment candidate (or all
/// stages, when the schedule is shorter).
pub const SELECTION_STAGES: usize = 2;

/// After the selection stages, every candidate whose objective is within this fraction of the
/// best one runs the next stage too, and so on until one is left or the `(σ, λ)` schedule ends:
/// near-ties at coarse σ are decided at a finer one. (Measured: a squat matched to an
/// arms-raised scan leaves its upright and an upside-down pose 1 % apart after the selection
/// stages, and 25 % apart one stage later.)
pub const SELECTION_MARGIN: f64 = 0.1;

/// A pre-alignment candidate from which [`match_meshes`] ran the selection stages (and the
/// race's further stages while it stayed within the margin).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CandidateTrial {
    /// The pose the path started from (its rotation, translation and rigid-fit distances).
    pub prealignment: Prealignment,
    /// The objective `E + λ·D` (plus `λ·D(q⁰, S)` when symmetric) at the end of the last
    /// stage it ran before the race ended for it, the selection criterion.
    pub objective: f64,
    /// Its parts: the path energy `E` and the fidelity `D(q^{N−1}, T)` (unit⁴).
    pub energy: f64,
    pub fidelity: f64,
    /// Stages it ran, and their solver iterations and wall time (s).
    pub stages: usize,
    pub iterations: usize,
    pub seconds: f64,
    /// Whether the rest of the schedule continued from this candidate's path.
    pub chosen: bool,
}

impl CandidateTrial {
    /// The trial of `prealignment` whose selection stages ended with `reports` (not chosen).
    fn new(prealignment: Prealignment, reports: &[StageReport]) -> Self {
        let last = reports.last().expect("a schedule has a stage");
        CandidateTrial {
            prealignment,
            objective: last.objective,
            energy: last.terms.energy.unwrap_or(f64::NAN),
            fidelity: last.terms.fidelity.unwrap_or(f64::NAN),
            stages: reports.len(),
            iterations: reports.iter().map(|r| r.iterations).sum(),
            seconds: reports.iter().map(|r| r.seconds).sum(),
            chosen: false,
        }
    }
}

/// Result of [`match_meshes`].
pub struct MatchResult {
    /// The path, in the target's frame; its connectivity is the source's unless
    /// multiresolution changed it.
    pub path: MeshPath,
    /// One report per stage of that path.
    pub reports: Vec<StageReport>,
    /// The six H2 terms of the path, when the energy is an H2 metric.
    pub energy_terms: Option<H2Terms>,
    /// `D` of the path's start (the moved source) and of its end to the target, at the last
    /// stage's σ.
    pub fidelity: Fidelity,
    /// The pre-alignment that moved the source before the path was solved (`None` for
    /// [`Prealign::None`]).
    pub prealignment: Option<Prealignment>,
    /// Every pre-alignment candidate tried, in the order of [`prealign_candidates`] (empty for
    /// [`Prealign::None`]).
    pub candidates: Vec<CandidateTrial>,
}

/// A path being solved from one start: the moved source, the connectivity the path is in,
/// its frames, the reports of its stages so far and the energy of the last stage.
struct PathState<E> {
    source: Mesh,
    mesh: Mesh,
    path: Frames,
    reports: Vec<StageReport>,
    energy: Option<E>,
}

/// What every stage of one [`match_meshes`] call shares.
struct Stages<'a, B> {
    target: &'a Mesh,
    metric: B,
    config: &'a MatchingConfig,
    base: VarifoldParams,
    ctx: &'a SolveContext,
}

impl<E: PathEnergy, B: Fn(&Mesh) -> Result<E, Error>> Stages<'_, B> {
    /// The state at the start of a path from `source` (already moved): `config.frames[0]`
    /// copies of it, on a decimated copy with multiresolution.
    fn start(&self, source: Mesh) -> PathState<E> {
        let config = self.config;
        let mesh = if config.multires_levels > 0 {
            decimate(
                &source,
                (source.n_faces() >> (2 * config.multires_levels)).max(20),
            )
        } else {
            source.clone()
        };
        PathState {
            path: vec![mesh.positions_flat(); config.frames[0]],
            source,
            mesh,
            reports: Vec::new(),
            energy: None,
        }
    }

    /// Solves one stage on `state`'s path with `n_frames` frames; its report is appended.
    fn run(
        &self,
        state: &mut PathState<E>,
        n_frames: usize,
        stage: FidelityStage,
        label: String,
    ) -> Result<(), Error> {
        let (config, mesh) = (self.config, &state.mesh);
        let energy = (self.metric)(mesh)?;
        let faces = FaceIndex::new(&mesh.faces, mesh.n_vertices())?;
        let params = VarifoldParams {
            sigma: stage.sigma,
            ..self.base
        };
        self.ctx.note(&format!(
            "{label}: building the target's varifold ({} faces)",
            self.target.n_faces()
        ));
        let target_v = VarifoldTarget::new(self.target, params)?;
        let source_v = if config.symmetric {
            Some(VarifoldTarget::new(&state.source, params)?)
        } else {
            None
        };
        if state.path.len() != n_frames {
            state.path = resample(&state.path, n_frames);
        }
        let start = state.path[0].clone();
        let problem = Matching {
            energy: &energy,
            faces: &faces,
            n_frames,
            start: (!config.symmetric).then_some(start.as_slice()),
            target: target_v,
            source: source_v,
            lambda: stage.lambda,
        };
        let skip = usize::from(!config.symmetric);
        let x0: Vec<f64> = state.path[skip..].concat();
        // With several free frames the fidelity's curvature on the last one breaks the product
        // form, so the assembled whole-path model is factorised instead.
        let preconditioner = match energy.h2_metric() {
            Some(metric) if config.solver.precondition => {
                let free = n_frames - skip;
                let p = PathPreconditioner::new(metric, n_frames, (skip..n_frames).collect())?;
                let last = x0.len() - 3 * mesh.n_vertices();
                let curvature = translation_curvature(&problem, &x0, last..x0.len());
                let p = p.with_end_curvature(free - 1, curvature, &x0[last..])?;
                let p = if free > 1 { p.coupled(n_frames)? } else { p };
                Some(Box::new(p) as Box<dyn solvers::Preconditioner>)
            }
            _ => None,
        };
        let (x, mut report) = run_preconditioned_stage(
            &label,
            &problem,
            preconditioner,
            &x0,
            &config.solver,
            self.ctx,
        )?;
        report.terms = problem.terms(&x);
        state.reports.push(report);
        state.path = problem.frames(&x);
        state.energy = Some(energy);
        Ok(())
    }

    /// Runs `stages` (numbered from `first`) on `state` with `config.frames[0]` frames; `prefix`
    /// leads every label.
    fn run_schedule(
        &self,
        state: &mut PathState<E>,
        stages: &[FidelityStage],
        first: usize,
        prefix: &str,
    ) -> Result<(), Error> {
        let n0 = self.config.frames[0];
        for (i, st) in stages.iter().enumerate() {
            let label = format!(
                "{prefix}stage {}: sigma {:.4} lambda {:.1e} ({} faces, {n0} frames)",
                first + i,
                st.sigma,
                st.lambda,
                state.mesh.n_faces()
            );
            self.run(state, n0, *st, label)?;
        }
        Ok(())
    }
}

/// Matches `source` to `target`, after moving the source by the configured pre-alignment
/// (the symmetric variant's fidelity to the source uses the moved source). With several
/// pre-alignment candidates, the first [`SELECTION_STAGES`] stages run from each and the path
/// of lowest objective continues (see the module documentation). `metric` builds the path
/// energy for a connectivity (it is called again when multiresolution changes it).
pub fn match_meshes<E, B>(
    source: &Mesh,
    target: &Mesh,
    metric: B,
    config: &MatchingConfig,
    ctx: &SolveContext,
) -> Result<MatchResult, Error>
where
    E: PathEnergy,
    B: Fn(&Mesh) -> Result<E, Error>,
{
    config.validate()?;
    let base = config.varifold.unwrap_or_else(|| VarifoldParams::new(1.0));
    let s = if config.scale_to_data {
        let e = principal_extents(target)?;
        e[0].max(e[1]).max(e[2]) / config.reference_size
    } else {
        1.0
    };
    let stages: Vec<FidelityStage> = config
        .stages
        .iter()
        .map(|st| FidelityStage {
            sigma: st.sigma * s,
            lambda: st.lambda / (s * s),
        })
        .collect();
    let schedule = Stages {
        target,
        metric,
        config,
        base,
        ctx,
    };
    let selection = &stages[..SELECTION_STAGES.min(stages.len())];

    let poses: Vec<Option<Prealignment>> = match config.prealign {
        Prealign::None => vec![None],
        mode => {
            ctx.note(&format!(
                "pre-aligning the source ({} faces) to the target ({} faces)",
                source.n_faces(),
                target.n_faces()
            ));
            prealign_candidates(
                source,
                target,
                &PrealignOptions {
                    similarity: mode == Prealign::Similarity,
                    varifold: base,
                    candidates: config.prealign_candidates,
                    ..PrealignOptions::default()
                },
            )?
            .into_iter()
            .map(Some)
            .collect()
        }
    };
    ctx.plan_stages(
        poses.len() * selection.len()
            + (stages.len() - selection.len())
            + config.multires_levels
            + config.frames.len().saturating_sub(1),
    );
    let several = poses.len() > 1;
    let prefix = |c: usize| {
        if several {
            format!("candidate {c}: ")
        } else {
            String::new()
        }
    };
    let mut states = Vec::with_capacity(poses.len());
    for (c, pose) in poses.iter().enumerate() {
        let moved = pose.map_or_else(|| source.clone(), |p| p.apply_to_mesh(source));
        let mut state = schedule.start(moved);
        schedule.run_schedule(&mut state, selection, 0, &prefix(c))?;
        states.push(Some(state));
    }
    // The race: candidates within the margin of the best objective run the next stage too.
    let mut trials: Vec<Option<CandidateTrial>> = vec![None; poses.len()];
    let mut alive: Vec<usize> = (0..poses.len()).collect();
    let mut next = selection.len();
    let objective = |states: &[Option<PathState<E>>], c: usize| {
        let state = states[c]
            .as_ref()
            .expect("a candidate in the race has a state");
        state
            .reports
            .last()
            .expect("a schedule has a stage")
            .objective
    };
    loop {
        let best = alive
            .iter()
            .map(|&c| objective(&states, c))
            .fold(f64::INFINITY, f64::min);
        let (close, out): (Vec<usize>, Vec<usize>) = alive
            .iter()
            .partition(|&&c| objective(&states, c) <= (1.0 + SELECTION_MARGIN) * best);
        if close.is_empty() {
            // no finite objective to compare: the race stops with every candidate still in it
            break;
        }
        for c in out {
            let state = states[c]
                .take()
                .expect("a candidate in the race has a state");
            trials[c] = poses[c].map(|pose| CandidateTrial::new(pose, &state.reports));
        }
        alive = close;
        if alive.len() <= 1 || next == stages.len() {
            break;
        }
        ctx.plan_stages(alive.len() - 1);
        for &c in &alive {
            let state = states[c]
                .as_mut()
                .expect("a candidate in the race has a state");
            schedule.run_schedule(state, &stages[next..=next], next, &prefix(c))?;
        }
        next += 1;
    }
    // The first of equal objectives (the better rigid fit) is chosen.
    let best = *alive
        .iter()
        .min_by(|&&a, &&b| objective(&states, a).total_cmp(&objective(&states, b)))
        .expect("the race keeps a candidate");
    for &c in &alive {
        let state = states[c]
            .as_ref()
            .expect("a candidate in the race has a state");
        trials[c] = poses[c].map(|pose| CandidateTrial::new(pose, &state.reports));
    }
    let mut candidates: Vec<CandidateTrial> = trials.into_iter().flatten().collect();
    if let Some(trial) = candidates.get_mut(best) {
        trial.chosen = true;
    }
    let prealignment = poses[best];
    let mut state = states[best]
        .take()
        .expect("the chosen candidate has a state");
    schedule.run_schedule(&mut state, &stages[next..], next, "")?;
    let last_stage = *stages.last().expect("validated: at least one stage");
    for level in 0..config.multires_levels {
        let sub = subdivide_midpoint(&state.mesh);
        state.path = state.path.iter().map(|q| sub.map.apply(q, 3)).collect();
        state.mesh = sub.mesh;
        let label = format!(
            "multires level {}: {} faces",
            level + 1,
            state.mesh.n_faces()
        );
        schedule.run(&mut state, config.frames[0], last_stage, label)?;
    }
    for &n_frames in &config.frames[1..] {
        let label = format!("time refinement: {n_frames} frames");
        schedule.run(&mut state, n_frames, last_stage, label)?;
    }
    let energy = state.energy.as_ref().expect("a schedule runs a stage");
    let energy_terms = h2_terms(energy, &state.path)?;
    let params = VarifoldParams {
        sigma: last_stage.sigma,
        ..base
    };
    let initial = varifold(&state.source, target, &params)?.0;
    let last = state.reports.last().expect("a schedule runs a stage");
    let fidelity = Fidelity::new(
        last_stage.sigma,
        initial,
        last.terms.fidelity.unwrap_or(f64::NAN),
    );
    Ok(MatchResult {
        path: MeshPath {
            faces: state.mesh.faces,
            frames: state.path,
        },
        reports: state.reports,
        energy_terms,
        fidelity,
        prealignment,
        candidates,
    })
}
