//! The parameters of a varifold distance and their names.
//!
//! The fieldless enums here are the one vocabulary of the kernels: configuration files
//! (`[varifold]`, serde) and the command line (clap) use their kebab-case names (`gaussian`,
//! `cauchy`; `current`, `absolute`, `unoriented`, `oriented`, `unoriented-gaussian`, `constant`;
//! `f64`, `f32`). [`OrientationKernel`] is the evaluated kernel: the two Gaussian kernels carry
//! their σ_n, so a kernel without one cannot hold it; a name plus a σ_n
//! ([`OrientationKind::with_sigma_n`]) gives one, as the `kernel` and `sigma_n` keys of a
//! configuration file do.

use serde::{Deserialize, Serialize};

use crate::energy::Discretization;
use crate::error::Error;

/// The spatial kernel `k(x, y)` of a varifold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SpatialKernel {
    /// `exp(−|x−y|²/σ²)`.
    #[default]
    Gaussian,
    /// `1 / (1 + |x−y|²/σ²)`.
    Cauchy,
}

/// The orientation kernel `ζ(u)` of a varifold, `u = n_f·n_g` the cosine of the angle between
/// unit normals; `σ_n > 0` is dimensionless. Its name is its [`OrientationKind`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum OrientationKernel {
    /// Current: `ζ(u) = u` (orientation-sensitive, linear; `a_f a_g ζ = N_f·N_g`).
    Current,
    /// `ζ(u) = |u|`.
    Absolute,
    /// Unoriented (Binet): `ζ(u) = u²`, the usual choice for body scans (default): it ignores
    /// orientation flips and is smooth.
    #[default]
    Unoriented,
    /// Oriented Gaussian: `ζ(u) = exp(2(u − 1)/σ_n²)`.
    Oriented { sigma_n: f64 },
    /// Unoriented Gaussian: `ζ(u) = exp(2(u² − 1)/σ_n²)`.
    UnorientedGaussian { sigma_n: f64 },
    /// `ζ = 1`: the areas at the centres, normals ignored.
    Constant,
}

/// The name of an [`OrientationKernel`], without its σ_n.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum OrientationKind {
    /// `ζ(u) = u`.
    Current,
    /// `ζ(u) = |u|`.
    Absolute,
    /// `ζ(u) = u²` (Binet; default).
    #[default]
    Unoriented,
    /// `ζ(u) = exp(2(u − 1)/σ_n²)`.
    Oriented,
    /// `ζ(u) = exp(2(u² − 1)/σ_n²)`.
    UnorientedGaussian,
    /// `ζ = 1`.
    Constant,
}

impl OrientationKind {
    /// Whether the kernel has a σ_n (`oriented`, `unoriented-gaussian`).
    pub fn uses_sigma_n(self) -> bool {
        matches!(
            self,
            OrientationKind::Oriented | OrientationKind::UnorientedGaussian
        )
    }

    /// The kernel of this name; `sigma_n` is used only by those with one.
    pub fn with_sigma_n(self, sigma_n: f64) -> OrientationKernel {
        match self {
            OrientationKind::Current => OrientationKernel::Current,
            OrientationKind::Absolute => OrientationKernel::Absolute,
            OrientationKind::Unoriented => OrientationKernel::Unoriented,
            OrientationKind::Oriented => OrientationKernel::Oriented { sigma_n },
            OrientationKind::UnorientedGaussian => {
                OrientationKernel::UnorientedGaussian { sigma_n }
            }
            OrientationKind::Constant => OrientationKernel::Constant,
        }
    }
}

impl OrientationKernel {
    /// The kernel's name.
    pub fn kind(self) -> OrientationKind {
        match self {
            OrientationKernel::Current => OrientationKind::Current,
            OrientationKernel::Absolute => OrientationKind::Absolute,
            OrientationKernel::Unoriented => OrientationKind::Unoriented,
            OrientationKernel::Oriented { .. } => OrientationKind::Oriented,
            OrientationKernel::UnorientedGaussian { .. } => OrientationKind::UnorientedGaussian,
            OrientationKernel::Constant => OrientationKind::Constant,
        }
    }

    /// σ_n of the two Gaussian kernels.
    pub fn sigma_n(self) -> Option<f64> {
        match self {
            OrientationKernel::Oriented { sigma_n }
            | OrientationKernel::UnorientedGaussian { sigma_n } => Some(sigma_n),
            _ => None,
        }
    }
}

/// The arithmetic of the pair loop on plain floats (dual numbers always run in their own type).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// `f64` throughout (default).
    #[default]
    F64,
    /// Pairs in `f32`, sums across blocks in `f64` (about twice the speed, 1e-5 relative).
    ///
    /// Pairs in `f32` (centres taken relative to the source's mean centre first), sums over each
    /// block of target faces in `f32`, added across blocks in `f64`: about twice the speed,
    /// relative error about 1e-5 on values and gradients.
    F32,
}

/// Parameters of a varifold distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VarifoldParams {
    /// Spatial scale σ (length, in the mesh's unit), finite and > 0.
    pub sigma: f64,
    pub spatial: SpatialKernel,
    pub orientation: OrientationKernel,
    pub discretization: Discretization,
    pub precision: Precision,
    /// Certified truncation τ ∈ [0, 1): face blocks whose spatial kernel bound `k(d_min²)`
    /// (`d_min` the distance between their bounding boxes) is ≤ τ are skipped, so each inner
    /// product loses at most `τ · Σ_f a_f · Σ_g a_g` (see `truncation`). 0 (default) is exact.
    pub truncation: f64,
}

impl VarifoldParams {
    /// Gaussian spatial kernel of scale `sigma`, unoriented (Binet) orientation kernel,
    /// standard discretisation.
    pub fn new(sigma: f64) -> Self {
        VarifoldParams {
            sigma,
            spatial: SpatialKernel::default(),
            orientation: OrientationKernel::default(),
            discretization: Discretization::default(),
            precision: Precision::default(),
            truncation: 0.0,
        }
    }

    /// σ finite and > 0, σ_n finite and > 0 for the kernels that use it, truncation in [0, 1).
    pub fn validate(&self) -> Result<(), Error> {
        positive("sigma", self.sigma)?;
        if !(self.truncation >= 0.0 && self.truncation < 1.0) {
            return Err(Error::BadParameter {
                name: "truncation".to_string(),
                message: format!("{} is not in [0, 1)", self.truncation),
            });
        }
        match self.orientation.sigma_n() {
            Some(sigma_n) => positive("sigma_n", sigma_n),
            None => Ok(()),
        }
    }
}

fn positive(name: &str, value: f64) -> Result<(), Error> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::BadParameter {
            name: name.to_string(),
            message: format!("{value} is not a finite number > 0"),
        })
    }
}
