//! Validity checks of mesh data: what loading enforces, and degenerate-face detection (which
//! loading leaves to the energies).

use crate::error::Defect;
use crate::mesh::types::Mesh;
use crate::mesh::vec3::{self, Vec3};

impl Mesh {
    /// Checks that the mesh is non-empty, its coordinates are finite, and every face has three
    /// distinct vertices in range.
    pub fn validate(&self) -> Result<(), Defect> {
        check_parts(&self.vertices, &self.faces)
    }
}

/// [`Mesh::validate`] on borrowed parts.
pub(crate) fn check_parts(vertices: &[Vec3], faces: &[[u32; 3]]) -> Result<(), Defect> {
    if vertices.is_empty() || faces.is_empty() {
        return Err(Defect::Empty {
            n_vertices: vertices.len(),
            n_faces: faces.len(),
        });
    }
    check_vertices(vertices)?;
    faces
        .iter()
        .enumerate()
        .try_for_each(|(f, &face)| check_triangle(f, face, vertices.len()))
}

/// Every coordinate is finite.
pub(crate) fn check_vertices(vertices: &[Vec3]) -> Result<(), Defect> {
    match vertices
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        Some(vertex) => Err(Defect::NonFiniteVertex { vertex }),
        None => Ok(()),
    }
}

/// Face `face` has three distinct vertices below `n_vertices`.
pub(crate) fn check_triangle(face: usize, tri: [u32; 3], n_vertices: usize) -> Result<(), Defect> {
    for &v in &tri {
        check_index(face, i64::from(v), n_vertices)?;
    }
    let [a, b, c] = tri;
    if a == b || a == c {
        Err(Defect::RepeatedVertex { face, vertex: a })
    } else if b == c {
        Err(Defect::RepeatedVertex { face, vertex: b })
    } else {
        Ok(())
    }
}

/// A vertex index read from a file, checked against the vertex count.
pub(crate) fn check_index(face: usize, index: i64, n_vertices: usize) -> Result<u32, Defect> {
    match u32::try_from(index) {
        Ok(v) if (v as usize) < n_vertices => Ok(v),
        _ => Err(Defect::IndexOutOfRange {
            face,
            index,
            n_vertices,
        }),
    }
}

/// Faces with `2 a_f ≤ tol · ℓ_max²`, `ℓ_max` the longest edge: `2 a_f / ℓ_max²` is the height
/// over the longest edge divided by that edge (√3/2 for an equilateral triangle, 0 for a
/// collinear one), so the test does not depend on the unit. `tol = 0` finds exactly-zero-area
/// faces; faces with three coincident corners are always reported.
pub fn degenerate_faces(mesh: &Mesh, tol: f64) -> Vec<usize> {
    (0..mesh.n_faces())
        .filter(|&f| {
            let (twice_area, longest) = twice_area_and_longest(mesh, f);
            longest == 0.0 || twice_area <= tol * longest
        })
        .collect()
}

/// What is wrong with face `f`, one of [`degenerate_faces`]: its size overflows, or it is
/// degenerate.
pub fn degenerate_face_defect(mesh: &Mesh, f: usize) -> Defect {
    match twice_area_and_longest(mesh, f).1.is_finite() {
        true => Defect::DegenerateFace { face: f },
        false => Defect::OverflowingFace { face: f },
    }
}

/// `(2 a_f, ℓ_max²)` of face `f`.
fn twice_area_and_longest(mesh: &Mesh, f: usize) -> (f64, f64) {
    let [a, b, c] = mesh.corners(f);
    let (e1, e2, e3) = (vec3::sub(b, a), vec3::sub(c, a), vec3::sub(c, b));
    let longest = vec3::dot(e1, e1)
        .max(vec3::dot(e2, e2))
        .max(vec3::dot(e3, e3));
    (vec3::norm(vec3::cross(e1, e2)), longest)
}
