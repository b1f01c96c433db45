//! Reading the meshes a run command is given; every error names the file.

use std::path::{Path, PathBuf};

use elastica::energy::Discretization;
use elastica::energy::h2::{DEGENERATE_TOL, H2Metric};
use elastica::error::{Defect, Error};
use elastica::mesh::{
    Mesh, MeshPath, degenerate_face_defect, degenerate_faces, read_mesh, read_path,
};

/// A mesh that carries the H2 metric: in `standard` mode it must have no degenerate face.
pub(crate) fn read_shape(path: &Path, discretization: Discretization) -> Result<Mesh, Error> {
    let mesh = read_mesh(path)?;
    check_shape(path, &mesh, discretization)?;
    Ok(mesh)
}

/// Meshes of one connectivity (the first file's vertex count and faces), each checked as by
/// [`read_shape`]; the error names the first file that differs.
pub(crate) fn read_registered(
    paths: &[PathBuf],
    discretization: Discretization,
) -> Result<MeshPath, Error> {
    let path = read_path(paths)?;
    for (s, file) in paths.iter().enumerate() {
        check_shape(file, &path.mesh(s), discretization)?;
    }
    Ok(path)
}

/// Whether `a` and `b` have the same vertex count and faces.
pub(crate) fn same_connectivity(a: &Mesh, b: &Mesh) -> bool {
    a.n_vertices() == b.n_vertices() && a.faces == b.faces
}

/// Refuses a vertex of `mesh` (read from `path`) that no face uses, and in `standard` mode a
/// degenerate face.
pub(crate) fn check_shape(
    path: &Path,
    mesh: &Mesh,
    discretization: Discretization,
) -> Result<(), Error> {
    let invalid = |defect| Error::Invalid {
        path: path.to_path_buf(),
        line: None,
        defect,
    };
    if let Some(vertex) = H2Metric::unreferenced_vertex(&mesh.faces, mesh.n_vertices()) {
        return Err(invalid(Defect::UnreferencedVertex { vertex }));
    }
    if discretization == Discretization::Reference {
        return Ok(());
    }
    match degenerate_faces(mesh, DEGENERATE_TOL).first() {
        Some(&face) => Err(invalid(degenerate_face_defect(mesh, face))),
        None => Ok(()),
    }
}
