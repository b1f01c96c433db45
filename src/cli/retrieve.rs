//! `elastica retrieve MANIFEST --label COLUMN --method METHOD`: the distance matrix of a
//! manifest's meshes or motions under one retrieval method and its NN / FT / ST scores
//! (`elastica::retrieval`); `--out DIR` also writes `distances.npy`, `labels.csv`,
//! `confusion.png`, `mds.png` and `report.json`.

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;

use clap::ValueEnum;
use elastica::energy::varifold::{OrientationKernel, OrientationKind, Precision, VarifoldParams};
use elastica::error::Error;
use elastica::retrieval::gram_hankel::{self, GramDistance, SweepPoint};
use elastica::retrieval::manifest::Manifest;
use elastica::retrieval::output::write_outputs;
use elastica::retrieval::scores::{ClassScores, Scores, classes};
use elastica::retrieval::{
    ConvexParams, Descriptor, GramHankelParams, Method, ThesisWeights, distance_matrix, work_units,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use super::{CommandResult, Output};

/// Default σ (m) and rank of `gram-hankel`: the best of `--sweep` and of r ∈ {12, 15} on the
/// visible Anny motions (σ = 0.05, r = 12: NN 65.6 %).
const GRAM_SIGMA: f64 = 0.05;
const GRAM_RANK: usize = 12;
/// Default certified truncation of the varifold inner products.
const GRAM_TRUNCATION: f64 = 1e-6;
/// Default σ (m) of `varifold`.
const VARIFOLD_SIGMA: f64 = 0.1;
/// The `--sweep` grid of `gram-hankel`.
const SWEEP_SIGMAS: [f64; 4] = [0.05, 0.1, 0.2, 0.4];
const SWEEP_RANKS: [usize; 7] = [2, 4, 6, 8, 10, 12, 15];

/// The `--method` values: the chapter 6 and 5 methods by name, and the chapter 4
/// [`Descriptor`]s by theirs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MethodName {
    Elastic,
    Srnf,
    Varifold,
    GramHankel,
    Convex(Descriptor),
}

impl MethodName {
    /// The `--method` spelling.
    fn name(self) -> String {
        match self {
            MethodName::Elastic => "elastic".into(),
            MethodName::Srnf => "srnf".into(),
            MethodName::Varifold => "varifold".into(),
            MethodName::GramHankel => "gram-hankel".into(),
            MethodName::Convex(d) => d
                .to_possible_value()
                .map(|v| v.get_name().to_owned())
                .unwrap_or_default(),
        }
    }
}

/// Parses a `--method` value.
fn method_name(s: &str) -> Result<MethodName, String> {
    Ok(match s {
        "elastic" => MethodName::Elastic,
        "srnf" => MethodName::Srnf,
        "varifold" => MethodName::Varifold,
        "gram-hankel" => MethodName::GramHankel,
        _ => MethodName::Convex(Descriptor::from_str(s, false).map_err(|_| {
            let descriptors: Vec<String> = Descriptor::value_variants()
                .iter()
                .filter_map(|d| Some(d.to_possible_value()?.get_name().to_string()))
                .collect();
            format!(
                "unknown method {s:?} (expected elastic, srnf, varifold, gram-hankel, {})",
                descriptors.join(", ")
            )
        })?),
    })
}

#[derive(clap::Args)]
pub(crate) struct Args {
    /// CSV manifest with a header: a `path` column (mesh file or folder of frame_*.ply,
    /// relative to the manifest) and label columns.
    manifest: PathBuf,
    /// The label column whose classes are retrieved.
    #[arg(long)]
    label: String,
    /// Retrieval method: elastic, srnf, varifold (ch. 6); gram-hankel (ch. 5); areas, breadths,
    /// areas-breadths, area-spectrum, breadth-spectrum, shape-invariant, q-breadth, q-shape
    /// (ch. 4).
    #[arg(long, value_parser = method_name)]
    method: MethodName,
    /// elastic: weights a,λ,c in the thesis' convention (λ = ours + 1/2).
    #[arg(long, default_value = "1,1e-4,0")]
    weights: String,
    /// varifold, gram-hankel: spatial scale σ in the meshes' unit (defaults 0.1, 0.05).
    #[arg(long, allow_hyphen_values = true)]
    sigma: Option<f64>,
    /// varifold (default unoriented), gram-hankel (default oriented): orientation kernel.
    #[arg(long, value_enum)]
    kernel: Option<OrientationKind>,
    /// σ_o of the oriented kernel.
    #[arg(long, default_value_t = 0.5)]
    sigma_o: f64,
    /// varifold, gram-hankel: certified truncation τ in [0, 1) of the inner products (each
    /// loses at most τ · area · area′; 0 is exact).
    #[arg(long, default_value_t = GRAM_TRUNCATION)]
    truncation: f64,
    /// gram-hankel: rows r of the Hankel matrix.
    #[arg(long, default_value_t = GRAM_RANK)]
    rank: usize,
    /// gram-hankel: Frobenius or log-Euclidean distance of the Gram–Hankel matrices.
    #[arg(long, value_enum, default_value_t = GramDistance::Frobenius)]
    distance: GramDistance,
    /// gram-hankel ablation: no centroid normalisation.
    #[arg(long)]
    no_centroid: bool,
    /// gram-hankel ablation: no inner-product normalisation.
    #[arg(long)]
    no_normalisation: bool,
    /// gram-hankel: also score σ ∈ {0.05, 0.1, 0.2, 0.4} × r ∈ {2, 4, 6, 8, 10, 12, 15}.
    #[arg(long)]
    sweep: bool,
    /// chapter 4 on sequences: temporal filter half-width K (window 2K + 1).
    #[arg(long, default_value_t = 0)]
    window: usize,
    /// Write distances.npy, labels.csv, confusion.png, mds.png and report.json here.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The run's result: scores in percent, `seconds` the wall time of the distance matrix.
#[derive(Debug, Serialize)]
struct Report {
    method: String,
    label: String,
    parameters: BTreeMap<&'static str, serde_json::Value>,
    n: usize,
    classes: usize,
    nn: f64,
    ft: f64,
    st: f64,
    seconds: f64,
    per_class: BTreeMap<String, ClassScores>,
    class_names: Vec<String>,
    confusion: Vec<Vec<usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sweep: Option<Vec<SweepPoint>>,
}

fn bad(name: &str, message: impl Into<String>) -> Error {
    Error::BadParameter {
        name: name.to_string(),
        message: message.into(),
    }
}

impl Args {
    fn orientation(
        &self,
        default: OrientationKind,
        allowed: &[OrientationKind],
    ) -> Result<OrientationKernel, Error> {
        let kernel = self.kernel.unwrap_or(default);
        if !allowed.contains(&kernel) {
            return Err(bad(
                "--kernel",
                format!("{kernel:?} is not available for this method"),
            ));
        }
        Ok(kernel.with_sigma_n(self.sigma_o))
    }

    fn weights(&self) -> Result<ThesisWeights, Error> {
        let values: Vec<f64> = self
            .weights
            .split(',')
            .map(|w| w.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| {
                bad(
                    "--weights",
                    format!("{:?}: {e} (expected a,λ,c)", self.weights),
                )
            })?;
        match values[..] {
            [a, lambda, c] => Ok(ThesisWeights { a, lambda, c }),
            _ => Err(bad(
                "--weights",
                format!("{:?} is not three numbers a,λ,c", self.weights),
            )),
        }
    }

    fn gram_params(&self) -> Result<GramHankelParams, Error> {
        let base = GramHankelParams::new(self.sigma.unwrap_or(GRAM_SIGMA), self.rank);
        Ok(GramHankelParams {
            varifold: VarifoldParams {
                orientation: self.orientation(
                    OrientationKind::Oriented,
                    &[
                        OrientationKind::Current,
                        OrientationKind::Absolute,
                        OrientationKind::Oriented,
                    ],
                )?,
                precision: Precision::F32,
                truncation: self.truncation,
                ..base.varifold
            },
            centre: !self.no_centroid,
            normalise: !self.no_normalisation,
            distance: self.distance,
            ..base
        })
    }

    /// The method and its parameters for the report.
    fn method(&self) -> Result<(Method, BTreeMap<&'static str, serde_json::Value>), Error> {
        use serde_json::json;
        let mut p = BTreeMap::new();
        let method = match self.method {
            MethodName::Elastic => {
                let w = self.weights()?;
                let ours = w.params()?;
                p.insert("weights_thesis", json!([w.a, w.lambda, w.c]));
                p.insert("lambda_ours", json!(ours.lambda));
                Method::Elastic(w)
            }
            MethodName::Srnf => Method::Srnf,
            MethodName::Varifold => {
                let orientation = self.orientation(
                    OrientationKind::Unoriented,
                    &[
                        OrientationKind::Current,
                        OrientationKind::Absolute,
                        OrientationKind::Unoriented,
                        OrientationKind::Oriented,
                    ],
                )?;
                let params = VarifoldParams {
                    orientation,
                    truncation: self.truncation,
                    ..VarifoldParams::new(self.sigma.unwrap_or(VARIFOLD_SIGMA))
                };
                p.insert("sigma", json!(params.sigma));
                p.insert("kernel", json!(format!("{orientation:?}")));
                p.insert("truncation", json!(params.truncation));
                Method::Varifold(params)
            }
            MethodName::GramHankel => {
                let g = self.gram_params()?;
                p.insert("sigma", json!(g.varifold.sigma));
                p.insert("kernel", json!(format!("{:?}", g.varifold.orientation)));
                p.insert("rank", json!(g.rank));
                p.insert("truncation", json!(g.varifold.truncation));
                p.insert("distance", json!(g.distance));
                p.insert("centroid", json!(g.centre));
                p.insert("normalisation", json!(g.normalise));
                Method::GramHankel(g)
            }
            MethodName::Convex(descriptor) => {
                p.insert("window", json!(self.window));
                Method::Convex(ConvexParams {
                    descriptor,
                    window: self.window,
                })
            }
        };
        if self.sweep && self.method != MethodName::GramHankel {
            return Err(bad("--sweep", "only gram-hankel has a sweep"));
        }
        Ok((method, p))
    }
}

/// A progress bar of `total` steps on stderr (hidden when stderr is not a terminal).
fn progress_bar(label: &str, total: u64) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.to_owned());
    bar
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let manifest = Manifest::read(&args.manifest)?;
    let labels = manifest.labels(&args.label)?;
    if classes(&labels).0.len() < 2 {
        return Err(bad(
            "--label",
            format!(
                "{}: column {:?} has a single class {:?}; retrieval needs at least two",
                args.manifest.display(),
                args.label,
                labels[0]
            ),
        )
        .into());
    }
    let (method, parameters) = args.method()?;
    let items = manifest.load()?;
    let name = args.method.name();

    let start = Instant::now();
    let bar = progress_bar(&name, work_units(items.len()));
    let distances = distance_matrix(&items, &method, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let scores = Scores::new(&distances, &labels)?;

    let sweep = match (&method, args.sweep) {
        (Method::GramHankel(params), true) => {
            let bar = progress_bar("sweep", (items.len() * SWEEP_SIGMAS.len()) as u64);
            let points = gram_hankel::sweep(
                &items,
                &labels,
                params,
                &SWEEP_SIGMAS,
                &SWEEP_RANKS,
                &|| bar.inc(1),
            )?;
            bar.finish_and_clear();
            Some(points)
        }
        _ => None,
    };
    let report = Report {
        method: name,
        label: args.label.clone(),
        parameters,
        n: items.len(),
        classes: scores.classes.len(),
        nn: scores.overall.nn,
        ft: scores.overall.ft,
        st: scores.overall.st,
        seconds,
        per_class: scores.per_class.clone(),
        class_names: scores.classes.clone(),
        confusion: scores.confusion.clone(),
        sweep,
    };
    if let Some(dir) = &args.out {
        let paths: Vec<PathBuf> = manifest.rows.iter().map(|r| r.path.clone()).collect();
        write_outputs(dir, &paths, &labels, &distances, &scores, &report)?;
    }
    output.emit(&report)
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} by {}: {} items, {} classes, {:.2} s",
            self.method, self.label, self.n, self.classes, self.seconds
        )?;
        writeln!(
            f,
            "  NN {:6.2}  FT {:6.2}  ST {:6.2}",
            self.nn, self.ft, self.st
        )?;
        for (name, s) in &self.per_class {
            writeln!(
                f,
                "  {name:<20} n {:3}  NN {:6.2}  FT {:6.2}  ST {:6.2}",
                s.n, s.nn, s.ft, s.st
            )?;
        }
        for p in self.sweep.iter().flatten() {
            writeln!(
                f,
                "  sweep σ {:<5} r {:2}  NN {:6.2}  FT {:6.2}  ST {:6.2}",
                p.sigma, p.rank, p.scores.nn, p.scores.ft, p.scores.st
            )?;
        }
        Ok(())
    }
}
