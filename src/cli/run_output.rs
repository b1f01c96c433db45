//! A run's output directory, shared by the commands that solve (`geodesic`, `match`, `shoot`,
//! `mean`, `demo`): it holds the resolved `config.toml` and the resumable stage results while
//! solving, and at the end the frames (binary PLY), `report.json`, `energy.svg` (objective per
//! iteration, all stages) and `path.png` (the frames side by side).

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use elastica::Error;
use elastica::config::Config;
use elastica::energy::h2::H2Terms;
use elastica::mesh::io::{PlyEncoding, ply};
use elastica::mesh::{Mesh, MeshPath, write_mesh};
use elastica::problem::interrupt;
use elastica::problem::solve::{Checkpoint, Fidelity, SolveContext, StageCount, StageReport};
use elastica::render::{RenderOptions, Series, energy_svg, render_path_png};
use serde::Serialize;

use super::config::CONFIG_FILE;
use super::out_dir::{self, Marker};
use super::resume::{ResumeLog, StageFiles, io};
use elastica::atomic::{write_bytes_whole, write_whole};

/// A path to write as `frame_000.ply`, … into `DIR/subdir` (`""`: the run directory itself).
pub(crate) struct OutputPath {
    pub subdir: String,
    pub path: MeshPath,
}

/// What a command computed, to be written by [`Run::finish`].
pub(crate) struct RunResult {
    pub paths: Vec<OutputPath>,
    /// Single meshes written as `DIR/<name>` (e.g. `mean.ply`).
    pub meshes: Vec<(String, Mesh)>,
    /// Arrays written as `DIR/<name>` (`.npy`, `f8`): name, shape, values in C order.
    pub arrays: Vec<(String, Vec<usize>, Vec<f64>)>,
    /// What `path.png` shows, left to right, with the panels' captions.
    pub panels: Vec<(String, Mesh)>,
    pub reports: Vec<StageReport>,
    /// H2 energy terms of the result (summed over its paths), as the problem computed them;
    /// `None` where the result is not a path of the H2 metric.
    pub energy_terms: Option<H2Terms>,
    pub fidelity: Option<Fidelity>,
    /// Command-specific entries of `report.json`.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// Captions of the `n` frames of a path: `source`, then `t = k/(n−1)` (`t = 0.50`).
pub(crate) fn time_labels(n: usize) -> Vec<String> {
    (0..n)
        .map(|k| match k {
            0 => "source".to_string(),
            _ => format!("t = {:.2}", k as f64 / (n - 1) as f64),
        })
        .collect()
}

impl RunResult {
    /// The result of a solve that produced one path, written into the run directory itself and
    /// shown as it is.
    pub(crate) fn path(
        path: MeshPath,
        reports: Vec<StageReport>,
        energy_terms: Option<H2Terms>,
    ) -> Self {
        RunResult {
            energy_terms,
            panels: time_labels(path.n_frames())
                .into_iter()
                .zip(path.meshes())
                .collect(),
            paths: vec![OutputPath {
                subdir: String::new(),
                path,
            }],
            meshes: Vec::new(),
            arrays: Vec::new(),
            reports,
            fidelity: None,
            extra: serde_json::Map::new(),
        }
    }
}

/// Sums over the stages, and the result's energy and fidelity.
#[derive(Clone, Debug, Serialize)]
pub(crate) struct Totals {
    pub stages: usize,
    /// Wall time of this invocation (replayed stages cost nothing).
    pub seconds: f64,
    pub iterations: usize,
    pub evaluations: usize,
    /// Final objective of the last stage.
    pub objective: f64,
    /// H2 energy of the result and its six terms (null where not computed).
    pub energy: Option<f64>,
    pub energy_terms: Option<H2Terms>,
    pub fidelity: Option<Fidelity>,
}

/// `report.json`.
#[derive(Serialize)]
struct Report<'a> {
    command: Vec<String>,
    totals: &'a Totals,
    stages: &'a [StageReport],
    resume: ResumeLog,
    /// Files written, relative to the run directory.
    files: &'a [String],
    #[serde(flatten)]
    extra: &'a serde_json::Map<String, serde_json::Value>,
    config: &'a Config,
}

/// What a run command prints: one line per stage and the totals (`--json`: one object).
#[derive(Clone, Debug, Serialize)]
pub(crate) struct RunSummary {
    pub out: PathBuf,
    pub totals: Totals,
    pub files: Vec<String>,
    #[serde(skip)]
    pub stages: Vec<StageReport>,
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for s in &self.stages {
            writeln!(
                f,
                "  {}: {} after {} iterations ({} evaluations), objective {:.6e}, {:.2} s",
                s.stage, s.stop_reason, s.iterations, s.evaluations, s.objective, s.seconds
            )?;
        }
        let t = &self.totals;
        write!(
            f,
            "  total: {} stages, {} iterations, {} evaluations, {:.2} s",
            t.stages, t.iterations, t.evaluations, t.seconds
        )?;
        if let Some(energy) = t.energy {
            write!(f, "; H2 energy {energy:.6e}")?;
        }
        if let Some(fid) = &t.fidelity {
            write!(
                f,
                "; fidelity (sigma {:.4}) {:.4e} -> ",
                fid.sigma, fid.initial
            )?;
            if fid.r#final == 0.0 {
                write!(f, "0 (exact)")?;
            } else {
                write!(
                    f,
                    "{:.4e} ({:.3} % of the initial)",
                    fid.r#final,
                    100.0 * fid.relative
                )?;
            }
        }
        writeln!(f)?;
        writeln!(
            f,
            "  wrote {} files to {}",
            self.files.len(),
            self.out.display()
        )
    }
}

/// A run in progress: its directory, resolved configuration and stage store.
pub(crate) struct Run {
    dir: PathBuf,
    config: Config,
    marker: Marker,
    store: Arc<StageFiles>,
    /// One count for every solve of the run (`stage i/n` in the progress).
    stages: Arc<StageCount>,
    quiet: bool,
    started: Instant,
}

/// How a run takes its folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Start {
    /// A new run: the folder must be new or empty, or (with `force`) hold a run of the same
    /// command, which is replaced.
    Fresh { force: bool },
    /// `--resume`: the folder holds an interrupted run of the same command on the same inputs.
    Resume,
}

impl Run {
    /// Takes `dir` for a run of `command` that reads `inputs` under the rules of
    /// [`super::out_dir`]: a fresh run writes `config.toml` and `run.json` there, a resumed one
    /// checks them and reuses its stage results.
    pub(crate) fn start(
        dir: &Path,
        start: Start,
        command: &str,
        inputs: &[&Path],
        config: Config,
        quiet: bool,
    ) -> Result<Self, Error> {
        let marker = match start {
            Start::Resume => out_dir::check_resume(dir, command, inputs)?,
            Start::Fresh { force } => {
                out_dir::claim(dir, command, force, inputs)?;
                let text = config.to_toml();
                write_bytes_whole(&dir.join(CONFIG_FILE), text.as_bytes())?;
                let marker = Marker::new(command, inputs, &text)?;
                marker.write(dir)?;
                marker
            }
        };
        let resume = start == Start::Resume;
        let store = StageFiles::new(dir, dir.join("checkpoint.json"), resume)?;
        // from here on the first Ctrl-C stops the running stage and keeps its checkpoint
        interrupt::install()?;
        Ok(Run {
            dir: dir.to_path_buf(),
            config,
            marker,
            store: Arc::new(store),
            stages: Arc::default(),
            quiet,
            started: Instant::now(),
        })
    }

    pub(crate) fn config(&self) -> &Config {
        &self.config
    }

    /// Progress (unless quiet), checkpoints and the stage store of this run.
    pub(crate) fn context(&self) -> SolveContext {
        let every = self.config.output.checkpoint_every;
        SolveContext {
            progress: !self.quiet,
            checkpoint: (every > 0).then(|| Checkpoint {
                path: self.dir.join("checkpoint.json"),
                every,
            }),
            store: Some(self.store.clone()),
            stages: self.stages.clone(),
        }
    }

    /// Writes the result's files and `report.json`; returns the summary to print.
    /// A result with a non-finite coordinate or energy is refused before anything is written.
    pub(crate) fn finish(self, result: RunResult) -> Result<RunSummary, Error> {
        check_finite(&result)?;
        let mut files = Vec::new();
        for output in &result.paths {
            let dir = self.dir.join(&output.subdir);
            std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
            for (s, frame) in output.path.meshes().iter().enumerate() {
                let path = dir.join(format!("frame_{s:03}.ply"));
                write_whole(&path, |tmp| {
                    ply::write(tmp, frame, PlyEncoding::BinaryLittleEndian)
                })?;
                files.push(self.relative(&path));
            }
        }
        for (name, m) in &result.meshes {
            let path = self.dir.join(name);
            write_whole(&path, |tmp| write_mesh(tmp, m))?;
            files.push(self.relative(&path));
        }
        for (name, shape, values) in &result.arrays {
            let path = self.dir.join(name);
            write_whole(&path, |tmp| elastica::npy::write_f8(tmp, shape, values))?;
            files.push(self.relative(&path));
        }
        let series: Vec<Series> = result
            .reports
            .iter()
            .map(|r| Series {
                label: r.stage.clone(),
                values: r.history.clone(),
            })
            .collect();
        if series.iter().any(|s| !s.values.is_empty()) {
            let svg = self.dir.join("energy.svg");
            write_whole(&svg, |tmp| {
                energy_svg(&series, tmp, "objective per iteration")
            })?;
            files.push(self.relative(&svg));
        }
        let output = &self.config.output;
        if output.render && !result.panels.is_empty() {
            let png = self.dir.join("path.png");
            let (labels, meshes): (Vec<String>, Vec<&Mesh>) =
                result.panels.iter().map(|(l, m)| (l.clone(), m)).unzip();
            let options = RenderOptions {
                panel_width: output.panel_width,
                panel_height: output.panel_height,
                max_frames: Some(output.max_frames),
                labels,
                ..RenderOptions::default()
            };
            write_whole(&png, |tmp| render_path_png(&meshes, tmp, &options))?;
            files.push(self.relative(&png));
        }
        files.push("report.json".into());
        let reports = &result.reports;
        let totals = Totals {
            stages: reports.len(),
            seconds: self.started.elapsed().as_secs_f64(),
            iterations: reports.iter().map(|r| r.iterations).sum(),
            evaluations: reports.iter().map(|r| r.evaluations).sum(),
            objective: reports.last().map_or(f64::NAN, |r| r.objective),
            energy: result.energy_terms.map(|t| t.total()),
            energy_terms: result.energy_terms,
            fidelity: result.fidelity,
        };
        let report = Report {
            command: std::env::args().collect(),
            totals: &totals,
            stages: reports,
            resume: self.store.log(),
            files: &files,
            extra: &result.extra,
            config: &self.config,
        };
        let path = self.dir.join("report.json");
        let text = serde_json::to_string_pretty(&report).map_err(|source| Error::Json {
            context: path.display().to_string(),
            source,
        })?;
        // run.json lists the files, then report.json marks the run complete
        let mut marker = self.marker.clone();
        marker.files = files.clone();
        marker.write(&self.dir)?;
        write_bytes_whole(&path, text.as_bytes())?;
        Ok(RunSummary {
            out: self.dir,
            totals,
            files,
            stages: result.reports,
        })
    }

    fn relative(&self, path: &Path) -> String {
        path.strip_prefix(&self.dir)
            .unwrap_or(path)
            .display()
            .to_string()
    }
}

/// The first non-finite coordinate of the result's frames and meshes, or a non-finite energy,
/// as an error naming it and the last stage's stop reason.
fn check_finite(result: &RunResult) -> Result<(), Error> {
    let frames = result.paths.iter().flat_map(|output| {
        let subdir = &output.subdir;
        output.path.frames.iter().enumerate().map(move |(s, q)| {
            let name = if subdir.is_empty() {
                format!("frame {s}")
            } else {
                format!("{subdir}/frame {s}")
            };
            (name, q.as_slice())
        })
    });
    let meshes = result
        .meshes
        .iter()
        .map(|(name, mesh)| (name.clone(), mesh.vertices.as_flattened()));
    let last = result.reports.last().map_or(String::new(), |r| {
        format!(" (last stage {:?}: {})", r.stage, r.stop_reason)
    });
    for (name, q) in frames.chain(meshes) {
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return Err(Error::BadParameter {
                name: "result".into(),
                message: format!(
                    "{name}: vertex {} is not finite, nothing written{last}",
                    i / 3
                ),
            });
        }
    }
    match result.energy_terms.map(|t| t.total()) {
        Some(e) if !e.is_finite() => Err(Error::BadParameter {
            name: "result".into(),
            message: format!("its H2 energy is {e}, nothing written{last}"),
        }),
        _ => Ok(()),
    }
}
