//! Rigid and similarity pre-alignment (`problem::prealign`): recovery of known motions of a body
//! (the shipped Anny body, and the shared Anny scans when present), bad input, and its use by
//! matching (library and `elastica match`).

use std::path::Path;
use std::process::Command;

use elastica::error::Error;
use elastica::mesh::align::RigidMotion;
use elastica::mesh::generators::capped_cylinder;
use elastica::mesh::remesh::decimate;
use elastica::mesh::vec3::{self, Vec3};
use elastica::mesh::{Mesh, read_mesh, write_mesh};
use elastica::problem::matching::{FidelityStage, MatchingConfig, match_meshes};
use elastica::problem::prealign::{Prealign, PrealignOptions, Prealignment, prealign};
use elastica::problem::solve::{SolveContext, SolverConfig};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde_json::Value;

use crate::common;

/// Rotation error bound (degrees) and translation error bound (metres).
const MAX_ANGLE_DEG: f64 = 1.0;
const MAX_SHIFT_M: f64 = 0.005;

/// The shipped full-resolution body (T pose, 26,692 faces), decimated to `faces` faces.
fn body(faces: usize) -> Mesh {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/anny/s00_p01.ply");
    decimate(&read_mesh(&path).unwrap(), faces)
}

/// The angle (degrees) of `a bᵀ`, the rotation between `a` and `b`.
fn angle_between(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> f64 {
    let trace: f64 = (0..3)
        .map(|i| (0..3).map(|k| a[i][k] * b[i][k]).sum::<f64>())
        .sum();
    ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Asserts that `found` is `truth` within the bounds, with the scale `scale`.
fn assert_recovers(found: &Prealignment, truth: &RigidMotion, scale: f64, what: &str) {
    let angle = angle_between(&found.motion.rotation, &truth.rotation);
    let shift = vec3::distance(found.motion.translation, truth.translation);
    eprintln!(
        "{what}: rotation error {angle:.4}°, translation error {:.3} mm, scale {:.5}, \
         D {:.3e} -> {:.3e}, {} starts, {:.2} s",
        1e3 * shift,
        found.scale,
        found.distance_before,
        found.distance_after,
        found.starts,
        found.seconds
    );
    assert!(angle < MAX_ANGLE_DEG, "{what}: rotation error {angle}°");
    assert!(shift < MAX_SHIFT_M, "{what}: translation error {shift} m");
    assert!(
        (found.scale / scale - 1.0).abs() < 2e-3,
        "{what}: scale {} instead of {scale}",
        found.scale
    );
    assert!(found.distance_after <= found.distance_before);
}

/// A random rotation by 30°–180° about a uniformly random axis, and a translation of up to
/// 0.5 m per coordinate.
fn random_motion(rng: &mut StdRng) -> RigidMotion {
    let axis: Vec3 = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
    let angle = rng.random_range(30f64..180.0).to_radians();
    RigidMotion {
        rotation: common::rotation(axis, angle),
        translation: std::array::from_fn(|_| rng.random_range(-0.5..0.5)),
    }
}

/// `s R x + t` applied to a mesh.
fn moved(mesh: &Mesh, motion: &RigidMotion, scale: f64) -> Mesh {
    Mesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|&x| {
                vec3::add(
                    motion.rotation.map(|r| scale * vec3::dot(r, x)),
                    motion.translation,
                )
            })
            .collect(),
        faces: mesh.faces.clone(),
    }
}

/// A body moved by random rotations of 30°–180° (and translations) is brought back within 1°
/// and 5 mm; the target is a coarser decimation of the body than the source, so the two do
/// not share vertices.
#[test]
fn recovers_random_rigid_motions_of_a_body() {
    let full =
        read_mesh(Path::new(env!("CARGO_MANIFEST_DIR")).join("data/anny/s00_p01.ply")).unwrap();
    let source = decimate(&full, 2400);
    let target_shape = decimate(&full, 1800);
    let mut rng = StdRng::seed_from_u64(7);
    for trial in 0..3 {
        let truth = random_motion(&mut rng);
        let target = moved(&target_shape, &truth, 1.0);
        let found = prealign(&source, &target, &PrealignOptions::default()).unwrap();
        assert_recovers(&found, &truth, 1.0, &format!("body, trial {trial}"));
    }
}

/// Half a turn about the vertical axis (the body turned to face backwards), the case where a
/// local search from the identity cannot succeed.
#[test]
fn recovers_a_half_turn() {
    let source = body(2000);
    let truth = RigidMotion {
        rotation: common::rotation([0.0, 0.0, 1.0], std::f64::consts::PI),
        translation: [0.1, -0.2, 0.05],
    };
    let target = moved(&source, &truth, 1.0);
    let found = prealign(&source, &target, &PrealignOptions::default()).unwrap();
    assert_recovers(&found, &truth, 1.0, "half turn");
}

/// A source already on the target stays there (up to rounding), in both modes.
#[test]
fn leaves_an_aligned_source_in_place() {
    let source = body(1500);
    for similarity in [false, true] {
        let options = PrealignOptions {
            similarity,
            ..PrealignOptions::default()
        };
        let found = prealign(&source, &source, &options).unwrap();
        let angle = angle_between(&found.motion.rotation, &RigidMotion::identity().rotation);
        let shift = vec3::norm(found.motion.translation);
        assert!(
            angle < 1e-4 && shift < 1e-6 && (found.scale - 1.0).abs() < 1e-6,
            "similarity {similarity}: {found:?}"
        );
    }
}

/// `similarity` also recovers a uniform scale (the body 12 % larger).
#[test]
fn similarity_recovers_the_scale() {
    let source = body(2000);
    let mut rng = StdRng::seed_from_u64(11);
    let truth = random_motion(&mut rng);
    let target = moved(&source, &truth, 1.12);
    let options = PrealignOptions {
        similarity: true,
        ..PrealignOptions::default()
    };
    let found = prealign(&source, &target, &options).unwrap();
    assert_recovers(&found, &truth, 1.12, "similarity");
}

/// Empty meshes, non-finite coordinates, zero area and bad options are errors.
#[test]
fn bad_input_is_an_error() {
    let good = capped_cylinder(8, 4, 0.2, 1.0);
    let options = PrealignOptions::default();
    let empty = Mesh {
        vertices: Vec::new(),
        faces: Vec::new(),
    };
    for (source, target) in [(&empty, &good), (&good, &empty)] {
        let error = prealign(source, target, &options).unwrap_err();
        assert!(matches!(error, Error::InvalidData { .. }), "{error}");
    }
    let mut nan = good.clone();
    nan.vertices[3][1] = f64::NAN;
    let error = prealign(&good, &nan, &options).unwrap_err();
    assert!(matches!(error, Error::InvalidData { .. }), "{error}");
    let flat = Mesh {
        vertices: good.vertices.iter().map(|_| [0.5, 0.5, 0.5]).collect(),
        faces: good.faces.clone(),
    };
    let error = prealign(&flat, &good, &options).unwrap_err();
    assert!(matches!(error, Error::BadParameter { .. }), "{error}");
    let bad_sigma = PrealignOptions {
        coarse_sigma: f64::NAN,
        ..PrealignOptions::default()
    };
    let error = prealign(&good, &good, &bad_sigma).unwrap_err();
    assert!(matches!(error, Error::BadParameter { .. }), "{error}");
    assert!("sideways".parse::<Prealign>().is_err());
}

/// The recorded `x_scan = R x_source + t` of a `meta.json` entry (identity for `null`).
fn recorded_motion(value: &Value) -> RigidMotion {
    if value.is_null() {
        return RigidMotion::identity();
    }
    let number = |v: &Value| v.as_f64().unwrap();
    RigidMotion {
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| number(&value["R"][i][j]))),
        translation: std::array::from_fn(|i| number(&value["t"][i])),
    }
}

/// Aligns the source grid mesh of each scan `scan_NN` (`NN` in `scans`) to the scan and
/// compares with the motion recorded in `meta.json`. Skipped when the shared data is absent.
fn check_scans(scans: &[usize]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/anny");
    if !root.join("scans").is_dir() {
        eprintln!("skipped: no Anny scans at {}", root.display());
        return;
    }
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("meta.json")).unwrap()).unwrap();
    for &n in scans {
        let name = format!("scans/scan_{n:02}.ply");
        let entry = &meta["files"][&name];
        let source = read_mesh(root.join(entry["source_grid_file"].as_str().unwrap())).unwrap();
        let scan = read_mesh(root.join(&name)).unwrap();
        let truth = recorded_motion(&entry["rigid_motion"]);
        let found = prealign(&source, &scan, &PrealignOptions::default()).unwrap();
        assert_recovers(&found, &truth, 1.0, &name);
    }
}

/// The scans that were rigidly moved (each scan is a remeshed, noisy, holed copy of the
/// full-resolution body of its grid mesh's subject and pose).
#[test]
fn recovers_the_motions_of_the_moved_scans() {
    check_scans(&[1, 3, 4, 8, 9]);
}

/// The scans left in place: the alignment stays at the identity.
#[test]
fn keeps_the_unmoved_scans_in_place() {
    check_scans(&[0, 2, 5, 6, 7]);
}

/// Matching pre-aligns: the path starts at the source moved by the reported motion, which
/// recovers the target's rigid motion; with `none` it starts at the source itself.
#[test]
fn matching_starts_from_the_prealigned_source() {
    let source = body(400);
    let truth = RigidMotion {
        rotation: common::rotation([1.0, 2.0, -0.5], 2.0),
        translation: [0.3, -0.1, 0.4],
    };
    let target = moved(&body(300), &truth, 1.0);
    let metric = |mesh: &Mesh| {
        elastica::energy::h2::H2Metric::new(
            &mesh.faces,
            mesh.n_vertices(),
            elastica::config::BODY_COEFFICIENTS,
            elastica::energy::Discretization::Standard,
        )
    };
    let config = MatchingConfig {
        stages: vec![FidelityStage {
            sigma: 0.4,
            lambda: 1e3,
        }],
        frames: vec![2],
        solver: SolverConfig {
            max_iterations: 5,
            ..SolverConfig::default()
        },
        ..MatchingConfig::default()
    };
    let ctx = SolveContext::default();
    let result = match_meshes(&source, &target, metric, &config, &ctx).unwrap();
    let found = result.prealignment.expect("rigid by default");
    assert!(angle_between(&found.motion.rotation, &truth.rotation) < MAX_ANGLE_DEG);
    assert!(vec3::distance(found.motion.translation, truth.translation) < MAX_SHIFT_M);
    assert_eq!(
        result.frames[0],
        found.apply_to_mesh(&source).positions_flat()
    );

    let none = MatchingConfig {
        prealign: Prealign::None,
        ..config
    };
    let result = match_meshes(&source, &target, metric, &none, &ctx).unwrap();
    assert!(result.prealignment.is_none());
    assert_eq!(result.frames[0], source.positions_flat());
}

/// `elastica match --prealign` records the transform in report.json (null with `none`) and
/// writes the path in the target's frame.
#[test]
fn match_command_reports_the_prealignment() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let source = body(400);
    let truth = RigidMotion {
        rotation: common::rotation([0.0, 1.0, 1.0], 1.2),
        translation: [0.0, 0.5, 0.0],
    };
    write_mesh(path("s.ply"), &source).unwrap();
    write_mesh(path("t.ply"), &moved(&source, &truth, 1.0)).unwrap();
    std::fs::write(
        path("fast.toml"),
        "[matching]\nframes = [2]\nstages = [{ sigma = 0.4, lambda = 1e3 }]\n\
         [matching.solver]\nmax_iterations = 5\n[output]\nrender = false\n",
    )
    .unwrap();
    let run = |mode: &str| {
        let out = path(mode);
        let status = Command::new(env!("CARGO_BIN_EXE_elastica"))
            .args(["match", &path("s.ply"), &path("t.ply"), "--out", &out])
            .args([
                "--config",
                &path("fast.toml"),
                "--prealign",
                mode,
                "--quiet",
            ])
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        let report = std::fs::read_to_string(Path::new(&out).join("report.json")).unwrap();
        (out, serde_json::from_str::<Value>(&report).unwrap())
    };
    let (out, report) = run("rigid");
    let p = &report["prealignment"];
    let found = recorded_motion(&serde_json::json!({
        "R": p["motion"]["rotation"],
        "t": p["motion"]["translation"],
    }));
    assert!(
        angle_between(&found.rotation, &truth.rotation) < MAX_ANGLE_DEG,
        "{p}"
    );
    assert_eq!(p["scale"].as_f64(), Some(1.0));
    assert!(p["distance_after"].as_f64().unwrap() < p["distance_before"].as_f64().unwrap());
    assert_eq!(report["config"]["matching"]["prealign"], "rigid");
    let first = read_mesh(Path::new(&out).join("frame_000.ply")).unwrap();
    let expected = moved(&source, &found, 1.0);
    let worst = first
        .vertices
        .iter()
        .zip(&expected.vertices)
        .map(|(&a, &b)| vec3::distance(a, b))
        .fold(0.0, f64::max);
    assert!(worst < 1e-5, "frame 0 is {worst} from the moved source");

    let (_, report) = run("none");
    assert!(report["prealignment"].is_null());
}
