//! The latent pipeline on a generated model (`elastica::model::{latent_path, encode,
//! interpolate, transfer}`): derivatives of the latent objective, the preconditioner, encoding
//! a moved and remeshed surface, interpolation, extrapolation and transfer.

use autodiff::Function;
use autodiff::check::{CheckOptions, check};
use elastica::config::Config;
use elastica::energy::h2::H2Metric;
use elastica::energy::varifold::{VarifoldParams, VarifoldTarget};
use elastica::mesh::Mesh;
use elastica::mesh::align::RigidMotion;
use elastica::mesh::generators::icosphere;
use elastica::mesh::geometry::FaceIndex;
use elastica::model::Model;
use elastica::model::build::{BuildConfig, build};
use elastica::model::encode::{EncodeConfig, encode};
use elastica::model::interpolate::{Resolved, extrapolate, interpolate, resolve};
use elastica::model::latent_path::{LatentFrame, LatentPath, LatentPreconditioner};
use elastica::model::transfer::transfer;
use elastica::problem::matching::FidelityStage;
use elastica::problem::path::{lerp, linear_path, path_energy_value};
use elastica::problem::prealign::rotation_angle_between;
use elastica::problem::shooting::ShootingConfig;
use elastica::problem::solve::{SolveContext, SolverConfig, run_preconditioned_stage, run_stage};
use solvers::Preconditioner;

use crate::common::rotation;
use crate::model_fixtures::{base, deformed, pose, subject, training_set};

/// A model spanning the fixture's three pose and three shape fields, subject s03 held out.
fn model() -> Model {
    let config = BuildConfig {
        pose_dims: Some(3),
        shape_dims: Some(3),
        exclude_subjects: vec!["s03".into()],
        ..BuildConfig::default()
    };
    build(&training_set(5, 3, 3, 14), &config).unwrap()
}

fn metric(model: &Model) -> H2Metric {
    Config::default()
        .metric(&model.template.faces, model.n_vertices())
        .unwrap()
}

fn ctx() -> SolveContext {
    SolveContext {
        progress: false,
        ..SolveContext::default()
    }
}

fn norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The fixture surface of subject s03 in a pose it was never seen in, sampled on `mesh`.
fn held_out(mesh: &Mesh) -> Mesh {
    mesh.with_positions(&deformed(mesh, [0.12, -0.15, 0.1], subject(3)))
}

/// A latent path from the template with two free frames, a fidelity on the last.
fn free_end_path<'a>(
    model: &'a Model,
    metric: &'a H2Metric,
    faces: &'a FaceIndex,
    target: &Mesh,
    sigma: f64,
) -> LatentPath<'a, H2Metric> {
    LatentPath {
        energy: metric,
        model,
        faces,
        frames: vec![
            LatentFrame::Fixed(vec![0.0; model.dim()]),
            LatentFrame::Free,
            LatentFrame::Free,
        ],
        fidelities: vec![(
            2,
            VarifoldTarget::new(target, VarifoldParams::new(sigma)).unwrap(),
        )],
        lambda: 30.0,
    }
}

#[test]
fn latent_objective_gradient_and_hessian_match_finite_differences() {
    let model = model();
    let metric = metric(&model);
    let faces = FaceIndex::new(&model.template.faces, model.n_vertices()).unwrap();
    let target = held_out(&icosphere(3, 1.0));
    let problem = free_end_path(&model, &metric, &faces, &target, 0.5);
    let truth = model.project(&held_out(&base()).positions_flat()).unwrap();
    let codes = linear_path(&vec![0.0; model.dim()], &truth, 3);
    let x: Vec<f64> = problem
        .variables(&codes)
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.01 * (i as f64).sin())
        .collect();
    assert_eq!(x.len(), 2 * model.dim());
    let options = CheckOptions {
        hessian: true,
        ..CheckOptions::default()
    };
    check(&problem, &x, &options).assert_below(1e-6, "latent path with an end fidelity");
    // the parts add up to the objective, and the energy is the path energy of the surfaces
    let (energy, fidelity) = problem.parts(&x);
    let value = autodiff::value(&problem, &mut autodiff::Tape::new(), &x);
    assert!((energy + problem.lambda * fidelity - value).abs() <= 1e-10 * value.abs());
    let frames = problem.positions(&x);
    let direct = path_energy_value(&metric, &frames);
    assert!(
        (direct - energy).abs() <= 1e-10 * energy.abs(),
        "{direct} vs {energy}"
    );
}

#[test]
fn preconditioner_is_symmetric_positive_definite_and_speeds_up_the_solve() {
    let model = model();
    let metric = metric(&model);
    let faces = FaceIndex::new(&model.template.faces, model.n_vertices()).unwrap();
    let target = held_out(&icosphere(3, 1.0));
    let problem = free_end_path(&model, &metric, &faces, &target, 0.5);
    let x0 = vec![0.0; problem.dim()];
    let mut p = LatentPreconditioner::new(&problem, &x0).expect("a preconditioner at the start");
    let n = problem.dim();
    let unit = |i: usize| {
        (0..n)
            .map(|j| f64::from(u8::from(i == j)))
            .collect::<Vec<_>>()
    };
    let columns: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut out = vec![0.0; n];
            assert!(p.apply(&x0, &unit(i), &mut out));
            out
        })
        .collect();
    for (i, column) in columns.iter().enumerate() {
        assert!(column[i] > 0.0, "P⁻¹[{i},{i}] = {}", column[i]);
        for (j, other) in columns.iter().enumerate().take(i) {
            let (a, b) = (column[j], other[i]);
            assert!(
                (a - b).abs() <= 1e-9 * (a.abs() + b.abs() + 1e-300),
                "{a} vs {b}"
            );
        }
    }
    let solver = SolverConfig::default();
    let (_, plain) = run_stage("plain", &problem, &x0, &solver, &ctx()).unwrap();
    let boxed = Some(Box::new(p) as Box<dyn Preconditioner>);
    let (x, preconditioned) =
        run_preconditioned_stage("preconditioned", &problem, boxed, &x0, &solver, &ctx()).unwrap();
    assert!(
        preconditioned.iterations < plain.iterations,
        "{} preconditioned vs {} plain iterations",
        preconditioned.iterations,
        plain.iterations
    );
    assert!(preconditioned.objective <= plain.objective * (1.0 + 1e-6) + 1e-12);
    assert!(x.iter().all(|v| v.is_finite()));
}

/// Encoding stages for the unit-sphere fixture (σ in the shape's own units).
fn encode_config() -> EncodeConfig {
    let stage = |sigma, lambda| FidelityStage { sigma, lambda };
    EncodeConfig {
        stages: vec![
            stage(0.8, 1e2),
            stage(0.4, 1e4),
            stage(0.2, 1e6),
            stage(0.1, 1e7),
        ],
        selection_sigma: 0.4,
        refine: Vec::new(),
        scale_to_data: false,
        ..EncodeConfig::default()
    }
}

#[test]
fn encoding_a_moved_remeshed_surface_recovers_its_code_and_motion() {
    let model = model();
    let metric = metric(&model);
    let truth = model.project(&held_out(&base()).positions_flat()).unwrap();
    let moved = RigidMotion {
        rotation: rotation([0.3, -1.0, 0.5], 2.1),
        translation: [0.7, -0.4, 1.5],
    };
    // a finer sampling of the same surface: other vertices, other faces
    let scan = moved.apply_to_mesh(&held_out(&icosphere(3, 1.0)));
    let encoding = encode(&scan, &model, &metric, &encode_config(), &ctx()).unwrap();
    let error = distance(&encoding.code, &truth);
    assert!(
        error < 0.1 * norm(&truth),
        "code {:?} vs {truth:?} (|error| {error})",
        encoding.code
    );
    let angle = rotation_angle_between(&encoding.motion.rotation, &moved.rotation).to_degrees();
    assert!(angle < 3.0, "rotation off by {angle}°");
    let shift = distance(&encoding.motion.translation, &moved.translation);
    assert!(shift < 0.05, "translation off by {shift}");
    assert_eq!(encoding.registered.faces, model.template.faces);
    // the latent surface sits on the scan: its vertices are near the true surface's
    let true_surface = moved.apply_to_mesh(&held_out(&base()));
    let vertex = distance(
        &encoding.latent.positions_flat(),
        &true_surface.positions_flat(),
    ) / (model.n_vertices() as f64).sqrt();
    assert!(vertex < 0.03, "vertex RMS {vertex}");
    assert!(encoding.reports.iter().all(|r| r.objective.is_finite()));
    assert!(encoding.selection.compared >= model.training.len());
}

fn resolved(model: &Model, metric: &H2Metric, mesh: &Mesh) -> Resolved {
    resolve(mesh, model, metric, &encode_config(), &ctx()).unwrap()
}

#[test]
fn interpolation_starts_and_ends_on_its_inputs_and_beats_the_linear_path() {
    let model = model();
    let metric = metric(&model);
    let b0 = base();
    let a = b0.with_positions(&deformed(&b0, pose(0), subject(1)));
    // outside the span: a residual the path must carry
    let mut q = deformed(&b0, pose(2), subject(1));
    q.iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v += 0.004 * (i as f64 * 0.7).cos());
    let b = b0.with_positions(&q);
    let (ra, rb) = (resolved(&model, &metric, &a), resolved(&model, &metric, &b));
    assert!(ra.encoding.is_none() && rb.encoding.is_none());
    assert!(norm(&ra.residual) < 1e-10, "|r_A| {}", norm(&ra.residual));
    assert!(norm(&rb.residual) > 1e-3);
    let n = 5;
    let path = interpolate(
        [&ra, &rb],
        &model,
        &metric,
        n,
        None,
        &SolverConfig::default(),
        &ctx(),
    )
    .unwrap();
    assert_eq!(path.frames.len(), n);
    assert_eq!(path.codes.len(), n);
    assert!(distance(&path.frames[0], &a.positions_flat()) < 1e-12);
    assert!(distance(&path.frames[n - 1], &b.positions_flat()) < 1e-12);
    let surfaces = |codes: &[Vec<f64>]| -> Vec<Vec<f64>> {
        codes.iter().map(|c| model.positions(c)).collect()
    };
    let geodesic = path_energy_value(&metric, &surfaces(&path.codes));
    let linear = path_energy_value(&metric, &surfaces(&linear_path(&ra.code, &rb.code, n)));
    assert!(
        geodesic <= linear * (1.0 + 1e-9),
        "{geodesic} vs linear {linear}"
    );
}

#[test]
fn extrapolation_passes_through_its_second_input_and_transfer_keeps_the_shape() {
    let model = model();
    let metric = metric(&model);
    let b0 = base();
    let frame =
        |t: usize| b0.with_positions(&deformed(&b0, [0.05 * t as f64, 0.0, 0.02], subject(2)));
    let (a, b) = (
        resolved(&model, &metric, &frame(0)),
        resolved(&model, &metric, &frame(1)),
    );
    let steps = 4;
    let shot = extrapolate(&a, &b, &model, &metric, steps, &ShootingConfig::default()).unwrap();
    assert_eq!(shot.frames.len(), steps + 1);
    assert!(distance(&shot.codes[0], &a.code) < 1e-12);
    assert!(distance(&shot.codes[1], &b.code) < 1e-9);
    assert!(distance(&shot.frames[1], &frame(1).positions_flat()) < 1e-9);
    // the steps keep moving the same way, by about the same amount
    let step = distance(&a.code, &b.code);
    for k in 1..steps {
        let d = distance(&shot.codes[k + 1], &shot.codes[k]);
        assert!((d - step).abs() < 0.25 * step, "step {k}: {d} vs {step}");
    }
    // transfer: the pose codes of the motion, the shape code of subject s04
    let body = b0.with_positions(&deformed(&b0, pose(1), subject(4)));
    let shape = resolved(&model, &metric, &body);
    let moved = transfer(&model, &[&a, &b], &shape).unwrap();
    for (code, source) in moved.codes.iter().zip([&a, &b]) {
        let (pose_part, shape_part) = model.split(code);
        assert_eq!(pose_part, model.split(&source.code).0);
        assert_eq!(shape_part, model.split(&shape.code).1);
    }
    // the frame is F(code) + r_M in the motion frame's placement (the identity here) ...
    let formula: Vec<f64> = model
        .positions(&moved.codes[1])
        .iter()
        .zip(&shape.residual)
        .map(|(p, r)| p + r)
        .collect();
    assert!(distance(&moved.frames[1], &formula) < 1e-12);
    // ... and it is s04's body in frame 1's pose, much nearer to that than frame 1 is
    let expected = deformed(&b0, [0.05, 0.0, 0.02], subject(4));
    let off = distance(&moved.frames[1], &expected);
    let before = distance(&frame(1).positions_flat(), &expected);
    assert!(
        off < 0.2 * before,
        "transferred frame off by {off} (the source by {before})"
    );
    assert!(transfer(&model, &[], &shape).is_err());
}

#[test]
fn extrapolating_the_first_two_frames_of_an_interpolation_reproduces_it() {
    let model = model();
    let metric = metric(&model);
    let b0 = base();
    let ends = [pose(0), pose(2)].map(|p| b0.with_positions(&deformed(&b0, p, subject(1))));
    let [ra, rb] = ends.each_ref().map(|m| resolved(&model, &metric, m));
    let n = 5;
    let path = interpolate(
        [&ra, &rb],
        &model,
        &metric,
        n,
        None,
        &SolverConfig::default(),
        &ctx(),
    )
    .unwrap();
    let [f0, f1] = [0, 1].map(|k| resolved(&model, &metric, &model.mesh(&path.codes[k])));
    let shot = extrapolate(&f0, &f1, &model, &metric, n - 1, &ShootingConfig::default()).unwrap();
    assert!(
        shot.reports.iter().all(|r| r.converged),
        "a shooting step failed"
    );
    let span = distance(&path.codes[0], &path.codes[n - 1]);
    for k in 2..n {
        let off = distance(&shot.codes[k], &path.codes[k]);
        let linear: Vec<f64> = lerp(&path.codes[0], &path.codes[1], k as f64);
        eprintln!(
            "frame {k}: off {off} linear {} span {span}",
            distance(&linear, &path.codes[k])
        );
        // the shot takes 4 substeps per frame: a finer discretisation of the same geodesic
        assert!(
            off < 0.05 * span,
            "frame {k}: {off} from the interpolation (span {span})"
        );
    }
}
