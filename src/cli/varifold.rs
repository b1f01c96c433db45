//! `elastica varifold SOURCE TARGET --sigma S`: the varifold distance² of two meshes of any
//! connectivity and the norm of its gradient with respect to the source's vertices.

use std::fmt;
use std::path::PathBuf;

use clap::ValueEnum;
use elastica::energy::varifold::{
    Discretization, OrientationKernel, Precision, SpatialKernel, VarifoldParams, varifold,
};
use elastica::mesh::read_mesh;
use serde::Serialize;

use super::{CommandResult, Output};

/// Orientation kernel names.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Kernel {
    Current,
    Absolute,
    Unoriented,
    Oriented,
    UnorientedGaussian,
    Constant,
}

/// Spatial kernel names.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Spatial {
    Gaussian,
    Cauchy,
}

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Source mesh (.ply or .obj); the gradient is taken with respect to its vertices.
    source: PathBuf,
    /// Target mesh (.ply or .obj), any connectivity.
    target: PathBuf,
    /// Spatial scale σ in the meshes' unit (e.g. 0.4 down to 0.025 for bodies in metres).
    #[arg(long, allow_hyphen_values = true)]
    sigma: f64,
    /// Orientation kernel ζ(u) of the normals' cosine u: current u, absolute |u|, unoriented
    /// (Binet) u², oriented exp(2(u−1)/σ_n²), unoriented-gaussian exp(2(u²−1)/σ_n²), constant 1.
    #[arg(long, value_enum, default_value_t = Kernel::Unoriented)]
    kernel: Kernel,
    /// σ_n of the oriented and unoriented-gaussian kernels (required by those, refused by the
    /// others).
    #[arg(long, allow_hyphen_values = true)]
    sigma_n: Option<f64>,
    /// Spatial kernel: exp(−r²/σ²) or 1/(1 + r²/σ²).
    #[arg(long, value_enum, default_value_t = Spatial::Gaussian)]
    spatial: Spatial,
    /// standard (exact areas), or reference (areas clamped below at 1e-3 as the published code).
    #[arg(long, default_value_t = Discretization::Standard)]
    discretization: Discretization,
    /// Pair arithmetic: f64, or f32 with f64 sums across blocks (about 1e-5 relative).
    #[arg(long, value_enum, default_value_t = PrecisionArg::F64)]
    precision: PrecisionArg,
    /// Certified truncation τ in [0, 1): skip face blocks whose kernel bound is ≤ τ; each inner
    /// product then loses at most τ · (source area) · (target area). 0 is exact.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    truncation: f64,
}

/// Pair arithmetic names.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum PrecisionArg {
    F64,
    F32,
}

impl Args {
    fn params(&self) -> Result<VarifoldParams, String> {
        let needs = matches!(self.kernel, Kernel::Oriented | Kernel::UnorientedGaussian);
        let name = self
            .kernel
            .to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default();
        let sigma_n = match (needs, self.sigma_n) {
            (true, Some(s)) => s,
            (true, None) => return Err(format!("--kernel {name} needs --sigma-n")),
            (false, Some(_)) => {
                return Err(format!("--sigma-n has no effect with --kernel {name}"));
            }
            (false, None) => 0.0,
        };
        let orientation = match self.kernel {
            Kernel::Current => OrientationKernel::Current,
            Kernel::Absolute => OrientationKernel::Absolute,
            Kernel::Unoriented => OrientationKernel::Unoriented,
            Kernel::Oriented => OrientationKernel::Oriented { sigma_n },
            Kernel::UnorientedGaussian => OrientationKernel::UnorientedGaussian { sigma_n },
            Kernel::Constant => OrientationKernel::Constant,
        };
        let spatial = match self.spatial {
            Spatial::Gaussian => SpatialKernel::Gaussian,
            Spatial::Cauchy => SpatialKernel::Cauchy,
        };
        Ok(VarifoldParams {
            sigma: self.sigma,
            spatial,
            orientation,
            discretization: self.discretization,
            precision: match self.precision {
                PrecisionArg::F64 => Precision::F64,
                PrecisionArg::F32 => Precision::F32,
            },
            truncation: self.truncation,
        })
    }
}

/// The report: `D` in unit⁴ (areas², orientation kernels are dimensionless), its gradient norm
/// in unit³.
#[derive(Debug, Serialize)]
struct Report {
    distance2: f64,
    gradient_norm: f64,
    #[serde(skip)]
    params: VarifoldParams,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let params = args.params()?;
    params.validate()?;
    let (source, target) = (read_mesh(&args.source)?, read_mesh(&args.target)?);
    let (distance2, gradient) = varifold(&source, &target, &params)?;
    output.emit(&Report {
        distance2,
        gradient_norm: gradient.iter().map(|g| g * g).sum::<f64>().sqrt(),
        params,
    })
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.params;
        writeln!(
            f,
            "varifold distance² ({:?} × {:?}, σ = {}, {}): {:.12e}",
            p.spatial, p.orientation, p.sigma, p.discretization, self.distance2
        )?;
        writeln!(f, "  gradient norm {:.12e}", self.gradient_norm)
    }
}
