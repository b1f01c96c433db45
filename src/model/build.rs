//! Building a [`Model`] from registered meshes of one connectivity (thesis §7.2, §6.3.3): grid
//! shapes (subjects × poses) and motion sequences.
//!
//! * **Template** `f̄`: the mean over subjects of one pose (default the Anny `t_pose` `p01` when
//!   present, else the first pose label in sorted order; unlabelled shapes form one group; with
//!   no grid shapes, the mean of the first frames of the sequences). `A_i` are its lumped vertex
//!   areas ([`lumped_vertex_areas`]).
//! * **Pose basis** `R`: [`weighted_pca`] of the motion increments `m_{t+τ} − m_t` (τ = 10
//!   frames, thesis §6.3.3) together with the grid pose differences `q_{s,p} − q_{s,p̄}`
//!   (`p̄` the template's pose), uncentred.
//! * **Shape basis** `S`: the subject differences `d = q_{s,p} − mean_s q_{·,p}` with their
//!   component in the pose span removed, `d − R Rᵀ A d`, then [`weighted_pca`], uncentred.
//! * `B = [R | S]` is re-orthonormalised in `⟨·,·⟩_A` ([`a_orthonormalize`]), pose columns first.
//! * Dimensions: the smallest count whose components explain the fraction
//!   [`BuildConfig::variance`] of the total variance, capped by `max_pose_dims` /
//!   `max_shape_dims`, unless given. Variances are of `A`-weighted displacements (m⁴ for metres).
//! * Training codes: [`Model::project`] of every grid shape and every motion frame.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::energy::latent::LatentModel;
use crate::error::Error;
use crate::mesh::{Mesh, read_mesh};

use super::basis::{
    a_orthonormalize, area_inner, from_columns, lumped_vertex_areas, motion_increments,
    weighted_pca,
};
use super::{Model, TrainingShape};

/// The settings of [`build`] (recorded in `model.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BuildConfig {
    /// Pose label whose subject mean is the template; `None`: `p01` if present, else the first.
    pub template_pose: Option<String>,
    /// Frame offset `τ` of the motion increments `m_{t+τ} − m_t`.
    pub tau: usize,
    /// Fraction in `(0, 1]` of the variance the chosen components explain (each part).
    pub variance: f64,
    /// Number of pose columns (overrides `variance`; capped by the available components).
    pub pose_dims: Option<usize>,
    /// Number of shape columns (overrides `variance`; capped by the available components).
    pub shape_dims: Option<usize>,
    /// At most this many pose columns when chosen by `variance` (thesis: 130).
    pub max_pose_dims: usize,
    /// At most this many shape columns when chosen by `variance` (thesis: 40).
    pub max_shape_dims: usize,
    /// Subjects left out (grid shapes and sequences with this subject label).
    pub exclude_subjects: Vec<String>,
    /// Sequences left out, by name (`<class>_<subject>`).
    pub exclude_sequences: Vec<String>,
}

impl Default for BuildConfig {
    fn default() -> Self {
        BuildConfig {
            template_pose: None,
            tau: 10,
            variance: 0.995,
            pose_dims: None,
            shape_dims: None,
            max_pose_dims: 130,
            max_shape_dims: 40,
            exclude_subjects: Vec::new(),
            exclude_sequences: Vec::new(),
        }
    }
}

impl BuildConfig {
    /// Checks `tau ≥ 1` and `0 < variance ≤ 1`.
    pub fn validate(&self) -> Result<(), Error> {
        if self.tau == 0 {
            return Err(Error::BadParameter {
                name: "tau".into(),
                message: "0 (need at least 1 frame)".into(),
            });
        }
        if !(self.variance > 0.0 && self.variance <= 1.0) {
            return Err(Error::BadParameter {
                name: "variance".into(),
                message: format!("{} (need a fraction in (0, 1])", self.variance),
            });
        }
        Ok(())
    }
}

/// The PCA of one part of the basis: every component's variance and how many were kept.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExplainedVariance {
    /// Number of sample vectors.
    pub samples: usize,
    /// Variance `σ_j² / (s − 1)` of every component computed, decreasing (m⁴ for metres).
    pub variances: Vec<f64>,
    /// Columns kept.
    pub kept: usize,
    /// Fraction of the total variance the kept columns explain (1 when there is none).
    pub explained: f64,
}

impl ExplainedVariance {
    fn new(samples: usize, variances: Vec<f64>, kept: usize) -> Self {
        let total: f64 = variances.iter().sum();
        let explained = if total > 0.0 {
            variances[..kept].iter().sum::<f64>() / total
        } else {
            1.0
        };
        ExplainedVariance {
            samples,
            variances,
            kept,
            explained,
        }
    }

    /// `Σ_{j<k} v_j / Σ_j v_j` for `k = 1 … len` (empty without components).
    pub fn cumulative(&self) -> Vec<f64> {
        let total: f64 = self.variances.iter().sum();
        let mut sum = 0.0;
        self.variances
            .iter()
            .map(|v| {
                sum += v;
                sum / total
            })
            .collect()
    }
}

/// How a model was built: its settings, the template's pose and both PCAs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildRecord {
    pub config: BuildConfig,
    /// The pose whose subject mean is the template (`None`: unlabelled shapes or first frames).
    pub template_pose: Option<String>,
    /// Number of meshes averaged into the template.
    pub template_members: usize,
    pub pose: ExplainedVariance,
    pub shape: ExplainedVariance,
}

/// A grid mesh of a training set: flat `n × 3` positions and its labels.
#[derive(Clone, Debug)]
pub struct GridMesh {
    pub file: String,
    pub subject: Option<String>,
    pub pose: Option<String>,
    pub positions: Vec<f64>,
}

/// A motion sequence of a training set: its frames in time order.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Its name (the folder's), e.g. `squat_s05`.
    pub name: String,
    pub subject: Option<String>,
    /// One file per frame.
    pub files: Vec<String>,
    /// Flat `n × 3` positions of every frame.
    pub frames: Vec<Vec<f64>>,
}

/// Registered meshes of one connectivity to build a model from.
#[derive(Clone, Debug)]
pub struct TrainingSet {
    pub faces: Vec<[u32; 3]>,
    pub n_vertices: usize,
    pub shapes: Vec<GridMesh>,
    pub sequences: Vec<Sequence>,
}

/// `(subject, pose)` of an Anny grid file stem `sSS_pPP`.
fn grid_labels(stem: &str) -> Option<(String, String)> {
    let (s, p) = stem.split_once('_')?;
    (is_label(s, 's') && is_label(p, 'p')).then(|| (s.to_string(), p.to_string()))
}

/// The subject of an Anny sequence name `<class>_<sSS>`.
fn sequence_subject(name: &str) -> Option<String> {
    let (_, s) = name.rsplit_once('_')?;
    is_label(s, 's').then(|| s.to_string())
}

/// `prefix` followed by at least one ASCII digit and nothing else.
fn is_label(s: &str, prefix: char) -> bool {
    s.strip_prefix(prefix)
        .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// `.ply` or `.obj` (any case).
fn is_mesh_file(p: &Path) -> bool {
    p.extension()
        .is_some_and(|x| x.eq_ignore_ascii_case("ply") || x.eq_ignore_ascii_case("obj"))
}

/// The mesh files of a folder, sorted by name.
fn mesh_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && is_mesh_file(p))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::Model {
            path: dir.to_path_buf(),
            message: "holds no .ply or .obj file".into(),
        });
    }
    Ok(files)
}

impl TrainingSet {
    /// Reads grid shapes (files, or folders whose `.ply`/`.obj` files are read in name order)
    /// and motion sequences (folders, frames in file-name order). Labels come from Anny names
    /// when they match (`sSS_pPP.*`: subject and pose; a sequence folder `<class>_sSS`: its
    /// subject); a sequence is named by its folder either way.
    ///
    /// # Errors
    /// The reader's error for an unreadable mesh; [`Error::Model`] naming the file whose vertex
    /// count or faces differ from the first mesh's, or an empty folder.
    pub fn load(shapes: &[PathBuf], motions: &[PathBuf]) -> Result<Self, Error> {
        let mut shape_files = Vec::new();
        for p in shapes {
            if p.is_dir() {
                shape_files.extend(mesh_files(p)?);
            } else {
                shape_files.push(p.clone());
            }
        }
        let sequence_files = motions
            .iter()
            .map(|d| Ok((d.clone(), mesh_files(d)?)))
            .collect::<Result<Vec<_>, Error>>()?;
        let all: Vec<&PathBuf> = shape_files
            .iter()
            .chain(sequence_files.iter().flat_map(|(_, f)| f))
            .collect();
        let meshes = all
            .par_iter()
            .map(read_mesh)
            .collect::<Result<Vec<Mesh>, Error>>()?;
        let Some(first) = meshes.first() else {
            return Err(Error::BadParameter {
                name: "model inputs".into(),
                message: "no shapes and no motions given".into(),
            });
        };
        for (mesh, path) in meshes.iter().zip(&all).skip(1) {
            check_topology(path, mesh, first, all[0])?;
        }
        let (faces, n_vertices) = (first.faces.clone(), first.n_vertices());
        let mut meshes = meshes.into_iter().map(|m| m.positions_flat());
        let shapes = shape_files
            .iter()
            .zip(meshes.by_ref())
            .map(|(p, positions)| {
                let labels = p
                    .file_stem()
                    .and_then(|s| grid_labels(&s.to_string_lossy()));
                GridMesh {
                    file: p.display().to_string(),
                    subject: labels.as_ref().map(|l| l.0.clone()),
                    pose: labels.map(|l| l.1),
                    positions,
                }
            })
            .collect();
        let sequences = sequence_files
            .into_iter()
            .map(|(dir, files)| {
                let name = dir
                    .file_name()
                    .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into());
                Sequence {
                    subject: sequence_subject(&name),
                    name,
                    frames: meshes.by_ref().take(files.len()).collect(),
                    files: files.iter().map(|f| f.display().to_string()).collect(),
                }
            })
            .collect();
        Ok(TrainingSet {
            faces,
            n_vertices,
            shapes,
            sequences,
        })
    }

    /// Every mesh's positions with its file, for a consistency check.
    fn meshes(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.shapes
            .iter()
            .map(|s| (s.file.as_str(), s.positions.as_slice()))
            .chain(self.sequences.iter().flat_map(|q| {
                q.files
                    .iter()
                    .map(String::as_str)
                    .zip(q.frames.iter().map(Vec::as_slice))
            }))
    }
}

/// [`Error::Model`] naming `path` when `mesh` does not have `first`'s connectivity.
fn check_topology(path: &Path, mesh: &Mesh, first: &Mesh, first_path: &Path) -> Result<(), Error> {
    let message = if mesh.n_vertices() != first.n_vertices() {
        format!(
            "{} vertices, but {} has {}: all inputs need one connectivity",
            mesh.n_vertices(),
            first_path.display(),
            first.n_vertices()
        )
    } else if let Some(f) =
        (0..mesh.n_faces().max(first.n_faces())).find(|&f| mesh.faces.get(f) != first.faces.get(f))
    {
        format!(
            "faces differ from those of {} (first at face {f}): all inputs need one connectivity",
            first_path.display()
        )
    } else {
        return Ok(());
    };
    Err(Error::Model {
        path: path.to_path_buf(),
        message,
    })
}

/// The mean of flat vectors (at least one).
fn mean(vectors: &[&[f64]]) -> Vec<f64> {
    let mut m = vec![0.0; vectors[0].len()];
    for v in vectors {
        m.iter_mut().zip(*v).for_each(|(a, b)| *a += b);
    }
    let k = vectors.len() as f64;
    m.iter_mut().for_each(|a| *a /= k);
    m
}

fn difference(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// The smallest count of leading `variances` explaining `fraction` of their sum, at most `cap`;
/// or `requested` (at most the number available).
fn choose_dims(variances: &[f64], fraction: f64, cap: usize, requested: Option<usize>) -> usize {
    if let Some(k) = requested {
        return k.min(variances.len());
    }
    let total: f64 = variances.iter().sum();
    let mut sum = 0.0;
    let mut k = 0;
    for v in variances {
        if sum >= fraction * total {
            break;
        }
        sum += v;
        k += 1;
    }
    k.min(cap)
}

/// The leading `k` columns of a `3n × m` matrix, as vectors.
fn columns(basis: &autodiff::DenseMatrix, k: usize) -> Vec<Vec<f64>> {
    (0..k)
        .map(|j| {
            (0..basis.rows)
                .map(|r| basis.data[r * basis.cols + j])
                .collect()
        })
        .collect()
}

/// Builds the model of `set` (see the module documentation).
///
/// # Errors
/// [`Error::BadParameter`] for invalid settings, an exclusion that matches no input, a template
/// pose that no shape has, inconsistent in-memory data, or inputs that do not vary (no column);
/// [`Error::InvalidData`] when the template has a vertex on no face.
pub fn build(set: &TrainingSet, config: &BuildConfig) -> Result<Model, Error> {
    config.validate()?;
    let n3 = 3 * set.n_vertices;
    for (file, q) in set.meshes() {
        if q.len() != n3 || q.iter().any(|v| !v.is_finite()) {
            return Err(Error::Model {
                path: file.into(),
                message: format!("needs {n3} finite coordinates, has {}", q.len()),
            });
        }
    }
    let bad = |name: &str, message: String| Error::BadParameter {
        name: name.into(),
        message,
    };
    for s in &config.exclude_subjects {
        let used = set.shapes.iter().any(|x| x.subject.as_ref() == Some(s))
            || set.sequences.iter().any(|x| x.subject.as_ref() == Some(s));
        if !used {
            return Err(bad("excluded subject", format!("{s:?} matches no input")));
        }
    }
    for s in &config.exclude_sequences {
        if !set.sequences.iter().any(|x| &x.name == s) {
            return Err(bad("excluded sequence", format!("{s:?} matches no input")));
        }
    }
    let excluded = |subject: &Option<String>| {
        subject
            .as_ref()
            .is_some_and(|s| config.exclude_subjects.contains(s))
    };
    let shapes: Vec<&GridMesh> = set
        .shapes
        .iter()
        .filter(|s| !excluded(&s.subject))
        .collect();
    let sequences: Vec<&Sequence> = set
        .sequences
        .iter()
        .filter(|q| !excluded(&q.subject) && !config.exclude_sequences.contains(&q.name))
        .filter(|q| !q.frames.is_empty())
        .collect();

    // template: the mean over subjects of one pose
    let poses: BTreeSet<&String> = shapes.iter().filter_map(|s| s.pose.as_ref()).collect();
    let template_pose = match &config.template_pose {
        Some(p) if poses.contains(p) => Some(p.clone()),
        Some(p) => {
            return Err(bad(
                "template pose",
                format!("{p:?}: no shape has this pose"),
            ));
        }
        None if poses.contains(&"p01".to_string()) => Some("p01".to_string()),
        None => poses.first().map(|p| p.to_string()),
    };
    let mut members: Vec<&[f64]> = shapes
        .iter()
        .filter(|s| s.pose == template_pose)
        .map(|s| s.positions.as_slice())
        .collect();
    if members.is_empty() {
        members = sequences.iter().map(|q| q.frames[0].as_slice()).collect();
    }
    if members.is_empty() {
        return Err(bad(
            "model inputs",
            "no shape or sequence is left to build from".into(),
        ));
    }
    let template_members = members.len();
    let f_bar = mean(&members);
    let template = Mesh {
        vertices: f_bar.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
        faces: set.faces.clone(),
    };
    template.validate()?;
    let areas = lumped_vertex_areas(&template);

    // pose samples: motion increments and grid pose differences
    let mut pose_samples: Vec<Vec<f64>> = sequences
        .iter()
        .flat_map(|q| motion_increments(&q.frames, config.tau))
        .collect();
    let rest: BTreeMap<&String, &[f64]> = shapes
        .iter()
        .rev()
        .filter(|s| s.pose == template_pose)
        .filter_map(|s| Some((s.subject.as_ref()?, s.positions.as_slice())))
        .collect();
    for s in &shapes {
        if let (Some(subject), true) = (&s.subject, s.pose != template_pose)
            && let Some(r) = rest.get(subject)
        {
            pose_samples.push(difference(&s.positions, r));
        }
    }
    let (pose_columns, pose) = part(&pose_samples, &areas, |v| {
        choose_dims(v, config.variance, config.max_pose_dims, config.pose_dims)
    })?;

    // shape samples: subject differences within each pose, minus their pose-span component
    let mut groups: BTreeMap<&Option<String>, Vec<&[f64]>> = BTreeMap::new();
    for s in &shapes {
        groups.entry(&s.pose).or_default().push(&s.positions);
    }
    let mut shape_samples = Vec::new();
    for group in groups.values().filter(|g| g.len() >= 2) {
        let m = mean(group);
        for q in group {
            let mut d = difference(q, &m);
            for r in &pose_columns {
                let p = area_inner(&d, r, &areas);
                d.iter_mut().zip(r).for_each(|(x, y)| *x -= p * y);
            }
            shape_samples.push(d);
        }
    }
    let (shape_columns, shape) = part(&shape_samples, &areas, |v| {
        choose_dims(v, config.variance, config.max_shape_dims, config.shape_dims)
    })?;

    let (n_pose, n_shape) = (pose_columns.len(), shape_columns.len());
    if n_pose + n_shape == 0 {
        return Err(bad(
            "model inputs",
            "the shapes do not vary (no pose or shape component)".into(),
        ));
    }
    let mut all: Vec<Vec<f64>> = pose_columns.into_iter().chain(shape_columns).collect();
    a_orthonormalize(&mut all, &areas)?;
    let latent = LatentModel::new(f_bar, from_columns(&all))?;
    let mut model = Model {
        template,
        latent,
        n_pose,
        n_shape,
        vertex_areas: areas,
        training: Vec::new(),
        build: Some(BuildRecord {
            config: config.clone(),
            template_pose,
            template_members,
            pose,
            shape,
        }),
    };
    let mut training = Vec::new();
    for s in &shapes {
        training.push(TrainingShape {
            file: s.file.clone(),
            subject: s.subject.clone(),
            pose: s.pose.clone(),
            sequence: None,
            frame: None,
            code: model.project(&s.positions)?,
        });
    }
    for q in &sequences {
        for (t, (file, frame)) in q.files.iter().zip(&q.frames).enumerate() {
            training.push(TrainingShape {
                file: file.clone(),
                subject: q.subject.clone(),
                pose: None,
                sequence: Some(q.name.clone()),
                frame: Some(t),
                code: model.project(frame)?,
            });
        }
    }
    model.training = training;
    Ok(model)
}

/// The weighted PCA of `samples` (none: no component), keeping `choose(variances)` columns.
fn part(
    samples: &[Vec<f64>],
    areas: &[f64],
    choose: impl Fn(&[f64]) -> usize,
) -> Result<(Vec<Vec<f64>>, ExplainedVariance), Error> {
    if samples.len() < 2 {
        return Ok((
            Vec::new(),
            ExplainedVariance::new(samples.len(), Vec::new(), 0),
        ));
    }
    let p = weighted_pca(samples, areas)?;
    let kept = choose(&p.variances);
    Ok((
        columns(&p.basis, kept),
        ExplainedVariance::new(samples.len(), p.variances, kept),
    ))
}
