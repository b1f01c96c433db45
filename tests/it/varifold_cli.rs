//! `elastica varifold`: the JSON report equals the library's result; bad options are one-line
//! errors with a failing exit code.

use std::process::{Command, Output};

use elastica::energy::varifold::{OrientationKernel, VarifoldParams, varifold};
use elastica::mesh::generators::{Axis, bend, icosphere, uv_torus};
use elastica::mesh::write_mesh;

fn elastica(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_elastica"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn json_report_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (source, target) = (
        icosphere(2, 1.0),
        bend(&uv_torus(20, 10, 1.0, 0.35), Axis::X, 0.7),
    );
    let (s, t) = (dir.path().join("s.ply"), dir.path().join("t.obj"));
    write_mesh(&s, &source).unwrap();
    write_mesh(&t, &target).unwrap();
    let (s, t) = (s.to_str().unwrap(), t.to_str().unwrap());

    let output = elastica(&[
        "varifold",
        s,
        t,
        "--sigma",
        "0.5",
        "--kernel",
        "oriented",
        "--sigma-n",
        "0.7",
        "--json",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    let report: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    // the files hold the same positions up to the writers' round trip
    let params = VarifoldParams {
        orientation: OrientationKernel::Oriented { sigma_n: 0.7 },
        ..VarifoldParams::new(0.5)
    };
    let (d, grad) = varifold(&source, &target, &params).unwrap();
    let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
    let (rd, rg) = (
        report["distance2"].as_f64().unwrap(),
        report["gradient_norm"].as_f64().unwrap(),
    );
    assert!(
        (rd - d).abs() <= 1e-9 * d && (rg - norm).abs() <= 1e-9 * norm,
        "{report} vs {d}, {norm}"
    );

    for bad in [
        vec!["--sigma", "0"],
        vec!["--sigma", "-0.5"],
        vec!["--sigma", "0.5", "--kernel", "unoriented-gaussian"],
        vec!["--sigma", "0.5", "--kernel", "current", "--sigma-n", "1"],
        vec!["--sigma", "0.5", "--kernel", "oriented", "--sigma-n", "-2"],
    ] {
        let output = elastica(&[&["varifold", s, t][..], &bad].concat());
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert!(!output.status.success(), "{bad:?} succeeded");
        assert_eq!(stderr.lines().count(), 1, "{bad:?}: {stderr}");
        assert!(stderr.starts_with("elastica: error: "), "{bad:?}: {stderr}");
    }
    let missing = elastica(&["varifold", "/nonexistent.ply", t, "--sigma", "1"]);
    assert!(!missing.status.success());
}
