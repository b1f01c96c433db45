//! The model folder (`Model::write` / `Model::read`): an exact round trip, and every bad
//! folder refused with `Error::Model` naming the offending file.

use std::path::Path;

use autodiff::DenseMatrix;
use elastica::Error;
use elastica::mesh::generators::icosphere;
use elastica::mesh::write_mesh;
use elastica::model::Model;
use elastica::model::basis::write_basis_npy;
use elastica::model::build::{BuildConfig, build};
use elastica::model::io::{BASIS_NPY, CODES_NPY, MODEL_JSON, TEMPLATE_PLY};
use elastica::npy::write_f8;

use crate::model_fixtures::training_set;

fn model() -> Model {
    build(&training_set(3, 3, 1, 12), &BuildConfig::default()).unwrap()
}

#[test]
fn folder_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let m = model();
    m.write(dir.path()).unwrap();
    let r = Model::read(dir.path()).unwrap();
    assert_eq!(r.template, m.template);
    assert_eq!(r.latent.mean, m.latent.mean);
    assert_eq!(*r.latent.basis, *m.latent.basis);
    assert_eq!((r.n_pose, r.n_shape), (m.n_pose, m.n_shape));
    assert_eq!(r.vertex_areas, m.vertex_areas);
    assert_eq!(r.training, m.training);
    assert_eq!(r.build, m.build);
    // writing again over the folder gives the same bytes and leaves no temporary file
    let before: Vec<Vec<u8>> = [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY]
        .iter()
        .map(|f| std::fs::read(dir.path().join(f)).unwrap())
        .collect();
    r.write(dir.path()).unwrap();
    for (f, bytes) in [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY]
        .iter()
        .zip(before)
    {
        assert_eq!(std::fs::read(dir.path().join(f)).unwrap(), bytes, "{f}");
    }
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
}

/// Writes a good folder, lets `spoil` damage it, and expects `Error::Model` naming `file` with
/// a message containing `words`.
fn refused(file: &str, words: &str, spoil: impl FnOnce(&Path, &Model)) {
    let dir = tempfile::tempdir().unwrap();
    let m = model();
    m.write(dir.path()).unwrap();
    spoil(dir.path(), &m);
    match Model::read(dir.path()) {
        Err(Error::Model { path, message }) => {
            assert_eq!(path, dir.path().join(file), "{message}");
            assert!(
                message.contains(words),
                "{file}: {message:?} lacks {words:?}"
            );
        }
        Err(other) => panic!("{file}: expected Error::Model, got {other}"),
        Ok(_) => panic!("{file}: a bad folder was accepted ({words})"),
    }
}

fn codes_of(m: &Model) -> Vec<f64> {
    m.training.iter().flat_map(|t| t.code.clone()).collect()
}

#[test]
fn missing_files_are_named() {
    for f in [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY] {
        refused(f, "", |d, _| std::fs::remove_file(d.join(f)).unwrap());
    }
}

#[test]
fn corrupt_files_are_named() {
    refused(MODEL_JSON, "corrupt JSON", |d, _| {
        std::fs::write(d.join(MODEL_JSON), "{\"format_version\": 1,").unwrap()
    });
    refused(TEMPLATE_PLY, "PLY", |d, _| {
        std::fs::write(d.join(TEMPLATE_PLY), "not a mesh").unwrap()
    });
    refused(BASIS_NPY, "npy", |d, _| {
        std::fs::write(d.join(BASIS_NPY), "garbage").unwrap()
    });
    refused(CODES_NPY, "npy", |d, _| {
        std::fs::write(d.join(CODES_NPY), "garbage").unwrap()
    });
    refused(CODES_NPY, "truncated", |d, _| {
        let bytes = std::fs::read(d.join(CODES_NPY)).unwrap();
        std::fs::write(d.join(CODES_NPY), &bytes[..bytes.len() - 9]).unwrap()
    });
    refused(MODEL_JSON, "format version", |d, _| {
        let text = std::fs::read_to_string(d.join(MODEL_JSON)).unwrap();
        let text = text.replace("\"format_version\": 1", "\"format_version\": 7");
        std::fs::write(d.join(MODEL_JSON), text).unwrap()
    });
}

#[test]
fn inconsistent_sizes_are_named() {
    // a basis of another vertex count than the template's
    refused(BASIS_NPY, "vertices", |d, m| {
        let b = DenseMatrix::new(3 * 42, m.dim(), vec![0.0; 3 * 42 * m.dim()]);
        write_basis_npy(&d.join(BASIS_NPY), &b).unwrap()
    });
    // a template of another vertex count than model.json says
    refused(TEMPLATE_PLY, "vertices", |d, _| {
        write_mesh(d.join(TEMPLATE_PLY), &icosphere(1, 1.0)).unwrap()
    });
    // a basis with a column less than n_pose + n_shape
    refused(BASIS_NPY, "columns", |d, m| {
        let b = &m.latent.basis;
        let cols = b.cols - 1;
        let data = (0..b.rows)
            .flat_map(|r| b.row(r)[..cols].to_vec())
            .collect();
        write_basis_npy(&d.join(BASIS_NPY), &DenseMatrix::new(b.rows, cols, data)).unwrap()
    });
    refused(CODES_NPY, "columns", |d, m| {
        let k = m.training.len();
        write_f8(
            &d.join(CODES_NPY),
            &[k, m.dim() + 1],
            &vec![0.0; k * (m.dim() + 1)],
        )
        .unwrap()
    });
    refused(CODES_NPY, "rows", |d, m| {
        let codes = codes_of(m);
        write_f8(
            &d.join(CODES_NPY),
            &[m.training.len() - 1, m.dim()],
            &codes[m.dim()..],
        )
        .unwrap()
    });
}

#[test]
fn non_finite_and_non_orthonormal_are_named() {
    refused(CODES_NPY, "not finite", |d, m| {
        let mut codes = codes_of(m);
        codes[5] = f64::NAN;
        write_f8(&d.join(CODES_NPY), &[m.training.len(), m.dim()], &codes).unwrap()
    });
    refused(BASIS_NPY, "not finite", |d, m| {
        let mut b = (*m.latent.basis).clone();
        b.data[17] = f64::INFINITY;
        write_basis_npy(&d.join(BASIS_NPY), &b).unwrap()
    });
    refused(BASIS_NPY, "orthonormal", |d, m| {
        let mut b = (*m.latent.basis).clone();
        let cols = b.cols;
        for r in 0..b.rows {
            b.data[r * cols] *= 1.001;
        }
        write_basis_npy(&d.join(BASIS_NPY), &b).unwrap()
    });
    // an error far below the tolerance is accepted
    let dir = tempfile::tempdir().unwrap();
    let m = model();
    m.write(dir.path()).unwrap();
    let mut b = (*m.latent.basis).clone();
    b.data[0] *= 1.0 + 1e-12;
    write_basis_npy(&dir.path().join(BASIS_NPY), &b).unwrap();
    assert!(Model::read(dir.path()).is_ok());
}
