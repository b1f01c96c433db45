//! `elastica mean MESH... --out DIR [--template T]`: the Karcher mean of the samples under the
//! H2 metric, jointly with the paths from the mean to every sample.
//!
//! The mean lives in the template's connectivity (default: the first sample's) and starts at
//! the template. When every sample has that connectivity, the paths end exactly at the samples
//! (registered); otherwise every path's last frame is pulled toward its sample by a varifold
//! end term through the `mean.stages` schedule (unregistered, σ in the data's units). Writes
//! `mean.ply`, each path's frames in `path_K/`, `report.json`, `energy.svg` and `path.png` (the
//! mean, then the samples).

use std::path::{Path, PathBuf};

use elastica::energy::latent::VertexSpace;
use elastica::memory::Estimate;
use elastica::mesh::geometry::FaceIndex;
use elastica::mesh::path::mesh_of;
use elastica::mesh::{Mesh, MeshPath, read_mesh};
use elastica::problem::mean::{Samples, karcher_mean};

use super::config::RunArgs;
use super::inputs::{check_shape, read_shape, same_connectivity};
use super::run_output::{OutputPath, RunResult};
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
    let inputs: Vec<&Path> = args
        .meshes
        .iter()
        .chain(&args.template)
        .map(|p| p.as_path())
        .collect();
    let mut need = Estimate::default().paths(samples.len(), config.mean.frames, template.n_faces());
    if !registered {
        need = need.target(samples.iter().map(Mesh::n_faces).sum());
    }
    let run = args.run.start("mean", &inputs, config, need)?;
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
    let paths: Vec<OutputPath> = mean
        .paths
        .into_iter()
        .enumerate()
        .map(|(k, frames)| OutputPath {
            subdir: format!("path_{k}"),
            path: MeshPath {
                faces: template.faces.clone(),
                frames,
            },
        })
        .collect();
    let mean_mesh = mesh_of(&template.faces, &mean.mean);
    let mut panels = vec![("mean".to_string(), mean_mesh.clone())];
    panels.extend((1..).map(|k| format!("sample {k}")).zip(samples));
    let result = RunResult {
        paths,
        meshes: vec![("mean.ply".into(), mean_mesh)],
        arrays: Vec::new(),
        panels,
        reports: mean.reports,
        energy_terms: mean.energy_terms,
        fidelity: mean.fidelity,
        extra: serde_json::Map::from_iter([("registered".to_string(), registered.into())]),
    };
    output.emit(&run.finish(result)?)
}
