//! The varifold measurements.
//!
//! * Throughput: value + gradient of `D(S, T)` with respect to the source's vertices on two
//!   icospheres (target prepared once in a `VarifoldTarget`, so one evaluation visits
//!   `|S|·(|S| + |T|)` face pairs: the source's self term and the cross term), in f64 and f32 on
//!   one thread and in f64 on two threads, interleaved. Per-core throughput is taken from the
//!   median repetition by the worker thread's CPU time (Linux; elsewhere the fastest by wall
//!   time), the two-thread speed-up from the median wall times. `FMA slots per pair` is the FMA
//!   lane-op rate divided by the pair rate, i.e. the number of FMA issue slots one pair costs:
//!   each evaluation is followed by a short FMA measurement on the same thread, the ratio is
//!   formed per evaluation (one clock-speed state) and its median reported, so that it compares
//!   across machines and turbo states.
//! * Certified truncation at σ = 0.025 m on the shipped Anny body (`data/anny/`, embedded in the
//!   binary): τ = 10⁻¹¹ against τ = 0, relative errors of `D` and of its gradient, the pair
//!   reduction of the truncation `total / covered` of `pair_stats`, and `total / evaluated`
//!   (kernel evaluations, where the symmetric self term evaluates each pair once).

use std::hint::black_box;
use std::time::Instant;

use autodiff::Tape;
use rayon::ThreadPool;

use super::Plan;
use super::fma::Fma;
use super::timing::{best_and_median, wall_and_cpu};
use crate::energy::varifold::{
    PairStats, Precision, VarifoldParams, VarifoldTarget, pair_stats,
    varifold_distance_from_positions,
};
use crate::error::Error;
use crate::mesh::Mesh;
use crate::mesh::generators::{Axis, bend, icosphere};
use crate::mesh::geometry::FaceIndex;
use crate::mesh::remesh::decimate;

/// σ of the truncation measurement, in metres (the finest scale of a body matching schedule).
const TRUNCATION_SIGMA: f64 = 0.025;
/// τ of the truncation measurement: the largest power of ten whose certified bound on the body
/// stays below 10⁻⁹ of `D` (6.9·10⁻¹⁰; 10⁻¹⁰ gives 7·10⁻⁹).
pub const TRUNCATION_TAU: f64 = 1e-11;

/// FMA runs (best kept) after each varifold repetition.
const FMA_BURST_RUNS: usize = 4;

/// Shortest timed window of evaluations: long against the few-ms resolution of the CPU clock.
const MIN_WINDOW_SECONDS: f64 = 0.1;

/// A source (connectivity and positions) against a prepared target.
struct VarifoldCase {
    faces: FaceIndex,
    x: Vec<f64>,
    target: VarifoldTarget,
}

impl VarifoldCase {
    fn new(source: &Mesh, target: &Mesh, params: VarifoldParams) -> Result<Self, Error> {
        Ok(VarifoldCase {
            faces: FaceIndex::new(&source.faces, source.n_vertices())?,
            x: source.positions_flat(),
            target: VarifoldTarget::new(target, params)?,
        })
    }

    /// `D` and `∂D/∂x` (into `grad`) on a reused tape.
    fn evaluate(&self, tape: &mut Tape<f64>, grad: &mut [f64]) -> f64 {
        tape.clear();
        let q = tape.var(self.faces.n_vertices(), 3, &self.x);
        let d = varifold_distance_from_positions(q, &self.faces, &self.target);
        tape.backward(d);
        tape.grad_into(q, grad);
        d.item()
    }
}

/// Timings of f64 and f32 on one thread and f64 on two threads.
pub struct Throughput {
    /// Source and target faces.
    pub faces: (usize, usize),
    /// Face pairs per evaluation, `|S|·(|S| + |T|)`.
    pub pairs: u64,
    pub repetitions: usize,
    /// Whether `core` holds CPU times.
    pub cpu_clock: bool,
    /// One-thread seconds per evaluation (f64, f32): the median by the worker thread's CPU time
    /// when the platform reports it (other work on the machine does not count, and the clock's
    /// tick-sized errors are symmetric), else the fastest by wall time (preemption only slows).
    pub core: [f64; 2],
    /// Median wall seconds `[f64 one thread, f32 one thread, f64 two threads]`.
    pub wall: [f64; 3],
    /// Medians over the repetitions of `(FMA lane-op rate measured right after) · (one-thread
    /// time) / pairs`, f64 and f32: FMA slots per pair, each from one clock-speed state.
    pub slots: [f64; 2],
    /// |D_f32 − D_f64| / |D_f64|.
    pub f32_rel_error: f64,
}

/// The throughput measurement on icospheres of the plan's level: one-thread figures on
/// `single`, two-thread on `double`, the FMA rate after each repetition by `fma`'s probe.
pub fn throughput(
    plan: &Plan,
    fma: &Fma,
    single: &ThreadPool,
    double: &ThreadPool,
) -> Result<Throughput, Error> {
    let source = icosphere(plan.sphere_level, 1.0);
    let target = bend(&source, Axis::X, 0.8);
    let params = VarifoldParams::new(0.2);
    let f32_params = VarifoldParams {
        precision: Precision::F32,
        ..params
    };
    let cases = [
        VarifoldCase::new(&source, &target, params)?,
        VarifoldCase::new(&source, &target, f32_params)?,
    ];
    let mut tape = Tape::new();
    let mut grad = vec![0.0; cases[0].x.len()];
    let mut values = [0.0; 2];
    let mut cpu_clock = true;
    // (wall seconds, per-core seconds) per evaluation of `window` evaluations of variant `k`
    // (0: f64, 1: f32, 2: f64 on two threads, where the per-core entry is the wall time)
    let mut run = |k: usize, window: usize| {
        let case = &cases[usize::from(k == 1)];
        let mut timed = || {
            let mut d = 0.0;
            for _ in 0..window {
                d = case.evaluate(&mut tape, &mut grad);
            }
            d
        };
        if k == 2 {
            let start = Instant::now();
            double.install(|| black_box(timed()));
            let wall = start.elapsed().as_secs_f64() / window as f64;
            return (wall, wall);
        }
        let (d, wall, cpu) = single.install(|| wall_and_cpu(timed));
        values[k] = d;
        cpu_clock &= cpu.is_some();
        let per = |t: f64| t / window as f64;
        (per(wall), per(cpu.unwrap_or(wall)))
    };
    // the first run also warms up; its time sizes the windows and the repetitions
    let first = run(0, 1).0;
    let window = ((MIN_WINDOW_SECONDS / first).ceil() as usize).max(1);
    let repetitions = plan.repetitions(2.5 * first * window as f64, plan.varifold_seconds);
    let (fs, ft) = (source.n_faces() as u64, target.n_faces() as u64);
    let pairs = fs * (fs + ft);
    let mut wall: [Vec<f64>; 3] = Default::default();
    let mut core: [Vec<f64>; 2] = Default::default();
    let mut slots: [Vec<f64>; 2] = Default::default();
    for _ in 0..repetitions {
        for (k, w) in wall.iter_mut().enumerate() {
            let (seconds, per_core) = run(k, window);
            w.push(seconds);
            if k < 2 {
                // FMA rate right after the run, on the same worker thread
                let rate = single.install(|| fma.probe.best_rate(k == 1, FMA_BURST_RUNS));
                slots[k].push(rate * per_core / pairs as f64);
                core[k].push(per_core);
            }
        }
    }
    Ok(Throughput {
        faces: (source.n_faces(), target.n_faces()),
        pairs,
        repetitions,
        cpu_clock,
        core: core.map(|mut t| {
            let (best, median) = best_and_median(&mut t);
            if cpu_clock { median } else { best }
        }),
        wall: wall.map(|mut t| best_and_median(&mut t).1),
        slots: slots.map(|mut s| best_and_median(&mut s).1),
        f32_rel_error: ((values[1] - values[0]) / values[0]).abs(),
    })
}

/// The truncation measurement on the body.
pub struct Truncation {
    /// Source and target faces.
    pub faces: (usize, usize),
    /// `pair_stats` of the truncated evaluation.
    pub stats: PairStats,
    /// `D_0`.
    pub exact_value: f64,
    /// |D_τ − D_0| / |D_0|.
    pub value_error: f64,
    /// ‖g_τ − g_0‖ / ‖g_0‖.
    pub gradient_error: f64,
    /// (exact, truncated) wall seconds.
    pub seconds: (f64, f64),
}

/// Pair counts and certified bound of the truncated evaluation (`pair_stats`, called only here).
fn truncated_pairs(
    source: &Mesh,
    target: &Mesh,
    params: &VarifoldParams,
) -> Result<PairStats, Error> {
    pair_stats(source, target, params)
}

/// The truncation measurement on `bodies` (decimated to the plan's size): exact against
/// truncated at [`TRUNCATION_TAU`], σ = 0.025 m.
pub fn truncation(plan: &Plan, bodies: &[Mesh; 2]) -> Result<Truncation, Error> {
    let (source, target) = match plan.body_faces {
        Some(n) => (decimate(&bodies[0], n), decimate(&bodies[1], n)),
        None => (bodies[0].clone(), bodies[1].clone()),
    };
    let exact = VarifoldParams::new(TRUNCATION_SIGMA);
    let truncated = VarifoldParams {
        truncation: TRUNCATION_TAU,
        ..exact
    };
    let evaluate = |params: VarifoldParams| -> Result<(f64, Vec<f64>, f64), Error> {
        let case = VarifoldCase::new(&source, &target, params)?;
        let (mut tape, mut grad) = (Tape::new(), vec![0.0; case.x.len()]);
        let start = Instant::now();
        let d = case.evaluate(&mut tape, &mut grad);
        Ok((d, grad, start.elapsed().as_secs_f64()))
    };
    let (d0, g0, t0) = evaluate(exact)?;
    let (d1, g1, t1) = evaluate(truncated)?;
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let gradient_error =
        norm(&mut g1.iter().zip(&g0).map(|(a, b)| a - b)) / norm(&mut g0.iter().copied());
    Ok(Truncation {
        faces: (source.n_faces(), target.n_faces()),
        stats: truncated_pairs(&source, &target, &truncated)?,
        exact_value: d0,
        value_error: ((d1 - d0) / d0).abs(),
        gradient_error,
        seconds: (t0, t1),
    })
}
