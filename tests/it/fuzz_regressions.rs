//! Replays `tests/fuzz_regressions/<target>/`: the inputs the fuzz targets of `fuzz/` found
//! crashing, and hand-made malformed ones, each through its target's reader. Every reader must
//! return, `Ok` or an error with a message, and never panic. A folder that is missing or empty
//! fails the test, so it cannot pass without replaying anything.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use elastica::config::Config;
use elastica::mesh::io::{obj, ply};
use elastica::model::Model;
use elastica::model::io::{BASIS_NPY, CODES_NPY, MODEL_JSON, TEMPLATE_PLY};
use elastica::npy;
use elastica::retrieval::manifest::Manifest;

/// The files of `tests/fuzz_regressions/<target>/`, sorted; panics when there are none.
fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("a folder entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{} has no inputs", dir.display());
    files
}

/// Runs `read` on every input of `target`: each must return (`Ok`, or an `Err` whose message is
/// not empty) without panicking. Returns how many were read without an error.
fn replay<E: std::fmt::Display, T>(target: &str, read: impl Fn(&Path) -> Result<T, E>) -> usize {
    let mut failures = Vec::new();
    let mut ok = 0;
    for file in inputs(target) {
        match catch_unwind(AssertUnwindSafe(|| read(&file))) {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) if !e.to_string().trim().is_empty() => {}
            Ok(Err(_)) => failures.push(format!("{}: an error without a message", file.display())),
            Err(_) => failures.push(format!("{}: panicked", file.display())),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    ok
}

fn bytes(file: &Path) -> Vec<u8> {
    std::fs::read(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

#[test]
fn ply_inputs() {
    replay("ply", |file| ply::from_bytes(&bytes(file), file));
}

#[test]
fn obj_inputs() {
    replay("obj", |file| obj::from_bytes(&bytes(file), file));
}

#[test]
fn npy_inputs() {
    replay("npy", |file| {
        npy::from_bytes(&bytes(file), file).inspect(|(shape, values)| {
            assert_eq!(shape.iter().product::<usize>(), values.len());
        })
    });
    // `read_f8` is `from_bytes` of the file's contents.
    for file in inputs("npy") {
        let (a, b) = (npy::read_f8(&file), npy::from_bytes(&bytes(&file), &file));
        assert_eq!(a.map_err(|e| e.to_string()), b.map_err(|e| e.to_string()));
    }
}

#[test]
fn config_inputs() {
    // `from_file` is `parse` then `validate`, after reading the file as UTF-8.
    replay("config", Config::from_file);
}

#[test]
fn manifest_inputs() {
    replay("manifest", |file| {
        let manifest = Manifest::read(file)?;
        for column in manifest
            .columns
            .iter()
            .chain([&"no such column".to_string()])
        {
            if let Ok(labels) = manifest.labels(column) {
                assert_eq!(labels.len(), manifest.rows.len());
            }
        }
        Ok::<_, elastica::Error>(manifest)
    });
}

include!("../../fuzz/model_input.rs");

#[test]
fn model_inputs() {
    let ok = replay("model", |file| {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let data = bytes(file);
        for (name, part) in [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY]
            .into_iter()
            .zip(split_model_input(&data))
        {
            if let Some(part) = part {
                std::fs::write(dir.path().join(name), part).expect("writing a part");
            }
        }
        Model::read(dir.path())
    });
    // The folder holds valid models too, so the split is known to reach a complete read.
    assert!(ok > 0, "no model input was read without an error");
}

/// The crashes found (see `tests/fuzz_regressions/README.md`) are now errors naming the file and
/// the problem.
#[test]
fn fixed_crashes_name_the_file_and_the_problem() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    for (name, expected) in [
        ("fuzz_oom_v2_header_length.npy", "header of"),
        ("fuzz_oom_v3_header_length.npy", "header of"),
        ("fuzz_timeout_unclosed_braces.npy", "nests brackets"),
        ("shape_product_overflow.npy", "more than 2^64 values"),
        ("shape_zero_and_huge.npy", "more than 2^64 values"),
        ("huge_count_truncated.npy", "values in 24 bytes of data"),
    ] {
        let file = dir.join("npy").join(name);
        let e = npy::read_f8(&file).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(expected), "{e}");
    }
    for (name, expected) in [
        ("dim_overflow.bin", "n_pose + n_shape"),
        ("dim_overflow_zero.bin", "n_pose + n_shape"),
        ("more_columns_than_rows.bin", "cannot be orthonormal"),
    ] {
        let folder = tempfile::tempdir().expect("a temporary folder");
        let data = bytes(&dir.join("model").join(name));
        for (file, part) in [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY]
            .into_iter()
            .zip(split_model_input(&data))
        {
            std::fs::write(folder.path().join(file), part.expect("four parts")).unwrap();
        }
        let e = Model::read(folder.path()).unwrap_err().to_string();
        assert!(e.contains(BASIS_NPY) && e.contains(expected), "{name}: {e}");
    }
}
