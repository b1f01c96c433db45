//! `elastica extrapolate A B --model MODEL --steps K --out DIR`: geodesic shooting in a
//! deformation model (thesis Algorithm 4, [`elastica::model::interpolate::extrapolate`]): A
//! and B are resolved (projected or encoded), then the latent geodesic is shot from A's code
//! with velocity `code(B) − code(A)` per step under `[shooting]`. Writes K + 1 frames in A's
//! frame (frame 1 stands for B), `codes.npy`, `report.json` (with the evaluation of frames 0
//! and 1 against A and B), `energy.svg`, `path.png`.

use std::path::PathBuf;

use elastica::model::interpolate::extrapolate;

use super::config::RunArgs;
use super::interpolate::latent_result;
use super::latent::{ModelArgs, resolve_file};
use super::run_output::Run;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// First frame (.ply or .obj).
    a: PathBuf,
    /// Second frame: one step after A.
    b: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    /// Steps shot from A (B is the first).
    #[arg(long, default_value_t = 8)]
    steps: usize,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|_| {})?;
    let (model, metric) = args.model.load(&config)?;
    let (dir, resume) = args.run.dir();
    let run = Run::start(dir, resume, config, args.run.quiet)?;
    let (config, ctx) = (run.config(), run.context());
    let a = resolve_file(&args.a, &model, &metric, config, &ctx)?;
    let b = resolve_file(&args.b, &model, &metric, config, &ctx)?;
    let shot = extrapolate(
        &a.resolved,
        &b.resolved,
        &model,
        &metric,
        args.steps,
        &config.shooting,
    )?;
    let result = latent_result(&model, &a, &b, 1, shot, config)?;
    output.emit(&run.finish(result)?)
}
