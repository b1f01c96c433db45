//! The exact step Hessian of the H2 path energy on the shipped 13,348-vertex Anny body
//! (`data/anny/`, poses 0 → 1): vertex-pair pattern (once per connectivity), assembly of one
//! step's 6 × 6 blocks, and the shooting Jacobian `∂_b ∂_a W` (3n = 40,044 unknowns) with its
//! sparse LU: symbolic analysis (once per shot), numeric factorisation (once per Newton
//! iteration) and one solve. Prints the sizes and, measured in this run, the assembly's cost in
//! units of one tape Hessian-vector product of the same step.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use autodiff::{Dual, Tape};
use criterion::Criterion;
use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Metric, StackedPath};
use elastica::mesh::read_mesh;
use elastica::problem::shooting::SparseNewtonStep;

/// The default coefficients of `elastica geodesic`.
const DEFAULTS: H2Coefficients = H2Coefficients::new(1.0, 100.0, 100.0, 1.0, 100.0, 1.0);

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/anny");
    let a = read_mesh(dir.join("s00_p00.ply")).expect("the shipped body loads");
    let b = read_mesh(dir.join("s00_p01.ply")).expect("the shipped body loads");
    let (x, y) = (a.positions_flat(), b.positions_flat());
    let metric = H2Metric::new(&a.faces, a.n_vertices(), DEFAULTS, Discretization::Standard)
        .expect("valid metric");
    let pairs = metric.pair_pattern();
    let tau = metric.tau(2);

    // one run's ratio: assembly / one tape HVP of the same step
    let path = StackedPath {
        metric: metric.clone(),
        n_frames: 2,
        term: None,
    };
    let stacked: Vec<f64> = x.iter().chain(&y).copied().collect();
    let v: Vec<f64> = (0..stacked.len()).map(|i| (0.3 * i as f64).sin()).collect();
    let mut tape = Tape::<Dual<f64>>::new();
    let mut hv = vec![0.0; v.len()];
    let repeats = 5;
    let start = Instant::now();
    for _ in 0..repeats {
        autodiff::hvp(&path, &mut tape, &stacked, &v, &mut hv, None);
    }
    let hvp = start.elapsed().as_secs_f64() / repeats as f64;
    let start = Instant::now();
    for _ in 0..repeats {
        black_box(metric.step_hessian(&pairs, &x, &y, tau));
    }
    let assembly = start.elapsed().as_secs_f64() / repeats as f64;
    let newton = SparseNewtonStep::new(&metric).expect("jacobian pattern");
    let values = newton.jacobian(&x, &y);
    let factor = newton.pattern().factor(&values).expect("factor");
    println!(
        "step Hessian of {} vertices: {} vertex pairs; assembly {:.1} ms = {:.1} tape HVPs \
         ({:.2} ms each); shooting Jacobian {} unknowns, {} nonzeros, condition estimate {:.1e}",
        a.n_vertices(),
        pairs.pairs(),
        1e3 * assembly,
        assembly / hvp,
        1e3 * hvp,
        newton.pattern().dim(),
        newton.pattern().nonzeros(),
        factor.condition()
    );

    let mut c = Criterion::default().sample_size(10).configure_from_args();
    let mut group = c.benchmark_group("step_hessian/anny_13348");
    group.bench_function("pair_pattern", |b| {
        b.iter(|| black_box(metric.pair_pattern()))
    });
    group.bench_function("assemble_step", |b| {
        b.iter(|| black_box(metric.step_hessian(&pairs, &x, &y, tau)))
    });
    group.bench_function("jacobian_pattern_and_lu_analysis", |b| {
        b.iter(|| black_box(SparseNewtonStep::new(&metric).unwrap()))
    });
    group.bench_function("jacobian_values", |b| {
        b.iter(|| black_box(newton.jacobian(&x, &y)))
    });
    group.bench_function("lu_factor", |b| {
        b.iter(|| black_box(newton.pattern().factor(&values).unwrap()))
    });
    let rhs: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.1).sin()).collect();
    group.bench_function("lu_solve", |b| {
        b.iter(|| {
            let mut z = rhs.clone();
            factor.solve_in_place(&mut z).unwrap();
            black_box(z)
        })
    });
    group.finish();
    c.final_summary();
}
