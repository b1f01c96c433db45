//! The exact Hessian of one step `E_s(X, Y) = τ Σ_t c_t S_t(X, Y)` of the path energy (the
//! fused op's six sums, module `op`), with respect to both frames `X = q^s`, `Y = q^{s+1}`,
//! as 6 × 6 blocks on the vertex pairs of the 2-ring pattern.
//!
//! The energy splits into face terms (the first-order densities) and vertex terms
//! `φ_v(z_v) = g0 A_v |Δ_v|² + g5 |(LΔ)_v|² / A_v` of `z_v = ((LΔ)_v, A_v, Δ_v)`, where
//! `(LΔ)_v` and `A_v` are sums of per-face quantities over the faces at `v`. By the chain rule
//!
//! ```text
//! ∇²E = Σ_f ∇²_f [face terms + Σ_{v∈f} (L̄Δ_v · c_{f,v} + Ā_v s a_f)]     (Ā, L̄Δ = ∂φ_v/∂z_v frozen)
//!     + Σ_v M_vᵀ (∇²φ_v) M_v                                           (M_v = ∂z_v/∂(X, Y), 7 × star)
//! ```
//!
//! The first sum is, per face, the fused op's own face adjoint (`H2Op::face_bar`) run on dual
//! numbers along each of the face's 18 local coordinates (forward over its hand-written
//! reverse): one 18 × 18 element Hessian per face. The same dual runs give the face's columns
//! of `M_v` (the tangents of its site area `a_f` and Laplacian corner contributions `c_{f,v}`).
//! With `A`, `y = (LΔ)_v`, `Δ = Δ_v`:
//!
//! ```text
//! ∂²φ/∂y² = 2 g5/A · I     ∂²φ/∂y∂A = −2 g5 y/A²     ∂²φ/∂A² = 2 g5 |y|²/A³
//! ∂²φ/∂Δ² = 2 g0 A · I     ∂²φ/∂A∂Δ = 2 g0 Δ         ∂²φ/∂y∂Δ = 0
//! ```
//!
//! Rows of a vertex are gathered in a fixed order (faces by incidence, stars by vertex), so the
//! result does not depend on the thread count.

use std::sync::Arc;

use autodiff::Dual;
use rayon::prelude::*;

use super::H2Metric;
use super::kernel::{FirstOrderWeights, V3, corner_pair, laplacian, site_area, vertex_area_rule};
use super::op::{Config, H2Op, Variant, corner, point, tail};
use crate::energy::Discretization;
use crate::mesh::geometry::FaceIndex;

/// Local coordinates of one face: (input `X`/`Y`, corner, coordinate), `9ι + 3c + k`.
const FACE_DIM: usize = 18;
/// Values of one vertex: `(X, Y)` × 3 coordinates.
const VERTEX_DIM: usize = 6;
/// Rows of `M_v`: `(LΔ)_v`, `A_v`, `Δ_v`.
const Z_DIM: usize = 7;

/// The vertex pairs `(u, w)` with `w` in the 2-ring of `u` (`u` included), and the stars (the
/// 1-rings, `v` included) they are made of; both sorted per vertex.
#[derive(Debug)]
pub struct PairPattern {
    offsets: Vec<usize>,
    columns: Vec<u32>,
    star_offsets: Vec<usize>,
    stars: Vec<u32>,
}

impl PairPattern {
    /// The pattern of `index`.
    pub fn new(index: &FaceIndex) -> Self {
        let n = index.n_vertices();
        let mut stars = vec![Vec::new(); n];
        for f in 0..index.n_faces() {
            let face = [0, 1, 2].map(|c| index.corner(c)[f]);
            for &v in &face {
                stars[v as usize].extend_from_slice(&face);
            }
        }
        for (v, star) in stars.iter_mut().enumerate() {
            star.push(v as u32);
            star.sort_unstable();
            star.dedup();
        }
        let (star_offsets, flat_stars) = csr(&stars);
        let rings: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|u| {
                let mut ring: Vec<u32> = stars[u]
                    .iter()
                    .flat_map(|&v| stars[v as usize].iter().copied())
                    .collect();
                ring.sort_unstable();
                ring.dedup();
                ring
            })
            .collect();
        let (offsets, columns) = csr(&rings);
        PairPattern {
            offsets,
            columns,
            star_offsets,
            stars: flat_stars,
        }
    }

    /// The number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The number of vertex pairs (blocks).
    pub fn pairs(&self) -> usize {
        self.columns.len()
    }

    /// The vertices `w` paired with `u`, increasing; block `k` of row `u` is at
    /// [`PairPattern::row_start`]`(u) + k`.
    pub fn row(&self, u: usize) -> &[u32] {
        &self.columns[self.offsets[u]..self.offsets[u + 1]]
    }

    /// The index of the first block of row `u`.
    pub fn row_start(&self, u: usize) -> usize {
        self.offsets[u]
    }

    /// The block index of the pair `(u, w)`, if it is in the pattern.
    pub fn slot(&self, u: usize, w: usize) -> Option<usize> {
        let row = self.row(u);
        row.binary_search(&(w as u32))
            .ok()
            .map(|k| self.offsets[u] + k)
    }

    /// The star of `v` (the vertices sharing a face with it, and `v`), increasing.
    pub fn star(&self, v: usize) -> &[u32] {
        &self.stars[self.star_offsets[v]..self.star_offsets[v + 1]]
    }
}

/// Offsets and concatenation of lists.
fn csr(lists: &[Vec<u32>]) -> (Vec<usize>, Vec<u32>) {
    let mut offsets = Vec::with_capacity(lists.len() + 1);
    offsets.push(0);
    for list in lists {
        offsets.push(offsets.last().copied().unwrap_or(0) + list.len());
    }
    (offsets, lists.concat())
}

/// The Hessian of one step's energy with respect to `(X, Y)`: for every pair `(u, w)` of the
/// [`PairPattern`] a 6 × 6 block, row `3ι + k` (input `ι` = 0 for `X`, 1 for `Y`, coordinate
/// `k` of vertex `u`), column `3κ + l` (of vertex `w`), stored row-major.
#[derive(Debug, Clone)]
pub struct StepHessian {
    pattern: Arc<PairPattern>,
    blocks: Vec<[f64; 36]>,
}

impl StepHessian {
    pub fn pattern(&self) -> &Arc<PairPattern> {
        &self.pattern
    }

    /// The blocks, in the pattern's pair order.
    pub fn blocks(&self) -> &[[f64; 36]] {
        &self.blocks
    }

    /// The block of the pair `(u, w)` (zero outside the pattern).
    pub fn block(&self, u: usize, w: usize) -> [f64; 36] {
        self.pattern
            .slot(u, w)
            .map_or([0.0; 36], |slot| self.blocks[slot])
    }

    /// `(h_X, h_Y) = H (v_X, v_Y)` (all `n × 3` row-major).
    pub fn multiply(&self, [vx, vy]: [&[f64]; 2], [hx, hy]: [&mut [f64]; 2]) {
        let p = &*self.pattern;
        hx.par_chunks_mut(3)
            .zip(hy.par_chunks_mut(3))
            .enumerate()
            .for_each(|(u, (hx, hy))| {
                let mut out = [0.0; VERTEX_DIM];
                for (k, &w) in p.row(u).iter().enumerate() {
                    let block = &self.blocks[p.row_start(u) + k];
                    let w = w as usize;
                    let v = [vx[3 * w], vx[3 * w + 1], vx[3 * w + 2]];
                    let v = [v[0], v[1], v[2], vy[3 * w], vy[3 * w + 1], vy[3 * w + 2]];
                    for (r, o) in out.iter_mut().enumerate() {
                        *o += (0..VERTEX_DIM)
                            .map(|c| block[6 * r + c] * v[c])
                            .sum::<f64>();
                    }
                }
                hx.copy_from_slice(&out[..3]);
                hy.copy_from_slice(&out[3..]);
            });
    }
}

impl H2Metric {
    /// The pattern of [`H2Metric::step_hessian`] for this metric's connectivity.
    pub fn pair_pattern(&self) -> Arc<PairPattern> {
        Arc::new(PairPattern::new(&self.index))
    }

    /// The exact Hessian of the step energy `τ Σ_t c_t S_t(X, Y)` of the frames `x → y`
    /// (row-major `n × 3`) with respect to both, on `pattern` (see the module docs): with `τ` of
    /// the whole path ([`H2Metric::tau`]), the path energy's Hessian is the sum of its steps'.
    pub fn step_hessian(
        &self,
        pattern: &Arc<PairPattern>,
        x: &[f64],
        y: &[f64],
        tau: f64,
    ) -> StepHessian {
        let on = self.plan.on().into_array();
        let c = self.coefficients.effective().into_array();
        let g: [f64; 6] = std::array::from_fn(|t| if on[t] { c[t] * tau } else { 0.0 });
        let plan = self.plan.clone();
        let blocks = match self.discretization {
            Discretization::Standard => {
                step_blocks(&H2Op::<Config<false, true>>::new(plan), pattern, x, y, g)
            }
            Discretization::Reference => {
                step_blocks(&H2Op::<Config<true, true>>::new(plan), pattern, x, y, g)
            }
        };
        StepHessian {
            pattern: pattern.clone(),
            blocks,
        }
    }
}

/// Per face: the element Hessian (column `d` = the tangent of the face's local gradient along
/// local coordinate `d`), and along each `d` the tangents of the site area and of the nine
/// Laplacian corner contributions.
struct FaceLocal {
    hessian: [[f64; FACE_DIM]; FACE_DIM],
    area: [f64; FACE_DIM],
    laplacian: [[f64; 9]; FACE_DIM],
}

/// Per vertex: `M_v` and `N_v = ∇²φ_v M_v`, both `7 × 6|star|` row-major.
struct StarLocal {
    m: Vec<f64>,
    n: Vec<f64>,
}

fn step_blocks<V: Variant>(
    op: &H2Op<V>,
    pattern: &PairPattern,
    x: &[f64],
    y: &[f64],
    g: [f64; 6],
) -> Vec<[f64; 36]> {
    let plan = &*op.plan;
    let n = plan.n_vertices;
    let mut rows = vec![0.0; plan.face_width() * plan.n_faces()];
    op.forward_faces(x, y, &mut rows);
    let mut saved = Vec::new();
    let vertex_terms = plan.vertex_terms();
    if vertex_terms {
        saved.resize(4 * n, 0.0);
        op.forward_vertices((x, y), &rows, &mut saved);
    }
    drop(rows);
    let vbar = if vertex_terms {
        op.vertex_adjoints(x, y, &saved, g)
    } else {
        Vec::new()
    };
    let faces: Vec<FaceLocal> = (0..plan.n_faces())
        .into_par_iter()
        .with_min_len(256)
        .map(|f| face_local(op, x, y, &vbar, g, f))
        .collect();
    let stars: Vec<StarLocal> = if vertex_terms {
        (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|v| star_local(op, pattern, &faces, (x, y), &saved, g, v))
            .collect()
    } else {
        Vec::new()
    };
    let mut blocks = vec![[0.0; 36]; pattern.pairs()];
    let mut row_slices = Vec::with_capacity(n);
    let mut rest = blocks.as_mut_slice();
    for u in 0..n {
        let (row, tail) = rest.split_at_mut(pattern.row(u).len());
        row_slices.push(row);
        rest = tail;
    }
    row_slices
        .into_par_iter()
        .enumerate()
        .with_min_len(256)
        .for_each(|(u, row)| {
            gather_faces(op, pattern, &faces, u, row);
            if vertex_terms {
                gather_stars(pattern, &stars, u, row);
            }
        });
    blocks
}

/// The face's local coordinate `d` as (input, corner, coordinate).
#[inline(always)]
fn local(d: usize) -> (usize, usize, usize) {
    (d / 9, (d % 9) / 3, d % 3)
}

/// The element Hessian of face `f` and its tangents (see [`FaceLocal`]).
fn face_local<V: Variant>(
    op: &H2Op<V>,
    x: &[f64],
    y: &[f64],
    vbar: &[f64],
    g: [f64; 6],
    f: usize,
) -> FaceLocal {
    let plan = &*op.plan;
    let corners = op.corners(f);
    let constant = |p: V3<f64>| p.map(Dual::constant);
    let px = corners.map(|v| point(x, v));
    let py = corners.map(|v| point(y, v));
    let bars = corners.map(|v| match vbar.get(4 * v..4 * v + 4) {
        Some(row) => [row[0], row[1], row[2], row[3]].map(Dual::constant),
        None => [Dual::constant(0.0); 4],
    });
    let weights = FirstOrderWeights::new([g[1], g[2], g[3], g[4]].map(Dual::constant));
    let [(bx, fx), (by, fy)] = H2Op::<V>::INPUT_WEIGHTS;
    let mut local_out = FaceLocal {
        hessian: [[0.0; FACE_DIM]; FACE_DIM],
        area: [0.0; FACE_DIM],
        laplacian: [[0.0; 9]; FACE_DIM],
    };
    for d in 0..FACE_DIM {
        let (input, c, k) = local(d);
        let mut dx = px.map(constant);
        let mut dy = py.map(constant);
        let seeded = if input == 0 { &mut dx } else { &mut dy };
        seeded[c][k].eps = 1.0;
        let face = H2Op::<V>::face_edges(dx, dy);
        if plan.vertex_terms() {
            let rule = V::SCHEME.vertex_areas;
            local_out.area[d] = site_area(rule, &face.base, face.site.as_ref()).eps;
            if plan.on().a2 {
                let lap = laplacian(V::SCHEME.laplacian, &face.base, &face.field);
                for (out, value) in local_out.laplacian[d].iter_mut().zip(lap.as_flattened()) {
                    *out = value.eps;
                }
            }
        }
        let [eb, xb, sb] = op.face_bar(&face, bars, &weights);
        let (eb, xb, sb) = (corner_pair(eb), corner_pair(xb), corner_pair(sb));
        let column = &mut local_out.hessian[d];
        for cc in 0..3 {
            let (b, fl, s) = (corner(eb, cc), corner(xb, cc), corner(sb, cc));
            for l in 0..3 {
                let mut gx = b[l].eps * bx + fl[l].eps * fx;
                if H2Op::<V>::SITE {
                    gx += s[l].eps;
                }
                column[3 * cc + l] = gx;
                column[9 + 3 * cc + l] = b[l].eps * by + fl[l].eps * fy;
            }
        }
    }
    local_out
}

/// `M_v` and `∇²φ_v M_v` of vertex `v` (see the module docs).
fn star_local<V: Variant>(
    op: &H2Op<V>,
    pattern: &PairPattern,
    faces: &[FaceLocal],
    (x, y): (&[f64], &[f64]),
    saved: &[f64],
    g: [f64; 6],
    v: usize,
) -> StarLocal {
    let plan = &*op.plan;
    let star = pattern.star(v);
    let width = VERTEX_DIM * star.len();
    let index = |w: usize| {
        star.binary_search(&(w as u32))
            .expect("a face's corners are in its vertices' stars")
    };
    let mut m = vec![0.0; Z_DIM * width];
    let (share, _) = vertex_area_rule(V::SCHEME.vertex_areas);
    for c in 0..3 {
        for f in plan.incidence.at(v, c) {
            let corners = op.corners(f);
            let face = &faces[f];
            for d in 0..FACE_DIM {
                let (input, cd, k) = local(d);
                let col = VERTEX_DIM * index(corners[cd]) + 3 * input + k;
                for r in 0..3 {
                    m[r * width + col] += face.laplacian[d][3 * c + r];
                }
                m[3 * width + col] += share * face.area[d];
            }
        }
    }
    // Δ_v = Y_v − X_v
    let sv = VERTEX_DIM * index(v);
    for k in 0..3 {
        m[(4 + k) * width + sv + k] = -1.0;
        m[(4 + k) * width + sv + 3 + k] = 1.0;
    }
    let area = saved[4 * v];
    let lap = tail(&saved[4 * v..]);
    let delta = op.field(x, y, v);
    let (g0, g5) = (g[0], g[5]);
    let mut phi = [[0.0; Z_DIM]; Z_DIM];
    for k in 0..3 {
        phi[k][k] = 2.0 * g5 / area;
        phi[k][3] = -2.0 * g5 * lap[k] / (area * area);
        phi[3][k] = phi[k][3];
        phi[4 + k][4 + k] = 2.0 * g0 * area;
        phi[3][4 + k] = 2.0 * g0 * delta[k];
        phi[4 + k][3] = phi[3][4 + k];
    }
    let lap2 = lap[0] * lap[0] + lap[1] * lap[1] + lap[2] * lap[2];
    phi[3][3] = 2.0 * g5 * lap2 / (area * area * area);
    let mut n = vec![0.0; Z_DIM * width];
    for (r, phi_row) in phi.iter().enumerate() {
        let out = &mut n[r * width..(r + 1) * width];
        for (s, &p) in phi_row.iter().enumerate() {
            if p != 0.0 {
                let row = &m[s * width..(s + 1) * width];
                out.iter_mut().zip(row).for_each(|(o, &a)| *o += p * a);
            }
        }
    }
    StarLocal { m, n }
}

/// Adds the element Hessians of the faces at `u` into `u`'s row of blocks.
fn gather_faces<V: Variant>(
    op: &H2Op<V>,
    pattern: &PairPattern,
    faces: &[FaceLocal],
    u: usize,
    row: &mut [[f64; 36]],
) {
    let start = pattern.row_start(u);
    for c in 0..3 {
        for f in op.plan.incidence.at(u, c) {
            let corners = op.corners(f);
            let hessian = &faces[f].hessian;
            for (cw, &w) in corners.iter().enumerate() {
                let slot = pattern.slot(u, w).expect("face corners are paired") - start;
                let block = &mut row[slot];
                for (input, k) in (0..2).flat_map(|i| (0..3).map(move |k| (i, k))) {
                    let r = 9 * input + 3 * c + k;
                    for (kappa, l) in (0..2).flat_map(|i| (0..3).map(move |l| (i, l))) {
                        block[6 * (3 * input + k) + 3 * kappa + l] +=
                            hessian[9 * kappa + 3 * cw + l][r];
                    }
                }
            }
        }
    }
}

/// Adds `Σ_v M_vᵀ N_v` of the stars that hold `u` into `u`'s row of blocks.
fn gather_stars(pattern: &PairPattern, stars: &[StarLocal], u: usize, row: &mut [[f64; 36]]) {
    let start = pattern.row_start(u);
    for &v in pattern.star(u) {
        let v = v as usize;
        let star = pattern.star(v);
        let width = VERTEX_DIM * star.len();
        let local = &stars[v];
        let su = VERTEX_DIM
            * star
                .binary_search(&(u as u32))
                .expect("stars are symmetric");
        for (sw, &w) in star.iter().enumerate() {
            let slot = pattern.slot(u, w as usize).expect("star pairs are paired") - start;
            let block = &mut row[slot];
            for p in 0..VERTEX_DIM {
                for q in 0..VERTEX_DIM {
                    let mut sum = 0.0;
                    for r in 0..Z_DIM {
                        sum +=
                            local.m[r * width + su + p] * local.n[r * width + VERTEX_DIM * sw + q];
                    }
                    block[6 * p + q] += sum;
                }
            }
        }
    }
}
