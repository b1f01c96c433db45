//! `elastica shoot MESH (--velocity VEL.ply | --towards MESH1) --steps N --out DIR`: geodesic
//! shooting from MESH by discrete geodesic calculus (sparse Newton per step).
//!
//! The initial velocity is either given as a mesh file in MESH's connectivity whose vertex
//! *positions* are the velocity vectors (per unit time: `--duration 1` moves by it once), or
//! taken from the registered geodesic MESH → MESH1, which is solved first (and written to
//! `DIR/geodesic/`): shooting with its initial velocity retraces it for `--duration 1` and
//! extrapolates beyond MESH1 for longer durations. The geodesic's last stage has the shot's
//! time step (`round(steps / duration) + 1` frames, see [`geodesic_schedule`]): a discrete
//! step is only well posed up to a length of the order of the mesh's resolution, and a shot
//! with coarser steps than its geodesic solves a different, often unsolvable, equation. Writes the shot's frames, `report.json`
//! (geodesic stages, then one entry per shooting step), `energy.svg` and `path.png`.

use std::path::{Path, PathBuf};

use elastica::Error;
use elastica::config::Config;
use elastica::energy::h2::H2Metric;
use elastica::energy::latent::VertexSpace;
use elastica::memory::Estimate;
use elastica::mesh::{MeshPath, read_path};
use elastica::problem::shooting::{initial_velocity, shoot_with};
use elastica::problem::solve::{SolveContext, StageReport};

use super::config::RunArgs;
use super::inputs::{check_shape, read_registered};
use super::run_output::{OutputPath, RunResult};
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Start of the shot (.ply or .obj).
    mesh: PathBuf,
    /// Initial velocity: a mesh in MESH's connectivity whose vertex positions are the
    /// velocity vectors.
    #[arg(
        long,
        value_name = "VEL.ply",
        required_unless_present = "towards",
        conflicts_with = "towards"
    )]
    velocity: Option<PathBuf>,
    /// Shoot with the initial velocity of the registered geodesic MESH → MESH1.
    #[arg(long, value_name = "MESH1")]
    towards: Option<PathBuf>,
    /// Number of steps (default: shooting.steps of the configuration).
    #[arg(long, allow_negative_numbers = true)]
    steps: Option<usize>,
    /// Time covered, in units of the velocity (default: shooting.duration, 1).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    duration: Option<f64>,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|c| {
        c.shooting.steps = args.steps.unwrap_or(c.shooting.steps);
        c.shooting.duration = args.duration.unwrap_or(c.shooting.duration);
        if args.towards.is_some() {
            c.geodesic.frames =
                geodesic_schedule(&c.geodesic.frames, c.shooting.steps, c.shooting.duration);
        }
    })?;
    let mesh = args.mesh.clone();
    let pair = match (&args.velocity, &args.towards) {
        // velocity vectors need not form a valid surface: only connectivity is checked
        (Some(velocity), _) => {
            let pair = read_path(&[mesh, velocity.clone()])?;
            check_shape(&args.mesh, &pair.mesh(0), config.discretization)?;
            pair
        }
        (None, Some(towards)) => read_registered(&[mesh, towards.clone()], config.discretization)?,
        (None, None) => unreachable!("clap requires --velocity or --towards"),
    };
    let second = args.velocity.as_ref().or(args.towards.as_ref());
    let inputs: Vec<&Path> = std::iter::once(&args.mesh)
        .chain(second)
        .map(|p| p.as_path())
        .collect();
    let mut frames = config.shooting.steps.saturating_add(1);
    if args.towards.is_some() {
        frames = frames.max(config.geodesic.frames.iter().max().copied().unwrap_or(2));
    }
    let need = Estimate::default().paths(1, frames, pair.n_faces());
    let run = args.run.start("shoot", &inputs, config, need)?;
    let config = run.config();
    let start = pair.frame(0);
    let (metric, velocity, reports, geodesic) = if args.velocity.is_some() {
        let metric = config.metric(&pair.faces, pair.n_vertices())?;
        (metric, pair.frame(1).to_vec(), Vec::new(), None)
    } else {
        let (metric, geodesic) = super::geodesic::solve(&pair, config, &run.context())?;
        let velocity = initial_velocity(&geodesic.frames);
        (metric, velocity, geodesic.reports, Some(geodesic.frames))
    };
    let mut result = solve(
        &metric,
        &pair.faces,
        start,
        &velocity,
        config,
        reports,
        &run.context(),
    )?;
    if let Some(frames) = geodesic {
        result.paths.push(OutputPath {
            subdir: "geodesic".into(),
            path: MeshPath {
                faces: pair.faces,
                frames,
            },
        });
    }
    output.emit(&run.finish(result)?)
}

/// The geodesic's frame schedule for a shot of `steps` over `duration`: its last stage has the
/// shot's time step, `F = round(steps / duration) + 1` frames (at least 2), after the stages of
/// `schedule` with at most `F / 2` frames.
pub(crate) fn geodesic_schedule(schedule: &[usize], steps: usize, duration: f64) -> Vec<usize> {
    let frames = ((steps as f64 / duration).round() as usize + 1).max(2);
    let mut out: Vec<usize> = schedule
        .iter()
        .copied()
        .filter(|&f| f <= frames / 2)
        .collect();
    out.push(frames);
    out
}

/// Shoots from `start` (flat positions with `faces`) with `velocity`; the result's reports are
/// `reports` (of what came before) followed by one per step.
pub(crate) fn solve(
    metric: &H2Metric,
    faces: &[[u32; 3]],
    start: &[f64],
    velocity: &[f64],
    config: &Config,
    mut reports: Vec<StageReport>,
    ctx: &SolveContext,
) -> Result<RunResult, Error> {
    let map = VertexSpace {
        n_vertices: start.len() / 3,
    };
    let shot = shoot_with(metric, &map, start, velocity, &config.shooting, ctx)?;
    reports.extend(shot.reports);
    let path = MeshPath {
        faces: faces.to_vec(),
        frames: shot.coordinates,
    };
    let mut result = RunResult::path(path, reports, shot.energy_terms);
    result
        .extra
        .insert("worst_relative_residual".into(), shot.worst_residual.into());
    Ok(result)
}
