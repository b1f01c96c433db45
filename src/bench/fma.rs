//! FMA calibration: independent chains `a ← a·b + c` on 256-bit vectors (4 × f64 or 8 × f32)
//! with AVX2 + FMA when the CPU has them (else plain multiply-add on arrays), one thread, the
//! fastest of many 5 ms runs (on a shared machine some of them run unpreempted). One FMA
//! lane-op is 2 flops.

use std::hint::black_box;

use super::Plan;
use super::timing::seconds;

/// Independent accumulator chains: at least (FMA latency) × (256-bit FMAs per cycle) in flight
/// (Zen 1: 5 × 1, its two 128-bit pipes taking one 256-bit FMA per cycle; Haswell to Skylake:
/// 4–5 × 2), and few enough to stay in the 16 vector registers with `b` and `c`.
const CHAINS: usize = 12;

/// Calibrated single-thread FMA rates.
pub struct Fma {
    /// The CPU has AVX2 / FMA (runtime detection; false off x86-64).
    pub avx2: bool,
    pub fma: bool,
    /// `avx2+fma`, or `mul+add` when the fallback loop was timed.
    pub path: &'static str,
    /// FMA lane-ops per second (f64 lanes, f32 lanes).
    pub f64_lane_ops: f64,
    pub f32_lane_ops: f64,
    /// The probe of the calibration, reused between the varifold timings.
    pub(super) probe: FmaProbe,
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

/// Step counts of the two chain loops (f64 lanes, f32 lanes) for runs of `FMA_RUN_SECONDS`.
#[derive(Clone, Copy)]
pub(super) struct FmaProbe {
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
    pub(super) fn best_rate(&self, wide: bool, runs: usize) -> f64 {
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

pub fn calibrate(plan: &Plan) -> Fma {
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
