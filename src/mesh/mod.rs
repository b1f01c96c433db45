//! Triangle meshes and paths of them: types, file I/O, validation, topology, generators,
//! remeshing and rigid alignment.

pub mod align;
pub mod generators;
pub mod geometry;
pub mod io;
pub mod path;
pub mod remesh;
pub mod topology;
pub mod types;
mod union_find;
pub mod validate;
pub mod vec3;

pub use io::{read_mesh, read_path, write_frames, write_mesh};
pub use path::{Frames, MeshPath};
pub use types::{BoundingBox, Mesh};
pub use validate::{degenerate_face_defect, degenerate_faces};
