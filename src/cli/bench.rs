//! `elastica bench [--quick]`: a self-benchmark of this build on this machine, about 60 s
//! (`--quick`: under 10 s, smaller problems). The measurements are `elastica::bench`'s (see
//! there for how each is taken); this command runs them in order and reports the figures.

use std::fmt;
use std::time::Instant;

use elastica::bench::{self, H2_FRAMES, Plan, TRUNCATION_TAU};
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
    let load_average = bench::load_average();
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
    let fma = bench::calibrate(&plan);

    progress("varifold throughput");
    let through = bench::throughput(&plan, &fma, &single, &double)?;

    progress("varifold truncation on the body");
    let bodies = [bench::body(0)?, bench::body(1)?];
    let trunc = bench::truncation(&plan, &bodies)?;

    progress("H2 path energy on the body");
    let h2 = bench::h2_ratios(&plan, &bodies)?;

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
