//! `elastica model build --shapes … --motions … --out MODEL`: a deformation model
//! ([`elastica::model::build`]) from registered grid shapes and motion sequences of one
//! connectivity. Writes the model folder (`model.json`, `template.ply`, `basis.npy`,
//! `codes.npy`), `variance.png` (unexplained variance against the number of components, pose
//! and shape) and `report.json` last.
//!
//! Also the output-folder check the model commands share ([`prepare_out`]): `--out` refuses a
//! non-empty folder that is not a folder of the same command, `--force` replaces such a folder
//! by deleting only the files its `report.json` lists; every file is written through
//! [`elastica::atomic::write_whole`].

use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use elastica::error::Error;
use elastica::model::build::{BuildConfig, BuildRecord, ExplainedVariance, TrainingSet, build};
use elastica::model::io::{BASIS_NPY, CODES_NPY, MODEL_JSON, TEMPLATE_PLY};
use elastica::render::canvas::Canvas;
use serde::Serialize;

use super::resume::io;
use super::{CommandResult, Output};
use elastica::atomic::write_whole;

/// The `model` subcommands.
#[derive(clap::Subcommand)]
pub(crate) enum Args {
    /// Builds a model from registered meshes of one connectivity: template, pose and shape
    /// bases by area-weighted PCA, training codes.
    Build(BuildArgs),
}

#[derive(clap::Args)]
pub(crate) struct BuildArgs {
    /// Grid shapes: mesh files, or folders whose .ply/.obj files are all read (Anny names
    /// sSS_pPP give subject and pose labels).
    #[arg(long, num_args = 1.., value_name = "FILE|DIR", required_unless_present = "motions")]
    shapes: Vec<PathBuf>,
    /// Motion sequences: one folder per sequence, frames in file-name order (a folder
    /// <class>_sSS gives the subject).
    #[arg(long, num_args = 1.., value_name = "DIR")]
    motions: Vec<PathBuf>,
    /// The model folder to write.
    #[arg(long, value_name = "MODEL")]
    out: PathBuf,
    /// Pose whose subject mean is the template (default p01 if present, else the first).
    #[arg(long, value_name = "POSE")]
    template_pose: Option<String>,
    /// Frame offset of the motion increments m(t+tau) - m(t).
    #[arg(long, default_value_t = BuildConfig::default().tau)]
    tau: usize,
    /// Fraction of the variance the kept components explain, per part.
    #[arg(long, default_value_t = BuildConfig::default().variance)]
    variance: f64,
    /// Number of pose columns (overrides --variance).
    #[arg(long)]
    pose_dims: Option<usize>,
    /// Number of shape columns (overrides --variance).
    #[arg(long)]
    shape_dims: Option<usize>,
    /// Cap on the pose columns chosen by --variance.
    #[arg(long, default_value_t = BuildConfig::default().max_pose_dims)]
    max_pose_dims: usize,
    /// Cap on the shape columns chosen by --variance.
    #[arg(long, default_value_t = BuildConfig::default().max_shape_dims)]
    max_shape_dims: usize,
    /// Leave a subject out (its grid shapes and sequences); repeatable.
    #[arg(long = "exclude-subject", value_name = "SUBJECT")]
    exclude_subjects: Vec<String>,
    /// Leave a sequence out, by folder name; repeatable.
    #[arg(long = "exclude-sequence", value_name = "SEQUENCE")]
    exclude_sequences: Vec<String>,
    /// Replace an earlier `model build` in --out.
    #[arg(long)]
    force: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    quiet: bool,
}

pub(crate) fn run(command: &Args, output: Output) -> CommandResult {
    match command {
        Args::Build(args) => run_build(args, output),
    }
}

/// The name `report.json` records, that [`prepare_out`] recognises.
const BUILD_COMMAND: &str = "model build";
const VARIANCE_PNG: &str = "variance.png";
const REPORT_JSON: &str = "report.json";

/// Inputs of a build, counted.
#[derive(Serialize)]
struct Inputs {
    shapes: usize,
    sequences: usize,
    frames: usize,
    n_vertices: usize,
    n_faces: usize,
}

/// Wall times, in seconds.
#[derive(Serialize)]
struct BuildSeconds {
    read: f64,
    build: f64,
    write: f64,
    total: f64,
}

/// `report.json` of `model build`, and what `--json` prints.
#[derive(Serialize)]
struct BuildReport {
    command: &'static str,
    argv: Vec<String>,
    out: PathBuf,
    inputs: Inputs,
    n_pose: usize,
    n_shape: usize,
    training: usize,
    #[serde(flatten)]
    record: BuildRecord,
    seconds: BuildSeconds,
    files: Vec<String>,
}

/// `part: kept of available components explain x % (samples)` and the first cumulative values.
fn part_line(f: &mut fmt::Formatter<'_>, name: &str, part: &ExplainedVariance) -> fmt::Result {
    write!(
        f,
        "  {name}: {} samples, {} of {} components kept, explaining {:.3} % of the variance",
        part.samples,
        part.kept,
        part.variances.len(),
        100.0 * part.explained
    )?;
    let cumulative = part.cumulative();
    if !cumulative.is_empty() {
        let first: Vec<String> = cumulative
            .iter()
            .take(8)
            .map(|c| format!("{:.1}", 100.0 * c))
            .collect();
        write!(f, "; cumulative % of the first: {}", first.join(", "))?;
    }
    writeln!(f)
}

impl fmt::Display for BuildReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let i = &self.inputs;
        writeln!(
            f,
            "  read {} shapes and {} sequences ({} frames), {} vertices, in {:.2} s",
            i.shapes, i.sequences, i.frames, i.n_vertices, self.seconds.read
        )?;
        writeln!(
            f,
            "  template: mean of {} meshes{}",
            self.record.template_members,
            self.record
                .template_pose
                .as_ref()
                .map(|p| format!(" in pose {p}"))
                .unwrap_or_default()
        )?;
        part_line(f, "pose", &self.record.pose)?;
        part_line(f, "shape", &self.record.shape)?;
        writeln!(
            f,
            "  model: {} pose + {} shape columns, {} training codes; built in {:.2} s, {:.2} s in all",
            self.n_pose, self.n_shape, self.training, self.seconds.build, self.seconds.total
        )?;
        writeln!(
            f,
            "  wrote {} files to {}",
            self.files.len(),
            self.out.display()
        )
    }
}

fn run_build(args: &BuildArgs, output: Output) -> CommandResult {
    let started = Instant::now();
    let config = BuildConfig {
        template_pose: args.template_pose.clone(),
        tau: args.tau,
        variance: args.variance,
        pose_dims: args.pose_dims,
        shape_dims: args.shape_dims,
        max_pose_dims: args.max_pose_dims,
        max_shape_dims: args.max_shape_dims,
        exclude_subjects: args.exclude_subjects.clone(),
        exclude_sequences: args.exclude_sequences.clone(),
    };
    config.validate()?;
    check_out(&args.out, BUILD_COMMAND, args.force)?;
    let progress = |message: String| {
        if !args.quiet {
            eprintln!("model build: {message}");
        }
    };
    let set = TrainingSet::load(&args.shapes, &args.motions)?;
    let read = started.elapsed().as_secs_f64();
    let frames = set.sequences.iter().map(|s| s.frames.len()).sum::<usize>();
    progress(format!(
        "read {} meshes in {read:.2} s",
        set.shapes.len() + frames
    ));
    let model = build(&set, &config)?;
    let built = started.elapsed().as_secs_f64();
    progress(format!("built in {:.2} s", built - read));
    prepare_out(&args.out, BUILD_COMMAND, args.force)?;
    model.write(&args.out)?;
    let mut files: Vec<String> = [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY]
        .map(String::from)
        .into();
    let record = model.build.clone().ok_or("the build recorded nothing")?;
    let png = args.out.join(VARIANCE_PNG);
    write_whole(&png, |tmp| variance_png(&record, tmp))?;
    files.push(VARIANCE_PNG.into());
    files.push(REPORT_JSON.into());
    let report = BuildReport {
        command: BUILD_COMMAND,
        argv: std::env::args().collect(),
        out: args.out.clone(),
        inputs: Inputs {
            shapes: set.shapes.len(),
            sequences: set.sequences.len(),
            frames,
            n_vertices: set.n_vertices,
            n_faces: set.faces.len(),
        },
        n_pose: model.n_pose,
        n_shape: model.n_shape,
        training: model.training.len(),
        record,
        seconds: BuildSeconds {
            read,
            build: built - read,
            write: started.elapsed().as_secs_f64() - built,
            total: started.elapsed().as_secs_f64(),
        },
        files,
    };
    write_report(&args.out, &report)?;
    output.emit(&report)
}

/// Writes `report` as pretty JSON to `dir/report.json` through a temporary file.
pub(crate) fn write_report(dir: &Path, report: &impl Serialize) -> Result<(), Error> {
    let path = dir.join(REPORT_JSON);
    let text = serde_json::to_string_pretty(report).map_err(|source| Error::Json {
        context: path.display().to_string(),
        source,
    })?;
    write_whole(&path, |tmp| {
        std::fs::write(tmp, &text).map_err(|e| io(tmp, e))
    })
}

/// Checks that `dir` may receive a run of `command`: it does not exist, or is empty, or holds
/// an earlier run of `command` (its `report.json` says so) and `force` is set. Returns that
/// earlier report, if any.
pub(crate) fn check_out(
    dir: &Path,
    command: &str,
    force: bool,
) -> Result<Option<serde_json::Value>, Error> {
    let refuse = |message: String| Error::BadParameter {
        name: "--out".into(),
        message: format!("{}: {message}", dir.display()),
    };
    if !dir.exists() {
        return Ok(None);
    }
    if !dir.is_dir() {
        return Err(refuse("not a folder".into()));
    }
    let mut entries = std::fs::read_dir(dir).map_err(|e| io(dir, e))?;
    if entries.next().is_none() {
        return Ok(None);
    }
    let report: Option<serde_json::Value> = std::fs::read_to_string(dir.join(REPORT_JSON))
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok());
    match report {
        Some(r) if r["command"].as_str() == Some(command) => {
            if force {
                Ok(Some(r))
            } else {
                Err(refuse(format!(
                    "holds an earlier `{command}`; pass --force to replace it"
                )))
            }
        }
        _ => Err(refuse(format!(
            "not empty and not the folder of an earlier `{command}` (no {REPORT_JSON} of it); choose another folder"
        ))),
    }
}

/// Makes `dir` ready for a run of `command` after [`check_out`]: creates it, or deletes the
/// files the earlier run listed in its `report.json` and that report (nothing else).
pub(crate) fn prepare_out(dir: &Path, command: &str, force: bool) -> Result<(), Error> {
    let Some(report) = check_out(dir, command, force)? else {
        return std::fs::create_dir_all(dir).map_err(|e| io(dir, e));
    };
    let report_path = dir.join(REPORT_JSON);
    let listed = report["files"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| f.as_str());
    for name in listed {
        let relative = Path::new(name);
        let plain = relative
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)));
        let path = dir.join(relative);
        if plain && name != REPORT_JSON && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| io(&path, e))?;
        }
    }
    std::fs::remove_file(&report_path).map_err(|e| io(&report_path, e))
}

const BLACK: [u8; 3] = [0, 0, 0];
const GREY: [u8; 3] = [190, 190, 190];
const POSE_COLOUR: [u8; 3] = [31, 119, 180];
const SHAPE_COLOUR: [u8; 3] = [214, 39, 40];

/// Lowest decade of the plot's y axis: unexplained fractions below it are drawn at it.
const FLOOR_DECADE: i32 = -8;

/// `variance.png`: the unexplained variance fraction `1 − Σ_{j<k} v_j / Σ_j v_j` against the
/// number of components `k` (log y axis, one curve per part), the `--variance` level dashed,
/// and a marker at each part's kept count.
fn variance_png(record: &BuildRecord, path: &Path) -> Result<(), Error> {
    let (width, height) = (760i64, 420i64);
    let (left, right, top, bottom) = (72.0, width as f64 - 24.0, 40.0, height as f64 - 48.0);
    let mut canvas = Canvas::new(width as usize, height as usize);
    let parts = [
        ("pose", &record.pose, POSE_COLOUR),
        ("shape", &record.shape, SHAPE_COLOUR),
    ];
    let max_k = parts
        .iter()
        .map(|p| p.1.variances.len())
        .max()
        .unwrap_or(0)
        .max(1) as f64;
    let x_of = |k: f64| left + (right - left) * k / max_k;
    let y_of = |fraction: f64| {
        let decade = fraction.max(10f64.powi(FLOOR_DECADE)).log10().min(0.0);
        top + (bottom - top) * decade / FLOOR_DECADE as f64
    };
    for d in FLOOR_DECADE..=0 {
        let y = y_of(10f64.powi(d));
        canvas.line((left, y), (right, y), [235, 235, 235]);
        canvas.text(8, y as i64 - 4, &format!("1e{d}"), BLACK);
    }
    let level = 1.0 - record.config.variance;
    if level > 0.0 {
        let y = y_of(level);
        let mut x = left;
        while x < right {
            canvas.line((x, y), ((x + 6.0).min(right), y), GREY);
            x += 12.0;
        }
    }
    canvas.line((left, top), (left, bottom), BLACK);
    canvas.line((left, bottom), (right, bottom), BLACK);
    for k in [0.0, max_k / 2.0, max_k] {
        let label = format!("{}", k.round());
        canvas.text(
            x_of(k) as i64 - 4 * label.len() as i64,
            bottom as i64 + 8,
            &label,
            BLACK,
        );
    }
    canvas.text(
        left as i64,
        12,
        "unexplained variance fraction vs number of components",
        BLACK,
    );
    canvas.text(
        (left + right) as i64 / 2 - 40,
        height - 20,
        "components",
        BLACK,
    );
    for (n, (name, part, colour)) in parts.iter().enumerate() {
        let mut previous = (x_of(0.0), y_of(1.0));
        for (k, c) in part.cumulative().iter().enumerate() {
            let point = (x_of(k as f64 + 1.0), y_of(1.0 - c));
            canvas.line(previous, point, *colour);
            previous = point;
        }
        if part.kept > 0 {
            let c = part.cumulative()[part.kept - 1];
            let (x, y) = (x_of(part.kept as f64), y_of(1.0 - c));
            canvas.rect(x as i64 - 4, y as i64 - 4, 9, 9, *colour);
        }
        let y = top as i64 + 8 + 16 * n as i64;
        canvas.rect(right as i64 - 200, y, 10, 10, *colour);
        canvas.text(
            right as i64 - 184,
            y + 1,
            &format!("{name}: {} kept", part.kept),
            BLACK,
        );
    }
    canvas.write(path)
}
