//! Command-line front end: one file per subcommand, each turning its arguments into a report
//! that is printed as text, or with `--json` as one JSON object on the last line.

mod inputs;
mod latent;
mod out_dir;
mod resume;
mod run_output;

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

/// The subcommands: each line declares the module (its file), the variant and, through the
/// doc comment, the help line; the module provides `Args` and `run(&Args, Output)`.
macro_rules! commands {
    ($($(#[$meta:meta])* $variant:ident => $module:ident,)*) => {
        $(mod $module;)*

        #[derive(Subcommand)]
        enum Command {
            $($(#[$meta])* $variant($module::Args),)*
        }

        fn dispatch(command: &Command, output: Output) -> CommandResult {
            match command {
                $(Command::$variant(args) => $module::run(args, output),)*
            }
        }
    };
}

commands! {
    /// Counts, area, bounding box, components, boundary loops, genus and degenerate faces.
    Info => info,
    /// H2 path energy of registered frames, its six terms and its gradient norm.
    Energy => energy,
    /// Varifold distance² of two meshes of any connectivity and its gradient norm.
    Varifold => varifold,
    /// Registered H2 geodesic between two meshes of one connectivity.
    Geodesic => geodesic,
    /// Unregistered matching of a source to a target of any connectivity.
    #[command(name = "match")]
    Match => matching,
    /// Geodesic shooting from a mesh with an initial velocity.
    Shoot => shoot,
    /// Karcher mean of meshes (registered, or unregistered via varifold end terms).
    Mean => mean,
    /// A matching and a shooting on built-in shapes, no input files.
    Demo => demo,
    /// The TOML configuration of the run commands.
    Config => config,
    /// Self-benchmark: FMA peak, varifold pairs/s, truncation, H2 derivative cost ratios.
    Bench => bench,
    /// Shape, pose or motion retrieval over a CSV manifest: distances and NN/FT/ST scores.
    Retrieve => retrieve,
    /// Registers a scan of any connectivity in a deformation model.
    Encode => encode,
    /// The latent geodesic between two meshes in a deformation model.
    Interpolate => interpolate,
    /// Geodesic shooting in a deformation model from two frames.
    Extrapolate => extrapolate,
    /// A motion's poses on another body's shape, through a deformation model.
    Transfer => transfer,
    /// Hausdorff, Chamfer (both conventions) and varifold distances of two meshes.
    Eval => eval,
    /// Deformation models (`model build`).
    #[command(subcommand)]
    Model => model,
    /// Random bodies from a model: mixtures of training velocities shot from the template.
    Sample => sample,
}

/// Refuses a result that is not a finite number: `what` names it; the message says which of the
/// usual causes applies to `coordinates` (the inputs' positions) and the kernel scale `sigma`
/// (when there is one): coordinates that overflow squared distances, a σ whose square
/// underflows, or values beyond the f32 range.
pub(crate) fn require_finite(
    what: &str,
    values: &[f64],
    coordinates: &[&[[f64; 3]]],
    sigma: Option<f64>,
    f32: bool,
) -> Result<(), Box<dyn Error>> {
    if values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    let largest = coordinates
        .iter()
        .flat_map(|c| c.iter().flatten())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let cause = if !largest.is_finite() || largest > 1e150 {
        format!("coordinates up to {largest:e} overflow squared distances in f64")
    } else if sigma.is_some_and(|s| s * s < f64::MIN_POSITIVE || !(s * s).is_finite()) {
        format!(
            "sigma {:e} squared is outside the f64 range",
            sigma.unwrap_or(0.0)
        )
    } else if f32 && largest > 1e18 {
        format!("coordinates up to {largest:e} overflow f32 (--precision f64 avoids it)")
    } else {
        "an intermediate value overflowed".into()
    };
    Err(format!("{what} is not finite: {cause}").into())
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
    let result = dispatch(&cli.command, output);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            let message = error.to_string().replace(['\n', '\r'], " ");
            eprintln!("elastica: error: {message}");
            match error.downcast_ref::<elastica::Error>() {
                Some(elastica::Error::Interrupted { .. }) => {
                    let args: Vec<String> = std::env::args().collect();
                    eprintln!("elastica: resume with: {}", resume_command(&args));
                    ExitCode::from(130)
                }
                _ => ExitCode::FAILURE,
            }
        }
    }
}

/// The command line that continues the interrupted run of `args` (the program's arguments):
/// the same, with `--out DIR` as `--resume DIR` and without the flags `--resume` takes from the
/// run folder (`--config`, `--coeffs`, `--discretization`, `--solver`, `--force`).
fn resume_command(args: &[String]) -> String {
    const DROPPED: [&str; 4] = ["--config", "--coeffs", "--discretization", "--solver"];
    let mut out = Vec::new();
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        let (flag, inline) = match arg.split_once('=') {
            Some((flag, value)) if flag.starts_with("--") => (flag, Some(value.to_string())),
            _ => (arg.as_str(), None),
        };
        let mut value = || inline.clone().or_else(|| args.next().cloned());
        match flag {
            "--out" => out.extend(["--resume".to_string(), value().unwrap_or_default()]),
            "--force" => {}
            f if DROPPED.contains(&f) => drop(value()),
            _ => out.push(arg.clone()),
        }
    }
    out.iter()
        .map(|a| shell_word(a))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `word` quoted for a POSIX shell where it needs it.
fn shell_word(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c);
    match !word.is_empty() && word.chars().all(plain) {
        true => word.to_string(),
        false => format!("'{}'", word.replace('\'', "'\\''")),
    }
}

#[cfg(test)]
mod tests {
    use super::resume_command;

    #[test]
    fn the_resume_command_replaces_out_and_drops_what_the_folder_holds() {
        let args: Vec<String> = [
            "elastica",
            "geodesic",
            "a b.ply",
            "c.ply",
            "--out=run",
            "--config",
            "x.toml",
            "--force",
            "--solver",
            "newton",
            "--quiet",
        ]
        .map(String::from)
        .to_vec();
        assert_eq!(
            resume_command(&args),
            "elastica geodesic 'a b.ply' c.ply --resume run --quiet"
        );
        let again: Vec<String> = ["elastica", "match", "s.ply", "t.ply", "--resume", "it's"]
            .map(String::from)
            .to_vec();
        assert_eq!(
            resume_command(&again),
            "elastica match s.ply t.ply --resume 'it'\\''s'"
        );
    }
}
