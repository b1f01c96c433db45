//! The fused H2 op: the six unweighted sums of the metric's bilinear form for one step of a
//! path (or one tangent vector) as a single tape node, with a hand-written adjoint.
//!
//! Inputs are two `n × 3` arrays `X`, `Y`; the output is `1 × 6`, the sums
//! `[Σ_v A_v|Δ_v|², Σ_f tr S² √det g, Σ_f (tr S)² √det g, Σ_f |δN|² √det g, Σ_f 2w²/√det g,
//! Σ_v |(LΔ)_v|²/A_v]` (zero for a term that is off) of the per-face math in [`super::kernel`].
//!
//! Passes (sums over fixed blocks of faces or vertices, independent of the thread count and
//! combined in block order; per-face values reach vertices in the fixed [`Incidence`] order,
//! never by atomics — so results are bit-identical for any number of threads):
//! * forward: faces → the four first-order sums, and per face its site area and its three
//!   Laplacian corner contributions; vertices → `A_v`, `(LΔ)_v` (kept for the backward pass)
//!   and the a0, a2 sums;
//! * backward: vertices → `Ā_v`, `(L̄Δ)_v`; faces → the adjoints of two corners (the third is
//!   minus their sum) of the base, the field and a separate site (first-order terms, areas,
//!   Laplacian), recomputing the face quantities; vertices → gather them and form `X̄_v`, `Ȳ_v`
//!   through `∂(base, field)/∂input`, plus the direct a0 part `2 ḡ A_v Δ_v`.
//!
//! Each op is compiled for one [`Variant`] (discretisation and form as constants), so that its
//! per-face loops carry no branch on either; this matters most on dual numbers (Hessian-vector
//! products), whose per-face state is twice as large. Nothing is allocated per face; the
//! per-face and per-vertex buffers are allocated once per pass, and the last pass adds straight
//! into the inputs' adjoints.

use std::marker::PhantomData;
use std::ops::Range;
use std::sync::Arc;

use autodiff::{CustomOp, Scalar, View};
use rayon::prelude::*;

use super::coefficients::H2Terms;
use super::incidence::Incidence;
use super::kernel::{
    Base, Edges, FirstOrderWeights, V3, acc, add, corner_pair, dot, edges, first_order,
    first_order_adjoint, laplacian, laplacian_adjoint, neg, scale, site_area, site_area_adjoint,
    sub, vertex_area_rule,
};
use super::scheme::Scheme;
use crate::energy::Discretization;
use crate::mesh::geometry::FaceIndex;

/// Faces per parallel task.
const FACE_BLOCK: usize = 512;
/// Vertices per parallel task.
const VERTEX_BLOCK: usize = 1024;

/// What the op needs of a metric, built once per connectivity.
#[derive(Clone, Debug)]
pub(super) struct Plan {
    pub corners: [Arc<[u32]>; 3],
    pub incidence: Incidence,
    pub n_vertices: usize,
    on: H2Terms<bool>,
}

impl Plan {
    pub fn new(index: &FaceIndex, on: H2Terms<bool>) -> Self {
        Plan {
            corners: [0, 1, 2].map(|c| index.corner(c).clone()),
            incidence: Incidence::new(index),
            n_vertices: index.n_vertices(),
            on,
        }
    }

    /// Which terms are evaluated.
    pub fn on(&self) -> H2Terms<bool> {
        self.on
    }

    pub fn n_faces(&self) -> usize {
        self.corners[0].len()
    }

    /// Whether the vertex-area terms (a0, a2) are on.
    pub fn vertex_terms(&self) -> bool {
        self.on.a0 || self.on.a2
    }

    /// Whether any of the first-order terms is on.
    fn first_order_terms(&self) -> bool {
        self.on.a1 || self.on.b1 || self.on.c1 || self.on.d1
    }

    /// Per face in the forward pass: the site area, then (a2) the corner contributions to `LΔ`.
    pub fn face_width(&self) -> usize {
        if self.on.a2 {
            10
        } else {
            usize::from(self.on.a0)
        }
    }
}

/// How the two inputs `X`, `Y` make the base point, the field and the site of the vertex areas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Form {
    /// A step `X = q^s → Y = q^{s+1}` of a path: base `m = X + ½(Y − X)`, field `Δ = Y − X`,
    /// vertex areas at `X` (scheme's `areas_at_step_start`) or at `m`; exact linearisations
    /// at `m`.
    Step,
    /// Base `X = q`, field `Y = h`, vertex areas at `q`; `δg`, `δN` linearised, or as the
    /// differences `g(q + h) − g(q)`, `N(q + h) − N(q)` (scheme's `one_sided_variation`).
    Tangent,
}

/// The constants one op is compiled for: the discretisation's scheme and the form.
pub(super) trait Variant: 'static {
    const SCHEME: Scheme;
    const FORM: Form;
}

/// The [`Variant`] of the reference (else standard) discretisation in the step (else tangent)
/// form.
pub(super) struct Config<const REFERENCE: bool, const STEP: bool>;

impl<const REFERENCE: bool, const STEP: bool> Variant for Config<REFERENCE, STEP> {
    const SCHEME: Scheme = if REFERENCE {
        Discretization::Reference
    } else {
        Discretization::Standard
    }
    .scheme();
    const FORM: Form = if STEP { Form::Step } else { Form::Tangent };
}

/// The fused op of `form` in `discretization`, on any scalar.
pub(super) fn op<T: Scalar>(
    plan: Arc<Plan>,
    discretization: Discretization,
    form: Form,
) -> Arc<dyn CustomOp<T>> {
    match (discretization, form) {
        (Discretization::Standard, Form::Step) => Arc::new(H2Op::<Config<false, true>>::new(plan)),
        (Discretization::Standard, Form::Tangent) => {
            Arc::new(H2Op::<Config<false, false>>::new(plan))
        }
        (Discretization::Reference, Form::Step) => Arc::new(H2Op::<Config<true, true>>::new(plan)),
        (Discretization::Reference, Form::Tangent) => {
            Arc::new(H2Op::<Config<true, false>>::new(plan))
        }
    }
}

/// The edges of one face in the base point, the field and (when it is not the base) the site.
pub(super) struct FaceEdges<T> {
    pub base: Base<T>,
    pub field: Edges<T>,
    pub site: Option<Edges<T>>,
}

/// The adjoints `p̄_j`, `p̄_k` of two corners of a face (`p̄_i = −(p̄_j + p̄_k)`).
pub(super) type Pair<T> = [V3<T>; 2];

/// Corner `c` of a face from its [`Pair`].
#[inline(always)]
pub(super) fn corner<T: Scalar>([pj, pk]: Pair<T>, c: usize) -> V3<T> {
    match c {
        0 => neg(add(pj, pk)),
        1 => pj,
        _ => pk,
    }
}

/// The backward face pass's values: per face the [`Pair`]s of the base and the field, and of the
/// site when it is apart from the base (else empty).
struct FaceBars<T> {
    pairs: Vec<[Pair<T>; 2]>,
    site: Vec<Pair<T>>,
}

/// The six sums of one step or tangent vector (see the module docs), compiled for `V`.
pub(super) struct H2Op<V> {
    pub plan: Arc<Plan>,
    variant: PhantomData<fn() -> V>,
}

/// `f(items, rows)` over consecutive blocks of `block` items (`n` in all), with the items'
/// `width`-wide rows of `buf`, in parallel; the results in block order.
fn blocks<T: Send, R: Send>(
    n: usize,
    block: usize,
    buf: &mut [T],
    width: usize,
    f: impl Fn(Range<usize>, &mut [T]) -> R + Sync,
) -> Vec<R> {
    let items = |b: usize| b * block..((b + 1) * block).min(n);
    if width == 0 {
        (0..n.div_ceil(block))
            .into_par_iter()
            .map(|b| f(items(b), &mut []))
            .collect()
    } else {
        buf.par_chunks_mut(width * block)
            .enumerate()
            .map(|(b, rows)| f(items(b), rows))
            .collect()
    }
}

/// Adds `K`-tuples in order.
fn fold<T: Scalar, const K: usize>(partials: &[[T; K]]) -> [T; K] {
    partials.iter().fold([T::zero(); K], |mut acc, p| {
        acc.iter_mut().zip(p).for_each(|(a, &b)| *a += b);
        acc
    })
}

/// Row `v` of an `n × 3` array.
#[inline(always)]
pub(super) fn point<T: Scalar>(data: &[T], v: usize) -> V3<T> {
    [data[3 * v], data[3 * v + 1], data[3 * v + 2]]
}

/// Values 1–3 of a row `[a, p0, p1, p2]`.
#[inline(always)]
pub(super) fn tail<T: Scalar>(row: &[T]) -> V3<T> {
    [row[1], row[2], row[3]]
}

impl<V: Variant> H2Op<V> {
    pub(super) const STEP: bool = matches!(V::FORM, Form::Step);
    /// Vertex areas at a site apart from the base: the step's start.
    pub(super) const SITE: bool = Self::STEP && V::SCHEME.areas_at_step_start;
    const ONE_SIDED: bool = !Self::STEP && V::SCHEME.one_sided_variation;
    /// `(∂base/∂input, ∂field/∂input)` for the inputs `X`, `Y`; a separate site is `X`.
    pub(super) const INPUT_WEIGHTS: [(f64, f64); 2] = if Self::STEP {
        [(0.5, -1.0), (0.5, 1.0)]
    } else {
        [(1.0, 0.0), (0.0, 1.0)]
    };

    pub(super) fn new(plan: Arc<Plan>) -> Self {
        H2Op {
            plan,
            variant: PhantomData,
        }
    }

    /// The vertices at the corners of face `f`.
    #[inline(always)]
    pub(super) fn corners(&self, f: usize) -> [usize; 3] {
        let c = &self.plan.corners;
        [c[0][f] as usize, c[1][f] as usize, c[2][f] as usize]
    }

    #[inline(always)]
    fn face<T: Scalar>(&self, x: &[T], y: &[T], f: usize) -> FaceEdges<T> {
        let [i, j, k] = self.corners(f);
        let px = [point(x, i), point(x, j), point(x, k)];
        let py = [point(y, i), point(y, j), point(y, k)];
        Self::face_edges(px, py)
    }

    /// The edges of a face with corner inputs `px` (of `X`) and `py` (of `Y`).
    #[inline(always)]
    pub(super) fn face_edges<T: Scalar>(px: [V3<T>; 3], py: [V3<T>; 3]) -> FaceEdges<T> {
        if Self::STEP {
            let d = [sub(py[0], px[0]), sub(py[1], px[1]), sub(py[2], px[2])];
            let half = T::cst(0.5);
            let m = [
                add(px[0], scale(d[0], half)),
                add(px[1], scale(d[1], half)),
                add(px[2], scale(d[2], half)),
            ];
            FaceEdges {
                base: Base::new(edges(m)),
                field: edges(d),
                site: Self::SITE.then(|| edges(px)),
            }
        } else {
            FaceEdges {
                base: Base::new(edges(px)),
                field: edges(py),
                site: None,
            }
        }
    }

    /// The field at vertex `v`.
    #[inline(always)]
    pub(super) fn field<T: Scalar>(&self, x: &[T], y: &[T], v: usize) -> V3<T> {
        if Self::STEP {
            sub(point(y, v), point(x, v))
        } else {
            point(y, v)
        }
    }

    /// Forward face pass: the per-face rows of [`Plan::face_width`] into `rows` and the
    /// first-order sums.
    pub(super) fn forward_faces<T: Scalar>(&self, x: &[T], y: &[T], rows: &mut [T]) -> [T; 4] {
        let plan = &*self.plan;
        let width = plan.face_width();
        let partials = blocks(plan.n_faces(), FACE_BLOCK, rows, width, |faces, rows| {
            let mut sums = [T::zero(); 4];
            for (k, f) in faces.enumerate() {
                let face = self.face(x, y, f);
                if plan.first_order_terms() {
                    let d = first_order(&face.base, &face.field, Self::ONE_SIDED);
                    sums.iter_mut().zip(d).for_each(|(s, d)| *s += d);
                }
                if width > 0 {
                    let row = &mut rows[k * width..(k + 1) * width];
                    let site = face.site.as_ref();
                    row[0] = site_area(V::SCHEME.vertex_areas, &face.base, site);
                    if plan.on.a2 {
                        let lap = laplacian(V::SCHEME.laplacian, &face.base, &face.field);
                        row[1..].copy_from_slice(lap.as_flattened());
                    }
                }
            }
            sums
        });
        fold(&partials)
    }

    /// Forward vertex pass: `[A_v, (LΔ)_v]` into `vertex` (`n × 4`) and the a0, a2 sums.
    pub(super) fn forward_vertices<T: Scalar>(
        &self,
        (x, y): (&[T], &[T]),
        faces: &[T],
        vertex: &mut [T],
    ) -> [T; 2] {
        let plan = &*self.plan;
        let width = plan.face_width();
        let (share, offset) = vertex_area_rule(V::SCHEME.vertex_areas);
        let partials = blocks(plan.n_vertices, VERTEX_BLOCK, vertex, 4, |vs, rows| {
            let mut sums = [T::zero(); 2];
            for (v, row) in vs.zip(rows.chunks_exact_mut(4)) {
                let mut area = T::zero();
                let mut lap = [T::zero(); 3];
                for c in 0..3 {
                    for f in plan.incidence.at(v, c) {
                        let face = &faces[f * width..(f + 1) * width];
                        area += face[0];
                        if plan.on.a2 {
                            acc(&mut lap, point(&face[1..], c));
                        }
                    }
                }
                let area = area * T::cst(share) + T::cst(offset);
                row[0] = area;
                row[1..].copy_from_slice(&lap);
                if plan.on.a0 {
                    let d = self.field(x, y, v);
                    sums[0] += dot(d, d) * area;
                }
                if plan.on.a2 {
                    sums[1] += dot(lap, lap) / area;
                }
            }
            sums
        });
        fold(&partials)
    }

    /// Backward vertex pass: `[Ā_v, (L̄Δ)_v]` (`n × 4`) from the saved `[A_v, (LΔ)_v]` with
    /// `Ā = ḡ0 |Δ|² − ḡ5 |LΔ|²/A²`, `L̄Δ = 2 ḡ5 LΔ/A`.
    pub(super) fn vertex_adjoints<T: Scalar>(
        &self,
        x: &[T],
        y: &[T],
        saved: &[T],
        g: [T; 6],
    ) -> Vec<T> {
        let plan = &*self.plan;
        let mut bars = vec![T::zero(); 4 * plan.n_vertices];
        blocks(plan.n_vertices, VERTEX_BLOCK, &mut bars, 4, |vs, rows| {
            for (v, row) in vs.zip(rows.chunks_exact_mut(4)) {
                let (area, lap) = (saved[4 * v], tail(&saved[4 * v..]));
                let d = self.field(x, y, v);
                let q = dot(lap, lap) / (area * area);
                row[0] = g[0] * dot(d, d) - g[5] * q;
                let s = T::cst(2.0) * g[5] / area;
                row[1..].copy_from_slice(&scale(lap, s));
            }
        });
        bars
    }

    /// One face's adjoints `[ē, x̄, s̄]` of the base, field and site edges (`s̄` stays zero
    /// without a separate site), from its corners' vertex adjoints `[Ā, (L̄Δ)]` and the
    /// first-order weights.
    #[inline(always)]
    pub(super) fn face_bar<T: Scalar>(
        &self,
        face: &FaceEdges<T>,
        vbar: [[T; 4]; 3],
        weights: &FirstOrderWeights<T>,
    ) -> [Edges<T>; 3] {
        let plan = &*self.plan;
        let (share, _) = vertex_area_rule(V::SCHEME.vertex_areas);
        // −0, not 0: the first addition into an accumulator is exact and free
        let zero = [[-T::zero(); 3]; 3];
        let (mut eb, mut xb, mut sb) = (zero, zero, zero);
        if plan.vertex_terms() {
            let [i, j, k] = vbar;
            let abar = (i[0] + j[0] + k[0]) * T::cst(share);
            let site = face.site.as_ref();
            let site_bar = if Self::SITE { &mut sb } else { &mut eb };
            site_area_adjoint(V::SCHEME.vertex_areas, &face.base, site, abar, site_bar);
            if plan.on.a2 {
                let cb = [tail(&i), tail(&j), tail(&k)];
                let rule = V::SCHEME.laplacian;
                laplacian_adjoint(rule, &face.base, &face.field, cb, &mut eb, &mut xb);
            }
        }
        if plan.first_order_terms() {
            let (base, field) = (&face.base, &face.field);
            first_order_adjoint(base, field, Self::ONE_SIDED, weights, &mut eb, &mut xb);
        }
        [eb, xb, sb]
    }

    /// Backward face pass: per face `p̄_j`, `p̄_k` of the base and the field and, with a separate
    /// site, of the site. Every face's values are its own, so any split of the faces among
    /// threads gives the same result; they are collected without zero-filling.
    fn face_adjoints<T: Scalar>(&self, x: &[T], y: &[T], vbar: &[T], g: [T; 6]) -> FaceBars<T> {
        let plan = &*self.plan;
        let weights = FirstOrderWeights::new([g[1], g[2], g[3], g[4]]);
        let face_bars = |f: usize| {
            let face = self.face(x, y, f);
            let corners = self.corners(f).map(|v| match vbar.get(4 * v..4 * v + 4) {
                Some(row) => [row[0], row[1], row[2], row[3]],
                None => [T::zero(); 4],
            });
            let [eb, xb, sb] = self.face_bar(&face, corners, &weights);
            ([corner_pair(eb), corner_pair(xb)], corner_pair(sb))
        };
        let faces = (0..plan.n_faces()).into_par_iter().with_min_len(FACE_BLOCK);
        let mut bars = FaceBars {
            pairs: Vec::new(),
            site: Vec::new(),
        };
        if Self::SITE {
            faces
                .map(face_bars)
                .unzip_into_vecs(&mut bars.pairs, &mut bars.site);
        } else {
            faces
                .map(|f| face_bars(f).0)
                .collect_into_vec(&mut bars.pairs);
        }
        bars
    }

    /// Final vertex pass, adding into the adjoints `[X̄, Ȳ]` of the inputs: per vertex the sums
    /// `B`, `F`, `S` of its corners' base, field and site adjoints, then `X̄_v += b_X B + f_X F
    /// + S`, `Ȳ_v += b_Y B + f_Y F` with `(b, f) = ∂(base, field)/∂input`, plus the direct a0
    /// part `f · 2 ḡ0 A_v Δ_v`.
    fn gather<T: Scalar>(
        &self,
        (x, y): (&[T], &[T]),
        saved: &[T],
        face_bars: &FaceBars<T>,
        g0: T,
        [grad_x, grad_y]: [&mut [T]; 2],
    ) {
        let plan = &*self.plan;
        let [(bx, fx), (by, fy)] = Self::INPUT_WEIGHTS.map(|(b, f)| (T::cst(b), T::cst(f)));
        let direct = Self::INPUT_WEIGHTS.map(|(_, f)| T::cst(2.0 * f) * g0);
        let chunk = 3 * VERTEX_BLOCK;
        grad_x
            .par_chunks_mut(chunk)
            .zip(grad_y.par_chunks_mut(chunk))
            .enumerate()
            .for_each(|(b, (gx, gy))| {
                let rows = gx.chunks_exact_mut(3).zip(gy.chunks_exact_mut(3));
                for (v, (gx, gy)) in (b * VERTEX_BLOCK..).zip(rows) {
                    let mut sums = [[-T::zero(); 3]; 3];
                    for c in 0..3 {
                        for f in plan.incidence.at(v, c) {
                            let [base, field] = face_bars.pairs[f];
                            acc(&mut sums[0], corner(base, c));
                            acc(&mut sums[1], corner(field, c));
                            if Self::SITE {
                                acc(&mut sums[2], corner(face_bars.site[f], c));
                            }
                        }
                    }
                    let [b, f, s] = sums;
                    let mut bar_x = add(scale(b, bx), scale(f, fx));
                    if Self::SITE {
                        acc(&mut bar_x, s);
                    }
                    let mut bar_y = add(scale(b, by), scale(f, fy));
                    if plan.on.a0 {
                        let d = self.field(x, y, v);
                        let area = saved[4 * v];
                        acc(&mut bar_x, scale(d, direct[0] * area));
                        acc(&mut bar_y, scale(d, direct[1] * area));
                    }
                    gx.iter_mut().zip(bar_x).for_each(|(g, b)| *g += b);
                    gy.iter_mut().zip(bar_y).for_each(|(g, b)| *g += b);
                }
            });
    }
}

/// The adjoint buffer of an input, or `spare` (zeroed, `len` values) for an input that needs
/// none.
fn or_spare<'a, T: Scalar>(
    slot: &'a mut Option<&mut [T]>,
    spare: &'a mut Vec<T>,
    len: usize,
) -> &'a mut [T] {
    match slot {
        Some(grad) => grad,
        None => {
            spare.resize(len, T::zero());
            spare
        }
    }
}

impl<T: Scalar, V: Variant> CustomOp<T> for H2Op<V> {
    fn name(&self) -> &'static str {
        "h2_fused"
    }

    fn output_shape(&self, inputs: &[(usize, usize)]) -> (usize, usize) {
        let shape = (self.plan.n_vertices, 3);
        assert!(
            inputs.len() == 2 && inputs.iter().all(|&s| s == shape),
            "h2_fused: expected two {}x3 inputs, got {inputs:?}",
            shape.0
        );
        (1, 6)
    }

    fn forward(&self, inputs: &[View<'_, T>], out: &mut [T], saved: &mut Vec<T>) {
        let (x, y) = (inputs[0].data, inputs[1].data);
        let plan = &*self.plan;
        let mut faces = vec![T::zero(); plan.face_width() * plan.n_faces()];
        let [a1, b1, c1, d1] = self.forward_faces(x, y, &mut faces);
        let [a0, a2] = if plan.vertex_terms() {
            saved.resize(4 * plan.n_vertices, T::zero());
            self.forward_vertices((x, y), &faces, saved)
        } else {
            [T::zero(); 2]
        };
        let sums = H2Terms::from_array([a0, a1, b1, c1, d1, a2]);
        let on = plan.on.into_array();
        for ((o, s), on) in out.iter_mut().zip(sums.into_array()).zip(on) {
            *o = if on { s } else { T::zero() };
        }
    }

    fn backward(
        &self,
        inputs: &[View<'_, T>],
        _: &[T],
        saved: &[T],
        grad_out: &[T],
        grad_inputs: &mut [Option<&mut [T]>],
    ) {
        let [slot_x, slot_y] = grad_inputs else {
            unreachable!("h2_fused has two inputs")
        };
        if slot_x.is_none() && slot_y.is_none() {
            return;
        }
        let (x, y) = (inputs[0].data, inputs[1].data);
        let on = self.plan.on.into_array();
        let g: [T; 6] = std::array::from_fn(|t| if on[t] { grad_out[t] } else { T::zero() });
        let vbar = if self.plan.vertex_terms() {
            self.vertex_adjoints(x, y, saved, g)
        } else {
            Vec::new()
        };
        let face_bars = self.face_adjoints(x, y, &vbar, g);
        let len = 3 * self.plan.n_vertices;
        let (mut spare_x, mut spare_y) = (Vec::new(), Vec::new());
        let grads = [
            or_spare(slot_x, &mut spare_x, len),
            or_spare(slot_y, &mut spare_y, len),
        ];
        self.gather((x, y), saved, &face_bars, g[0], grads);
    }
}
