//! Results that are not finite numbers end the command with an error naming the cause, never
//! with `null` in the report and exit status 0.

use elastica::mesh::generators::icosphere;
use elastica::mesh::write_mesh;

use crate::common::{elastica, run_error};

#[test]
fn overflowing_coordinates_and_underflowing_sigma_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let sphere = icosphere(1, 1.0);
    let mut huge = sphere.clone();
    huge.vertices[0] = [1e300, 0.0, 0.0];
    let (plain, far) = (dir.path().join("plain.ply"), dir.path().join("far.ply"));
    write_mesh(&plain, &sphere).unwrap();
    write_mesh(&far, &huge).unwrap();
    let (plain, far) = (plain.display().to_string(), far.display().to_string());

    let message = run_error(&["info", &far, "--json"]);
    assert!(
        message.contains("not finite") && message.contains("overflow"),
        "{message}"
    );

    let message = run_error(&["varifold", &plain, &far, "--sigma", "0.5", "--json"]);
    assert!(
        message.contains("not finite") && message.contains("overflow"),
        "{message}"
    );

    // the H2 energy of frames whose coordinates overflow names the cause (was: "face 0 is
    // degenerate (zero area)")
    let message = run_error(&["energy", "--coeffs", "1,1,1,1,1,1", &far, &far, "--json"]);
    assert!(
        message.contains("face 0 has coordinates so large that its area overflows f64"),
        "{message}"
    );

    let message = run_error(&["varifold", &plain, &plain, "--sigma", "1e-300", "--json"]);
    assert!(
        message.contains("not finite") && message.contains("sigma"),
        "{message}"
    );
}

/// Negative values reach the range checks instead of being taken for flags.
#[test]
fn negative_values_get_range_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sphere.ply");
    write_mesh(&path, &icosphere(1, 1.0)).unwrap();
    let path = path.display().to_string();
    let message = run_error(&["info", &path, "--degenerate-tol", "-1"]);
    assert!(message.contains("--degenerate-tol -1"), "{message}");
    let out = dir.path().join("shot").display().to_string();
    let message = run_error(&[
        "shoot",
        &path,
        "--velocity",
        &path,
        "--duration",
        "-1",
        "--out",
        &out,
        "--quiet",
    ]);
    assert!(message.contains("duration"), "{message}");
    // clap's own (multi-line) message for a count below 0
    let run = elastica(&[
        "shoot",
        &path,
        "--velocity",
        &path,
        "--steps",
        "-1",
        "--out",
        &out,
    ]);
    let message = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        message.contains("invalid value '-1' for '--steps"),
        "{message}"
    );
}

/// A vertex used by no face has no area: the H2 commands refuse it, naming the file and the
/// vertex, instead of printing a NaN energy.
#[test]
fn unreferenced_vertices_are_refused_by_the_h2_commands() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = icosphere(1, 1.0);
    mesh.vertices.push([5.0, 5.0, 5.0]);
    let path = dir.path().join("stray.ply");
    write_mesh(&path, &mesh).unwrap();
    let path = path.display().to_string();
    let message = run_error(&["energy", "--coeffs", "1,1,1,1,1,1", &path, &path]);
    assert!(
        message.contains("vertex 42 is used by no face"),
        "{message}"
    );
    let out = dir.path().join("geo").display().to_string();
    let message = run_error(&["geodesic", &path, &path, "--out", &out, "--quiet"]);
    assert!(
        message.contains("stray.ply") && message.contains("vertex 42"),
        "{message}"
    );
}
