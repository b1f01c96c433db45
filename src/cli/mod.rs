//! Command-line front end: one file per subcommand, each turning its arguments into a report
//! that is printed as text, or with `--json` as one JSON object on the last line.

mod bench;
mod config;
mod demo;
mod encode;
mod energy;
mod eval;
mod extrapolate;
mod geodesic;
mod info;
mod inputs;
mod interpolate;
mod latent;
mod matching;
mod mean;
mod model;
mod resume;
mod retrieve;
mod run_output;
mod sample;
mod shoot;
mod transfer;
mod varifold;

use std::error::Error;
use std::fmt::Display;
use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use serde::Serialize;

/// Elastic shape analysis of triangulated surfaces.
#[derive(Parser)]
#[command(name = "elastica", version)]
struct Cli {
    /// Print the result as one JSON object on the last line.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Counts, area, bounding box, components, boundary loops, genus and degenerate faces.
    Info(info::Args),
    /// H2 path energy of registered frames, its six terms and its gradient norm.
    Energy(energy::Args),
    /// Varifold distance² of two meshes of any connectivity and its gradient norm.
    Varifold(varifold::Args),
    /// Registered H2 geodesic between two meshes of one connectivity.
    Geodesic(geodesic::Args),
    /// Unregistered matching of a source to a target of any connectivity.
    #[command(name = "match")]
    Match(matching::Args),
    /// Geodesic shooting from a mesh with an initial velocity.
    Shoot(shoot::Args),
    /// Karcher mean of meshes (registered, or unregistered via varifold end terms).
    Mean(mean::Args),
    /// A matching and a shooting on built-in shapes, no input files.
    Demo(demo::Args),
    /// The TOML configuration of the run commands.
    Config(config::Args),
    /// Self-benchmark: FMA peak, varifold pairs/s, truncation, H2 derivative cost ratios.
    Bench(bench::Args),
    /// Shape, pose or motion retrieval over a CSV manifest: distances and NN/FT/ST scores.
    Retrieve(retrieve::Args),
    /// Registers a scan of any connectivity in a deformation model.
    Encode(encode::Args),
    /// The latent geodesic between two meshes in a deformation model.
    Interpolate(interpolate::Args),
    /// Geodesic shooting in a deformation model from two frames.
    Extrapolate(extrapolate::Args),
    /// A motion's poses on another body's shape, through a deformation model.
    Transfer(transfer::Args),
    /// Hausdorff, Chamfer (both conventions) and varifold distances of two meshes.
    Eval(eval::Args),
    /// Deformation models (`model build`).
    #[command(subcommand)]
    Model(model::Command),
    /// Random bodies from a model: mixtures of training velocities shot from the template.
    Sample(sample::Args),
}

/// The result of a subcommand: nothing, or a message for stderr.
pub(crate) type CommandResult = Result<(), Box<dyn Error>>;

/// How a subcommand prints its report.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Output {
    json: bool,
}

impl Output {
    /// Prints `report` as text, or as one JSON line with `--json`.
    pub(crate) fn emit<R: Serialize + Display>(&self, report: &R) -> CommandResult {
        let mut stdout = std::io::stdout().lock();
        if self.json {
            writeln!(stdout, "{}", serde_json::to_string(report)?)?;
        } else {
            write!(stdout, "{report}")?;
        }
        stdout.flush()?;
        Ok(())
    }
}

/// Parses the arguments, runs the subcommand and turns an error into one line on stderr and a
/// failing exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let output = Output { json: cli.json };
    let result = match &cli.command {
        Command::Info(args) => info::run(args, output),
        Command::Energy(args) => energy::run(args, output),
        Command::Varifold(args) => varifold::run(args, output),
        Command::Geodesic(args) => geodesic::run(args, output),
        Command::Match(args) => matching::run(args, output),
        Command::Shoot(args) => shoot::run(args, output),
        Command::Mean(args) => mean::run(args, output),
        Command::Demo(args) => demo::run(args, output),
        Command::Config(args) => config::run(args, output),
        Command::Bench(args) => bench::run(args, output),
        Command::Retrieve(args) => retrieve::run(args, output),
        Command::Encode(args) => encode::run(args, output),
        Command::Interpolate(args) => interpolate::run(args, output),
        Command::Extrapolate(args) => extrapolate::run(args, output),
        Command::Transfer(args) => transfer::run(args, output),
        Command::Eval(args) => eval::run(args, output),
        Command::Model(command) => model::run(command, output),
        Command::Sample(args) => sample::run(args, output),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            let message = error.to_string().replace(['\n', '\r'], " ");
            eprintln!("elastica: error: {message}");
            ExitCode::FAILURE
        }
    }
}
