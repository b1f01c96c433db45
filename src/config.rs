//! The configuration of every problem the command line runs, as one TOML document.
//!
//! Every key has a default ([`Config::default`]); a file only lists what it changes. Unknown
//! keys are errors. `elastica config --print-defaults` prints the full default document:
//!
//! ```toml
//! discretization = "standard"   # of the H2 metric and the varifold: standard or reference
//! [h2]                          # the six coefficients (published convention), all required
//! [varifold]                    # orientation and spatial kernel of the fidelity terms
//! [geodesic]                    # registered geodesic: time-refinement schedule, solver
//! [matching]                    # unregistered matching: pre-alignment, (sigma, lambda) schedule, frames, solver
//! [shooting]                    # geodesic shooting: steps, duration, Gauss-Newton settings
//! [mean]                        # Karcher mean: frames, (sigma, lambda) schedule, solver
//! [encode]                      # scan registration in a model: latent (sigma, lambda) schedule, refinement
//! [output]                      # pictures and checkpoints of a run
//! ```
//!
//! Names (`standard`, `unoriented`, `gaussian`, `f64`, `rigid`, …) are those of the library's
//! enums, the same on the command line.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::energy::Discretization;
use crate::energy::h2::{H2Coefficients, H2Metric};
use crate::energy::varifold::{OrientationKind, Precision, SpatialKernel, VarifoldParams};
use crate::error::Error;
use crate::model::encode::EncodeConfig;
use crate::problem::geodesic::GeodesicConfig;
use crate::problem::matching::MatchingConfig;
use crate::problem::mean::MeanConfig;
use crate::problem::shooting::ShootingConfig;
use crate::problem::solve::SolverConfig;

/// H2 coefficients `(a0, a1, b1, c1, d1, a2) = (1, 100, 100, 1, 100, 1)`: the default, for
/// human bodies in metres in `standard` mode.
///
/// The terms scale like length⁴ (a0), length² (a1, b1, d1), length⁶ (c1) and length⁰ (a2), so
/// ratios of coefficients are lengths: `√(a2/a1) = 0.1 m` (about a limb's radius) is where
/// bending (a2) costs as much as stretching (a1, d1); `√(a0/a1) = 10 m` and `(c1/a1)^¼ ≈ 0.3 m`
/// keep the zeroth-order and area-normal terms small on a body (a0 only makes rigid motions
/// cost something). `b1 = a1` gives `b′ = (b1 − a1)/8 = 0`, a plainly positive first-order
/// part, and `d1 = a1` weighs shear like stretch. The thesis set `(1, 1000, 100, 1, 1, 1)` was
/// tuned in the published code, where the area clamp (≥ 10⁻³ m²) is active on every face of a
/// body mesh and the negative `b′` term is dropped; in `standard` mode it keeps `b′ = −112.5`.
///
/// Measured on the Anny t-pose → wave pair (`grid/s00_p01` → `s00_p07`, 1229 vertices, 3 then
/// 5 frames, L-BFGS): with this set the objective after 500 iterations is within 1.1 % / 0.5 %
/// of its value after 2000, against 7.7 % / 2.5 % for the thesis set and 1.6 % / 5.6 % or
/// 1.2 % / 11 % with `a2` = 0.1 or 10; the frames are smooth (no flipped or collapsed face,
/// checked in `tests/cli_problems.rs`). No set reaches the gradient tolerance within these
/// caps: the second-order term makes the problem stiff on 3 cm triangles.
pub const BODY_COEFFICIENTS: H2Coefficients =
    H2Coefficients::new(1.0, 100.0, 100.0, 1.0, 100.0, 1.0);

/// Every parameter of the problems the command line runs (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// `standard` (default) or `reference` (the published code's conventions), for the H2
    /// metric and the varifold alike.
    pub discretization: Discretization,
    /// The H2 coefficients (default [`BODY_COEFFICIENTS`]).
    #[serde(with = "CoefficientsDef")]
    pub h2: H2Coefficients,
    pub varifold: VarifoldConfig,
    pub geodesic: GeodesicConfig,
    pub matching: MatchingConfig,
    pub shooting: ShootingConfig,
    pub mean: MeanConfig,
    pub encode: EncodeConfig,
    pub output: OutputConfig,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            discretization: Discretization::Standard,
            h2: BODY_COEFFICIENTS,
            varifold: VarifoldConfig::default(),
            geodesic: GeodesicConfig::default(),
            matching: MatchingConfig::default(),
            shooting: ShootingConfig::default(),
            mean: MeanConfig::default(),
            encode: EncodeConfig::default(),
            output: OutputConfig::default(),
        }
    }
}

/// `H2Coefficients` in TOML: a table of the six numbers.
#[derive(Serialize, Deserialize)]
#[serde(remote = "H2Coefficients", deny_unknown_fields)]
struct CoefficientsDef {
    a0: f64,
    a1: f64,
    b1: f64,
    c1: f64,
    d1: f64,
    a2: f64,
}

/// The varifold of the fidelity terms (matching, unregistered means); σ comes from the stages.
/// It reaches the problems only through [`Config::matching`] and [`Config::mean`] (and
/// `elastica varifold --config`). The names are the library's: [`OrientationKind`] (with
/// `sigma_n` for the two Gaussian kernels), [`SpatialKernel`], [`Precision`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VarifoldConfig {
    /// `current`, `absolute`, `unoriented` (default: Binet, ignores orientation flips),
    /// `oriented`, `unoriented-gaussian` or `constant`.
    pub kernel: OrientationKind,
    /// σ_n of the `oriented` and `unoriented-gaussian` kernels (default 0.5; unused otherwise).
    pub sigma_n: f64,
    /// `gaussian` (default) or `cauchy`.
    pub spatial: SpatialKernel,
    /// `f64` (default) or `f32` pair arithmetic (f64 sums across blocks).
    pub precision: Precision,
    /// Certified truncation τ in [0, 1) (0: exact); each inner product loses at most
    /// τ · (source area) · (target area). Default 1e-14: on a body (about 1.8 m² each way) a
    /// stage of weight λ = 1e8 then moves by at most ~1e-5 in its objective (tens of thousands),
    /// far below the solvers' tolerances, while a fine σ skips most face pairs (the body → scan
    /// match ran 15× faster, see the issue 10 note).
    pub truncation: f64,
}

impl Default for VarifoldConfig {
    fn default() -> Self {
        VarifoldConfig {
            kernel: OrientationKind::Unoriented,
            sigma_n: 0.5,
            spatial: SpatialKernel::Gaussian,
            precision: Precision::F64,
            truncation: 1e-14,
        }
    }
}

impl VarifoldConfig {
    /// The varifold parameters at scale `sigma`.
    pub fn params(&self, sigma: f64, discretization: Discretization) -> VarifoldParams {
        VarifoldParams {
            sigma,
            spatial: self.spatial,
            orientation: self.kernel.with_sigma_n(self.sigma_n),
            discretization,
            precision: self.precision,
            truncation: self.truncation,
        }
    }
}

/// What a run writes besides its frames and `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputConfig {
    /// Render the frames side by side into `path.png` (default true).
    pub render: bool,
    /// Size of one frame's panel in `path.png`, pixels (default 240 × 360).
    pub panel_width: u32,
    pub panel_height: u32,
    /// At most this many frames in `path.png`, evenly chosen with the first and the last
    /// (default 10).
    pub max_frames: usize,
    /// Write `checkpoint.json` every this many iterations of a stage (default 10; 0: never).
    pub checkpoint_every: usize,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            render: true,
            panel_width: 240,
            panel_height: 360,
            max_frames: 10,
            checkpoint_every: 10,
        }
    }
}

/// Why a configuration cannot be used; every message names the file (if any) and the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{}: {source}", .path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a value of the wrong type (toml's message names the key).
    #[error("{}: line {line}, column {column}: {message}", .path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// A value out of range.
    #[error("{}invalid {key}: {message}", .path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Invalid {
        path: Option<PathBuf>,
        key: String,
        message: String,
    },
}

/// Writes `top`'s keys into `base`, merging tables key by key (any other value replaces).
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl Config {
    /// Reads and validates a TOML file.
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let config = Config::parse(&text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start).min(text.len());
            let before = &text[..offset];
            ConfigError::Parse {
                path: path.to_path_buf(),
                line: before.matches('\n').count() + 1,
                column: before.chars().rev().take_while(|&c| c != '\n').count() + 1,
                message: e.message().trim().to_string(),
            }
        })?;
        config.validate().map_err(|e| match e {
            ConfigError::Invalid { key, message, .. } => ConfigError::Invalid {
                path: Some(path.to_path_buf()),
                key,
                message,
            },
            other => other,
        })?;
        Ok(config)
    }

    /// Parses a TOML document (no validation). A key the document leaves out keeps its
    /// section's default, also inside a nested table: `[geodesic.solver] memory = 20` keeps the
    /// geodesic's own `ftol` and `max_iterations`, not those of a bare solver section.
    pub fn parse(text: &str) -> Result<Config, toml::de::Error> {
        // typed first, for errors that point at the document's line and key
        toml::from_str::<Config>(text)?;
        let mut merged = toml::Table::try_from(Config::default())
            .expect("the default configuration has a TOML form");
        overlay(&mut merged, toml::from_str(text)?);
        toml::Value::Table(merged).try_into()
    }

    /// The configuration as a TOML document (every key).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("every field of the configuration has a TOML form")
    }

    /// Checks every section; the error names the key, e.g. `geodesic.frames` or `h2.b1`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.h2
            .validate(self.discretization)
            .map_err(|e| in_section("h2", e))?;
        self.varifold
            .params(1.0, self.discretization)
            .validate()
            .map_err(|e| in_section("varifold", e))?;
        self.geodesic
            .validate()
            .map_err(|e| in_section("geodesic", e))?;
        self.matching
            .validate()
            .map_err(|e| in_section("matching", e))?;
        self.shooting
            .validate()
            .map_err(|e| in_section("shooting", e))?;
        self.mean.validate().map_err(|e| in_section("mean", e))?;
        self.encode
            .validate()
            .map_err(|e| in_section("encode", e))?;
        self.validate_output()
    }

    /// The H2 metric of this configuration on a connectivity.
    pub fn metric(&self, faces: &[[u32; 3]], n_vertices: usize) -> Result<H2Metric, Error> {
        H2Metric::new(faces, n_vertices, self.h2, self.discretization)
    }

    /// The varifold of the fidelity terms at scale `sigma`.
    pub fn varifold_params(&self, sigma: f64) -> VarifoldParams {
        self.varifold.params(sigma, self.discretization)
    }

    /// The settings of [`crate::problem::matching::match_meshes`]: `[matching]` with the
    /// varifold of `[varifold]` and `discretization` (σ is set per stage). This and
    /// [`Config::mean`] are how the varifold settings reach the problems.
    pub fn matching(&self) -> MatchingConfig {
        MatchingConfig {
            varifold: Some(self.varifold_params(1.0)),
            ..self.matching.clone()
        }
    }

    /// The settings of [`crate::problem::mean::karcher_mean`]: `[mean]` with the varifold of
    /// `[varifold]` and `discretization` for unregistered samples (σ is set per stage).
    pub fn mean(&self) -> MeanConfig {
        MeanConfig {
            varifold: Some(self.varifold_params(1.0)),
            ..self.mean.clone()
        }
    }

    /// The settings of [`crate::model::encode::encode`]: `[encode]` with the varifold of
    /// `[varifold]` and `discretization` (σ is set per stage).
    pub fn encode(&self) -> EncodeConfig {
        EncodeConfig {
            varifold: Some(self.varifold_params(1.0)),
            ..self.encode.clone()
        }
    }

    /// Sets the solver of every optimisation (geodesic, matching, mean, encode).
    pub fn set_solver(&mut self, name: &str) {
        for solver in self.solvers_mut() {
            solver.name = name.to_string();
        }
    }

    fn solvers_mut(&mut self) -> [&mut SolverConfig; 4] {
        [
            &mut self.geodesic.solver,
            &mut self.matching.solver,
            &mut self.mean.solver,
            &mut self.encode.solver,
        ]
    }

    fn validate_output(&self) -> Result<(), ConfigError> {
        let o = &self.output;
        let invalid = |key: &str, message: &str| {
            Err(ConfigError::Invalid {
                path: None,
                key: format!("output.{key}"),
                message: message.to_string(),
            })
        };
        for (key, side) in [
            ("panel_width", o.panel_width),
            ("panel_height", o.panel_height),
        ] {
            if !(1..=16384).contains(&side) {
                return invalid(key, "must be in 1..=16384");
            }
        }
        if o.max_frames == 0 {
            return invalid("max_frames", "must be at least 1");
        }
        Ok(())
    }
}

/// A library parameter error as an error of `section`'s key.
fn in_section(section: &str, error: Error) -> ConfigError {
    match error {
        Error::BadParameter { name, message } => ConfigError::Invalid {
            path: None,
            key: if name.starts_with(&format!("{section}.")) {
                name
            } else {
                format!("{section}.{name}")
            },
            message,
        },
        other => ConfigError::Invalid {
            path: None,
            key: section.to_string(),
            message: other.to_string(),
        },
    }
}
