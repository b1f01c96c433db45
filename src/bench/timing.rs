//! Clocks of the benchmark: wall time, the calling thread's CPU time (Linux) and the machine's
//! load average.

use std::hint::black_box;
use std::time::Instant;

/// The one-minute load average (first field of `/proc/loadavg`).
pub fn load_average() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Minimum and median of `times` (not empty).
pub(super) fn best_and_median(times: &mut [f64]) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2])
}

/// Wall seconds of one call of `f`.
pub(super) fn seconds<R>(f: impl FnOnce() -> R) -> f64 {
    let start = Instant::now();
    black_box(f());
    start.elapsed().as_secs_f64()
}

/// CPU seconds the calling thread has run (Linux `/proc/thread-self/schedstat`, first field in
/// ns; updated at least every scheduler tick, so good to a few ms).
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Wall and (when known) CPU seconds of `f` on the calling thread.
pub(super) fn wall_and_cpu<R>(f: impl FnOnce() -> R) -> (R, f64, Option<f64>) {
    let (start, cpu) = (Instant::now(), thread_cpu_seconds());
    let r = black_box(f());
    let wall = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_seconds().zip(cpu).map(|(b, a)| b - a);
    (r, wall, cpu)
}
