//! `elastica demo --cylinder`: the quick demo on generated shapes.
//!
//! The source is a capped cylinder (a limb-like shape 1.7 units tall); the target is a finer
//! cylinder, bent by 70° and decimated, so it has another connectivity. The demo matches the
//! source to the target (unregistered, multiscale schedule for these shapes) into `DIR/match/`,
//! then shoots from the source with the matched path's initial velocity for 1.5 time units —
//! retracing the match and extrapolating beyond it — into `DIR/shoot/`. The two shapes are
//! written as `DIR/source.ply` and `DIR/target.ply`.

use std::fmt;
use std::time::Instant;

use elastica::config::Config;
use elastica::mesh::generators::{Axis, bend, capped_cylinder};
use elastica::mesh::remesh::decimate;
use elastica::mesh::{Mesh, write_mesh};
use elastica::problem::matching::FidelityStage;
use elastica::problem::prealign::Prealign;
use elastica::problem::shooting::initial_velocity;
use serde::Serialize;

use super::Args;
use crate::cli::run_output::{Run, RunSummary, Start};
use crate::cli::{CommandResult, Output};

/// Sizes of the demo problem.
struct Setup {
    /// Source cylinder: vertices around and rings along.
    source: (usize, usize),
    /// Finer cylinder, bent and decimated to `target_faces`.
    fine: (usize, usize),
    target_faces: usize,
    /// `(σ, λ)` for a shape 1.7 tall; the last σ stays above the edge length.
    stages: Vec<(f64, f64)>,
    frames: Vec<usize>,
    shooting_steps: usize,
}

impl Setup {
    fn new(quick: bool) -> Self {
        if quick {
            Setup {
                source: (8, 6),
                fine: (12, 10),
                target_faces: 160,
                stages: vec![(0.6, 1e2), (0.3, 1e4)],
                frames: vec![2, 3],
                shooting_steps: 3,
            }
        } else {
            Setup {
                source: (12, 8),
                fine: (24, 20),
                target_faces: 400,
                stages: vec![(0.6, 1e2), (0.3, 1e4), (0.15, 1e6)],
                frames: vec![2, 5],
                shooting_steps: 6,
            }
        }
    }

    /// The demo's configuration: the defaults with this schedule.
    fn config(&self) -> Config {
        let mut config = Config::default();
        config.matching.stages = self
            .stages
            .iter()
            .map(|&(sigma, lambda)| FidelityStage { sigma, lambda })
            .collect();
        config.matching.frames = self.frames.clone();
        // The two shapes share a frame, and the shot starts from the source as built.
        config.matching.prealign = Prealign::None;
        config.shooting.steps = self.shooting_steps;
        config.shooting.duration = 1.5;
        config.shooting.tolerance = 1e-6;
        config.shooting.max_iterations = 25;
        config.output.checkpoint_every = 0;
        config
    }

    fn shapes(&self) -> (Mesh, Mesh) {
        let (radius, height) = (0.2, 1.7);
        let source = capped_cylinder(self.source.0, self.source.1, radius, height);
        let fine = capped_cylinder(self.fine.0, self.fine.1, radius, height);
        let target = decimate(&bend(&fine, Axis::Y, 70f64.to_radians()), self.target_faces);
        (source, target)
    }
}

/// What the demo prints.
#[derive(Serialize)]
struct Summary {
    source_vertices: usize,
    target_vertices: usize,
    r#match: RunSummary,
    shoot: RunSummary,
    /// Final fidelity of the match relative to the initial one.
    relative_fidelity: f64,
    seconds: f64,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "elastica demo: a cylinder ({} vertices) matched to a bent, remeshed cylinder ({} vertices), then shot along the match",
            self.source_vertices, self.target_vertices
        )?;
        writeln!(f, "match:\n{}shoot:\n{}", self.r#match, self.shoot)?;
        writeln!(
            f,
            "final fidelity {:.3} % of the initial; wall time {:.1} s",
            100.0 * self.relative_fidelity,
            self.seconds
        )
    }
}

pub(super) fn run(args: &Args, output: Output) -> CommandResult {
    let started = Instant::now();
    let setup = Setup::new(args.quick);
    let config = setup.config();
    let (source, target) = setup.shapes();
    std::fs::create_dir_all(&args.out).map_err(|e| crate::cli::resume::io(&args.out, e))?;
    write_mesh(args.out.join("source.ply"), &source)?;
    write_mesh(args.out.join("target.ply"), &target)?;

    // the demo's own subfolders: an earlier demo there is replaced
    let fresh = Start::Fresh { force: true };
    let (source_path, target_path) = (args.out.join("source.ply"), args.out.join("target.ply"));
    let inputs = [source_path.as_path(), target_path.as_path()];
    let run = Run::start(
        &args.out.join("match"),
        fresh,
        "match",
        &inputs,
        config.clone(),
        args.quiet,
    )?;
    let matched = crate::cli::matching::solve(&source, &target, &config, &run.context())?;
    let relative_fidelity = matched.fidelity.as_ref().map_or(f64::NAN, |f| f.relative);
    let path = &matched.paths[0].path;
    let (faces, velocity) = (path.faces.clone(), initial_velocity(&path.frames));
    let r#match = run.finish(matched)?;

    let run = Run::start(
        &args.out.join("shoot"),
        fresh,
        "shoot",
        &inputs[..1],
        config.clone(),
        args.quiet,
    )?;
    let metric = config.metric(&faces, source.n_vertices())?;
    let start = source.positions_flat();
    let ctx = run.context();
    let shot = crate::cli::shoot::solve(
        &metric,
        &faces,
        &start,
        &velocity,
        &config,
        Vec::new(),
        &ctx,
    )?;
    let shoot = run.finish(shot)?;

    output.emit(&Summary {
        source_vertices: source.n_vertices(),
        target_vertices: target.n_vertices(),
        r#match,
        shoot,
        relative_fidelity,
        seconds: started.elapsed().as_secs_f64(),
    })
}
