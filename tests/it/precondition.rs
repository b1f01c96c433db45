//! The metric preconditioner of path problems: exact inverse of `2τ (T ⊗ G)` when every free
//! frame has the same metric, and a registered geodesic on a fine mesh that converges to its
//! gradient tolerance with it, far sooner than without (L-BFGS with `H⁰ = P⁻¹`, and Newton–CG
//! with P-preconditioned CG).

use elastica::energy::h2::{Discretization, H2Coefficients, H2Metric};
use elastica::mesh::generators::{Axis, bend, icosphere};
use elastica::problem::geodesic::{GeodesicConfig, Parameterization, registered_geodesic};
use elastica::problem::precondition::PathPreconditioner;
use elastica::problem::solve::{SolveContext, SolverConfig};
use solvers::Preconditioner;

/// The default coefficients of `elastica geodesic`.
const DEFAULTS: H2Coefficients = H2Coefficients::new(1.0, 100.0, 100.0, 1.0, 100.0, 1.0);

#[test]
fn preconditioner_inverts_the_frozen_metric_hessian() {
    let sphere = icosphere(2, 1.0);
    let q = bend(&sphere, Axis::X, 0.5).positions_flat();
    let n3 = q.len();
    let metric = H2Metric::new(&sphere.faces, n3 / 3, DEFAULTS, Discretization::Standard).unwrap();
    let pattern = metric.matrix_pattern().unwrap();
    let g = metric.matrix_values(&pattern, &q);
    // 6 frames, the 4 interior ones free, all at q: H = 2τ (T ⊗ G), T = tridiag(−1, 2, −1)
    let (n_frames, m) = (6, 4);
    let tau = metric.tau(n_frames);
    let v: Vec<f64> = (0..m * n3)
        .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.1)
        .collect();
    let mut gv = vec![0.0; m * n3];
    for a in 0..m {
        pattern.multiply(&g, &v[a * n3..(a + 1) * n3], &mut gv[a * n3..(a + 1) * n3]);
    }
    let hv: Vec<f64> = (0..m * n3)
        .map(|i| {
            let (a, k) = (i / n3, i % n3);
            let mut t = 2.0 * gv[i];
            if a > 0 {
                t -= gv[(a - 1) * n3 + k];
            }
            if a + 1 < m {
                t -= gv[(a + 1) * n3 + k];
            }
            2.0 * tau * t
        })
        .collect();
    let mut p = PathPreconditioner::new(&metric, n_frames, (1..n_frames - 1).collect()).unwrap();
    let x = q.repeat(m);
    let mut z = vec![0.0; m * n3];
    assert!(p.apply(&x, &hv, &mut z));
    let error = z
        .iter()
        .zip(&v)
        .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
    assert!(error < 1e-8, "P⁻¹ H v differs from v by {error:e}");
    assert_eq!(p.factorisations(), 1);
}

#[test]
fn preconditioned_geodesic_converges_on_a_fine_mesh() {
    let sphere = icosphere(3, 1.0);
    let start = sphere.positions_flat();
    let end = bend(&sphere, Axis::X, 1.2).positions_flat();
    let metric = H2Metric::new(
        &sphere.faces,
        sphere.n_vertices(),
        DEFAULTS,
        Discretization::Standard,
    )
    .unwrap();
    let solve = |precondition: bool, name: &str| {
        let config = GeodesicConfig {
            frames: vec![5],
            solver: SolverConfig {
                name: name.into(),
                ftol: if name == "newton-cg" { 0.0 } else { 1e-15 },
                max_iterations: 300,
                precondition,
                ..SolverConfig::default()
            },
        };
        let ctx = SolveContext::default();
        registered_geodesic(
            &metric,
            &start,
            &end,
            Parameterization::Vertices,
            &config,
            &ctx,
        )
        .unwrap()
        .1
        .remove(0)
    };
    let with = solve(true, "lbfgs");
    let without = solve(false, "lbfgs");
    // Newton–CG on exact Hessian-vector products, CG preconditioned by the same matrix
    let newton = solve(true, "newton-cg");
    assert_eq!(newton.stop_reason, "gradient_tolerance");
    assert!(
        newton.iterations < 30,
        "{} Newton iterations",
        newton.iterations
    );
    assert!((newton.objective - with.objective).abs() <= 1e-9 * with.objective);
    println!(
        "preconditioned: {} iterations ({}), E = {}; plain: {} iterations ({}), E = {}",
        with.iterations,
        with.stop_reason,
        with.objective,
        without.iterations,
        without.stop_reason,
        without.objective
    );
    assert_eq!(with.stop_reason, "gradient_tolerance");
    assert!(with.iterations < 100, "{} iterations", with.iterations);
    assert!(with.objective <= without.objective * (1.0 + 1e-9));
    assert!(
        without.iterations > 2 * with.iterations,
        "plain L-BFGS took {} iterations, preconditioned {}",
        without.iterations,
        with.iterations
    );
}

/// The multiscale stages of a match (one free frame) converge with the preconditioner (with
/// the fidelity's translation curvature on the end frame) in fewer iterations than without, to
/// an objective no worse.
#[test]
fn preconditioned_matching_stages_converge_sooner() {
    use elastica::mesh::generators::relabel;
    use elastica::mesh::remesh::{decimate, subdivide_midpoint};
    use elastica::problem::matching::{FidelityStage, MatchingConfig, match_meshes};
    use elastica::problem::prealign::Prealign;

    let source = icosphere(3, 1.0);
    let target = relabel(
        &decimate(&subdivide_midpoint(&bend(&source, Axis::X, 0.8)).mesh, 1500),
        3,
    )
    .mesh;
    let metric = |mesh: &elastica::mesh::Mesh| {
        H2Metric::new(
            &mesh.faces,
            mesh.n_vertices(),
            DEFAULTS,
            Discretization::Standard,
        )
    };
    let run = |precondition: bool| {
        let config = MatchingConfig {
            stages: [(0.4, 1e3), (0.2, 1e5)]
                .map(|(sigma, lambda)| FidelityStage { sigma, lambda })
                .to_vec(),
            frames: vec![2],
            prealign: Prealign::None,
            solver: SolverConfig {
                max_iterations: 400,
                precondition,
                ..SolverConfig::default()
            },
            ..MatchingConfig::default()
        };
        match_meshes(&source, &target, metric, &config, &SolveContext::default())
            .unwrap()
            .reports
    };
    let (with, without) = (run(true), run(false));
    for (w, o) in with.iter().zip(&without) {
        println!(
            "{}: preconditioned {} it. ({}, {}), plain {} it. ({}, {})",
            w.stage,
            w.iterations,
            w.stop_reason,
            w.objective,
            o.iterations,
            o.stop_reason,
            o.objective
        );
        assert!(w.converged, "{}: {}", w.stage, w.stop_reason);
        assert!(w.objective <= o.objective * (1.0 + 1e-6), "{}", w.stage);
    }
    let total = |r: &[elastica::problem::solve::StageReport]| -> usize {
        r.iter().map(|s| s.iterations).sum()
    };
    assert!(
        total(&with) < total(&without),
        "{} vs {}",
        total(&with),
        total(&without)
    );
}
