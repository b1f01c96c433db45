//! `elastica extrapolate A B --model MODEL --steps K --out DIR`: geodesic shooting in a
//! deformation model (thesis Algorithm 4, [`elastica::model::interpolate::extrapolate`]): A
//! and B are resolved (projected or encoded), then the latent geodesic is shot from A's code
//! with velocity `code(B) − code(A)` per step under `[shooting]`. Writes K + 1 frames in A's
//! frame (frame 1 stands for B), `codes.npy`, `report.json` (with the evaluation of frames 0
//! and 1 against A and B), `energy.svg`, `path.png`.

use elastica::model::interpolate::extrapolate;

use super::interpolate::latent_result;
use super::latent::{PairArgs, start_pair};
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    // A is the first frame, B the second (one step after A).
    #[command(flatten)]
    pair: PairArgs,
    /// Steps shot from A (B is the first).
    #[arg(long, default_value_t = 8)]
    steps: usize,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let pair = start_pair("extrapolate", &args.pair, args.steps.saturating_add(1))?;
    let config = pair.run.config();
    let shot = extrapolate(
        &pair.a.resolved,
        &pair.b.resolved,
        &pair.model,
        &pair.metric,
        args.steps,
        &config.shooting,
    )?;
    let result = latent_result(&pair.model, &pair.a, &pair.b, 1, shot, config)?;
    output.emit(&pair.run.finish(result)?)
}
