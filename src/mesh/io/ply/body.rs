//! Decoding a PLY body into a mesh, the same for every encoding: elements in header order, each
//! property read in declaration order; `vertex` gives x/y/z, `face` gives polygons (fan-
//! triangulated), every other element and property is read and dropped.

use std::path::Path;

use crate::error::{Defect, Error, Location};
use crate::mesh::io::fan_triangulate;
use crate::mesh::types::Mesh;
use crate::mesh::validate;
use crate::mesh::vec3::Vec3;

use super::header::{Element, Header, PropertyType, ScalarType};

/// A stream of typed values, as stored by one encoding.
pub(super) trait Values<'h> {
    /// Starts element `index` of `element`.
    fn begin(&mut self, element: &'h Element, index: usize) -> Result<(), Error>;
    /// The next value, declared as `ty`, as `f64` (exact for every PLY integer type).
    fn next(&mut self, ty: ScalarType) -> Result<f64, Error>;
    /// Ends the current element.
    fn end(&mut self) -> Result<(), Error>;
    /// Ends the body.
    fn finish(&mut self, header: &'h Header) -> Result<(), Error>;
    /// Where the current element is, for error messages.
    fn location(&self) -> Location;
    /// `error`, found in the current element, or what explains it better.
    fn explain(&self, error: Error) -> Error {
        error
    }
}

/// The elements and properties that make the mesh.
struct Layout {
    vertex: usize,
    /// For each property of the vertex element, the coordinate axis it gives.
    axis: Vec<Option<usize>>,
    face: usize,
    /// The property of the face element that lists the vertex indices.
    indices: usize,
}

impl Layout {
    fn of(header: &Header, path: &Path) -> Result<Self, Error> {
        let find = |name: &'static str| {
            header
                .elements
                .iter()
                .position(|e| e.name == name)
                .ok_or_else(|| Error::MissingElement {
                    path: path.to_path_buf(),
                    element: name,
                })
        };
        let (vertex, face) = (find("vertex")?, find("face")?);
        let bad_type = |element: &Element, property: &str, expected: &str| Error::Header {
            path: path.to_path_buf(),
            line: element.line,
            message: format!(
                "property {property:?} of element {:?} must be {expected}",
                element.name
            ),
        };
        let missing = |element: &Element, property: &'static str| Error::MissingProperty {
            path: path.to_path_buf(),
            line: element.line,
            element: element.name.clone(),
            property,
        };

        let vertices = &header.elements[vertex];
        let mut axis = vec![None; vertices.properties.len()];
        for (a, name) in ["x", "y", "z"].into_iter().enumerate() {
            let k = vertices
                .properties
                .iter()
                .position(|p| p.name == name)
                .ok_or_else(|| missing(vertices, name))?;
            if !matches!(vertices.properties[k].ty, PropertyType::Scalar(_)) {
                return Err(bad_type(vertices, name, "a scalar"));
            }
            axis[k] = Some(a);
        }

        let faces = &header.elements[face];
        let indices = faces
            .properties
            .iter()
            .position(|p| p.name == "vertex_indices" || p.name == "vertex_index")
            .ok_or_else(|| missing(faces, "vertex_indices"))?;
        match faces.properties[indices].ty {
            PropertyType::List { item, .. } if item.integer_range().is_some() => {}
            _ => {
                let name = faces.properties[indices].name.clone();
                return Err(bad_type(faces, &name, "a list of integers"));
            }
        }
        Ok(Layout {
            vertex,
            axis,
            face,
            indices,
        })
    }
}

/// Decodes the body described by `header` from `values`. `body_len` (bytes) bounds the
/// capacity reserved up front: no more elements than the body can hold.
pub(super) fn read<'h, V: Values<'h>>(
    header: &'h Header,
    values: &mut V,
    body_len: usize,
    path: &Path,
) -> Result<Mesh, Error> {
    let layout = Layout::of(header, path)?;
    let capacity = |e: &Element| e.count.min(body_len / e.min_size(header.encoding));
    let n_vertices = header.elements[layout.vertex].count;
    let mut vertices: Vec<Vec3> = Vec::with_capacity(capacity(&header.elements[layout.vertex]));
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(capacity(&header.elements[layout.face]));
    let mut polygon: Vec<u32> = Vec::new();
    let invalid = |values: &V, defect: Defect| Error::Invalid {
        path: path.to_path_buf(),
        line: match values.location() {
            Location::Line(line) => Some(line),
            Location::Element { .. } => None,
        },
        defect,
    };

    for (e, element) in header.elements.iter().enumerate() {
        // An element without properties stores nothing (whatever its count).
        if element.properties.is_empty() {
            continue;
        }
        let (is_vertex, is_face) = (e == layout.vertex, e == layout.face);
        for index in 0..element.count {
            values.begin(element, index)?;
            let mut row = || -> Result<(), Error> {
                let mut position = [0.0; 3];
                polygon.clear();
                for (k, property) in element.properties.iter().enumerate() {
                    match property.ty {
                        PropertyType::Scalar(ty) => {
                            let value = values.next(ty)?;
                            if let Some(&Some(a)) = layout.axis.get(k).filter(|_| is_vertex) {
                                position[a] = value;
                            }
                        }
                        PropertyType::List { count, item } => {
                            let length = list_length(values, count, path)?;
                            let wanted = is_face && k == layout.indices;
                            for _ in 0..length {
                                let value = values.next(item)?;
                                if wanted {
                                    // Integer item types make `value` an exact integer.
                                    polygon.push(
                                        validate::check_index(index, value as i64, n_vertices)
                                            .map_err(|d| invalid(values, d))?,
                                    );
                                }
                            }
                        }
                    }
                }
                if is_vertex {
                    if !position.iter().all(|c| c.is_finite()) {
                        return Err(invalid(values, Defect::NonFiniteVertex { vertex: index }));
                    }
                    vertices.push(position);
                }
                if is_face {
                    fan_triangulate(index, &polygon, n_vertices, &mut faces)
                        .map_err(|d| invalid(values, d))?;
                }
                values.end()
            };
            row().map_err(|e| values.explain(e))?;
        }
    }
    values.finish(header)?;
    if vertices.is_empty() || faces.is_empty() {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            line: None,
            defect: Defect::Empty {
                n_vertices: vertices.len(),
                n_faces: faces.len(),
            },
        });
    }
    Ok(Mesh { vertices, faces })
}

/// Reads a list length, which must not be negative.
fn list_length<'h, V: Values<'h>>(
    values: &mut V,
    ty: ScalarType,
    path: &Path,
) -> Result<usize, Error> {
    let length = values.next(ty)?;
    if length < 0.0 {
        return Err(Error::NegativeLength {
            path: path.to_path_buf(),
            at: values.location(),
            length: length as i64,
        });
    }
    Ok(length as usize)
}
