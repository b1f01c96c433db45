//! Reading the meshes a run command is given; every error names the file.

use std::path::{Path, PathBuf};

use elastica::energy::Discretization;
use elastica::energy::h2::DEGENERATE_TOL;
use elastica::error::{Defect, Error};
use elastica::mesh::{Mesh, MeshSequence, degenerate_faces, read_mesh};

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
) -> Result<MeshSequence, Error> {
    let sequence = MeshSequence::load(paths)?;
    for (s, path) in paths.iter().enumerate() {
        check_shape(path, &sequence.frame(s), discretization)?;
    }
    Ok(sequence)
}

/// Whether `a` and `b` have the same vertex count and faces.
pub(crate) fn same_connectivity(a: &Mesh, b: &Mesh) -> bool {
    a.n_vertices() == b.n_vertices() && a.faces == b.faces
}

/// In `standard` mode, refuses a degenerate face of `mesh` (read from `path`).
pub(crate) fn check_shape(
    path: &Path,
    mesh: &Mesh,
    discretization: Discretization,
) -> Result<(), Error> {
    if discretization == Discretization::Reference {
        return Ok(());
    }
    match degenerate_faces(mesh, DEGENERATE_TOL).first() {
        Some(&face) => Err(Error::Invalid {
            path: path.to_path_buf(),
            line: None,
            defect: Defect::DegenerateFace { face },
        }),
        None => Ok(()),
    }
}
