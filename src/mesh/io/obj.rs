//! Wavefront OBJ: `v x y z` vertices (extra values such as `w` or colours ignored) and
//! `f a b c …` polygons (`v`, `v/vt`, `v/vt/vn`, `v//vn`; negative indices count back from the
//! last vertex so far), fan-triangulated. Other statements (`vt`, `vn`, `g`, `o`, `usemtl`, `l`,
//! …) are ignored. Vertices keep their file order and one index space across groups, so
//! registered OBJ frames keep their correspondence. Errors name the line; face indices in
//! errors count `f` statements from 0.
//!
//! Written with shortest round-trip `f64` formatting, so a written mesh reads back bit-exact.

use std::io::Write;
use std::path::Path;

use crate::error::{Defect, Error, Location};
use crate::mesh::io::fan_triangulate;
use crate::mesh::io::text::{self, Lines, Tokens};
use crate::mesh::types::Mesh;

/// Reads an OBJ file.
pub fn read(path: &Path) -> Result<Mesh, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    from_bytes(&bytes, path)
}

/// Decodes an OBJ file held in memory; `path` names it in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Mesh, Error> {
    let mut mesh = Mesh::default();
    let mut polygon: Vec<u32> = Vec::new();
    let mut n_polygons = 0;
    for (line, content) in Lines::new(bytes, 1) {
        let invalid = |defect| Error::Invalid {
            path: path.to_path_buf(),
            line: Some(line),
            defect,
        };
        let bad_value = |token: &[u8], expected: &str| Error::BadValue {
            path: path.to_path_buf(),
            line,
            token: text::show(token),
            expected: expected.to_string(),
        };
        let mut tokens = Tokens::new(content);
        match tokens.next() {
            Some(b"v") => {
                let mut position = [0.0; 3];
                for (axis, c) in position.iter_mut().enumerate() {
                    let token = tokens.next().ok_or_else(|| Error::Truncated {
                        path: path.to_path_buf(),
                        at: Location::Line(line),
                        expected: format!("coordinate {}", axis + 1),
                    })?;
                    *c = text::parse_f64(token).ok_or_else(|| bad_value(token, "a number"))?;
                }
                if !position.iter().all(|c| c.is_finite()) {
                    return Err(invalid(Defect::NonFiniteVertex {
                        vertex: mesh.vertices.len(),
                    }));
                }
                mesh.vertices.push(position);
            }
            Some(b"f") => {
                let n_vertices = mesh.vertices.len();
                polygon.clear();
                for token in tokens {
                    let index = token.split(|&b| b == b'/').next().unwrap_or_default();
                    let written =
                        text::parse_i64(index).ok_or_else(|| bad_value(token, "a vertex index"))?;
                    // 1-based, or negative: relative to the end of the vertices read so far.
                    let index = if written < 0 {
                        (n_vertices as i64).saturating_add(written)
                    } else {
                        written - 1
                    };
                    // the error shows the index as written, with the range it must be in
                    let range = format!(
                        "a vertex index of face {n_polygons} in 1..={n_vertices} or \
                         -{n_vertices}..=-1 ({n_vertices} vertices before this line)"
                    );
                    polygon.push(
                        crate::mesh::validate::check_index(n_polygons, index, n_vertices)
                            .map_err(|_| bad_value(token, &range))?,
                    );
                }
                fan_triangulate(n_polygons, &polygon, n_vertices, &mut mesh.faces)
                    .map_err(invalid)?;
                n_polygons += 1;
            }
            _ => {}
        }
    }
    mesh.validate().map_err(|defect| Error::Invalid {
        path: path.to_path_buf(),
        line: None,
        defect,
    })?;
    Ok(mesh)
}

/// Writes `mesh` as OBJ (`v` and `f` lines only).
pub fn write(path: &Path, mesh: &Mesh) -> Result<(), Error> {
    let mut out = Vec::with_capacity(40 * mesh.n_vertices() + 20 * mesh.n_faces());
    // Writing to a Vec cannot fail.
    let _ = writeln!(out, "# written by elastica");
    for [x, y, z] in &mesh.vertices {
        let _ = writeln!(out, "v {x:?} {y:?} {z:?}");
    }
    for [i, j, k] in &mesh.faces {
        let _ = writeln!(out, "f {} {} {}", i + 1, j + 1, k + 1);
    }
    std::fs::write(path, out).map_err(|e| Error::io(path, e))
}
