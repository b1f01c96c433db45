//! `elastica match SOURCE TARGET --out DIR`: unregistered matching — a path from the source (in
//! its connectivity) whose last frame approaches the target (any connectivity) under the
//! varifold fidelity, solved through the multiscale `matching.stages` schedule (rescaled to the
//! target's size) and then time refinement. The source is first pre-aligned to the target
//! (`--prealign` / `matching.prealign`: `rigid` by default, `similarity` or `none`), so the frames
//! are in the target's frame; with several pre-alignment candidates (`matching.prealign_candidates`)
//! the coarse stages run from each and the path of lowest objective goes on. Writes the path's
//! frames, `report.json` (with the fidelity before and after, `prealignment`: the motion
//! `x ↦ s R x + t` the path started from, or null, `prealignment_candidates`: every candidate
//! tried, with its motion, its objective `E + λ·D` after the selection stages and whether it was
//! chosen, and `fit`: Chamfer and Hausdorff distances of the last frame to the target),
//! `energy.svg` and `path.png` (the frames, then the target).

use std::path::PathBuf;

use elastica::Error;
use elastica::config::Config;
use elastica::eval::{chamfer, hausdorff};
use elastica::memory::Estimate;
use elastica::mesh::Mesh;
use elastica::problem::matching::{MatchResult, match_meshes};
use elastica::problem::prealign::Prealign;
use elastica::problem::solve::SolveContext;

use super::config::RunArgs;
use super::inputs::read_shape;
use super::run_output::RunResult;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Source mesh (.ply or .obj): the path starts here, in its connectivity.
    source: PathBuf,
    /// Target mesh (.ply or .obj), any connectivity.
    target: PathBuf,
    /// Also free the first frame under a fidelity term to the source.
    #[arg(long)]
    symmetric: bool,
    /// Pre-alignment of the source to the target: none, rigid (the default of
    /// `matching.prealign`) or similarity (rigid motion and uniform scale).
    #[arg(long, value_name = "MODE")]
    prealign: Option<Prealign>,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|c| {
        c.matching.symmetric |= args.symmetric;
        if let Some(mode) = args.prealign {
            c.matching.prealign = mode;
        }
    })?;
    let source = read_shape(&args.source, config.discretization)?;
    let target = elastica::mesh::read_mesh(&args.target)?;
    let frames = config.matching.frames.iter().max().copied().unwrap_or(2);
    let need = Estimate::default()
        .paths(1, frames, source.n_faces())
        .target(target.n_faces());
    let run = args
        .run
        .start("match", &[&args.source, &args.target], config, need)?;
    let result = solve(&source, &target, run.config(), &run.context())?;
    output.emit(&run.finish(result)?)
}

/// Matches `source` to `target`; the result's panels end with the target. The initial fidelity
/// is that of the path's start, the pre-aligned source.
pub(crate) fn solve(
    source: &Mesh,
    target: &Mesh,
    config: &Config,
    ctx: &SolveContext,
) -> Result<RunResult, Error> {
    let metric = |mesh: &Mesh| config.metric(&mesh.faces, mesh.n_vertices());
    let MatchResult {
        path,
        reports,
        energy_terms,
        fidelity,
        prealignment,
        candidates,
    } = match_meshes(source, target, metric, &config.matching(), ctx)?;
    let fit = fit_to_target(&path.mesh(path.n_frames() - 1), target)?;
    let mut result = RunResult::path(path, reports, energy_terms);
    result.panels.push(("target".into(), target.clone()));
    result.fidelity = Some(fidelity);
    result.extra.insert(
        "prealignment".to_string(),
        serde_json::to_value(prealignment).expect("a pre-alignment is plain numbers"),
    );
    result.extra.insert(
        "prealignment_candidates".to_string(),
        serde_json::to_value(candidates).expect("the candidates are plain numbers"),
    );
    result.extra.insert("fit".to_string(), fit);

    Ok(result)
}

/// How well the last frame fits the target, by vertex-to-surface distances both ways (unit of
/// the positions): the area-weighted Chamfer distance and the Hausdorff distance
/// ([`elastica::eval`]).
fn fit_to_target(last: &Mesh, target: &Mesh) -> Result<serde_json::Value, Error> {
    let c = chamfer(last, target)?;
    let h = hausdorff(last, target)?;
    Ok(serde_json::json!({
        "chamfer": c.chamfer,
        "chamfer_to_target": c.a_to_b,
        "chamfer_from_target": c.b_to_a,
        "hausdorff": h.hausdorff,
        "hausdorff_to_target": h.a_to_b,
        "hausdorff_from_target": h.b_to_a,
    }))
}
