//! H2 path energy of 10 frames on the body (13 348 vertices, default coefficients and fused
//! kernel; the linear path from pose p00 to pose p01, the 8 interior frames free): the time
//! ratios value + gradient / value and HVP / value + gradient, from interleaved medians.

use autodiff::{Dual, Tape, gradient, hvp, value};

use super::Plan;
use super::timing::{best_and_median, seconds};
use crate::config::Config;
use crate::error::Error;
use crate::mesh::Mesh;
use crate::problem::geodesic::{Parameterization, RegisteredGeodesic};

/// Frames of the H2 path.
pub const H2_FRAMES: usize = 10;

/// Timings of the H2 path energy on the body.
pub struct H2Ratios {
    /// Vertices per frame.
    pub vertices: usize,
    pub repetitions: usize,
    /// Median seconds of value, value + gradient, HVP.
    pub median: [f64; 3],
}

/// Value, value + gradient and HVP of the path energy between `bodies`, interleaved; the
/// repetitions fill the plan's H2 budget.
pub fn h2_ratios(plan: &Plan, bodies: &[Mesh; 2]) -> Result<H2Ratios, Error> {
    let n = bodies[0].n_vertices();
    let metric = Config::default().metric(&bodies[0].faces, n)?;
    let (start, end) = (bodies[0].positions_flat(), bodies[1].positions_flat());
    let problem =
        RegisteredGeodesic::new(&metric, &start, &end, H2_FRAMES, Parameterization::Vertices)?;
    let x = problem.initial();
    let direction: Vec<f64> = (0..x.len()).map(|i| (0.37 * i as f64).sin()).collect();
    let (mut tape, mut dual) = (Tape::<f64>::new(), Tape::<Dual<f64>>::new());
    let (mut grad, mut hv) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    let mut run = |k: usize| match k {
        0 => seconds(|| value(&problem, &mut tape, &x)),
        1 => seconds(|| gradient(&problem, &mut tape, &x, &mut grad)),
        _ => seconds(|| hvp(&problem, &mut dual, &x, &direction, &mut hv, None)),
    };
    let first: f64 = (0..3).map(&mut run).sum();
    let repetitions = plan.repetitions(first, plan.h2_seconds);
    let mut times: [Vec<f64>; 3] = Default::default();
    for _ in 0..repetitions {
        for (k, t) in times.iter_mut().enumerate() {
            t.push(run(k));
        }
    }
    Ok(H2Ratios {
        vertices: n,
        repetitions,
        median: times.map(|mut t| best_and_median(&mut t).1),
    })
}
