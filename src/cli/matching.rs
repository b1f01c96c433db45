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
use elastica::energy::varifold::varifold;
use elastica::eval::{chamfer, hausdorff};
use elastica::mesh::Mesh;
use elastica::problem::matching::{MatchResult, match_meshes};
use elastica::problem::prealign::Prealign;
use elastica::problem::solve::SolveContext;

use super::config::RunArgs;
use super::inputs::read_shape;
use super::run_output::{Fidelity, PathFrames, Run, RunResult};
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
    let (dir, resume) = args.run.dir();
    let run = Run::start(dir, resume, config, args.run.quiet)?;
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
        mesh,
        frames,
        reports,
        prealignment,
        candidates,
    } = match_meshes(source, target, metric, &config.matching(), ctx)?;
    let last = reports.last().expect("matching runs at least one stage");
    let sigma = last.terms["sigma"];
    let start = prealignment.map(|p| p.apply_to_mesh(source));
    let (initial, _) = varifold(
        start.as_ref().unwrap_or(source),
        target,
        &config.varifold_params(sigma),
    )?;
    let r#final = last.terms["fidelity"];
    let fidelity = Fidelity {
        sigma,
        initial,
        r#final,
        relative: r#final / initial,
    };
    let fit = fit_to_target(&mesh, frames.last().expect("a path has frames"), target)?;
    let path = PathFrames {
        subdir: String::new(),
        faces: mesh.faces,
        frames,
    };
    let mut result = RunResult::path(path, reports, config)?;
    result.panels.push(target.clone());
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

/// How well the last frame (`positions` in `mesh`'s connectivity) fits the target, by
/// vertex-to-surface distances both ways (unit of the positions): the area-weighted Chamfer
/// distance and the Hausdorff distance ([`elastica::eval`]).
fn fit_to_target(
    mesh: &Mesh,
    positions: &[f64],
    target: &Mesh,
) -> Result<serde_json::Value, Error> {
    let last = mesh.with_positions(positions);
    let c = chamfer(&last, target)?;
    let h = hausdorff(&last, target)?;
    Ok(serde_json::json!({
        "chamfer": c.chamfer,
        "chamfer_to_target": c.a_to_b,
        "chamfer_from_target": c.b_to_a,
        "hausdorff": h.hausdorff,
        "hausdorff_to_target": h.a_to_b,
        "hausdorff_from_target": h.b_to_a,
    }))
}
