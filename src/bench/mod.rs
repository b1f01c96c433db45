//! The measurements of `elastica bench`: a self-benchmark of this build on this machine, about
//! 60 s (a quick [`Plan`]: under 10 s, smaller problems).
//!
//! Measured in one process, so that the ratios see the same machine load: the FMA calibration
//! ([`calibrate`]), the varifold throughput ([`throughput`]), the certified truncation on the
//! shipped body ([`truncation`]) and the derivative cost ratios of the H2 path energy on the
//! body ([`h2_ratios`]), in that order; each module's head says how it measures.

mod fma;
mod h2;
mod timing;
mod varifold;

use std::path::Path;

pub use fma::{Fma, calibrate};
pub use h2::{H2_FRAMES, H2Ratios, h2_ratios};
pub use timing::load_average;
pub use varifold::{TRUNCATION_TAU, Throughput, Truncation, throughput, truncation};

use crate::error::Error;
use crate::mesh::Mesh;
use crate::mesh::io::ply;

/// The shipped bodies (metres, +z up; `data/anny/README.txt`), embedded so that the binary runs
/// from anywhere: pose p00 (arms raised) and p01 (T pose) of subject s00, one face list.
const BODY: [(&str, &[u8]); 2] = [
    (
        "data/anny/s00_p00.ply",
        include_bytes!("../../data/anny/s00_p00.ply"),
    ),
    (
        "data/anny/s00_p01.ply",
        include_bytes!("../../data/anny/s00_p01.ply"),
    ),
];

/// Sizes and time budgets of one run.
pub struct Plan {
    /// Icosphere subdivision level of the varifold throughput meshes (level `l` has `20·4^l`
    /// faces).
    sphere_level: u32,
    /// Faces the body is decimated to for the truncation measurement (`None`: full body).
    body_faces: Option<usize>,
    /// Short FMA runs (best kept) of the calibration, per lane width.
    fma_runs: usize,
    /// Seconds of all varifold repetitions together.
    varifold_seconds: f64,
    /// Seconds of all H2 repetitions together.
    h2_seconds: f64,
    /// Repetitions: at least, at most.
    repetitions: (usize, usize),
}

impl Plan {
    /// The full run (about 60 s), or with `quick` the short one (under 10 s).
    pub fn new(quick: bool) -> Self {
        if quick {
            Plan {
                sphere_level: 3,
                body_faces: Some(3000),
                fma_runs: 10,
                varifold_seconds: 1.0,
                h2_seconds: 1.5,
                repetitions: (3, 7),
            }
        } else {
            Plan {
                sphere_level: 4,
                body_faces: None,
                fma_runs: 60,
                varifold_seconds: 8.0,
                h2_seconds: 5.0,
                repetitions: (5, 15),
            }
        }
    }

    /// Repetitions of a measurement whose single run took `seconds`, to fill `budget`.
    fn repetitions(&self, seconds: f64, budget: f64) -> usize {
        let (min, max) = self.repetitions;
        ((budget / seconds.max(1e-9)) as usize).clamp(min, max)
    }
}

/// Shipped body `i < 2` (0: pose p00, 1: pose p01), decoded from the bytes embedded in the
/// library.
pub fn body(i: usize) -> Result<Mesh, Error> {
    let (name, bytes) = BODY[i];
    ply::from_bytes(bytes, Path::new(name))
}
