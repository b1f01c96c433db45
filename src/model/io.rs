//! A model folder: `model.json` (format version, sizes, inner product, how it was built, the
//! training list in the order of the codes), `template.ply` (binary PLY, `double` coordinates),
//! `basis.npy` (`m × n × 3`, `f8`) and `codes.npy` (`k × m`, `f8`, one row per training shape).
//!
//! [`Model::write`] writes every file to a temporary name in the folder and renames it into
//! place, `model.json` last. [`Model::read`] checks every file and returns [`Error::Model`]
//! naming the offending one: missing or unreadable, corrupt, sizes that disagree with each
//! other, non-finite values, or a basis that is not orthonormal in the template's area inner
//! product `⟨u, v⟩_A = Σ_i A_i u_i · v_i` (worst entry of `|BᵀAB − I|` above
//! [`ORTHONORMALITY_TOL`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::atomic::write_whole;
use crate::energy::latent::LatentModel;
use crate::error::Error;
use crate::mesh::{read_mesh, write_mesh};

use super::basis::{lumped_vertex_areas, orthonormality_defect, read_basis_npy, write_basis_npy};
use super::build::BuildRecord;
use super::{Model, TrainingShape};

/// The version of the folder layout this code writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Largest `|BᵀAB − I|` entry [`Model::read`] accepts.
pub const ORTHONORMALITY_TOL: f64 = 1e-8;
/// The file names of a model folder.
pub const MODEL_JSON: &str = "model.json";
pub const TEMPLATE_PLY: &str = "template.ply";
pub const BASIS_NPY: &str = "basis.npy";
pub const CODES_NPY: &str = "codes.npy";

/// The inner product the basis is orthonormal in, as recorded in `model.json`.
const AREA: &str = "area";

/// `model.json`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format_version: u32,
    n_vertices: usize,
    n_pose: usize,
    n_shape: usize,
    inner_product: String,
    build: Option<BuildRecord>,
    /// In the order of the rows of `codes.npy`.
    training: Vec<TrainingEntry>,
}

/// A training shape without its code (that is in `codes.npy`).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainingEntry {
    file: String,
    subject: Option<String>,
    pose: Option<String>,
    sequence: Option<String>,
    frame: Option<usize>,
}

fn model_error(path: &Path, message: impl Into<String>) -> Error {
    Error::Model {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// `error` as an [`Error::Model`] of `path`, without a repeated `path: ` prefix.
fn about(path: &Path, error: Error) -> Error {
    let text = match error {
        Error::Io { source, .. } => source.to_string(),
        Error::BadParameter { message, .. } => message,
        other => other.to_string(),
    };
    let prefix = format!("{}: ", path.display());
    let message = text.strip_prefix(&prefix).unwrap_or(&text).to_string();
    model_error(path, message)
}

impl Model {
    /// Writes the model folder `dir` (created if needed), see the module documentation.
    ///
    /// # Errors
    /// [`Error::Io`] (or [`Error::Json`]) when a file cannot be written; [`Error::Model`] when a
    /// training code does not have `n_pose + n_shape` entries.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let m = self.dim();
        if let Some(t) = self.training.iter().find(|t| t.code.len() != m) {
            return Err(model_error(
                &dir.join(CODES_NPY),
                format!(
                    "the code of {} has {} entries, need {m}",
                    t.file,
                    t.code.len()
                ),
            ));
        }
        let template = dir.join(TEMPLATE_PLY);
        write_whole(&template, |tmp| write_mesh(tmp, &self.template))?;
        let basis = dir.join(BASIS_NPY);
        write_whole(&basis, |tmp| write_basis_npy(tmp, &self.latent.basis))?;
        let codes: Vec<f64> = self
            .training
            .iter()
            .flat_map(|t| t.code.iter().copied())
            .collect();
        let codes_path = dir.join(CODES_NPY);
        write_whole(&codes_path, |tmp| {
            crate::npy::write_f8(tmp, &[self.training.len(), m], &codes)
        })?;
        let file = ModelFile {
            format_version: FORMAT_VERSION,
            n_vertices: self.n_vertices(),
            n_pose: self.n_pose,
            n_shape: self.n_shape,
            inner_product: AREA.into(),
            build: self.build.clone(),
            training: self
                .training
                .iter()
                .map(|t| TrainingEntry {
                    file: t.file.clone(),
                    subject: t.subject.clone(),
                    pose: t.pose.clone(),
                    sequence: t.sequence.clone(),
                    frame: t.frame,
                })
                .collect(),
        };
        let json_path = dir.join(MODEL_JSON);
        let text = serde_json::to_string_pretty(&file).map_err(|source| Error::Json {
            context: json_path.display().to_string(),
            source,
        })?;
        write_whole(&json_path, |tmp| {
            std::fs::write(tmp, text).map_err(|e| Error::io(tmp, e))
        })
    }

    /// Reads and checks the model folder `dir`, see the module documentation. The vertex areas
    /// are recomputed from the template (lumped, a third of the adjacent face areas).
    ///
    /// # Errors
    /// [`Error::Model`] naming the file that is missing, corrupt or inconsistent.
    pub fn read(dir: &Path) -> Result<Model, Error> {
        let json_path = dir.join(MODEL_JSON);
        let text = std::fs::read_to_string(&json_path)
            .map_err(|e| model_error(&json_path, e.to_string()))?;
        let file: ModelFile = serde_json::from_str(&text)
            .map_err(|e| model_error(&json_path, format!("corrupt JSON: {e}")))?;
        if file.format_version != FORMAT_VERSION {
            return Err(model_error(
                &json_path,
                format!(
                    "format version {} (this build reads {FORMAT_VERSION})",
                    file.format_version
                ),
            ));
        }
        if file.inner_product != AREA {
            return Err(model_error(
                &json_path,
                format!("inner product {:?} (expected {AREA:?})", file.inner_product),
            ));
        }
        let template_path = dir.join(TEMPLATE_PLY);
        let template = read_mesh(&template_path).map_err(|e| about(&template_path, e))?;
        let n = template.n_vertices();
        if n != file.n_vertices {
            return Err(model_error(
                &template_path,
                format!("{n} vertices, {MODEL_JSON} says {}", file.n_vertices),
            ));
        }
        let basis_path = dir.join(BASIS_NPY);
        let basis = read_basis_npy(&basis_path, n).map_err(|e| match e {
            Error::BadParameter { message, .. } if message.starts_with("shape") => model_error(
                &basis_path,
                format!("{message}: its columns must have the {n} vertices of {TEMPLATE_PLY}"),
            ),
            other => about(&basis_path, other),
        })?;
        // Saturating: `model.json` may hold any u64 (no basis has usize::MAX columns).
        let m = file.n_pose.saturating_add(file.n_shape);
        if basis.cols != m || m == 0 {
            return Err(model_error(
                &basis_path,
                format!(
                    "{} columns, {MODEL_JSON} says n_pose + n_shape = {} + {} (at least 1)",
                    basis.cols, file.n_pose, file.n_shape
                ),
            ));
        }
        let codes_path = dir.join(CODES_NPY);
        let (shape, codes) = crate::npy::read_f8(&codes_path).map_err(|e| about(&codes_path, e))?;
        let [rows, cols] = shape[..] else {
            return Err(model_error(
                &codes_path,
                format!("shape {shape:?}: expected 2 axes"),
            ));
        };
        if cols != m {
            return Err(model_error(
                &codes_path,
                format!("{cols} columns, need n_pose + n_shape = {m}"),
            ));
        }
        if rows != file.training.len() {
            return Err(model_error(
                &codes_path,
                format!(
                    "{rows} rows, {MODEL_JSON} lists {} training shapes",
                    file.training.len()
                ),
            ));
        }
        if let Some(k) = codes.iter().position(|v| !v.is_finite()) {
            return Err(model_error(
                &codes_path,
                format!("value {k} (row {}, column {}) is not finite", k / m, k % m),
            ));
        }
        // More columns than coordinates cannot be orthonormal; checked first because the test
        // below holds an m × m Gram matrix (at most the basis's size when m ≤ 3n).
        if m > basis.rows {
            return Err(model_error(
                &basis_path,
                format!(
                    "{m} columns for {} coordinates (3 × the {n} vertices of {TEMPLATE_PLY}): cannot be orthonormal",
                    basis.rows
                ),
            ));
        }
        let areas = lumped_vertex_areas(&template);
        let (worst, i, j) = orthonormality_defect(&basis, &areas);
        if worst.is_nan() || worst > ORTHONORMALITY_TOL {
            return Err(model_error(
                &basis_path,
                format!(
                    "not orthonormal in the area inner product of {TEMPLATE_PLY}: |BᵀAB − I| = {worst:e} at ({i}, {j}) (tolerance {ORTHONORMALITY_TOL:e})"
                ),
            ));
        }
        let latent = LatentModel::new(template.positions_flat(), basis)
            .map_err(|e| about(&basis_path, e))?;
        let training = file
            .training
            .into_iter()
            .zip(codes.chunks_exact(m))
            .map(|(t, code)| TrainingShape {
                file: t.file,
                subject: t.subject,
                pose: t.pose,
                sequence: t.sequence,
                frame: t.frame,
                code: code.to_vec(),
            })
            .collect();
        Ok(Model {
            template,
            latent,
            n_pose: file.n_pose,
            n_shape: file.n_shape,
            vertex_areas: areas,
            training,
            build: file.build,
        })
    }
}
