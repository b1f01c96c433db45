//! `elastica encode SCAN --model MODEL --out DIR`: registers a scan of any connectivity in a
//! deformation model (thesis Algorithm 3, [`elastica::model::encode`]): rigid pre-alignment,
//! the nearest training code, the latent (σ, λ) schedule of `[encode]`, then the free-vertex
//! refinement (`encode.refine`, `--no-refine` skips it). Writes `registered.ply` (the
//! template's connectivity in the scan's frame), `latent.ply` (the model's surface of the
//! code, same frame), `code.npy` (`1 × m`), `report.json` (stages, the rigid motion
//! `x_scan = R x + t`, the selection, and the evaluation of both surfaces against the scan)
//! and `path.png` (registered, latent, scan).

use std::path::{Path, PathBuf};

use elastica::Error;
use elastica::config::Config;
use elastica::mesh::Mesh;

use elastica::memory::Estimate;
use elastica::model::encode::{Encoding, encode};
use serde_json::json;

use super::config::RunArgs;
use super::latent::{ModelArgs, codes_array, evaluation};
use super::run_output::RunResult;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The scan (.ply or .obj), any connectivity, in any rigid position.
    scan: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    /// Keep the latent registration: no free-vertex refinement.
    #[arg(long)]
    no_refine: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|c| {
        if args.no_refine {
            c.encode.refine.clear();
        }
    })?;
    let scan = elastica::mesh::read_mesh(&args.scan)?;
    let (model, metric) = args.model.load(&config)?;
    let need = Estimate::default()
        .paths(1, config.encode.frames, model.template.n_faces())
        .target(scan.n_faces());
    let run = args
        .run
        .start("encode", &[&args.scan, &args.model.model], config, need)?;
    let config = run.config();
    let encoding = encode(&scan, &model, &metric, &config.encode(), &run.context())?;
    let result = encode_result(&args.scan, &scan, &args.model.model, &encoding, config)?;
    output.emit(&run.finish(result)?)
}

/// The files and report of an encoding of `scan` (read from `scan_path`) in the model at
/// `model_path` (see the module documentation).
pub(crate) fn encode_result(
    scan_path: &Path,
    scan: &Mesh,
    model_path: &Path,
    encoding: &Encoding,
    config: &Config,
) -> Result<RunResult, Error> {
    let mut extra = serde_json::Map::new();
    extra.insert("scan".into(), scan_path.display().to_string().into());
    extra.insert("model".into(), model_path.display().to_string().into());
    extra.insert("motion".into(), json!(encoding.motion));
    extra.insert("selection".into(), json!(encoding.selection));
    extra.insert("hypotheses".into(), json!(encoding.hypotheses));
    extra.insert("alignment".into(), json!(encoding.refined_alignment));
    extra.insert(
        "evaluation".into(),
        evaluation(&encoding.registered, scan, config)?,
    );
    extra.insert(
        "evaluation_latent".into(),
        evaluation(&encoding.latent, scan, config)?,
    );
    Ok(RunResult {
        paths: Vec::new(),
        panels: vec![
            ("registered".into(), encoding.registered.clone()),
            ("latent".into(), encoding.latent.clone()),
            ("scan".into(), scan.clone()),
        ],
        meshes: vec![
            ("registered.ply".into(), encoding.registered.clone()),
            ("latent.ply".into(), encoding.latent.clone()),
        ],
        arrays: vec![codes_array(
            "code.npy",
            std::slice::from_ref(&encoding.code),
        )],
        reports: encoding.reports.clone(),
        energy_terms: None,
        fidelity: None,
        extra,
    })
}
