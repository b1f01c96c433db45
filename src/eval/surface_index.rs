//! Point-to-surface distance `d(p, S) = min_f |p − q_f(p)|`, `q_f` the closest point of face
//! `f` ([`closest_point_on_triangle`]), through a bounding-volume hierarchy of axis-aligned boxes.
//!
//! The hierarchy is built once, top-down: a node's triangles are split at the median of their
//! centres along the longest axis of the centres' bounding box, down to leaves of at most four
//! triangles. A query is a depth-first branch and bound on a fixed-size stack (no allocation):
//! a node is opened only when the squared distance from `p` to its box is below the best squared
//! distance so far, and the nearer child is opened first. Since every face lies in the boxes of
//! its ancestors, this returns the same minimum as trying every face.

use rayon::prelude::*;

use crate::error::Error;
use crate::eval::triangle::closest_point_on_triangle;
use crate::mesh::types::Mesh;
use crate::mesh::vec3::Vec3;

/// Most triangles in a leaf.
const LEAF_SIZE: usize = 4;

/// Capacity of the query stack. Median splits halve the triangle count per level, so the depth
/// is at most `log₂(n_faces) < 64`, and a depth-first walk that keeps one pending sibling per
/// level holds at most `depth + 1` nodes.
const STACK_SIZE: usize = 64;

/// The closest point of a surface to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Face of the mesh (its index in `Mesh::faces`) that holds the point.
    pub face: usize,
    pub point: Vec3,
    /// Squared distance from the query point.
    pub distance_squared: f64,
}

/// A triangle mesh prepared for closest-point queries.
#[derive(Debug, Clone)]
pub struct SurfaceIndex {
    /// Depth-first order: an inner node's first child follows it directly.
    nodes: Vec<Node>,
    /// Corners of every face, in leaf order.
    triangles: Vec<[Vec3; 3]>,
    /// `faces[t]`: the mesh face stored as `triangles[t]`.
    faces: Vec<usize>,
}

#[derive(Debug, Clone)]
struct Node {
    bounds: Aabb,
    /// A leaf's first triangle, or an inner node's second child.
    index: usize,
    /// A leaf's triangle count; 0 for an inner node.
    count: usize,
}

/// Axis-aligned box `[min, max]`.
#[derive(Debug, Clone, Copy)]
struct Aabb {
    min: Vec3,
    max: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: [f64::INFINITY; 3],
        max: [f64::NEG_INFINITY; 3],
    };

    fn include(&mut self, p: Vec3) {
        self.min = [0, 1, 2].map(|k| self.min[k].min(p[k]));
        self.max = [0, 1, 2].map(|k| self.max[k].max(p[k]));
    }

    /// `Σ_k max(min_k − p_k, 0, p_k − max_k)²`, a lower bound of the squared distance from `p`
    /// to anything inside the box.
    #[inline]
    fn distance_squared(&self, p: Vec3) -> f64 {
        (0..3)
            .map(|k| {
                let gap = (self.min[k] - p[k]).max(p[k] - self.max[k]).max(0.0);
                gap * gap
            })
            .sum()
    }

    fn longest_axis(&self) -> usize {
        let extent = [0, 1, 2].map(|k| self.max[k] - self.min[k]);
        (0..3).fold(0, |best, k| if extent[k] > extent[best] { k } else { best })
    }
}

impl SurfaceIndex {
    /// Builds the hierarchy of a valid mesh ([`Mesh::validate`]; otherwise
    /// [`Error::InvalidData`] with the defect).
    pub fn new(mesh: &Mesh) -> Result<Self, Error> {
        check_mesh(mesh)?;
        let centres = mesh.face_centres();
        let mut builder = Builder {
            mesh,
            centres: &centres,
            order: (0..mesh.n_faces()).collect(),
            nodes: Vec::with_capacity(2 * mesh.n_faces().div_ceil(LEAF_SIZE)),
        };
        builder.build(0, mesh.n_faces());
        let Builder { order, nodes, .. } = builder;
        Ok(SurfaceIndex {
            nodes,
            triangles: order.iter().map(|&f| mesh.corners(f)).collect(),
            faces: order,
        })
    }

    /// The closest point of the surface to a finite point `p` (on equal distances, one of the
    /// nearest faces).
    pub fn nearest(&self, p: Vec3) -> Nearest {
        let mut best = Nearest {
            face: self.faces[0],
            point: self.triangles[0][0],
            distance_squared: f64::INFINITY,
        };
        let mut stack = [(0usize, 0.0f64); STACK_SIZE];
        stack[0] = (0, self.nodes[0].bounds.distance_squared(p));
        let mut len = 1;
        while len > 0 {
            len -= 1;
            let (n, bound) = stack[len];
            if bound >= best.distance_squared {
                continue;
            }
            let node = &self.nodes[n];
            if node.count > 0 {
                for t in node.index..node.index + node.count {
                    let [a, b, c] = self.triangles[t];
                    let closest = closest_point_on_triangle(p, a, b, c);
                    if closest.distance_squared < best.distance_squared {
                        best = Nearest {
                            face: self.faces[t],
                            point: closest.point,
                            distance_squared: closest.distance_squared,
                        };
                    }
                }
            } else {
                let first = (n + 1, self.nodes[n + 1].bounds.distance_squared(p));
                let second = (
                    node.index,
                    self.nodes[node.index].bounds.distance_squared(p),
                );
                let (near, far) = if first.1 <= second.1 {
                    (first, second)
                } else {
                    (second, first)
                };
                stack[len] = far;
                stack[len + 1] = near;
                len += 2;
            }
        }
        best
    }

    /// `d(p, S)`, the distance from a finite point `p` to the surface.
    pub fn distance(&self, p: Vec3) -> f64 {
        self.nearest(p).distance_squared.sqrt()
    }

    /// `d(p, S)` for every point, in parallel.
    pub fn distances(&self, points: &[Vec3]) -> Vec<f64> {
        points.par_iter().map(|&p| self.distance(p)).collect()
    }
}

/// [`Mesh::validate`], with the defect as [`Error::InvalidData`].
pub(crate) fn check_mesh(mesh: &Mesh) -> Result<(), Error> {
    Ok(mesh.validate()?)
}

/// Top-down construction state: `order` is permuted in place so that every node covers a
/// contiguous range of it.
struct Builder<'a> {
    mesh: &'a Mesh,
    centres: &'a [Vec3],
    order: Vec<usize>,
    nodes: Vec<Node>,
}

impl Builder<'_> {
    /// Appends the subtree of `order[start..end]` (non-empty) and returns its root.
    fn build(&mut self, start: usize, end: usize) -> usize {
        let range = &mut self.order[start..end];
        let mut bounds = Aabb::EMPTY;
        let mut centre_bounds = Aabb::EMPTY;
        for &f in range.iter() {
            self.mesh
                .corners(f)
                .into_iter()
                .for_each(|q| bounds.include(q));
            centre_bounds.include(self.centres[f]);
        }
        let root = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            index: start,
            count: range.len(),
        });
        if range.len() > LEAF_SIZE {
            let axis = centre_bounds.longest_axis();
            let half = range.len() / 2;
            let centres = self.centres;
            range.select_nth_unstable_by(half, |&f, &g| {
                centres[f][axis].total_cmp(&centres[g][axis])
            });
            self.build(start, start + half);
            let second = self.build(start + half, end);
            self.nodes[root].index = second;
            self.nodes[root].count = 0;
        }
        root
    }
}
