//! Cost of the tape's derivatives on one H2 path step (2 frames: an icosphere with 20480 faces
//! and a bent copy): value, value + gradient and Hessian-vector product (forward-over-reverse on
//! `Dual<f64>`), each reusing one tape. The energy is composed of the tape's generic array ops
//! (`Kernel::Tape`, about 94 nodes per step), so this measures the tape itself; `benches/h2.rs`
//! compares it with the fused H2 op. Energies:
//! - `tr-S2`: `Σ_f √det g · tr(S²)`, `S = g⁻¹δg` — coefficients (0, 1, 1, 0, 0, 0), since the
//!   (tr S)² term is weighted by `b′ = (b1 − a1)/8`;
//! - `a1-only`: coefficients (0, 1, 0, 0, 0, 0), which also keep `b′ (tr S)²` with `b′ = −1/8`;
//! - `six-term`: the thesis set (1, 1000, 100, 1, 1, 1).
//!
//! After the criterion groups, value, gradient and HVP are timed in interleaved rounds (so load
//! changes hit all three alike), on rayon's default pool and on one thread, and the medians of
//! the per-round ratios gradient/value (goal ≤ 4×) and HVP/gradient (goal ≤ 3×) are printed.

use std::hint::black_box;
use std::time::{Duration, Instant};

use autodiff::{Dual, Function, Scalar, Tape, Var, gradient, hvp, value};
use criterion::Criterion;
use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Metric, Kernel};
use elastica::mesh::Mesh;
use elastica::mesh::generators::{Axis, bend, icosphere};

/// Interleaved rounds for the ratios.
const ROUNDS: usize = 31;

/// The path energy of two frames stacked in `x = [q⁰; q¹]`.
struct StepEnergy {
    metric: H2Metric,
}

impl Function for StepEnergy {
    fn dim(&self) -> usize {
        6 * self.metric.index().n_vertices()
    }

    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let n = self.metric.index().n_vertices();
        let q0 = x.rows(0, 3 * n).reshape(n, 3);
        let q1 = x.rows(3 * n, 3 * n).reshape(n, 3);
        self.metric.path_energy(&[q0, q1])
    }
}

/// One energy at its point, with the tapes and buffers reused by every evaluation.
struct Case {
    name: &'static str,
    f: StepEnergy,
    x: Vec<f64>,
    v: Vec<f64>,
    grad: Vec<f64>,
    hv: Vec<f64>,
    tape: Tape<f64>,
    dual: Tape<Dual<f64>>,
}

impl Case {
    /// The step from `mesh` to the frames stacked in `x`.
    fn new(name: &'static str, coefficients: H2Coefficients, mesh: &Mesh, x: &[f64]) -> Self {
        let metric = H2Metric::new(
            &mesh.faces,
            mesh.n_vertices(),
            coefficients,
            Discretization::Standard,
        )
        .expect("valid metric")
        .with_kernel(Kernel::Tape);
        let n = x.len();
        Case {
            name,
            f: StepEnergy { metric },
            v: (0..n).map(|i| (0.37 * i as f64).sin()).collect(),
            x: x.to_vec(),
            grad: vec![0.0; n],
            hv: vec![0.0; n],
            tape: Tape::new(),
            dual: Tape::new(),
        }
    }

    fn value(&mut self) -> f64 {
        value(&self.f, &mut self.tape, &self.x)
    }

    fn gradient(&mut self) -> f64 {
        gradient(&self.f, &mut self.tape, &self.x, &mut self.grad)
    }

    fn hvp(&mut self) -> f64 {
        hvp(
            &self.f,
            &mut self.dual,
            &self.x,
            &self.v,
            &mut self.hv,
            None,
        )
    }

    /// Median times of value, gradient and HVP and the medians of the per-round ratios
    /// gradient/value and HVP/gradient. Each timed call follows an untimed one of its kind, so
    /// all three run on warm tapes and caches, as in a solver's repeated evaluations.
    fn ratios(&mut self) -> ([Duration; 3], [f64; 2]) {
        let mut times: [Vec<f64>; 3] = Default::default();
        let ops: [fn(&mut Self) -> f64; 3] = [Self::value, Self::gradient, Self::hvp];
        for _ in 0..ROUNDS {
            for (op, t) in ops.iter().zip(&mut times) {
                black_box(op(self));
                let start = Instant::now();
                black_box(op(self));
                t.push(start.elapsed().as_secs_f64());
            }
        }
        let ratio = |a: &[f64], b: &[f64]| median(a.iter().zip(b).map(|(a, b)| a / b));
        (
            times
                .each_ref()
                .map(|t| Duration::from_secs_f64(median(t.iter().copied()))),
            [ratio(&times[1], &times[0]), ratio(&times[2], &times[1])],
        )
    }
}

fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let sphere = icosphere(5, 1.0);
    let x = [
        sphere.positions_flat(),
        bend(&sphere, Axis::X, 1.0).positions_flat(),
    ]
    .concat();
    let mut cases = [
        ("tr-S2", H2Coefficients::new(0.0, 1.0, 1.0, 0.0, 0.0, 0.0)),
        ("a1-only", H2Coefficients::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0)),
        (
            "six-term",
            H2Coefficients::new(1.0, 1000.0, 100.0, 1.0, 1.0, 1.0),
        ),
    ]
    .map(|(name, coefficients)| Case::new(name, coefficients, &sphere, &x));
    let faces = cases[0].f.metric.index().n_faces();
    let mut criterion = Criterion::default().configure_from_args();
    for case in &mut cases {
        let mut group = criterion.benchmark_group(format!("tape/{}/{faces}f", case.name));
        group.sample_size(20);
        group.bench_function("value", |b| b.iter(|| black_box(case.value())));
        group.bench_function("value+gradient", |b| b.iter(|| black_box(case.gradient())));
        group.bench_function("hvp", |b| b.iter(|| black_box(case.hvp())));
        group.finish();
    }
    criterion.final_summary();

    // The default pool, then one thread: the latter shows the tape's own overhead, without the
    // parallel efficiency of each pass.
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    for threads in [rayon::current_num_threads(), 1] {
        println!(
            "\ntape ratios, {faces} faces, 2 frames, {threads} thread(s): medians of {ROUNDS} interleaved rounds (goals: grad/value <= 4x, hvp/grad <= 3x)"
        );
        println!(
            "{:<10} {:>6} {:>11} {:>11} {:>11} {:>11} {:>10}",
            "energy", "nodes", "value", "value+grad", "hvp", "grad/value", "hvp/grad"
        );
        for case in &mut cases {
            let ([v, g, h], [gv, hg]) = if threads == 1 {
                serial.install(|| case.ratios())
            } else {
                case.ratios()
            };
            println!(
                "{:<10} {:>6} {:>11.3?} {:>11.3?} {:>11.3?} {:>10.2}x {:>9.2}x",
                case.name,
                case.tape.len(),
                v,
                g,
                h,
                gv,
                hg
            );
        }
    }
}
