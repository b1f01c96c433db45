//! `elastica demo [--out DIR]`: complete runs on built-in data, no input files. By default the
//! body pipeline of [`body`] (a deformation model from shipped Anny bodies, a raw scan
//! registered in it, a latent interpolation); `--cylinder` runs the quick generated-shape demo
//! of [`cylinder`] (an unregistered match, then geodesic shooting).

mod body;
mod cylinder;

use std::path::PathBuf;

use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Output directory (created).
    #[arg(long, value_name = "DIR", default_value = "elastica-demo")]
    out: PathBuf,
    /// The generated-cylinder demo (a match and a shot, a few seconds) instead of the bodies.
    #[arg(long)]
    cylinder: bool,
    /// No progress spinner.
    #[arg(long)]
    quiet: bool,
    /// Coarser shapes and a shorter schedule (for tests).
    #[arg(long, hide = true)]
    quick: bool,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    if args.cylinder {
        cylinder::run(args, output)
    } else {
        body::run(args, output)
    }
}
