//! `elastica model build` then `elastica sample` on small generated data: the files, the
//! reports, `--json`, reproducible samples, and the output-folder rules (`--force`).

use std::path::Path;
use std::process::{Command, Output};

use elastica::model::Model;
use serde_json::Value;

use crate::model_fixtures::write_anny_like;

fn elastica(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_elastica"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs a command that must succeed; returns its `--json` last line.
fn run_json(args: &[&str]) -> Value {
    let out = elastica(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?} failed: {stderr}");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let last = text.lines().last().expect("some output");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("last line {last:?} is not JSON: {e}"))
}

/// Runs a command that must fail; returns stderr.
fn run_error(args: &[&str]) -> String {
    let out = elastica(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn build_then_sample() {
    let dir = tempfile::tempdir().unwrap();
    let (grid, motions) = write_anny_like(dir.path(), 4, 3, 2, 14);
    let model_dir = dir.path().join("model");
    let mut build = vec![
        "model".to_string(),
        "build".into(),
        "--shapes".into(),
        s(&grid),
        "--motions".into(),
    ];
    build.extend(motions.iter().map(|m| s(m)));
    build.extend([
        "--out".into(),
        s(&model_dir),
        "--quiet".into(),
        "--json".into(),
    ]);
    let args: Vec<&str> = build.iter().map(String::as_str).collect();
    let report = run_json(&args);
    assert_eq!(report["command"], "model build");
    assert_eq!(report["inputs"]["shapes"], 12);
    assert_eq!(report["inputs"]["frames"], 28);
    assert_eq!(report["template_pose"], "p01");
    let (n_pose, n_shape) = (
        report["n_pose"].as_u64().unwrap(),
        report["n_shape"].as_u64().unwrap(),
    );
    assert!(n_pose >= 1 && n_shape >= 1);
    assert!(report["pose"]["explained"].as_f64().unwrap() >= 0.995);
    for f in [
        "model.json",
        "template.ply",
        "basis.npy",
        "codes.npy",
        "variance.png",
        "report.json",
    ] {
        assert!(model_dir.join(f).is_file(), "{f} missing");
    }
    let model = Model::read(&model_dir).unwrap();
    assert_eq!(model.training.len(), 40);
    assert_eq!(
        (model.n_pose as u64, model.n_shape as u64),
        (n_pose, n_shape)
    );

    // the same folder again: refused without --force, replaced with it
    let e = run_error(&args);
    assert!(e.contains("--force"), "{e}");
    let mut forced = args.clone();
    forced.push("--force");
    run_json(&forced);
    assert!(Model::read(&model_dir).is_ok());

    let config = dir.path().join("fast.toml");
    std::fs::write(
        &config,
        "[shooting]\nsteps = 3\n[output]\npanel_width = 40\npanel_height = 40\n",
    )
    .unwrap();
    let sample = |out: &Path, seed: &str| {
        run_json(&[
            "sample",
            "--model",
            &s(&model_dir),
            "--count",
            "2",
            "--seed",
            seed,
            "--out",
            &s(out),
            "--config",
            &s(&config),
            "--quiet",
            "--json",
        ])
    };
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    let report = sample(&a, "5");
    sample(&b, "5");
    sample(&c, "6");
    assert_eq!(report["seed"], 5);
    assert_eq!(report["samples"].as_array().unwrap().len(), 2);
    let nearest = &report["samples"][0]["nearest"];
    assert!(nearest["chamfer"].as_f64().unwrap() >= 0.0);
    assert!(nearest["file"].as_str().unwrap().ends_with(".ply"));
    for f in ["sample_000.ply", "sample_001.ply", "codes.npy"] {
        let bytes = std::fs::read(a.join(f)).unwrap();
        assert_eq!(
            bytes,
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs for one seed"
        );
        assert_ne!(
            bytes,
            std::fs::read(c.join(f)).unwrap(),
            "{f} equal for two seeds"
        );
    }
    assert_ne!(
        std::fs::read(a.join("sample_000.ply")).unwrap(),
        std::fs::read(a.join("sample_001.ply")).unwrap()
    );
    assert!(a.join("samples.png").is_file() && a.join("report.json").is_file());

    // a non-empty folder of something else is refused, even with --force; nothing is deleted
    let e = run_error(&[
        "sample",
        "--model",
        &s(&model_dir),
        "--out",
        &s(&grid),
        "--force",
        "--quiet",
    ]);
    assert!(e.contains("not empty"), "{e}");
    assert_eq!(std::fs::read_dir(&grid).unwrap().count(), 12);
    // a sample folder is not a model folder
    let e = run_error(&[
        "sample",
        "--model",
        &s(&a),
        "--out",
        &s(&dir.path().join("d")),
    ]);
    assert!(e.contains("model.json"), "{e}");
}
