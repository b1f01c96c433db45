//! `elastica mean MESH... --out DIR [--template T]`: the Karcher mean of the samples under the
//! H2 metric, jointly with the paths from the mean to every sample.
//!
//! The mean lives in the template's connectivity (default: the first sample's) and starts at
//! the template. When every sample has that connectivity, the paths end exactly at the samples
//! (registered); otherwise every path's last frame is pulled toward its sample by a varifold
//! end term through the `mean.stages` schedule (unregistered, σ in the data's units). Writes
//! `mean.ply`, each path's frames in `path_K/`, `report.json`, `energy.svg` and `path.png` (the
//! mean, then the samples).

use std::path::PathBuf;

use elastica::energy::h2::H2Terms;
use elastica::energy::latent::VertexSpace;
use elastica::energy::varifold::varifold;
use elastica::mesh::geometry::FaceIndex;
use elastica::mesh::{Mesh, read_mesh};
use elastica::problem::mean::{Samples, karcher_mean};

use super::config::RunArgs;
use super::inputs::{check_shape, read_shape, same_connectivity};
use super::run_output::{Fidelity, PathFrames, Run, RunResult, mesh};
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Samples (.ply or .obj), any connectivity.
    #[arg(required = true, num_args = 2..)]
    meshes: Vec<PathBuf>,
    /// Connectivity and starting point of the mean (default: the first sample).
    #[arg(long, value_name = "T")]
    template: Option<PathBuf>,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let config = args.run.resolve(|_| {})?;
    let disc = config.discretization;
    let template_path = args.template.as_ref().unwrap_or(&args.meshes[0]);
    let template = read_shape(template_path, disc)?;
    let samples = args
        .meshes
        .iter()
        .map(read_mesh)
        .collect::<Result<Vec<_>, _>>()?;
    let registered = samples.iter().all(|s| same_connectivity(s, &template));
    if registered {
        for (path, sample) in args.meshes.iter().zip(&samples) {
            check_shape(path, sample, disc)?;
        }
    }
    let (dir, resume) = args.run.dir();
    let run = Run::start(dir, resume, config, args.run.quiet)?;
    let config = run.config();
    let n = template.n_vertices();
    let metric = config.metric(&template.faces, n)?;
    let faces = FaceIndex::new(&template.faces, n)?;
    let ends: Vec<Vec<f64>> = samples.iter().map(Mesh::positions_flat).collect();
    let input = if registered {
        Samples::Registered(&ends)
    } else {
        Samples::Unregistered(&samples)
    };
    let mean = karcher_mean(
        &metric,
        &VertexSpace { n_vertices: n },
        &faces,
        &template.positions_flat(),
        &input,
        &config.mean(),
        &run.context(),
    )?;
    let paths: Vec<PathFrames> = mean
        .paths
        .into_iter()
        .enumerate()
        .map(|(k, frames)| PathFrames {
            subdir: format!("path_{k}"),
            faces: template.faces.clone(),
            frames,
        })
        .collect();
    let mut terms = [0.0; 6];
    for path in &paths {
        for (sum, t) in terms
            .iter_mut()
            .zip(path.energy_terms(config)?.into_array())
        {
            *sum += t;
        }
    }
    let mean_mesh = mesh(&template.faces, &mean.mean);
    let fidelity = match (registered, mean.reports.last()) {
        (false, Some(last)) => {
            let sigma = config.mean.stages.last().map_or(1.0, |s| s.sigma);
            let p = config.varifold_params(sigma);
            let mut initial = 0.0;
            for sample in &samples {
                initial += varifold(&template, sample, &p)?.0;
            }
            let r#final = last.terms.get("fidelity").copied().unwrap_or(f64::NAN);
            Some(Fidelity {
                sigma,
                initial,
                r#final,
                relative: r#final / initial,
            })
        }
        _ => None,
    };
    let mut panels = vec![mean_mesh.clone()];
    panels.extend(samples);
    let result = RunResult {
        paths,
        meshes: vec![("mean.ply".into(), mean_mesh)],
        arrays: Vec::new(),
        panels,
        reports: mean.reports,
        energy_terms: H2Terms::from_array(terms),
        fidelity,
        extra: serde_json::Map::from_iter([("registered".to_string(), registered.into())]),
    };
    output.emit(&run.finish(result)?)
}
