//! What the commands that work in a deformation model share (`encode`, `interpolate`,
//! `extrapolate`, `transfer`): the `--model` flag, resolving an input file in the model, and
//! the evaluation every report carries.

use std::path::{Path, PathBuf};

use elastica::Error;
use elastica::config::Config;
use elastica::energy::h2::H2Metric;
use elastica::eval::evaluate;
use elastica::memory::Estimate;
use elastica::mesh::{Mesh, read_mesh};
use elastica::model::Model;
use elastica::model::interpolate::{Resolved, resolve};
use elastica::problem::solve::SolveContext;
use serde_json::{Value, json};

use super::config::RunArgs;
use super::run_output::Run;

/// The varifold scale of every evaluation (thesis §7.4, m).
pub(crate) const EVAL_SIGMA: f64 = 0.025;

#[derive(clap::Args)]
pub(crate) struct ModelArgs {
    /// A model folder written by `elastica model build`.
    #[arg(long, value_name = "MODEL")]
    pub model: PathBuf,
}

impl ModelArgs {
    /// The model and the H2 metric of its template under `config`.
    pub(crate) fn load(&self, config: &Config) -> Result<(Model, H2Metric), Error> {
        let model = Model::read(&self.model)?;
        let metric = config.metric(&model.template.faces, model.n_vertices())?;
        Ok((model, metric))
    }
}

/// The arguments of a command on two meshes in a model (`interpolate`, `extrapolate`).
#[derive(clap::Args)]
pub(crate) struct PairArgs {
    /// Mesh A (.ply or .obj): the path starts here.
    a: PathBuf,
    /// Mesh B (.ply or .obj): the end of an interpolation, the second frame of an
    /// extrapolation.
    b: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    pub run: RunArgs,
}

/// A started run on two inputs resolved in the model (`interpolate`, `extrapolate`).
pub(crate) struct Pair {
    pub run: Run,
    pub model: Model,
    pub metric: H2Metric,
    pub a: Input,
    pub b: Input,
}

/// Loads the model, starts the run and resolves `a` and `b` under the run's configuration.
/// `frames` is the length of the latent path the command computes (for the memory estimate).
pub(crate) fn start_pair(
    command: &str,
    args: &PairArgs,
    frames: usize,
) -> Result<Pair, Box<dyn std::error::Error>> {
    let config = args.run.resolve(|_| {})?;
    let (model, metric) = args.model.load(&config)?;
    let frames = frames.max(config.encode.frames);
    let need = Estimate::default().paths(1, frames, model.template.n_faces());
    let run = args.run.start(
        command,
        &[&args.a, &args.b, &args.model.model],
        config,
        need,
    )?;
    let (config, ctx) = (run.config(), run.context());
    let a = resolve_file(&args.a, &model, &metric, config, &ctx)?;
    let b = resolve_file(&args.b, &model, &metric, config, &ctx)?;
    Ok(Pair {
        run,
        model,
        metric,
        a,
        b,
    })
}

/// An input file and its resolution in the model (projected when it has the template's
/// connectivity, else encoded with `[encode]`).
pub(crate) struct Input {
    pub path: PathBuf,
    pub mesh: Mesh,
    pub resolved: Resolved,
}

/// Reads and resolves `path`.
pub(crate) fn resolve_file(
    path: &Path,
    model: &Model,
    metric: &H2Metric,
    config: &Config,
    ctx: &SolveContext,
) -> Result<Input, Error> {
    let mesh = read_mesh(path)?;
    let resolved = resolve(&mesh, model, metric, &config.encode(), ctx).map_err(|e| match e {
        Error::BadParameter { name, message } => Error::BadParameter {
            name: format!("{} ({name})", path.display()),
            message,
        },
        other => other,
    })?;
    Ok(Input {
        path: path.to_path_buf(),
        mesh,
        resolved,
    })
}

impl Input {
    /// How the input was resolved, for report.json.
    pub(crate) fn record(&self) -> Value {
        let r = &self.resolved;
        let encoding = r.encoding.as_ref().map(|e| {
            json!({
                "selection": e.selection,
                "hypotheses": e.hypotheses,
                "alignment": e.refined_alignment,
            })
        });
        json!({
            "file": self.path.display().to_string(),
            "registered": r.encoding.is_none(),
            "code": r.code,
            "motion": r.motion,
            "residual_rms": rms(&r.residual),
            "encoding": encoding,
        })
    }
}

/// `√(mean of the squared vertex displacements)` of a flat `n × 3` field (m).
pub(crate) fn rms(field: &[f64]) -> f64 {
    let n = (field.len() / 3).max(1) as f64;
    (field.iter().map(|v| v * v).sum::<f64>() / n).sqrt()
}

/// [`evaluate`] of `result` against `reference` at [`EVAL_SIGMA`], as JSON.
pub(crate) fn evaluation(result: &Mesh, reference: &Mesh, config: &Config) -> Result<Value, Error> {
    let e = evaluate(result, reference, &config.varifold_params(EVAL_SIGMA))?;
    serde_json::to_value(e).map_err(|source| Error::Json {
        context: "evaluation".into(),
        source,
    })
}

/// Codes as a `k × m` array for [`super::run_output::RunResult::arrays`].
pub(crate) fn codes_array(name: &str, codes: &[Vec<f64>]) -> (String, Vec<usize>, Vec<f64>) {
    let m = codes.first().map_or(0, Vec::len);
    (name.to_string(), vec![codes.len(), m], codes.concat())
}
