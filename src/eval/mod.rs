//! Evaluation of matchings: distances between two triangulated surfaces that need no
//! correspondence between their vertices.
//!
//! * [`triangle`]: the closest point of a triangle to a point, with its Voronoi region;
//! * [`surface_index`]: point-to-surface distance `d(p, S) = min_{y ∈ S} |p − y|` through a
//!   bounding-volume hierarchy;
//! * [`hausdorff`](mod@hausdorff): Hausdorff distance from vertices to surfaces, both ways;
//! * [`chamfer`](mod@chamfer): area-weighted mean vertex-to-surface distance, both ways;
//! * [`summary`]: all of them and the varifold distance, as the latent commands report them.
//!
//! Distances are in the unit of the positions. The varifold distance of the evaluation lives
//! with the energies.

pub mod chamfer;
pub mod hausdorff;
mod sampling;
pub mod summary;
pub mod surface_index;
pub mod triangle;

pub use chamfer::{ChamferReport, chamfer};
pub use hausdorff::{HausdorffReport, hausdorff};
pub use summary::{Evaluation, evaluate};
pub use surface_index::{Nearest, SurfaceIndex};
pub use triangle::{ClosestPoint, Region, closest_point_on_triangle};
