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
use elastica::energy::h2::{H2Terms, h2_path_energy};
use elastica::mesh::io::PlyEncoding;
use elastica::mesh::vec3::Vec3;
use elastica::mesh::{Mesh, MeshSequence, write_mesh};
use elastica::problem::path::Frames;
use elastica::problem::solve::{Checkpoint, SolveContext, StageReport};
use elastica::render::{RenderOptions, Series, energy_svg, render_path_png};
use serde::Serialize;

use super::config::CONFIG_FILE;
use super::resume::{ResumeLog, StageFiles, io};

/// One path of frames to write as `frame_000.ply`, … into `DIR/subdir`.
pub(crate) struct PathFrames {
    /// `""` for the run directory itself.
    pub subdir: String,
    pub faces: Vec<[u32; 3]>,
    pub frames: Frames,
}

impl PathFrames {
    /// The frames as meshes (for `path.png`).
    pub(crate) fn meshes(&self) -> Vec<Mesh> {
        self.frames.iter().map(|q| mesh(&self.faces, q)).collect()
    }

    /// The H2 energy of the path and its six terms.
    pub(crate) fn energy_terms(&self, config: &Config) -> Result<H2Terms, Error> {
        let frames: Vec<&[f64]> = self.frames.iter().map(Vec::as_slice).collect();
        Ok(h2_path_energy(&frames, &self.faces, config.h2, config.discretization)?.terms)
    }
}

/// A mesh with `faces` and flat positions `q`.
pub(crate) fn mesh(faces: &[[u32; 3]], q: &[f64]) -> Mesh {
    Mesh {
        vertices: vertices(q),
        faces: faces.to_vec(),
    }
}

fn vertices(q: &[f64]) -> Vec<Vec3> {
    q.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect()
}

/// The varifold distance of a result to its target, before and after.
#[derive(Clone, Debug, Serialize)]
pub(crate) struct Fidelity {
    /// The kernel scale both are measured at (the last stage's).
    pub sigma: f64,
    pub initial: f64,
    pub r#final: f64,
    /// `final / initial`.
    pub relative: f64,
}

/// What a command computed, to be written by [`Run::finish`].
pub(crate) struct RunResult {
    pub paths: Vec<PathFrames>,
    /// Single meshes written as `DIR/<name>` (e.g. `mean.ply`).
    pub meshes: Vec<(String, Mesh)>,
    /// Arrays written as `DIR/<name>` (`.npy`, `f8`): name, shape, values in C order.
    pub arrays: Vec<(String, Vec<usize>, Vec<f64>)>,
    /// What `path.png` shows, left to right.
    pub panels: Vec<Mesh>,
    pub reports: Vec<StageReport>,
    /// H2 energy terms of the result (summed over its paths).
    pub energy_terms: H2Terms,
    pub fidelity: Option<Fidelity>,
    /// Command-specific entries of `report.json`.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl RunResult {
    /// The result of a solve that produced one path, written into the run directory itself and
    /// shown as it is.
    pub(crate) fn path(
        path: PathFrames,
        reports: Vec<StageReport>,
        config: &Config,
    ) -> Result<Self, Error> {
        Ok(RunResult {
            energy_terms: path.energy_terms(config)?,
            panels: path.meshes(),
            paths: vec![path],
            meshes: Vec::new(),
            arrays: Vec::new(),
            reports,
            fidelity: None,
            extra: serde_json::Map::new(),
        })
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
    /// H2 energy of the result and its six terms.
    pub energy: f64,
    pub energy_terms: H2Terms,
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
            "  total: {} stages, {} iterations, {} evaluations, {:.2} s; H2 energy {:.6e}",
            t.stages, t.iterations, t.evaluations, t.seconds, t.energy
        )?;
        if let Some(fid) = &t.fidelity {
            write!(
                f,
                "; fidelity (sigma {:.4}) {:.4e} -> {:.4e} ({:.3} % of the initial)",
                fid.sigma,
                fid.initial,
                fid.r#final,
                100.0 * fid.relative
            )?;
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
    store: Arc<StageFiles>,
    quiet: bool,
    started: Instant,
}

impl Run {
    /// Creates `dir` and saves the configuration there; a fresh run (`resume` false) drops the
    /// stage results of an earlier run in `dir`, a resumed one reuses them.
    pub(crate) fn start(
        dir: &Path,
        resume: bool,
        config: Config,
        quiet: bool,
    ) -> Result<Self, Error> {
        if resume && !dir.join(CONFIG_FILE).is_file() {
            return Err(Error::BadParameter {
                name: "--resume".into(),
                message: format!(
                    "{} holds no {CONFIG_FILE}: not a run directory",
                    dir.display()
                ),
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let config_path = dir.join(CONFIG_FILE);
        std::fs::write(&config_path, config.to_toml()).map_err(|e| io(&config_path, e))?;
        let store = StageFiles::new(dir, dir.join("checkpoint.json"), resume)?;
        Ok(Run {
            dir: dir.to_path_buf(),
            config,
            store: Arc::new(store),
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
        }
    }

    /// Writes the result's files and `report.json`; returns the summary to print.
    pub(crate) fn finish(self, result: RunResult) -> Result<RunSummary, Error> {
        let mut files = Vec::new();
        for path in &result.paths {
            let dir = self.dir.join(&path.subdir);
            remove_stale_frames(&dir)?;
            let sequence = MeshSequence {
                faces: path.faces.clone(),
                frames: path.frames.iter().map(|q| vertices(q)).collect(),
            };
            for written in sequence.write_frames(&dir, PlyEncoding::BinaryLittleEndian)? {
                files.push(self.relative(&written));
            }
        }
        for (name, m) in &result.meshes {
            let path = self.dir.join(name);
            write_mesh(&path, m)?;
            files.push(self.relative(&path));
        }
        for (name, shape, values) in &result.arrays {
            let path = self.dir.join(name);
            elastica::npy::write_f8(&path, shape, values)?;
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
            energy_svg(&series, &svg, "objective per iteration")?;
            files.push(self.relative(&svg));
        }
        let output = &self.config.output;
        if output.render && !result.panels.is_empty() {
            let png = self.dir.join("path.png");
            let options = RenderOptions {
                panel_width: output.panel_width,
                panel_height: output.panel_height,
                max_frames: Some(output.max_frames),
                ..RenderOptions::default()
            };
            render_path_png(&result.panels, &png, &options)?;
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
            energy: result.energy_terms.total(),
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
        std::fs::write(&path, text).map_err(|e| io(&path, e))?;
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

/// Removes `frame_NNN.ply` files an earlier run left in `dir`, so that only this run's remain.
fn remove_stale_frames(dir: &Path) -> Result<(), Error> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let is_frame = name
            .strip_prefix("frame_")
            .and_then(|rest| rest.strip_suffix(".ply"))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        if is_frame {
            std::fs::remove_file(entry.path()).map_err(|e| io(&entry.path(), e))?;
        }
    }
    Ok(())
}
