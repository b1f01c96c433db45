//! `elastica eval A B [--sigma 0.025]`: how far a result A is from a reference B
//! ([`elastica::eval::evaluate`]): Hausdorff (vertices to surfaces, both ways), Chamfer in both
//! conventions (`chamfer_mean`, ours: the mean of the two area-weighted vertex-to-surface
//! means; `chamfer_sum`, the thesis': their sum) and the varifold distance at σ with the
//! kernels of `--config FILE` (default configuration without one).

use std::fmt;
use std::path::PathBuf;

use elastica::config::Config;
use elastica::eval::{Evaluation, evaluate};
use elastica::mesh::read_mesh;
use serde::Serialize;

use super::latent::EVAL_SIGMA;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The result (.ply or .obj).
    a: PathBuf,
    /// The reference, any connectivity.
    b: PathBuf,
    /// σ of the varifold distance (m).
    #[arg(long, default_value_t = EVAL_SIGMA)]
    sigma: f64,
    /// TOML configuration whose `[varifold]` kernels are used.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report {
    a: String,
    b: String,
    #[serde(flatten)]
    evaluation: Evaluation,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = &self.evaluation;
        writeln!(f, "{} against {}", self.a, self.b)?;
        writeln!(
            f,
            "hausdorff      {:.6}  (A→B {:.6}, B→A {:.6})",
            e.hausdorff, e.hausdorff_a_to_b, e.hausdorff_b_to_a
        )?;
        writeln!(
            f,
            "chamfer_mean   {:.6}  (A→B {:.6}, B→A {:.6})",
            e.chamfer_mean, e.chamfer_a_to_b, e.chamfer_b_to_a
        )?;
        writeln!(
            f,
            "chamfer_sum    {:.6}  (thesis convention)",
            e.chamfer_sum
        )?;
        writeln!(f, "varifold       {:.6e}  (sigma {})", e.varifold, e.sigma)
    }
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = match &args.config {
        Some(path) => Config::from_file(path)?,
        None => Config::default(),
    };
    if !(args.sigma.is_finite() && args.sigma > 0.0) {
        return Err(format!("--sigma {}: must be a finite number > 0", args.sigma).into());
    }
    let (a, b) = (read_mesh(&args.a)?, read_mesh(&args.b)?);
    let evaluation = evaluate(&a, &b, &config.varifold_params(args.sigma))?;
    output.emit(&Report {
        a: args.a.display().to_string(),
        b: args.b.display().to_string(),
        evaluation,
    })
}
