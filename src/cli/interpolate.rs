//! `elastica interpolate A B --model MODEL --frames N --out DIR`: the latent geodesic between
//! two meshes ([`elastica::model::interpolate`]). Each is projected when it has the template's
//! connectivity and encoded otherwise; between unregistered meshes the ends stay free under
//! varifold fidelities to them at the last `[encode]` stage (thesis eq. 7.3). Writes N frames
//! (in A's frame), `codes.npy` (`N × m`), `report.json` (with how each input was resolved and
//! the evaluation of the first and last frame against A and B), `energy.svg`, `path.png`.

use elastica::Error;
use elastica::config::Config;
use elastica::energy::varifold::VarifoldTarget;
use elastica::mesh::MeshPath;
use elastica::mesh::path::mesh_of;
use elastica::model::Model;
use elastica::model::interpolate::{EndTerms, LatentResult, interpolate};
use elastica::problem::prealign::principal_extents;

use super::latent::{Input, PairArgs, codes_array, evaluation, start_pair};
use super::run_output::RunResult;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    // A is the start of the path, B its end.
    #[command(flatten)]
    pair: PairArgs,
    /// Frames of the path, the ends included.
    #[arg(long, default_value_t = 5)]
    frames: usize,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let pair = start_pair("interpolate", &args.pair, args.frames)?;
    let (config, ctx) = (pair.run.config(), pair.run.context());
    let ends = end_terms(&pair.a, &pair.b, config)?;
    let path = interpolate(
        [&pair.a.resolved, &pair.b.resolved],
        &pair.model,
        &pair.metric,
        args.frames,
        ends,
        &config.encode.solver,
        &ctx,
    )?;
    let result = latent_result(&pair.model, &pair.a, &pair.b, args.frames - 1, path, config)?;
    output.emit(&pair.run.finish(result)?)
}

/// Fidelities on free ends when both inputs are unregistered (the last `[encode]` stage's σ
/// and λ, rescaled to A like the encoding was).
fn end_terms(a: &Input, b: &Input, config: &Config) -> Result<Option<EndTerms>, Error> {
    if a.resolved.encoding.is_none() || b.resolved.encoding.is_none() {
        return Ok(None);
    }
    let encode = config.encode();
    let last = *encode.stages.last().expect("validated: at least one stage");
    let s = if encode.scale_to_data {
        let e = principal_extents(&a.mesh)?;
        e[0].max(e[1]).max(e[2]) / encode.reference_size
    } else {
        1.0
    };
    let params = config.varifold_params(last.sigma * s);
    Ok(Some(EndTerms {
        start: VarifoldTarget::new(&a.resolved.in_model, params)?,
        end: VarifoldTarget::new(&b.resolved.in_model, params)?,
        lambda: last.lambda / (s * s),
    }))
}

/// The frames, codes, inputs and evaluations of a latent path from `a` whose frame `b_frame`
/// stands for `b` (the last of an interpolation, frame 1 of an extrapolation). The frames are
/// in A's frame, so B is compared after moving it there.
pub(crate) fn latent_result(
    model: &Model,
    a: &Input,
    b: &Input,
    b_frame: usize,
    path: LatentResult,
    config: &Config,
) -> Result<RunResult, Error> {
    let faces = model.template.faces.clone();
    let first = mesh_of(&faces, &path.frames[0]);
    let at_b = mesh_of(&faces, &path.frames[b_frame]);
    let b_in_a = a.resolved.motion.apply_to_mesh(&b.resolved.in_model);
    let mut reports = Vec::new();
    for input in [a, b] {
        if let Some(e) = &input.resolved.encoding {
            reports.extend(e.reports.iter().cloned().map(|mut r| {
                r.stage = format!("encode {}: {}", input.path.display(), r.stage);
                r
            }));
        }
    }
    reports.extend(path.reports);
    let arrays = vec![codes_array("codes.npy", &path.codes)];
    let frames = MeshPath {
        faces,
        frames: path.frames,
    };
    let mut result = RunResult::path(frames, reports, Some(path.energy_terms));
    result.arrays = arrays;
    result.extra.insert("a".into(), a.record());
    result.extra.insert("b".into(), b.record());
    result
        .extra
        .insert("evaluation_a".into(), evaluation(&first, &a.mesh, config)?);
    result.extra.insert(
        format!("evaluation_b_frame_{b_frame}"),
        evaluation(&at_b, &b_in_a, config)?,
    );
    Ok(result)
}
