//! The metric preconditioner of path problems: exact inverse of `2τ (T ⊗ G)` when every free
//! frame has the same metric, and a registered geodesic on a fine mesh that converges to its
//! gradient tolerance with it, far sooner than without (L-BFGS with `H⁰ = P⁻¹`, and Newton–CG
//! with P-preconditioned CG).

use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Metric};
use elastica::energy::latent::VertexSpace;
use elastica::mesh::generators::{Axis, bend, icosphere};
use elastica::mesh::geometry::FaceIndex;
use elastica::problem::geodesic::{GeodesicConfig, Parameterization, registered_geodesic};
use elastica::problem::matching::FidelityStage;
use elastica::problem::mean::{MeanConfig, Samples, karcher_mean};
use elastica::problem::precondition::PathPreconditioner;
use elastica::problem::solve::{SolveContext, SolverConfig, StageReport};
use solvers::Preconditioner;

/// The default coefficients of `elastica geodesic`.
const DEFAULTS: H2Coefficients = H2Coefficients::new(1.0, 100.0, 100.0, 1.0, 100.0, 1.0);

/// A bent sphere's metric, its pattern, its shape `q` and `G_q`'s values.
fn bent_sphere_metric() -> (H2Metric, Vec<f64>) {
    let sphere = icosphere(2, 1.0);
    let q = bend(&sphere, Axis::X, 0.5).positions_flat();
    let metric = H2Metric::new(
        &sphere.faces,
        q.len() / 3,
        DEFAULTS,
        Discretization::Standard,
    )
    .unwrap();
    (metric, q)
}

/// `2τ (T ⊗ G) v` for `m` free frames of an `n_frames`-frame path that all sit at `q`: the
/// interior frames (`T = tridiag(−1, 2, −1)`), or with `free_end` every frame but the first
/// (the last diagonal entry of `T` is then 1).
fn frozen_hessian_times(
    metric: &H2Metric,
    q: &[f64],
    n_frames: usize,
    free_end: bool,
    v: &[f64],
) -> Vec<f64> {
    let pattern = metric.matrix_pattern().unwrap();
    let g = metric.matrix_values(&pattern, q);
    let n3 = q.len();
    let m = v.len() / n3;
    let tau = metric.tau(n_frames);
    let mut gv = vec![0.0; m * n3];
    for a in 0..m {
        pattern.multiply(&g, &v[a * n3..(a + 1) * n3], &mut gv[a * n3..(a + 1) * n3]);
    }
    (0..m * n3)
        .map(|i| {
            let (a, k) = (i / n3, i % n3);
            let diagonal = if free_end && a + 1 == m { 1.0 } else { 2.0 };
            let mut t = diagonal * gv[i];
            if a > 0 {
                t -= gv[(a - 1) * n3 + k];
            }
            if a + 1 < m {
                t -= gv[(a + 1) * n3 + k];
            }
            2.0 * tau * t
        })
        .collect()
}

/// `max |P⁻¹ H v − v|` for the preconditioner of these free frames, product or coupled form.
fn inversion_error(free_end: bool, coupled: bool) -> f64 {
    let (metric, q) = bent_sphere_metric();
    let n3 = q.len();
    let n_frames = 6;
    let free: Vec<usize> = if free_end {
        (1..n_frames).collect()
    } else {
        (1..n_frames - 1).collect()
    };
    let m = free.len();
    let v: Vec<f64> = (0..m * n3)
        .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.1)
        .collect();
    let hv = frozen_hessian_times(&metric, &q, n_frames, free_end, &v);
    let mut p = PathPreconditioner::new(&metric, n_frames, free).unwrap();
    if coupled {
        p = p.coupled(n_frames).unwrap();
    }
    let mut z = vec![0.0; m * n3];
    assert!(p.apply(&q.repeat(m), &hv, &mut z));
    assert_eq!(p.factorisations(), 1);
    z.iter()
        .zip(&v)
        .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()))
}

#[test]
fn preconditioner_inverts_the_frozen_metric_hessian() {
    for free_end in [false, true] {
        for coupled in [false, true] {
            let error = inversion_error(free_end, coupled);
            assert!(
                error < 1e-8,
                "free end {free_end}, coupled {coupled}: P⁻¹ H v differs from v by {error:e}"
            );
        }
    }
}

/// With a fidelity's curvature on the end frame: one free frame gives the same `P` in both
/// forms, and the coupled `P⁻¹` of several free frames is symmetric and positive definite.
#[test]
fn coupled_preconditioner_with_end_curvature() {
    let (metric, q) = bent_sphere_metric();
    let n3 = q.len();
    let n_frames = 5;
    let build = |free: Vec<usize>, coupled: bool| {
        let end = free.len() - 1;
        let p = PathPreconditioner::new(&metric, n_frames, free)
            .unwrap()
            .with_end_curvature(end, 1e6, &q)
            .unwrap();
        if coupled {
            p.coupled(n_frames).unwrap()
        } else {
            p
        }
    };
    let u: Vec<f64> = (0..n3).map(|i| ((i * 5 % 13) as f64 - 6.0) * 0.1).collect();
    let apply = |p: &mut PathPreconditioner, r: &[f64]| {
        let mut z = vec![0.0; r.len()];
        assert!(p.apply(&q.repeat(r.len() / n3), r, &mut z));
        z
    };
    let (one, coupled_one) = (
        apply(&mut build(vec![n_frames - 1], false), &u),
        apply(&mut build(vec![n_frames - 1], true), &u),
    );
    let scale = one.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let gap = one
        .iter()
        .zip(&coupled_one)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        gap < 1e-10 * scale,
        "one free frame: the forms differ by {gap:e} (scale {scale:e})"
    );

    let mut p = build((1..n_frames).collect(), true);
    assert_symmetric_positive_definite(4 * n3, |r| apply(&mut p, r));
}

/// `uᵀ(P⁻¹w) = wᵀ(P⁻¹u)` and `uᵀP⁻¹u > 0` for two fixed vectors of length `n`.
fn assert_symmetric_positive_definite(n: usize, mut apply: impl FnMut(&[f64]) -> Vec<f64>) {
    let u: Vec<f64> = (0..n).map(|i| ((i * 5 % 13) as f64 - 6.0) * 0.1).collect();
    let w: Vec<f64> = (0..n).map(|i| ((i * 3 % 7) as f64 - 3.0) * 0.2).collect();
    let (pu, pw) = (apply(&u), apply(&w));
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (uw, wu) = (dot(&u, &pw), dot(&w, &pu));
    assert!(
        (uw - wu).abs() < 1e-9 * uw.abs().max(wu.abs()),
        "not symmetric: {uw} vs {wu}"
    );
    assert!(
        dot(&u, &pu) > 0.0 && dot(&w, &pw) > 0.0,
        "not positive definite"
    );
}

#[test]
fn preconditioned_geodesic_converges_on_a_fine_mesh() {
    let sphere = icosphere(3, 1.0);
    let start = sphere.positions_flat();
    let end = bend(&sphere, Axis::X, 1.2).positions_flat();
    let metric = default_metric(&sphere);
    let solve = |precondition: bool, name: &str| {
        let config = GeodesicConfig {
            frames: vec![5],
            coarse_ftol: 0.0,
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
        .reports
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
    assert!(with.iterations < 100, "{} iterations", with.iterations);
    assert_preconditioning_pays(&with, &without);
}

/// The multiscale stages of a match (one free frame) converge with the preconditioner (with
/// the fidelity's translation curvature on the end frame) in fewer iterations than without, to
/// an objective no worse.
#[test]
fn preconditioned_matching_stages_converge_sooner() {
    use elastica::mesh::generators::relabel;
    use elastica::mesh::remesh::{decimate, subdivide_midpoint};
    use elastica::problem::matching::{MatchingConfig, match_meshes};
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

/// The star model of a Karcher mean of `n_paths` paths of `n_frames` frames, all frames at `q`,
/// inverts the frozen Hessian `2τ Σ_steps (D_s ⊗ I)ᵀ G (D_s ⊗ I)`: a step between free frames
/// `a`, `b` adds `G (v_a − v_b)` at `a` and `G (v_b − v_a)` at `b`, a step into the fixed
/// sample adds `G v_a`.
#[test]
fn star_preconditioner_inverts_the_frozen_mean_hessian() {
    let (metric, q) = bent_sphere_metric();
    let (n3, n_frames, n_paths) = (q.len(), 4, 3);
    let inner = n_frames - 2;
    let m = 1 + n_paths * inner;
    let pattern = metric.matrix_pattern().unwrap();
    let g = metric.matrix_values(&pattern, &q);
    let v: Vec<f64> = (0..m * n3)
        .map(|i| ((i * 5 % 13) as f64 - 6.0) * 0.1)
        .collect();
    let mut hv = vec![0.0; m * n3];
    let mut gd = vec![0.0; n3];
    let two_tau = 2.0 * metric.tau(n_frames);
    for i in 0..n_paths {
        let chain: Vec<usize> = std::iter::once(0)
            .chain((0..inner).map(|j| 1 + i * inner + j))
            .collect();
        let mut add = |a: usize, b: Option<usize>| {
            let d: Vec<f64> = (0..n3)
                .map(|k| v[a * n3 + k] - b.map_or(0.0, |b| v[b * n3 + k]))
                .collect();
            pattern.multiply(&g, &d, &mut gd);
            for k in 0..n3 {
                hv[a * n3 + k] += two_tau * gd[k];
                if let Some(b) = b {
                    hv[b * n3 + k] -= two_tau * gd[k];
                }
            }
        };
        for w in chain.windows(2) {
            add(w[0], Some(w[1]));
        }
        add(*chain.last().unwrap(), None);
    }
    let mut p = PathPreconditioner::star(&metric, n_frames, n_paths, false).unwrap();
    let mut z = vec![0.0; m * n3];
    assert!(p.apply(&q.repeat(m), &hv, &mut z));
    let error = z
        .iter()
        .zip(&v)
        .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
    assert!(error < 1e-8, "P⁻¹ H v differs from v by {error:e}");
    assert!(PathPreconditioner::star(&metric, 1, n_paths, false).is_err());
    assert!(PathPreconditioner::star(&metric, n_frames, 0, false).is_err());
    assert!(p.with_end_curvature(m, 1e6, &q).is_err());
}

/// The star of an unregistered mean: free end frames, each with its fidelity's curvature (the
/// only terms that pin the star's common translation). The model is symmetric positive
/// definite.
#[test]
fn free_star_with_end_curvatures_is_symmetric_positive_definite() {
    let (metric, q) = bent_sphere_metric();
    let (n3, n_frames, n_paths) = (q.len(), 3, 2);
    let per_path = n_frames - 1;
    let m = 1 + n_paths * per_path;
    let mut p = PathPreconditioner::star(&metric, n_frames, n_paths, true).unwrap();
    for i in 0..n_paths {
        p = p.with_end_curvature((i + 1) * per_path, 1e6, &q).unwrap();
    }
    assert_symmetric_positive_definite(m * n3, |r| {
        let mut z = vec![0.0; r.len()];
        assert!(p.apply(&q.repeat(m), r, &mut z));
        z
    });
}

/// A registered Karcher mean on a fine sphere reaches its gradient tolerance with the star
/// preconditioner, in fewer iterations than plain L-BFGS, to an objective no worse.
#[test]
fn preconditioned_mean_converges_on_a_fine_mesh() {
    let sphere = icosphere(3, 1.0);
    let samples: Vec<Vec<f64>> = [(Axis::X, 0.8), (Axis::Y, -0.6), (Axis::Z, 0.7)]
        .iter()
        .map(|&(axis, angle)| bend(&sphere, axis, angle).positions_flat())
        .collect();
    let solve = |precondition: bool| {
        let config = mean_config(MeanConfig::default().stages, 300, precondition);
        first_mean_stage(&sphere, &Samples::Registered(&samples), &config)
    };
    let (with, without) = (solve(true), solve(false));
    assert_preconditioning_pays(&with, &without);
}

/// An unregistered Karcher mean (varifold end terms, samples in other connectivities) with the
/// free star preconditioner reaches a lower objective than plain L-BFGS in the same number of
/// iterations. Neither converges within them: with every frame free and the fidelity blind to
/// tangential motion, the objective is (in the continuum) invariant under reparametrising the
/// whole star, so its discrete minimum lies along nearly flat directions.
#[test]
fn preconditioned_unregistered_mean_descends_further() {
    let template = icosphere(3, 1.0);
    let coarse = icosphere(2, 1.0);
    let samples: Vec<elastica::mesh::Mesh> = [(Axis::X, 0.8), (Axis::Y, -0.6)]
        .iter()
        .map(|&(axis, angle)| bend(&coarse, axis, angle))
        .collect();
    let solve = |precondition: bool| {
        let stages = vec![FidelityStage {
            sigma: 0.3,
            lambda: 1e3,
        }];
        let config = mean_config(stages, 150, precondition);
        first_mean_stage(&template, &Samples::Unregistered(&samples), &config)
    };
    let (with, without) = (solve(true), solve(false));
    println!(
        "preconditioned: {} iterations, E = {}; plain: {} iterations, E = {}",
        with.iterations, with.objective, without.iterations, without.objective
    );
    assert!(with.objective.is_finite() && without.iterations == with.iterations);
    assert!(
        with.objective < without.objective,
        "preconditioned {} is not below plain {}",
        with.objective,
        without.objective
    );
}

/// Mean settings with these stages and a solver to `ftol = 1e-15` within `max_iterations`.
fn mean_config(
    stages: Vec<FidelityStage>,
    max_iterations: usize,
    precondition: bool,
) -> MeanConfig {
    MeanConfig {
        stages,
        solver: SolverConfig {
            max_iterations,
            ftol: 1e-15,
            precondition,
            ..MeanConfig::default().solver
        },
        ..MeanConfig::default()
    }
}

/// The first stage's report of the Karcher mean of `samples` from `template`, in vertex space
/// under [`default_metric`].
fn first_mean_stage(
    template: &elastica::mesh::Mesh,
    samples: &Samples<'_>,
    config: &MeanConfig,
) -> StageReport {
    let faces = FaceIndex::new(&template.faces, template.n_vertices()).unwrap();
    let map = VertexSpace {
        n_vertices: template.n_vertices(),
    };
    let init = template.positions_flat();
    karcher_mean(
        &default_metric(template),
        &map,
        &faces,
        &init,
        samples,
        config,
        &SolveContext::default(),
    )
    .unwrap()
    .reports
    .remove(0)
}

/// The preconditioned stage reached its gradient tolerance, in fewer than half the plain stage's
/// iterations, at an objective no worse.
fn assert_preconditioning_pays(with: &StageReport, without: &StageReport) {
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
    assert!(with.objective <= without.objective * (1.0 + 1e-9));
    assert!(
        without.iterations > 2 * with.iterations,
        "plain L-BFGS took {} iterations, preconditioned {}",
        without.iterations,
        with.iterations
    );
}

/// The metric of `elastica geodesic`'s defaults on `mesh`'s connectivity.
fn default_metric(mesh: &elastica::mesh::Mesh) -> H2Metric {
    H2Metric::new(
        &mesh.faces,
        mesh.n_vertices(),
        DEFAULTS,
        Discretization::Standard,
    )
    .unwrap()
}
