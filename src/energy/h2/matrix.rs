//! The matrix `G_q` of the metric's quadratic form at a shape `q`: `‖h‖²_q = hᵀ G_q h` for a
//! field `h` flattened row-major (`3v + c` is coordinate `c` of vertex `v`), assembled from the
//! same per-face math as the fused op ([`super::kernel`]):
//!
//! ```text
//! G_q = a0 · diag(A_v) ⊗ I₃                       (vertex areas at q)
//!     + Σ_f M_f                                   (first-order terms: M_f = ½ ∇²_h of the face's
//!                                                  weighted densities, 9 × 9 on its corners)
//!     + a2 · (Lᵀ diag(1/A_v) L) ⊗ I₃              (L the cotangent Laplacian at q, n × n)
//! ```
//!
//! The variations `δg`, `δN` are the linearisations at `q`, so `G_q` is exact for the standard
//! discretisation's inner product (`tests/it/h2_matrix.rs` checks `G_q h = ½ ∇_h ‖h‖²_q`). For
//! the reference discretisation it uses that scheme's areas and Laplacian with the same
//! linearisation, a close symmetric approximation of its one-sided inner product. Its pattern is
//! the vertex 2-ring (the a2 term couples the stars of each vertex), fixed per connectivity: the
//! pattern and its symbolic Cholesky analysis are built once ([`MetricPattern`]) and each `q`
//! only fills values. The main use is as a preconditioner of path problems, whose Hessian
//! behaves like the bilaplacian of this matrix.

use std::sync::Arc;

use solvers::sparse::{CholeskyFactor, SymmetricPattern};

use super::H2Metric;
use super::coefficients::H2Terms;
use super::kernel::{
    Base, FirstOrderWeights, V3, corner_pair, edges, first_order_adjoint, laplacian, neg,
    site_area, vertex_area_rule,
};
use crate::error::Error;
use crate::mesh::geometry::FaceIndex;

/// The fixed pattern of `G_q` for one connectivity and set of active terms.
#[derive(Debug)]
pub struct MetricPattern {
    n_vertices: usize,
    corners: Vec<[usize; 3]>,
    /// `(row, col)` of every listed entry, `row ≥ col`, in assembly order: the `3n` diagonal
    /// entries, then (first-order terms) 45 per face, then (a2) the star products per vertex.
    entries: Vec<(usize, usize)>,
    /// Laplacian rows: slots `star_offsets[v]..star_offsets[v + 1]` hold `L_vu` for the
    /// vertices `u` of the star of `v`, increasing.
    star_offsets: Vec<usize>,
    /// For face `f` and corners `(b, a)`, the slot of `L_{v_b v_a}`: `laplacian_slots[9f + 3b + a]`.
    laplacian_slots: Vec<usize>,
    on: H2Terms<bool>,
    symmetric: SymmetricPattern,
}

impl MetricPattern {
    /// The pattern of `G_q` on `index` with the terms `on`.
    pub fn new(index: &FaceIndex, on: H2Terms<bool>) -> Result<Self, Error> {
        let n = index.n_vertices();
        let corners: Vec<[usize; 3]> = (0..index.n_faces())
            .map(|f| [0, 1, 2].map(|c| index.corner(c)[f] as usize))
            .collect();
        let mut entries: Vec<(usize, usize)> = (0..3 * n).map(|i| (i, i)).collect();
        if on.a1 || on.b1 || on.c1 || on.d1 {
            for face in &corners {
                face_block(face, |row, col| entries.push((row, col)));
            }
        }
        let mut neighbours = vec![Vec::new(); n];
        for face in &corners {
            for &v in face {
                neighbours[v].extend_from_slice(face);
            }
        }
        let mut star_offsets = vec![0];
        let mut stars = Vec::new();
        for list in &mut neighbours {
            list.sort_unstable();
            list.dedup();
            stars.extend_from_slice(list);
            star_offsets.push(stars.len());
        }
        let slot = |v: usize, u: usize| {
            let row = &stars[star_offsets[v]..star_offsets[v + 1]];
            star_offsets[v]
                + row
                    .binary_search(&u)
                    .expect("a face's corners are in its stars")
        };
        let laplacian_slots = corners
            .iter()
            .flat_map(|face| {
                let slot = &slot;
                (0..9).map(move |ba| slot(face[ba / 3], face[ba % 3]))
            })
            .collect();
        if on.a2 {
            for v in 0..n {
                let star = &stars[star_offsets[v]..star_offsets[v + 1]];
                star_products(star, |row, col| entries.push((row, col)));
            }
        }
        let symmetric =
            SymmetricPattern::new(3 * n, &entries).map_err(Error::sparse("H2 metric matrix"))?;
        Ok(MetricPattern {
            n_vertices: n,
            corners,
            entries,
            star_offsets,
            laplacian_slots,
            on,
            symmetric,
        })
    }

    /// The matrix size `3n`.
    pub fn dim(&self) -> usize {
        3 * self.n_vertices
    }

    /// The listed entries (`row ≥ col`, repeats are summed), in the order of the values.
    pub fn entries(&self) -> &[(usize, usize)] {
        &self.entries
    }

    /// Nonzeros of the lower triangle.
    pub fn nonzeros(&self) -> usize {
        self.symmetric.nonzeros()
    }

    /// `y = A x` for the symmetric matrix with these values of the pattern's entries.
    pub fn multiply(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (&(row, col), &v) in self.entries.iter().zip(values) {
            y[row] += v * x[col];
            if row != col {
                y[col] += v * x[row];
            }
        }
    }

    /// Cholesky factorisation of the symmetric matrix with these values (a Levenberg shift is
    /// added when it is singular, see [`SymmetricPattern::factor`]).
    pub fn factor(&self, values: &[f64]) -> Result<CholeskyFactor, Error> {
        self.symmetric
            .factor(values)
            .map_err(Error::sparse("H2 metric matrix"))
    }
}

/// Calls `entry(row, col)` for the lower triangle (`row ≥ col`) of a face's 9 × 9 block, rows
/// and columns in the order (corner a, coordinate c) × (corner b, coordinate d).
fn face_block(face: &[usize; 3], mut entry: impl FnMut(usize, usize)) {
    for ac in 0..9 {
        for bd in 0..9 {
            let (row, col) = (3 * face[ac / 3] + ac % 3, 3 * face[bd / 3] + bd % 3);
            if row >= col {
                entry(row, col);
            }
        }
    }
}

/// Calls `entry(row, col)` for `(3u + c, 3w + c)` over the star pairs `u ≥ w` and coordinates `c`.
fn star_products(star: &[usize], mut entry: impl FnMut(usize, usize)) {
    for (i, &u) in star.iter().enumerate() {
        for &w in &star[..=i] {
            for c in 0..3 {
                entry(3 * u + c, 3 * w + c);
            }
        }
    }
}

/// Unit vector `c` as a point.
fn unit(c: usize) -> V3<f64> {
    std::array::from_fn(|d| if d == c { 1.0 } else { 0.0 })
}

impl H2Metric {
    /// The pattern of [`H2Metric::matrix_values`] for this metric's connectivity and terms.
    pub fn matrix_pattern(&self) -> Result<Arc<MetricPattern>, Error> {
        MetricPattern::new(&self.index, self.plan.on()).map(Arc::new)
    }

    /// The values of `G_q` (see the module docs) on `pattern` at the shape `q` (row-major
    /// `n × 3`), in the order of [`MetricPattern::entries`].
    pub fn matrix_values(&self, pattern: &MetricPattern, q: &[f64]) -> Vec<f64> {
        let scheme = self.discretization.scheme();
        let c = self.coefficients.effective();
        let on = pattern.on;
        let n = pattern.n_vertices;
        let mut values = vec![0.0; pattern.entries.len()];
        let point = |v: usize| -> V3<f64> { [q[3 * v], q[3 * v + 1], q[3 * v + 2]] };
        let (share, offset) = vertex_area_rule(scheme.vertex_areas);
        let mut areas = vec![offset; n];
        let mut lap = vec![0.0; *pattern.star_offsets.last().expect("n + 1 offsets")];
        let masked = |on: bool, c: f64| if on { c } else { 0.0 };
        let weights = FirstOrderWeights::new([
            masked(on.a1, c.a1),
            masked(on.b1, c.b1),
            masked(on.c1, c.c1),
            masked(on.d1, c.d1),
        ]);
        let first = on.a1 || on.b1 || on.c1 || on.d1;
        let mut next = 3 * n;
        for (f, face) in pattern.corners.iter().enumerate() {
            let base = Base::new(edges(face.map(point)));
            let area = share * site_area(scheme.vertex_areas, &base, None);
            face.iter().for_each(|&v| areas[v] += area);
            // columns of L: the corner contributions of a unit field at corner a
            for a in (0..3).filter(|_| on.a2) {
                let mut field = [[0.0; 3]; 3];
                field[a] = unit(0);
                let contributions = laplacian(scheme.laplacian, &base, &edges(field));
                for (b, contribution) in contributions.iter().enumerate() {
                    lap[pattern.laplacian_slots[9 * f + 3 * b + a]] += contribution[0];
                }
            }
            if !first {
                continue;
            }
            // column (a, c) of M_f = ½ ∇_h of the weighted densities at the unit field
            let mut block = [[0.0; 9]; 9];
            for (ac, column) in block.iter_mut().enumerate() {
                let mut field = [[0.0; 3]; 3];
                field[ac / 3] = unit(ac % 3);
                let (mut eb, mut xb) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
                first_order_adjoint(&base, &edges(field), false, &weights, &mut eb, &mut xb);
                let [pj, pk] = corner_pair(xb);
                let pi = neg([pj[0] + pk[0], pj[1] + pk[1], pj[2] + pk[2]]);
                for (b, p) in [pi, pj, pk].iter().enumerate() {
                    for d in 0..3 {
                        column[3 * b + d] = 0.5 * p[d];
                    }
                }
            }
            let mut k = 0;
            for (ac, column) in block.iter().enumerate() {
                for (bd, &v) in column.iter().enumerate() {
                    let (row, col) = (3 * face[ac / 3] + ac % 3, 3 * face[bd / 3] + bd % 3);
                    if row >= col {
                        values[next + k] = v;
                        k += 1;
                    }
                }
            }
            next += k;
        }
        // a0 fills only the diagonal, which every pattern holds: this metric's own flag decides
        if self.plan.on().a0 {
            for (diagonal, &area) in values.chunks_exact_mut(3).zip(&areas) {
                diagonal.iter_mut().for_each(|x| *x += c.a0 * area);
            }
        }
        if on.a2 {
            for (v, &area) in areas.iter().enumerate() {
                let row = &lap[pattern.star_offsets[v]..pattern.star_offsets[v + 1]];
                let w = c.a2 / area;
                for (i, &lu) in row.iter().enumerate() {
                    for &lw in &row[..=i] {
                        let value = w * lu * lw;
                        values[next..next + 3].iter_mut().for_each(|x| *x = value);
                        next += 3;
                    }
                }
            }
        }
        debug_assert_eq!(next, values.len());
        values
    }
}
