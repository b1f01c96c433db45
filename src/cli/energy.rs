//! `elastica energy MESH0 MESH1 [MESH…]`: the H2 path energy of registered frames (one
//! connectivity), its six terms and the norm of its gradient with respect to all frames and to
//! the interior frames (all but the first and the last): the optimality measure of a boundary
//! problem, zero on a geodesic. The coefficients and the discretisation are those of
//! `--config FILE` (its `h2` and `discretization`), overridden by `--coeffs` and
//! `--discretization`.

use std::fmt;
use std::path::PathBuf;

use elastica::Error;
use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Terms, h2_path_energy};
use elastica::error::PathPoint;
use elastica::mesh::read_path;
use serde::Serialize;

use super::config::with_h2_flags;
use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Frames of the path (.ply or .obj), all with the first file's vertex count and faces.
    #[arg(required = true, num_args = 2..)]
    meshes: Vec<PathBuf>,
    /// TOML configuration (see `elastica config --print-defaults`): its `h2` coefficients and
    /// `discretization`; the flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// The coefficients a0,a1,b1,c1,d1,a2 (published convention: the trace term is weighted by
    /// (b1 − a1)/8), e.g. 1,1000,100,1,1,1 (required without --config).
    #[arg(long, allow_hyphen_values = true, required_unless_present = "config")]
    coeffs: Option<H2Coefficients>,
    /// standard (default), or reference (the published implementation's conventions).
    #[arg(long)]
    discretization: Option<Discretization>,
}

/// The report: energy and terms in the unit the coefficients imply (see `energy::h2`).
#[derive(Debug, Serialize)]
struct Report {
    energy: f64,
    terms: H2Terms<f64>,
    /// `‖∂E/∂(q⁰ … q^{N−1})‖₂`.
    gradient_norm: f64,
    /// `‖∂E/∂(q¹ … q^{N−2})‖₂` (0 for two frames).
    interior_gradient_norm: f64,
    #[serde(skip)]
    discretization: Discretization,
    #[serde(skip)]
    n_frames: usize,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    // The coefficients are checked by the energy (with the flags' messages, e.g. `invalid b1`).
    let config = with_h2_flags(args.config.as_deref(), args.coeffs, args.discretization)?;
    let path = read_path(&args.meshes)?;
    let result = h2_path_energy(&path, config.h2, config.discretization)
        .map_err(|e| locate(e, &args.meshes))?;
    let mut values = result.gradient.clone();
    values.push(result.energy);
    let meshes = path.meshes();
    let coordinates: Vec<&[[f64; 3]]> = meshes.iter().map(|m| m.vertices.as_slice()).collect();
    super::require_finite(
        "the H2 energy or its gradient",
        &values,
        &coordinates,
        None,
        false,
    )?;
    let norm = |g: &[f64]| g.iter().fold(0.0, |s, g| s + g * g).sqrt();
    let (g, k) = (&result.gradient, 3 * path.n_vertices());
    let interior = if g.len() > 2 * k {
        &g[k..g.len() - k]
    } else {
        &[]
    };
    output.emit(&Report {
        energy: result.energy,
        terms: result.terms,
        gradient_norm: norm(&result.gradient),
        interior_gradient_norm: norm(interior),
        discretization: config.discretization,
        n_frames: path.n_frames(),
    })
}

/// Names the file(s) behind a frame or midpoint the energy rejected.
fn locate(error: Error, paths: &[PathBuf]) -> Box<dyn std::error::Error> {
    match error {
        Error::InvalidData {
            at: Some(PathPoint::Frame(s)),
            defect,
        } => Box::new(Error::Invalid {
            path: paths[s].clone(),
            line: None,
            defect,
        }),
        Error::InvalidData {
            at: Some(PathPoint::Midpoint(s)),
            defect,
        } => format!(
            "midpoint of {} and {}: {defect}",
            paths[s].display(),
            paths[s + 1].display()
        )
        .into(),
        other => Box::new(other),
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "H2 path energy ({}, {} frames): {:.12e}",
            self.discretization, self.n_frames, self.energy
        )?;
        for (name, value) in H2Terms::<f64>::NAMES.iter().zip(self.terms.into_array()) {
            writeln!(f, "  {name} {value:.12e}")?;
        }
        writeln!(f, "  gradient norm {:.12e}", self.gradient_norm)?;
        writeln!(
            f,
            "  interior gradient norm {:.12e}",
            self.interior_gradient_norm
        )
    }
}
