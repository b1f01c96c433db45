//! `elastica bench [--quick]`: a self-benchmark of this build on this machine, about 60 s
//! (`--quick`: under 10 s, smaller problems).
//!
//! Measured in one process, so that the ratios see the same machine load:
//!
//! * FMA calibration: independent chains `a ← a·b + c` on 256-bit vectors (4 × f64 or 8 × f32)
//!   with AVX2 + FMA when the CPU has them (else plain multiply-add on arrays), one thread, the
//!   fastest of many 5 ms runs (on a shared machine some of them run unpreempted). One FMA
//!   lane-op is 2 flops.
//! * Varifold throughput: value + gradient of `D(S, T)` with respect to the source's vertices on
//!   two icospheres (target prepared once in a `VarifoldTarget`, so one evaluation visits
//!   `|S|·(|S| + |T|)` face pairs: the source's self term and the cross term), in f64 and f32 on
//!   one thread and in f64 on two threads, interleaved. Per-core throughput is taken from the
//!   median repetition by the worker thread's CPU time (Linux; elsewhere the fastest by wall
//!   time), the two-thread speed-up from the median wall times. `FMA slots per pair` is the FMA lane-op
//!   rate divided by the pair rate, i.e. the number of FMA issue slots one pair costs: each
//!   evaluation is followed by a short FMA measurement on the same thread, the ratio is formed
//!   per evaluation (one clock-speed state) and its median reported, so that it compares across
//!   machines and turbo states.
//! * Certified truncation at σ = 0.025 m on the shipped Anny body (`data/anny/`, embedded in the
//!   binary): τ = 10⁻¹¹ against τ = 0, relative errors of `D` and of its gradient, the pair
//!   reduction of the truncation `total / covered` of `pair_stats`, and `total / evaluated`
//!   (kernel evaluations, where the symmetric self term evaluates each pair once).
//! * H2 path energy of 10 frames on the body (13 348 vertices, default coefficients and fused
//!   kernel; the linear path from pose p00 to pose p01, the 8 interior frames free): the time
//!   ratios value + gradient / value and HVP / value + gradient, from interleaved medians.

use std::fmt;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use autodiff::{Dual, Tape, gradient, hvp, value};
use elastica::config::Config;
use elastica::energy::varifold::{
    PairStats, Precision, VarifoldParams, VarifoldTarget, pair_stats,
    varifold_distance_from_positions,
};
use elastica::error::Error;
use elastica::mesh::Mesh;
use elastica::mesh::generators::{Axis, bend, icosphere};
use elastica::mesh::geometry::FaceIndex;
use elastica::mesh::io::ply;
use elastica::mesh::remesh::decimate;
use elastica::problem::geodesic::{Parameterization, RegisteredGeodesic};
use rayon::ThreadPool;
use serde::Serialize;

use super::{CommandResult, Output};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Smaller problems and fewer repetitions (under 10 s; for tests and a first look).
    #[arg(long)]
    quick: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    quiet: bool,
}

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

/// σ of the truncation measurement, in metres (the finest scale of a body matching schedule).
const TRUNCATION_SIGMA: f64 = 0.025;
/// τ of the truncation measurement: the largest power of ten whose certified bound on the body
/// stays below 10⁻⁹ of `D` (6.9·10⁻¹⁰; 10⁻¹⁰ gives 7·10⁻⁹).
const TRUNCATION_TAU: f64 = 1e-11;
/// Frames of the H2 path.
const H2_FRAMES: usize = 10;

/// Sizes and time budgets of one run.
struct Plan {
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
    fn new(quick: bool) -> Self {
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

/// The report; rates are per second, times in seconds, `*_per_core` on one thread.
#[derive(Debug, Serialize)]
struct Report {
    quick: bool,
    /// CPU has AVX2 / FMA (runtime detection; false off x86-64).
    avx2: bool,
    fma: bool,
    /// `avx2+fma`, or `mul+add` when the fallback loop was timed.
    fma_path: &'static str,
    /// Threads of the default pool (what the solvers use).
    threads: usize,
    /// One-minute load average when the run started (Linux `/proc/loadavg`; null elsewhere):
    /// above about `threads − 1` other work competes and the two-thread figures mean little.
    load_average: Option<f64>,
    /// 2 × FMA lane-ops/s, in 10⁹ (f64 lanes).
    fma_gflops_per_core: f64,
    fma_f32_gflops_per_core: f64,
    fma_f64_lane_ops_per_s_per_core: f64,
    fma_f32_lane_ops_per_s_per_core: f64,

    varifold_source_faces: usize,
    varifold_target_faces: usize,
    /// `|S|·(|S| + |T|)`.
    varifold_pairs_per_evaluation: u64,
    varifold_repetitions: usize,
    /// Clock of the per-core figures: `thread-cpu` (CPU time of the worker thread, so other
    /// work on the machine does not count) or `wall`.
    varifold_clock: &'static str,
    /// One-thread seconds per evaluation by that clock (median by CPU time, fastest by wall).
    varifold_f64_seconds: f64,
    varifold_f32_seconds: f64,
    /// Median wall seconds of one evaluation, one and two threads (f64).
    varifold_f64_wall_seconds: f64,
    varifold_f64_two_thread_seconds: f64,
    varifold_f64_pairs_per_s_per_core: f64,
    varifold_f32_pairs_per_s_per_core: f64,
    /// Median one-thread wall time / median two-thread wall time (f64).
    varifold_two_thread_speedup: f64,
    /// FMA lane-ops/s ÷ pairs/s: FMA issue slots per pair (median of per-repetition ratios, the
    /// FMA rate measured right after each evaluation).
    varifold_f64_fma_slots_per_pair: f64,
    varifold_f32_fma_slots_per_pair: f64,
    /// |D_f32 − D_f64| / |D_f64| on the throughput meshes.
    varifold_f32_rel_error: f64,

    truncation_source_faces: usize,
    truncation_target_faces: usize,
    truncation_pairs_total: u64,
    truncation_pairs_covered: u64,
    truncation_pairs_evaluated: u64,
    /// `total / covered` pairs at τ = 10⁻¹¹, σ = 0.025 m: what the truncation skips.
    truncation_pair_reduction_sigma_0_025: f64,
    /// `total / evaluated`: kernel evaluations, the symmetric self term included.
    truncation_evaluation_reduction_sigma_0_025: f64,
    /// max of the two errors below.
    truncation_rel_error_sigma_0_025: f64,
    /// |D_τ − D_0| / |D_0|.
    truncation_rel_error_value_sigma_0_025: f64,
    /// ‖g_τ − g_0‖ / ‖g_0‖.
    truncation_rel_error_gradient_sigma_0_025: f64,
    /// `pair_stats`' certified bound on |D_τ − D_0|, relative to D_0.
    truncation_rel_bound_sigma_0_025: f64,
    /// Wall time of one exact / one truncated evaluation (all threads, target prepared).
    truncation_exact_seconds: f64,
    truncation_truncated_seconds: f64,

    h2_vertices: usize,
    h2_frames: usize,
    h2_repetitions: usize,
    h2_value_seconds: f64,
    h2_grad_seconds: f64,
    h2_hvp_seconds: f64,
    /// Median (value + gradient) time / median value time.
    h2_grad_over_value: f64,
    /// Median HVP time / median (value + gradient) time.
    hvp_over_grad: f64,

    seconds: f64,
}

pub(crate) fn run(args: &Args, output: Output) -> CommandResult {
    let started = Instant::now();
    let load_average = load_average();
    let plan = Plan::new(args.quick);
    let progress = |what: &str| {
        if !args.quiet {
            eprintln!(
                "elastica bench: {what} ({:.1} s)",
                started.elapsed().as_secs_f64()
            );
        }
    };
    let single = pool(1)?;
    let double = pool(2)?;

    progress("FMA calibration");
    let fma = calibrate(&plan);

    progress("varifold throughput");
    let through = throughput(&plan, &fma.probe, &single, &double)?;

    progress("varifold truncation on the body");
    let bodies = [body(0)?, body(1)?];
    let trunc = truncation(&plan, &bodies)?;

    progress("H2 path energy on the body");
    let h2 = h2_ratios(&plan, &bodies)?;

    let pairs = through.pairs as f64;
    let (f64_rate, f32_rate) = (pairs / through.core[0], pairs / through.core[1]);
    let report = Report {
        quick: args.quick,
        avx2: fma.avx2,
        fma: fma.fma,
        fma_path: fma.path,
        threads: rayon::current_num_threads(),
        load_average,
        fma_gflops_per_core: 2.0 * fma.f64_lane_ops / 1e9,
        fma_f32_gflops_per_core: 2.0 * fma.f32_lane_ops / 1e9,
        fma_f64_lane_ops_per_s_per_core: fma.f64_lane_ops,
        fma_f32_lane_ops_per_s_per_core: fma.f32_lane_ops,
        varifold_source_faces: through.faces.0,
        varifold_target_faces: through.faces.1,
        varifold_pairs_per_evaluation: through.pairs,
        varifold_repetitions: through.repetitions,
        varifold_clock: if through.cpu_clock {
            "thread-cpu"
        } else {
            "wall"
        },
        varifold_f64_seconds: through.core[0],
        varifold_f32_seconds: through.core[1],
        varifold_f64_wall_seconds: through.wall[0],
        varifold_f64_two_thread_seconds: through.wall[2],
        varifold_f64_pairs_per_s_per_core: f64_rate,
        varifold_f32_pairs_per_s_per_core: f32_rate,
        varifold_two_thread_speedup: through.wall[0] / through.wall[2],
        varifold_f64_fma_slots_per_pair: through.slots[0],
        varifold_f32_fma_slots_per_pair: through.slots[1],
        varifold_f32_rel_error: through.f32_rel_error,
        truncation_source_faces: trunc.faces.0,
        truncation_target_faces: trunc.faces.1,
        truncation_pairs_total: trunc.stats.total,
        truncation_pairs_covered: trunc.stats.covered,
        truncation_pairs_evaluated: trunc.stats.evaluated,
        truncation_pair_reduction_sigma_0_025: trunc.stats.total as f64
            / trunc.stats.covered.max(1) as f64,
        truncation_evaluation_reduction_sigma_0_025: trunc.stats.total as f64
            / trunc.stats.evaluated.max(1) as f64,
        truncation_rel_error_sigma_0_025: trunc.value_error.max(trunc.gradient_error),
        truncation_rel_error_value_sigma_0_025: trunc.value_error,
        truncation_rel_error_gradient_sigma_0_025: trunc.gradient_error,
        truncation_rel_bound_sigma_0_025: trunc.stats.dropped_bound / trunc.exact_value.abs(),
        truncation_exact_seconds: trunc.seconds.0,
        truncation_truncated_seconds: trunc.seconds.1,
        h2_vertices: h2.vertices,
        h2_frames: H2_FRAMES,
        h2_repetitions: h2.repetitions,
        h2_value_seconds: h2.median[0],
        h2_grad_seconds: h2.median[1],
        h2_hvp_seconds: h2.median[2],
        h2_grad_over_value: h2.median[1] / h2.median[0],
        hvp_over_grad: h2.median[2] / h2.median[1],
        seconds: started.elapsed().as_secs_f64(),
    };
    output.emit(&report)
}

fn pool(threads: usize) -> Result<ThreadPool, rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build()
}

/// The one-minute load average (first field of `/proc/loadavg`).
fn load_average() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Body `i` of [`BODY`], decoded from the embedded bytes.
fn body(i: usize) -> Result<Mesh, Error> {
    let (name, bytes) = BODY[i];
    ply::from_bytes(bytes, Path::new(name))
}

/// Minimum and median of `times` (not empty).
fn best_and_median(times: &mut [f64]) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2])
}

/// Wall seconds of one call of `f`.
fn seconds<R>(f: impl FnOnce() -> R) -> f64 {
    let start = Instant::now();
    black_box(f());
    start.elapsed().as_secs_f64()
}

// ---------------------------------------------------------------------------------------------
// FMA calibration

/// Independent accumulator chains: at least (FMA latency) × (256-bit FMAs per cycle) in flight
/// (Zen 1: 5 × 1, its two 128-bit pipes taking one 256-bit FMA per cycle; Haswell to Skylake:
/// 4–5 × 2), and few enough to stay in the 16 vector registers with `b` and `c`.
const CHAINS: usize = 12;

/// Calibrated single-thread FMA rates.
struct Fma {
    avx2: bool,
    fma: bool,
    path: &'static str,
    /// FMA lane-ops per second (f64 lanes, f32 lanes).
    f64_lane_ops: f64,
    f32_lane_ops: f64,
    /// The probe of the calibration, reused between the varifold timings.
    probe: FmaProbe,
}

/// `b` and `c` of the chains `a ← a·b + c`: `b < 1` keeps every chain bounded (it converges to
/// `c / (1 − b)`), so no lane overflows or becomes subnormal.
const F64_BC: (f64, f64) = (0.999_999_9, 1e-7);
const F32_BC: (f32, f32) = (0.999_9, 1e-4);

/// `CHAINS` chains of 4 f64 lanes, `a ← fma(a, b, c)`, `iterations` steps; returns the sum of
/// all lanes (so that nothing is dead code).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn chains_f64_fma(iterations: u64, seed: f64) -> f64 {
    use std::arch::x86_64::*;
    let b = _mm256_set1_pd(black_box(F64_BC.0));
    let c = _mm256_set1_pd(black_box(F64_BC.1));
    let mut acc = [_mm256_setzero_pd(); CHAINS];
    for (k, a) in acc.iter_mut().enumerate() {
        *a = _mm256_set1_pd(seed + k as f64);
    }
    for _ in 0..iterations {
        for a in acc.iter_mut() {
            *a = _mm256_fmadd_pd(*a, b, c);
        }
    }
    let mut sum = _mm256_setzero_pd();
    for a in acc {
        sum = _mm256_add_pd(sum, a);
    }
    let half = _mm_add_pd(_mm256_castpd256_pd128(sum), _mm256_extractf128_pd::<1>(sum));
    _mm_cvtsd_f64(_mm_hadd_pd(half, half))
}

/// As [`chains_f64_fma`] with 8 f32 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn chains_f32_fma(iterations: u64, seed: f32) -> f32 {
    use std::arch::x86_64::*;
    let b = _mm256_set1_ps(black_box(F32_BC.0));
    let c = _mm256_set1_ps(black_box(F32_BC.1));
    let mut acc = [_mm256_setzero_ps(); CHAINS];
    for (k, a) in acc.iter_mut().enumerate() {
        *a = _mm256_set1_ps(seed + k as f32);
    }
    for _ in 0..iterations {
        for a in acc.iter_mut() {
            *a = _mm256_fmadd_ps(*a, b, c);
        }
    }
    let mut sum = _mm256_setzero_ps();
    for a in acc {
        sum = _mm256_add_ps(sum, a);
    }
    let half = _mm_add_ps(_mm256_castps256_ps128(sum), _mm256_extractf128_ps::<1>(sum));
    let quarter = _mm_hadd_ps(half, half);
    _mm_cvtss_f32(_mm_hadd_ps(quarter, quarter))
}

/// The fallback: `CHAINS` chains of `L` lanes, `a ← a·b + c` (a multiply and an add, not
/// fused), `iterations` steps; returns the sum of all lanes.
fn chains_plain<T, const L: usize>(iterations: u64, seed: T, (b, c): (T, T)) -> T
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<Output = T> + From<u8>,
{
    let (b, c) = (black_box(b), black_box(c));
    let mut acc = [[seed; L]; CHAINS];
    for (k, chain) in acc.iter_mut().enumerate() {
        for lane in chain.iter_mut() {
            *lane = *lane + T::from(k as u8);
        }
    }
    for _ in 0..iterations {
        for chain in acc.iter_mut() {
            for lane in chain.iter_mut() {
                *lane = *lane * b + c;
            }
        }
    }
    acc.iter()
        .flatten()
        .fold(T::from(0), |sum, &lane| sum + lane)
}

/// Whether the CPU has AVX2 and FMA.
fn cpu_features() -> (bool, bool) {
    #[cfg(target_arch = "x86_64")]
    {
        (
            std::arch::is_x86_feature_detected!("avx2"),
            std::arch::is_x86_feature_detected!("fma"),
        )
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        (false, false)
    }
}

/// One chain run of `iterations` steps in f64 (`wide` false) or f32 lanes, on the fast path
/// when `fast`.
fn run_chains(fast: bool, wide: bool, iterations: u64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if fast {
        // SAFETY: `fast` is set only when the CPU reports both AVX2 and FMA (`cpu_features`),
        // which is all the target-feature functions require.
        return unsafe {
            if wide {
                f64::from(chains_f32_fma(iterations, black_box(1.0)))
            } else {
                chains_f64_fma(iterations, black_box(1.0))
            }
        };
    }
    let _ = fast;
    if wide {
        f64::from(chains_plain::<f32, 8>(iterations, black_box(1.0), F32_BC))
    } else {
        chains_plain::<f64, 4>(iterations, black_box(1.0), F64_BC)
    }
}

/// Length of one FMA run: short enough that some runs see no preemption on a loaded machine,
/// long enough for the clock's resolution and the loop's start-up not to matter.
const FMA_RUN_SECONDS: f64 = 0.005;
/// FMA runs (best kept) after each varifold repetition.
const FMA_BURST_RUNS: usize = 4;

/// Step counts of the two chain loops (f64 lanes, f32 lanes) for runs of `FMA_RUN_SECONDS`.
#[derive(Clone, Copy)]
struct FmaProbe {
    fast: bool,
    steps: [u64; 2],
}

impl FmaProbe {
    /// Doubles the steps until a run takes 1 ms, then scales them to `FMA_RUN_SECONDS`.
    fn new(fast: bool) -> Self {
        let steps = [false, true].map(|wide| {
            let mut steps = 1u64 << 10;
            let mut elapsed = seconds(|| run_chains(fast, wide, steps));
            while elapsed < 1e-3 {
                steps *= 2;
                elapsed = seconds(|| run_chains(fast, wide, steps));
            }
            ((steps as f64 * FMA_RUN_SECONDS / elapsed) as u64).max(1)
        });
        FmaProbe { fast, steps }
    }

    /// FMA lane-ops per second, `steps · CHAINS · lanes / seconds`, of the fastest of `runs`
    /// runs (wall time; preempted runs are only slower), f64 lanes (`wide` false) or f32 lanes.
    fn best_rate(&self, wide: bool, runs: usize) -> f64 {
        let (steps, lanes) = if wide {
            (self.steps[1], 8)
        } else {
            (self.steps[0], 4)
        };
        let best = (0..runs.max(1))
            .map(|_| seconds(|| run_chains(self.fast, wide, steps)))
            .fold(f64::INFINITY, f64::min);
        (steps * (CHAINS * lanes) as u64) as f64 / best
    }
}

fn calibrate(plan: &Plan) -> Fma {
    let (avx2, fma) = cpu_features();
    let fast = avx2 && fma;
    let probe = FmaProbe::new(fast);
    Fma {
        avx2,
        fma,
        path: if fast { "avx2+fma" } else { "mul+add" },
        f64_lane_ops: probe.best_rate(false, plan.fma_runs),
        f32_lane_ops: probe.best_rate(true, plan.fma_runs),
        probe,
    }
}

/// CPU seconds the calling thread has run (Linux `/proc/thread-self/schedstat`, first field in
/// ns; updated at least every scheduler tick, so good to a few ms).
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Shortest timed window of evaluations: long against the few-ms resolution of the CPU clock.
const MIN_WINDOW_SECONDS: f64 = 0.1;

/// Wall and (when known) CPU seconds of `f` on the calling thread.
fn wall_and_cpu<R>(f: impl FnOnce() -> R) -> (R, f64, Option<f64>) {
    let (start, cpu) = (Instant::now(), thread_cpu_seconds());
    let r = black_box(f());
    let wall = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_seconds().zip(cpu).map(|(b, a)| b - a);
    (r, wall, cpu)
}

// ---------------------------------------------------------------------------------------------
// Varifold throughput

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
struct Throughput {
    faces: (usize, usize),
    pairs: u64,
    repetitions: usize,
    /// Whether `core` holds CPU times.
    cpu_clock: bool,
    /// One-thread seconds per evaluation (f64, f32): the median by the worker thread's CPU time
    /// when the platform reports it (other work on the machine does not count, and the clock's
    /// tick-sized errors are symmetric), else the fastest by wall time (preemption only slows).
    core: [f64; 2],
    /// Median wall seconds `[f64 one thread, f32 one thread, f64 two threads]`.
    wall: [f64; 3],
    /// Medians over the repetitions of `(FMA lane-op rate measured right after) · (one-thread
    /// time) / pairs`, f64 and f32: FMA slots per pair, each from one clock-speed state.
    slots: [f64; 2],
    f32_rel_error: f64,
}

fn throughput(
    plan: &Plan,
    fma: &FmaProbe,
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
                let rate = single.install(|| fma.best_rate(k == 1, FMA_BURST_RUNS));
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

// ---------------------------------------------------------------------------------------------
// Truncation

struct Truncation {
    faces: (usize, usize),
    stats: PairStats,
    exact_value: f64,
    value_error: f64,
    gradient_error: f64,
    /// (exact, truncated) wall seconds.
    seconds: (f64, f64),
}

/// Pair counts and certified bound of the truncated evaluation (`pair_stats`, called only here).
fn truncated_pairs(
    source: &Mesh,
    target: &Mesh,
    params: &VarifoldParams,
) -> Result<PairStats, Error> {
    pair_stats(source, target, params)
}

fn truncation(plan: &Plan, bodies: &[Mesh; 2]) -> Result<Truncation, Error> {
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

// ---------------------------------------------------------------------------------------------
// H2

struct H2Ratios {
    vertices: usize,
    repetitions: usize,
    /// Median seconds of value, value + gradient, HVP.
    median: [f64; 3],
}

fn h2_ratios(plan: &Plan, bodies: &[Mesh; 2]) -> Result<H2Ratios, Error> {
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

// ---------------------------------------------------------------------------------------------
// Text report

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mode = if self.quick { ", quick" } else { "" };
        let load = self
            .load_average
            .map_or(String::new(), |l| format!(", load average {l:.2} at start"));
        writeln!(
            f,
            "elastica bench ({} threads, AVX2 {}, FMA {}{load}{mode}): {:.1} s",
            self.threads,
            yes(self.avx2),
            yes(self.fma),
            self.seconds
        )?;
        let row = |f: &mut fmt::Formatter<'_>, name: &str, value: String| {
            writeln!(f, "  {name:<46} {value}")
        };
        writeln!(f, "FMA calibration, one thread ({}):", self.fma_path)?;
        row(
            f,
            "f64 GFLOP/s (FMA = 2 flops)",
            format!("{:.2}", self.fma_gflops_per_core),
        )?;
        row(
            f,
            "f32 GFLOP/s",
            format!("{:.2}", self.fma_f32_gflops_per_core),
        )?;
        row(
            f,
            "f64 / f32 FMA lane-ops per s",
            format!(
                "{:.3e} / {:.3e}",
                self.fma_f64_lane_ops_per_s_per_core, self.fma_f32_lane_ops_per_s_per_core
            ),
        )?;
        writeln!(
            f,
            "varifold value + gradient, {} x {} faces, {:.3e} pairs, {} repetitions ({} clock):",
            self.varifold_source_faces,
            self.varifold_target_faces,
            self.varifold_pairs_per_evaluation as f64,
            self.varifold_repetitions,
            self.varifold_clock
        )?;
        row(
            f,
            "f64 pairs/s/core (FMA slots per pair)",
            format!(
                "{:.3e} ({:.1}), {:.3} s",
                self.varifold_f64_pairs_per_s_per_core,
                self.varifold_f64_fma_slots_per_pair,
                self.varifold_f64_seconds
            ),
        )?;
        row(
            f,
            "f32 pairs/s/core (FMA slots per pair)",
            format!(
                "{:.3e} ({:.1}), {:.3} s; rel. diff of D {:.1e}",
                self.varifold_f32_pairs_per_s_per_core,
                self.varifold_f32_fma_slots_per_pair,
                self.varifold_f32_seconds,
                self.varifold_f32_rel_error
            ),
        )?;
        row(
            f,
            "two-thread speed-up (f64, medians)",
            format!("{:.2}x", self.varifold_two_thread_speedup),
        )?;
        writeln!(
            f,
            "varifold truncation tau = {TRUNCATION_TAU:e}, sigma = 0.025 m, body {} x {} faces:",
            self.truncation_source_faces, self.truncation_target_faces
        )?;
        row(
            f,
            "pairs total / covered",
            format!(
                "{} / {} = {:.2}x",
                self.truncation_pairs_total,
                self.truncation_pairs_covered,
                self.truncation_pair_reduction_sigma_0_025
            ),
        )?;
        row(
            f,
            "kernel evaluations (symmetric self term)",
            format!(
                "{} = {:.2}x fewer",
                self.truncation_pairs_evaluated, self.truncation_evaluation_reduction_sigma_0_025
            ),
        )?;
        row(
            f,
            "rel. error of D / of gradient (bound on D)",
            format!(
                "{:.2e} / {:.2e} ({:.2e})",
                self.truncation_rel_error_value_sigma_0_025,
                self.truncation_rel_error_gradient_sigma_0_025,
                self.truncation_rel_bound_sigma_0_025
            ),
        )?;
        row(
            f,
            "exact / truncated time (all threads)",
            format!(
                "{:.3} s / {:.3} s",
                self.truncation_exact_seconds, self.truncation_truncated_seconds
            ),
        )?;
        writeln!(
            f,
            "H2 path energy, body {} vertices, {} frames, medians of {}:",
            self.h2_vertices, self.h2_frames, self.h2_repetitions
        )?;
        row(
            f,
            "value / value+gradient / HVP",
            format!(
                "{:.1} / {:.1} / {:.1} ms",
                1e3 * self.h2_value_seconds,
                1e3 * self.h2_grad_seconds,
                1e3 * self.h2_hvp_seconds
            ),
        )?;
        row(
            f,
            "grad/value, HVP/grad",
            format!(
                "{:.2}x, {:.2}x",
                self.h2_grad_over_value, self.hvp_over_grad
            ),
        )
    }
}

fn yes(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}
