//! The sparse metric matrix `G_q` of the shipped 13,348-vertex Anny body (`data/anny/`): pattern
//! and symbolic Cholesky analysis (once per connectivity), value assembly and numeric
//! factorisation (once per preconditioner refresh and frame), and one solve (once per
//! preconditioned iteration and frame). Prints the pattern's size and the factor's shift.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::Criterion;
use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Metric};
use elastica::mesh::read_mesh;

/// The default coefficients of `elastica geodesic`.
const DEFAULTS: H2Coefficients = H2Coefficients::new(1.0, 100.0, 100.0, 1.0, 100.0, 1.0);

fn main() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/anny/s00_p01.ply");
    let body = read_mesh(&path).expect("the shipped body loads");
    let q = body.positions_flat();
    let metric = H2Metric::new(
        &body.faces,
        body.n_vertices(),
        DEFAULTS,
        Discretization::Standard,
    )
    .expect("valid metric");
    let pattern = metric.matrix_pattern().expect("pattern");
    let values = metric.matrix_values(&pattern, &q);
    let factor = pattern.factor(&values).expect("factor");
    println!(
        "G_q of {} vertices: {} unknowns, {} listed entries, {} lower nonzeros, shift {}",
        body.n_vertices(),
        pattern.dim(),
        pattern.entries().len(),
        pattern.nonzeros(),
        factor.shift()
    );
    let mut c = Criterion::default().sample_size(10).configure_from_args();
    let mut group = c.benchmark_group("metric_matrix/anny_13348");
    group.bench_function("pattern_and_analysis", |b| {
        b.iter(|| black_box(metric.matrix_pattern().unwrap()))
    });
    group.bench_function("assemble", |b| {
        b.iter(|| black_box(metric.matrix_values(&pattern, &q)))
    });
    group.bench_function("factor", |b| {
        b.iter(|| black_box(pattern.factor(&values).unwrap()))
    });
    let rhs: Vec<f64> = (0..q.len()).map(|i| (i as f64 * 0.1).sin()).collect();
    group.bench_function("solve", |b| {
        b.iter(|| {
            let mut x = rhs.clone();
            factor.solve_in_place(&mut x);
            black_box(x)
        })
    });
    group.finish();
    c.final_summary();
}
