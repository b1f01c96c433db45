//! The configuration on the command line: `elastica config --print-defaults`, and the flags
//! every run command shares (`--config FILE.toml`, overrides, `--out` / `--resume`, `--quiet`).
//! Every command that reads a configuration (the run commands, `energy`, `varifold`) starts
//! from `--config FILE` (the defaults without one) and lets its flags override it.

use std::fmt;
use std::path::{Path, PathBuf};

use elastica::Error;
use elastica::config::{Config, ConfigError};
use elastica::energy::Discretization;
use elastica::energy::h2::H2Coefficients;
use elastica::memory::{Estimate, Limit};
use serde::Serialize;

use super::run_output::{Run, Start};
use super::{CommandResult, Output};

/// Name of the resolved configuration in a run's directory (read back by `--resume`).
pub(crate) const CONFIG_FILE: &str = "config.toml";

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Print the full default configuration as TOML.
    #[arg(long, required = true)]
    print_defaults: bool,
}

/// The default configuration: printed as TOML, or as JSON with `--json`.
#[derive(Serialize)]
#[serde(transparent)]
struct Defaults(Config);

impl fmt::Display for Defaults {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "# elastica configuration: every key with its default value."
        )?;
        write!(f, "{}", self.0.to_toml())
    }
}

pub(crate) fn run(_args: &Args, output: Output) -> CommandResult {
    output.emit(&Defaults(Config::default()))
}

/// Flags shared by the run commands. Flags override the configuration file.
#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// Output directory (created): frames, report.json, energy.svg, path.png.
    #[arg(long, value_name = "DIR", required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the interrupted run in DIR with its saved configuration (DIR/config.toml):
    /// completed stages are reused, the interrupted one restarts from DIR/checkpoint.json.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "config", "coeffs", "discretization", "solver"])]
    resume: Option<PathBuf>,
    /// TOML configuration (see `elastica config --print-defaults`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// H2 coefficients a0,a1,b1,c1,d1,a2.
    #[arg(long, allow_hyphen_values = true)]
    coeffs: Option<H2Coefficients>,
    /// standard, or reference (the published implementation's conventions).
    #[arg(long)]
    discretization: Option<Discretization>,
    /// Solver of every optimisation: lbfgs, lbfgsb, gd, newton-cg, argmin-lbfgs, argmin-cg, or
    /// newton (sparse Newton; registered geodesics only).
    #[arg(long)]
    solver: Option<String>,
    /// Replace an earlier run of the same command in --out (only the files it wrote).
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// No progress spinner.
    #[arg(long)]
    pub quiet: bool,
    /// Refuse a run whose estimated peak memory is above this many GB (10⁹ bytes; default:
    /// the memory available when the run starts).
    #[arg(long, value_name = "GB", value_parser = positive_gb, allow_hyphen_values = true)]
    memory_limit: Option<f64>,
}

impl RunArgs {
    /// Starts the run of `command` on `inputs` in `--out` (fresh, `--force` to replace an
    /// earlier one) or `--resume` ([`Run::start`]).
    ///
    /// `need` is the estimated peak memory of the solve ([`Estimate`]); with the picture of
    /// `[output]` added, it must stay under `--memory-limit`, checked before anything is
    /// written.
    pub(crate) fn start(
        &self,
        command: &str,
        inputs: &[&Path],
        config: Config,
        need: Estimate,
    ) -> Result<Run, Error> {
        let o = &config.output;
        let need = match o.render {
            // the frames and one panel for a target
            true => need.picture(o.max_frames + 1, o.panel_width, o.panel_height),
            false => need,
        };
        let limit = self
            .memory_limit
            .map_or_else(Limit::available, Limit::given);
        need.check(&limit)?;
        let (dir, start) = match (&self.resume, &self.out) {
            (Some(dir), _) => (dir, Start::Resume),
            (None, Some(dir)) => (dir, Start::Fresh { force: self.force }),
            (None, None) => unreachable!("clap requires --out or --resume"),
        };
        Run::start(dir, start, command, inputs, config, self.quiet)
    }

    /// The configuration: the resumed run's, or the file's (default without one) with the
    /// flags and then the command's own overrides `apply` applied; validated.
    pub(crate) fn resolve(
        &self,
        apply: impl FnOnce(&mut Config),
    ) -> Result<Config, Box<dyn std::error::Error>> {
        let file = match (&self.resume, &self.config) {
            (Some(dir), _) => Some(dir.join(CONFIG_FILE)),
            (None, path) => path.clone(),
        };
        let mut config = with_h2_flags(file.as_deref(), self.coeffs, self.discretization)?;
        if let Some(solver) = &self.solver {
            config.set_solver(solver);
        }
        apply(&mut config);
        config.validate()?;
        Ok(config)
    }
}

/// A finite positive number of gigabytes.
fn positive_gb(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(gb) if gb.is_finite() && gb > 0.0 => Ok(gb),
        _ => Err(format!("{text:?} is not a positive number of gigabytes")),
    }
}

/// The configuration of `file` (validated; the default without one) with the H2 flags
/// `--coeffs` and `--discretization` applied (not validated: the caller does).
pub(crate) fn with_h2_flags(
    file: Option<&Path>,
    coeffs: Option<H2Coefficients>,
    discretization: Option<Discretization>,
) -> Result<Config, ConfigError> {
    let mut config = match file {
        Some(path) => Config::from_file(path)?,
        None => Config::default(),
    };
    if let Some(coeffs) = coeffs {
        config.h2 = coeffs;
    }
    if let Some(discretization) = discretization {
        config.discretization = discretization;
    }
    Ok(config)
}
