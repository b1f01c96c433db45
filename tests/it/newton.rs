//! Second-order solves on exact sparse Hessians: the path Hessian against the tape's
//! Hessian-vector products, quadratic convergence of sparse Newton on registered geodesics,
//! and shooting by sparse Newton retracing a geodesic (generated shapes; an Anny body when the
//! shared data is beside the repository).

use crate::common::relative_l2;
use std::path::PathBuf;

use autodiff::{Dual, Tape};
use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Metric};
use elastica::energy::latent::VertexSpace;
use elastica::mesh::Mesh;
use elastica::mesh::generators::{Axis, bend, icosphere, twist};
use elastica::mesh::io::read_mesh;
use elastica::objective::TapeObjective;
use elastica::problem::geodesic::{
    GeodesicConfig, GeodesicResult, Parameterization, RegisteredGeodesic, registered_geodesic,
};
use elastica::problem::path::relative_rms;
use elastica::problem::path_hessian::PathHessian;
use elastica::problem::shooting::{ShootingConfig, initial_velocity, shoot};
use elastica::problem::solve::{ExactHessian, SolveContext, SolverConfig};
use solvers::sparse::SymmetricPattern;
use solvers::{
    FnObserver, HessianObjective, IterRecord, MinimizerOptions, Objective, SparseNewton,
    StopCriteria, StopReason,
};

fn pair() -> (Mesh, Mesh) {
    let a = icosphere(2, 1.0);
    let b = twist(&bend(&a, Axis::X, 0.8), Axis::Z, 0.6);
    (a, b)
}

fn metric(mesh: &Mesh, discretization: Discretization) -> H2Metric {
    H2Metric::new(
        &mesh.faces,
        mesh.n_vertices(),
        H2Coefficients::new(1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
        discretization,
    )
    .unwrap()
}

/// The registered problem with its exact Hessian beside the tape objective.
struct Problem<'m> {
    objective: TapeObjective<RegisteredGeodesic<'m, H2Metric>>,
    hessian: PathHessian<'m>,
}

impl Objective for Problem<'_> {
    fn dim(&self) -> usize {
        self.objective.dim()
    }
    fn eval(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        self.objective.eval(x, grad)
    }
}

impl HessianObjective for Problem<'_> {
    fn hessian_pattern(&self) -> &SymmetricPattern {
        self.hessian.pattern()
    }
    fn hessian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        self.hessian.values(x, values)
    }
}

fn problem<'m>(m: &'m H2Metric, a: &Mesh, b: &Mesh, n_frames: usize) -> Problem<'m> {
    let (start, end) = (a.positions_flat(), b.positions_flat());
    let geodesic =
        RegisteredGeodesic::new(m, &start, &end, n_frames, Parameterization::Vertices).unwrap();
    Problem {
        objective: TapeObjective::new(geodesic),
        hessian: PathHessian::new(m, &start, &end, n_frames).unwrap(),
    }
}

#[test]
fn path_hessian_matches_tape_hessian_vector_products() {
    let (a, b) = pair();
    for discretization in [Discretization::Standard, Discretization::Reference] {
        let m = metric(&a, discretization);
        let mut p = problem(&m, &a, &b, 5);
        let geodesic = RegisteredGeodesic::new(
            &m,
            &a.positions_flat(),
            &b.positions_flat(),
            5,
            Parameterization::Vertices,
        )
        .unwrap();
        let x: Vec<f64> = geodesic
            .initial()
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.02 * (0.37 * i as f64).sin())
            .collect();
        let v: Vec<f64> = (0..x.len()).map(|i| (0.91 * i as f64).cos()).collect();
        let mut values = vec![0.0; p.hessian.pattern().entries()];
        assert!(p.hessian.values(&x, &mut values));
        let mut ours = vec![0.0; x.len()];
        p.hessian
            .pattern()
            .multiply(&values, &v, &mut ours)
            .unwrap();
        let mut tape = Tape::<Dual<f64>>::new();
        let mut reference = vec![0.0; x.len()];
        autodiff::hvp(&geodesic, &mut tape, &x, &v, &mut reference, None);
        let err = relative_l2(&ours, &reference);
        assert!(
            err < 1e-11,
            "{discretization:?}: path Hessian vs tape HVP, relative error {err:e}"
        );
    }
}

#[test]
fn sparse_newton_converges_quadratically_on_a_geodesic() {
    let (a, b) = pair();
    let m = metric(&a, Discretization::Standard);
    let mut p = problem(&m, &a, &b, 6);
    let x0: Vec<f64> = RegisteredGeodesic::new(
        &m,
        &a.positions_flat(),
        &b.positions_flat(),
        6,
        Parameterization::Vertices,
    )
    .unwrap()
    .initial();
    let scale = p.eval(&x0, None);
    let solver = SparseNewton::new(MinimizerOptions {
        stop: StopCriteria {
            gtol: 1e-12 * scale,
            ftol: 0.0,
            max_iterations: 30,
            max_evaluations: 200,
        },
        ..MinimizerOptions::default()
    })
    .unwrap();
    let mut norms = Vec::new();
    let mut observer = FnObserver(|r: &IterRecord| {
        norms.push(r.gradient_norm);
        solvers::Control::Continue
    });
    let report = solver.minimize(&mut p, &x0, &mut observer);
    eprintln!("sparse Newton gradient norms: {norms:?}");
    assert_eq!(report.stop_reason, StopReason::GradientTolerance);
    assert!(report.iterations <= 15, "{} iterations", report.iterations);
    // quadratic convergence, ‖g_{k+1}‖/‖g_0‖ ≤ C (‖g_k‖/‖g_0‖)², on every step that ends
    // above the rounding floor (1e-11 of the start)
    let e: Vec<f64> = norms.iter().map(|g| g / norms[0]).collect();
    let checked: Vec<&[f64]> = e.windows(2).filter(|w| w[1] > 1e-11).collect();
    assert!(checked.len() >= 3, "too few steps to see the rate: {e:?}");
    for w in checked {
        assert!(
            w[1] <= 0.1 * w[0] * w[0],
            "not quadratic: relative gradient {:e} after {:e}",
            w[1],
            w[0]
        );
    }
}

/// A tightly solved geodesic of `frames` frames (sparse Newton).
fn tight_geodesic(m: &H2Metric, a: &[f64], b: &[f64], frames: usize) -> Vec<Vec<f64>> {
    let config = GeodesicConfig {
        frames: vec![3, frames],
        coarse_ftol: 0.0,
        solver: SolverConfig {
            name: "newton".into(),
            gtol: 1e-13,
            ftol: 0.0,
            max_iterations: 50,
            ..SolverConfig::default()
        },
    };
    let GeodesicResult {
        frames, reports, ..
    } = registered_geodesic(
        m,
        a,
        b,
        Parameterization::Vertices,
        &config,
        &SolveContext::default(),
    )
    .unwrap();
    for r in &reports {
        assert!(
            r.converged,
            "{}: {} after {} iterations",
            r.stage, r.stop_reason, r.iterations
        );
        assert_eq!(r.solver, "newton");
    }
    frames
}

/// Shoots `steps` steps with the geodesic's initial velocity; asserts every step converged in at
/// most `max_iterations` Newton iterations and returns the relative RMS distance of the last
/// frame from the geodesic's end.
fn round_trip(m: &H2Metric, frames: &[Vec<f64>], max_iterations: usize) -> f64 {
    let steps = frames.len() - 1;
    let shot = shoot(
        m,
        &VertexSpace {
            n_vertices: frames[0].len() / 3,
        },
        &frames[0],
        &initial_velocity(frames),
        &ShootingConfig {
            steps,
            ..ShootingConfig::default()
        },
    )
    .unwrap();
    for r in &shot.reports {
        assert_eq!(r.solver, "newton");
        assert!(r.converged, "{}: {}", r.stage, r.stop_reason);
        assert!(
            r.iterations <= max_iterations,
            "{}: {} Newton iterations",
            r.stage,
            r.iterations
        );
    }
    relative_rms(&shot.coordinates[steps], &frames[steps])
}

#[test]
fn newton_shooting_retraces_a_geodesic() {
    let (a, b) = pair();
    let m = metric(&a, Discretization::Standard);
    let frames = tight_geodesic(&m, &a.positions_flat(), &b.positions_flat(), 6);
    let err = round_trip(&m, &frames, 10);
    assert!(
        err < 1e-6,
        "shooting landed {err:e} (relative RMS) from the geodesic's end"
    );
}

#[test]
fn newton_shooting_retraces_a_body_geodesic() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/anny/grid");
    let (Ok(a), Ok(b)) = (
        read_mesh(dir.join("s05_p01.ply")),
        read_mesh(dir.join("s05_p04.ply")),
    ) else {
        eprintln!(
            "note: {} is absent, the body round trip is skipped",
            dir.display()
        );
        return;
    };
    let m = H2Metric::new(
        &a.faces,
        a.n_vertices(),
        elastica::config::BODY_COEFFICIENTS,
        Discretization::Standard,
    )
    .unwrap();
    let frames = tight_geodesic(&m, &a.positions_flat(), &b.positions_flat(), 6);
    let err = round_trip(&m, &frames, 25);
    assert!(
        err < 1e-6,
        "shooting landed {err:e} (relative RMS) from the geodesic's end"
    );
}

#[test]
fn newton_needs_a_problem_with_a_hessian() {
    let (a, b) = pair();
    let m = metric(&a, Discretization::Standard);
    let config = GeodesicConfig {
        frames: vec![3],
        coarse_ftol: 0.0,
        solver: SolverConfig {
            name: "newton".into(),
            ..SolverConfig::default()
        },
    };
    let n3 = 3 * a.n_vertices();
    let basis = std::sync::Arc::new(autodiff::DenseMatrix::new(n3, 2, vec![0.0; 2 * n3]));
    let err = registered_geodesic(
        &m,
        &a.positions_flat(),
        &b.positions_flat(),
        Parameterization::Basis(basis),
        &config,
        &SolveContext::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("exact sparse Hessian"), "{err}");
}
