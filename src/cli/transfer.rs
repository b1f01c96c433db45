//! `elastica transfer MOTION_DIR --shape MESH --model MODEL --out DIR`: motion transfer in a
//! deformation model (thesis §7.4.6, [`elastica::model::transfer`]): every frame of the motion
//! (the `.ply`/`.obj` files of MOTION_DIR in name order) and the shape mesh are resolved
//! (projected or encoded); each output frame has the motion frame's pose code and the shape
//! mesh's shape code. Writes the frames, `codes.npy`, `report.json`, `path.png`.

use std::path::{Path, PathBuf};

use elastica::Error;
use elastica::memory::Estimate;
use elastica::mesh::MeshPath;
use elastica::model::transfer::transfer;

use super::config::RunArgs;
use super::latent::{ModelArgs, codes_array, resolve_file};
use super::run_output::RunResult;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Folder of the motion's frames (.ply or .obj, in name order).
    motion: PathBuf,
    /// The body whose shape the motion is put on.
    #[arg(long, value_name = "MESH")]
    shape: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    run: RunArgs,
}

/// The mesh files of `dir`, sorted by name.
fn frame_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| x.eq_ignore_ascii_case("ply") || x.eq_ignore_ascii_case("obj"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::BadParameter {
            name: dir.display().to_string(),
            message: "holds no .ply or .obj frame".into(),
        });
    }
    Ok(files)
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|_| {})?;
    let (model, metric) = args.model.load(&config)?;
    let files = frame_files(&args.motion)?;
    let mut inputs: Vec<&Path> = vec![&args.model.model, &args.shape];
    inputs.extend(files.iter().map(PathBuf::as_path));
    // the frames are encoded one after the other
    let need = Estimate::default().paths(1, config.encode.frames, model.template.n_faces());
    let run = args.run.start("transfer", &inputs, config, need)?;
    let (config, ctx) = (run.config(), run.context());
    let shape = resolve_file(&args.shape, &model, &metric, config, &ctx)?;
    let motion = files
        .iter()
        .map(|f| resolve_file(f, &model, &metric, config, &ctx))
        .collect::<Result<Vec<_>, Error>>()?;
    let resolved: Vec<_> = motion.iter().map(|m| &m.resolved).collect();
    let moved = transfer(&model, &resolved, &shape.resolved)?;
    let mut reports = Vec::new();
    for input in std::iter::once(&shape).chain(&motion) {
        if let Some(e) = &input.resolved.encoding {
            reports.extend(e.reports.iter().cloned().map(|mut r| {
                r.stage = format!("encode {}: {}", input.path.display(), r.stage);
                r
            }));
        }
    }
    let energy_terms = metric.evaluate_path(&moved.frames)?.terms;
    let path = MeshPath {
        faces: model.template.faces.clone(),
        frames: moved.frames,
    };
    let mut result = RunResult::path(path, reports, Some(energy_terms));
    result.arrays = vec![codes_array("codes.npy", &moved.codes)];
    result.extra.insert("shape".into(), shape.record());
    result.extra.insert(
        "motion".into(),
        motion.iter().map(|m| m.record()).collect::<Vec<_>>().into(),
    );
    output.emit(&run.finish(result)?)
}
