//! Generated training data for the model tests: an icosphere mapped onto a bent ellipsoid and
//! deformed by three smooth "shape" fields (one amplitude vector per subject) and three smooth "pose" fields (one per pose, or
//! a smooth curve per motion sequence), added together. Grid differences within a pose are
//! then exactly shape fields and motion increments exactly pose fields, so a model built from
//! them spans every such shape.

use std::path::{Path, PathBuf};

use elastica::mesh::generators::icosphere;
use elastica::mesh::{Mesh, write_mesh};
use elastica::model::build::{GridMesh, Sequence, TrainingSet};

/// The six deformation fields at a point of the unit sphere: three pose fields (quadratic),
/// then three shape fields (linear).
fn fields(p: [f64; 3]) -> [[f64; 3]; 6] {
    let [x, y, z] = p;
    [
        [-0.5 * y * z, 0.5 * x * z, 0.0],
        [z * z, 0.0, 0.0],
        [0.0, 0.0, x * y],
        [x, 0.0, 0.0],
        [0.0, y, 0.0],
        [0.0, 0.0, z],
    ]
}

/// The sphere every shape deforms (icosphere, 2 subdivisions: 162 vertices).
pub fn base() -> Mesh {
    icosphere(2, 1.0)
}

/// The rest surface over the unit sphere: an ellipsoid with semi-axes 1.3, 0.8, 0.55, bent so
/// that no rotation maps it onto itself, by terms no pose or shape field cancels (a rigid pose
/// is then well defined).
fn rest([x, y, z]: [f64; 3]) -> [f64; 3] {
    [
        1.3 * x + 0.4 * y * y,
        0.8 * y + 0.35 * x * x,
        0.55 * z + 0.3 * x * x,
    ]
}

/// `g(x) + Σ_k pose_k P_k(x) + Σ_l shape_l S_l(x)` at every vertex `x` of `base` (on the unit
/// sphere), flat, with `g` the rest surface.
pub fn deformed(base: &Mesh, pose: [f64; 3], shape: [f64; 3]) -> Vec<f64> {
    base.vertices
        .iter()
        .flat_map(|&p| {
            let f = fields(p);
            let mut q = rest(p);
            for (k, a) in pose.iter().chain(&shape).enumerate() {
                for c in 0..3 {
                    q[c] += a * f[k][c];
                }
            }
            q
        })
        .collect()
}

/// A deterministic amplitude in `[−scale, scale]` from two integers. Not separable in `i` and
/// `j`, so that any four subjects' amplitude vectors, centred, span all three directions.
fn amplitude(i: usize, j: usize, scale: f64) -> f64 {
    scale * (1.684 * ((i + 1) * (j + 1)) as f64 + 0.3 * j as f64).sin()
}

/// Subject `s`'s shape amplitudes.
pub fn subject(s: usize) -> [f64; 3] {
    [0, 1, 2].map(|j| amplitude(s, j, 0.2))
}

/// Pose `p`'s amplitudes.
pub fn pose(p: usize) -> [f64; 3] {
    [0, 1, 2].map(|j| amplitude(p + 40, j, 0.3))
}

/// Frame `t` of sequence `c`: a smooth curve of pose amplitudes.
pub fn motion(c: usize, t: usize) -> [f64; 3] {
    let phase = t as f64 * 0.35 + c as f64;
    [
        0.3 * phase.sin(),
        0.2 * (1.3 * phase).cos(),
        0.25 * (0.7 * phase + 1.0).sin(),
    ]
}

/// `sSS_pPP`.
pub fn grid_name(s: usize, p: usize) -> String {
    format!("s{s:02}_p{p:02}")
}

/// In-memory training set: every subject in every pose, and `sequences` motion sequences of
/// `frames` frames, sequence `c` of subject `c % subjects`.
pub fn training_set(subjects: usize, poses: usize, sequences: usize, frames: usize) -> TrainingSet {
    let b = base();
    let mut shapes = Vec::new();
    for s in 0..subjects {
        for p in 0..poses {
            shapes.push(GridMesh {
                file: format!("{}.ply", grid_name(s, p)),
                subject: Some(format!("s{s:02}")),
                pose: Some(format!("p{p:02}")),
                positions: deformed(&b, pose(p), subject(s)),
            });
        }
    }
    let sequences = (0..sequences)
        .map(|c| {
            let s = c % subjects;
            let name = format!("move{c}_s{s:02}");
            Sequence {
                files: (0..frames)
                    .map(|t| format!("{name}/frame_{t:03}.ply"))
                    .collect(),
                frames: (0..frames)
                    .map(|t| deformed(&b, motion(c, t), subject(s)))
                    .collect(),
                subject: Some(format!("s{s:02}")),
                name,
            }
        })
        .collect();
    TrainingSet {
        faces: b.faces.clone(),
        n_vertices: b.n_vertices(),
        shapes,
        sequences,
    }
}

/// Writes the same data as [`training_set`] under `dir` with Anny names: `dir/grid/sSS_pPP.ply`
/// and `dir/motions/move<c>_sSS/frame_NNN.ply`. Returns the grid folder and the sequence folders.
pub fn write_anny_like(
    dir: &Path,
    subjects: usize,
    poses: usize,
    sequences: usize,
    frames: usize,
) -> (PathBuf, Vec<PathBuf>) {
    let set = training_set(subjects, poses, sequences, frames);
    let b = base();
    let grid = dir.join("grid");
    std::fs::create_dir_all(&grid).unwrap();
    for s in &set.shapes {
        write_mesh(grid.join(&s.file), &b.with_positions(&s.positions)).unwrap();
    }
    let motions = dir.join("motions");
    let mut folders = Vec::new();
    for q in &set.sequences {
        let folder = motions.join(&q.name);
        std::fs::create_dir_all(&folder).unwrap();
        for (file, frame) in q.files.iter().zip(&q.frames) {
            write_mesh(motions.join(file), &b.with_positions(frame)).unwrap();
        }
        folders.push(folder);
    }
    (grid, folders)
}
