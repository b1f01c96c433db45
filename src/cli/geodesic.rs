//! `elastica geodesic F0 F1 --out DIR`: the registered H2 geodesic between two meshes of one
//! connectivity (every vertex of every interior frame free), solved through the time-refinement
//! schedule `geodesic.frames`. Writes the frames, `report.json`, `energy.svg`, `path.png`.

use std::path::PathBuf;

use elastica::Error;
use elastica::config::Config;
use elastica::energy::h2::H2Metric;
use elastica::memory::Estimate;
use elastica::mesh::MeshPath;
use elastica::problem::geodesic::{GeodesicResult, Parameterization, registered_geodesic};
use elastica::problem::solve::SolveContext;

use super::config::RunArgs;
use super::inputs::read_registered;
use super::run_output::RunResult;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Start of the path (.ply or .obj).
    start: PathBuf,
    /// End of the path, in the start's connectivity (same vertex count and faces).
    end: PathBuf,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|_| {})?;
    let ends = read_registered(
        &[args.start.clone(), args.end.clone()],
        config.discretization,
    )?;
    let frames = config.geodesic.frames.iter().max().copied().unwrap_or(2);
    let need = Estimate::default().paths(1, frames, ends.n_faces());
    let run = args
        .run
        .start("geodesic", &[&args.start, &args.end], config, need)?;
    let (_, geodesic) = solve(&ends, run.config(), &run.context())?;
    let path = MeshPath {
        faces: ends.faces,
        frames: geodesic.frames,
    };
    let mut result = RunResult::path(path, geodesic.reports, geodesic.energy_terms);
    if let Some((label, _)) = result.panels.last_mut() {
        // the last frame is the given end
        *label = "target".into();
    }
    output.emit(&run.finish(result)?)
}

/// The registered geodesic from the first to the last frame of `ends`, with its metric.
pub(crate) fn solve(
    ends: &MeshPath,
    config: &Config,
    ctx: &SolveContext,
) -> Result<(H2Metric, GeodesicResult), Error> {
    let metric = config.metric(&ends.faces, ends.n_vertices())?;
    let geodesic = registered_geodesic(
        &metric,
        ends.frame(0),
        ends.frame(ends.n_frames() - 1),
        Parameterization::Vertices,
        &config.geodesic,
        ctx,
    )?;
    Ok((metric, geodesic))
}
