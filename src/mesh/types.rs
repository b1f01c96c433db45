//! Triangle meshes and sequences of meshes with one connectivity.
//!
//! Geometry here is plain `f64` (lengths in the file's unit, areas in unit²); the differentiable
//! versions of the same quantities live with the energies.

use std::path::{Path, PathBuf};

use crate::error::{Defect, Error};
use crate::mesh::io::{self, PlyEncoding};
use crate::mesh::validate;
use crate::mesh::vec3::{self, Vec3};

/// A triangle mesh: vertex positions and oriented triangles `(i, j, k)` (counter-clockwise seen
/// from the side the normal points to).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    pub vertices: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
}

/// Axis-aligned bounding box. For an empty point set `min` is +∞ and `max` is −∞.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundingBox {
    pub min: Vec3,
    pub max: Vec3,
}

impl BoundingBox {
    /// The smallest box containing `points`.
    pub fn of(points: &[Vec3]) -> Self {
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
        }
        BoundingBox { min, max }
    }

    /// `max − min` per axis.
    pub fn extent(&self) -> Vec3 {
        vec3::sub(self.max, self.min)
    }

    /// `(min + max) / 2`.
    pub fn centre(&self) -> Vec3 {
        vec3::scale(vec3::add(self.min, self.max), 0.5)
    }

    /// Length of the diagonal `|max − min|`.
    pub fn diagonal(&self) -> f64 {
        vec3::norm(self.extent())
    }
}

impl Mesh {
    /// A mesh after [`Mesh::validate`].
    pub fn new(vertices: Vec<Vec3>, faces: Vec<[u32; 3]>) -> Result<Self, Defect> {
        let mesh = Mesh { vertices, faces };
        mesh.validate()?;
        Ok(mesh)
    }

    pub fn n_vertices(&self) -> usize {
        self.vertices.len()
    }

    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// Positions as one row-major `n × 3` array `[x0, y0, z0, x1, …]`.
    pub fn positions_flat(&self) -> Vec<f64> {
        self.vertices.iter().flatten().copied().collect()
    }

    /// The same connectivity with positions taken from a row-major `n × 3` array.
    ///
    /// # Panics
    /// If `positions.len() != 3 · n_vertices`.
    pub fn with_positions(&self, positions: &[f64]) -> Mesh {
        assert_eq!(
            positions.len(),
            3 * self.n_vertices(),
            "with_positions: expected {} values (n_vertices × 3)",
            3 * self.n_vertices()
        );
        Mesh {
            vertices: positions
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect(),
            faces: self.faces.clone(),
        }
    }

    /// The three corner positions `(q_i, q_j, q_k)` of face `f`.
    #[inline]
    pub fn corners(&self, f: usize) -> [Vec3; 3] {
        let [i, j, k] = self.faces[f];
        [
            self.vertices[i as usize],
            self.vertices[j as usize],
            self.vertices[k as usize],
        ]
    }

    pub fn bounding_box(&self) -> BoundingBox {
        BoundingBox::of(&self.vertices)
    }

    /// Diagonal of the bounding box.
    pub fn diagonal(&self) -> f64 {
        self.bounding_box().diagonal()
    }

    /// Area-normals `N_f = ½ (q_j − q_i) × (q_k − q_i)`; `|N_f|` is the face area.
    pub fn face_area_normals(&self) -> Vec<Vec3> {
        (0..self.n_faces())
            .map(|f| {
                let [a, b, c] = self.corners(f);
                vec3::scale(vec3::cross(vec3::sub(b, a), vec3::sub(c, a)), 0.5)
            })
            .collect()
    }

    /// Face areas `a_f = |N_f|`.
    pub fn face_areas(&self) -> Vec<f64> {
        self.face_area_normals()
            .into_iter()
            .map(vec3::norm)
            .collect()
    }

    /// Unit normals `n_f = N_f / a_f` (the zero vector for a zero-area face).
    pub fn face_normals(&self) -> Vec<Vec3> {
        self.face_area_normals()
            .into_iter()
            .map(vec3::normalized)
            .collect()
    }

    /// Face centres `c_f = (q_i + q_j + q_k) / 3`.
    pub fn face_centres(&self) -> Vec<Vec3> {
        (0..self.n_faces())
            .map(|f| {
                let [a, b, c] = self.corners(f);
                vec3::scale(vec3::add(vec3::add(a, b), c), 1.0 / 3.0)
            })
            .collect()
    }

    /// Total area `Σ_f a_f`.
    pub fn area(&self) -> f64 {
        self.face_areas().iter().sum()
    }

    /// Mean edge length: the mean of the three edge lengths of every face (an interior edge
    /// counts once per face); 0 for a mesh without faces.
    pub fn mean_edge_length(&self) -> f64 {
        let total: f64 = (0..self.n_faces())
            .map(|f| {
                let [a, b, c] = self.corners(f);
                vec3::norm(vec3::sub(a, b))
                    + vec3::norm(vec3::sub(b, c))
                    + vec3::norm(vec3::sub(c, a))
            })
            .sum();
        if self.n_faces() == 0 {
            0.0
        } else {
            total / (3 * self.n_faces()) as f64
        }
    }
}

/// Frames of one connectivity: `frames[s][v]` is vertex `v` at frame `s`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshSequence {
    pub faces: Vec<[u32; 3]>,
    pub frames: Vec<Vec<Vec3>>,
}

impl MeshSequence {
    /// A sequence after [`MeshSequence::validate`].
    pub fn new(faces: Vec<[u32; 3]>, frames: Vec<Vec<Vec3>>) -> Result<Self, Defect> {
        let sequence = MeshSequence { faces, frames };
        sequence.validate()?;
        Ok(sequence)
    }

    /// At least one frame, every frame with the first frame's vertex count, and each frame a
    /// valid mesh with the shared faces.
    pub fn validate(&self) -> Result<(), Defect> {
        let first = self.frames.first().ok_or(Defect::NoFrames)?;
        validate::check_parts(first, &self.faces)?;
        for (frame, vertices) in self.frames.iter().enumerate().skip(1) {
            if vertices.len() != first.len() {
                return Err(Defect::FrameVertexCount {
                    frame,
                    expected: first.len(),
                    found: vertices.len(),
                });
            }
            validate::check_vertices(vertices)?;
        }
        Ok(())
    }

    /// Reads one mesh per file; every file must have the first file's vertex count and faces.
    /// The error names the first file that disagrees.
    pub fn load<P: AsRef<Path>>(paths: &[P]) -> Result<Self, Error> {
        let (first_path, rest) = paths.split_first().ok_or(Error::NoFiles)?;
        let first = io::read_mesh(first_path.as_ref())?;
        let mut frames = Vec::with_capacity(paths.len());
        frames.push(first.vertices);
        for (offset, path) in rest.iter().enumerate() {
            let frame = offset + 1;
            let path = path.as_ref();
            let mesh = io::read_mesh(path)?;
            let invalid = |defect| Error::Invalid {
                path: path.to_path_buf(),
                line: None,
                defect,
            };
            if mesh.n_vertices() != frames[0].len() {
                return Err(invalid(Defect::FrameVertexCount {
                    frame,
                    expected: frames[0].len(),
                    found: mesh.n_vertices(),
                }));
            }
            if let Some(face) = first_difference(&first.faces, &mesh.faces) {
                return Err(invalid(Defect::FrameFaces { frame, face }));
            }
            frames.push(mesh.vertices);
        }
        Ok(MeshSequence {
            faces: first.faces,
            frames,
        })
    }

    /// Writes `dir/frame_000.ply`, `dir/frame_001.ply`, … (creating `dir`) and returns the paths.
    pub fn write_frames(&self, dir: &Path, encoding: PlyEncoding) -> Result<Vec<PathBuf>, Error> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        self.frames
            .iter()
            .enumerate()
            .map(|(s, vertices)| {
                let path = dir.join(format!("frame_{s:03}.ply"));
                io::ply::write_parts(&path, vertices, &self.faces, encoding)?;
                Ok(path)
            })
            .collect()
    }

    pub fn n_frames(&self) -> usize {
        self.frames.len()
    }

    /// Vertex count of every frame (0 without frames).
    pub fn n_vertices(&self) -> usize {
        self.frames.first().map_or(0, Vec::len)
    }

    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// Frame `s` as a mesh (copies the faces).
    pub fn frame(&self, s: usize) -> Mesh {
        Mesh {
            vertices: self.frames[s].clone(),
            faces: self.faces.clone(),
        }
    }
}

/// Index of the first face that differs between `a` and `b` (the shorter length when one is a
/// prefix of the other), or `None` when they are equal.
fn first_difference(a: &[[u32; 3]], b: &[[u32; 3]]) -> Option<usize> {
    match a.iter().zip(b).position(|(x, y)| x != y) {
        Some(face) => Some(face),
        None if a.len() != b.len() => Some(a.len().min(b.len())),
        None => None,
    }
}
