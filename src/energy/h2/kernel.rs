//! Per-face math of the fused H2 kernel: values and hand-derived adjoints, for one face at a
//! time, on plain arrays of any [`Scalar`] (no allocation, no tape).
//!
//! A face is seen through the edges `e1 = p_j − p_i`, `e2 = p_k − p_i`, `e3 = p_k − p_j` of three
//! per-vertex fields: the base point (`e`), the tangent field (`x`, so `ξ = [x1 x2]`) and the
//! site of the vertex areas (`s`). Every adjoint function *adds* `F̄ · ∂F/∂edges` into the
//! edge adjoints it is given.

use autodiff::Scalar;

use crate::mesh::geometry::{CotLaplacian, HERON_CLAMP, VertexAreas};

/// A 3-vector.
pub(super) type V3<T> = [T; 3];

/// The edges `[e1, e2, e3]` of one face of one field.
pub(super) type Edges<T> = [V3<T>; 3];

#[inline(always)]
pub(super) fn sub<T: Scalar>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
pub(super) fn add<T: Scalar>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub(super) fn scale<T: Scalar>(a: V3<T>, c: T) -> V3<T> {
    [a[0] * c, a[1] * c, a[2] * c]
}

#[inline(always)]
pub(super) fn dot<T: Scalar>(a: V3<T>, b: V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross<T: Scalar>(a: V3<T>, b: V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(super) fn neg<T: Scalar>(a: V3<T>) -> V3<T> {
    [-a[0], -a[1], -a[2]]
}

/// `y += c·a`.
#[inline(always)]
fn axpy<T: Scalar>(y: &mut V3<T>, c: T, a: V3<T>) {
    for (y, a) in y.iter_mut().zip(a) {
        *y += c * a;
    }
}

/// `a·u + b·v`.
#[inline(always)]
fn comb<T: Scalar>(a: T, u: V3<T>, b: T, v: V3<T>) -> V3<T> {
    [
        a * u[0] + b * v[0],
        a * u[1] + b * v[1],
        a * u[2] + b * v[2],
    ]
}

/// `y += a`.
#[inline(always)]
pub(super) fn acc<T: Scalar>(y: &mut V3<T>, a: V3<T>) {
    for (y, a) in y.iter_mut().zip(a) {
        *y += a;
    }
}

/// `[p_j − p_i, p_k − p_i, p_k − p_j]` of the corner values `[p_i, p_j, p_k]`.
#[inline(always)]
pub(super) fn edges<T: Scalar>([pi, pj, pk]: [V3<T>; 3]) -> Edges<T> {
    [sub(pj, pi), sub(pk, pi), sub(pk, pj)]
}

/// The adjoints of the corners `p_j`, `p_k` from those of the edges: `p̄_j = ē1 − ē3`,
/// `p̄_k = ē2 + ē3`; the third is `p̄_i = −(ē1 + ē2) = −(p̄_j + p̄_k)`.
#[inline(always)]
pub(super) fn corner_pair<T: Scalar>([e1, e2, e3]: Edges<T>) -> [V3<T>; 2] {
    [sub(e1, e3), add(e2, e3)]
}

/// The base point's edges of one face with `c = e1×e2`, `r = |c|` and `1/r`, shared by every
/// term: `r = √det g` (Lagrange's identity `|e1×e2|² = det αᵀα`) is twice the face area.
pub(super) struct Base<T> {
    pub e: Edges<T>,
    c: V3<T>,
    r: T,
    ir: T,
}

impl<T: Scalar> Base<T> {
    #[inline(always)]
    pub fn new(e: Edges<T>) -> Self {
        let c = cross(e[0], e[1]);
        let r = dot(c, c).sqrt();
        Base {
            e,
            c,
            r,
            ir: r.recip(),
        }
    }

    /// The face area `|N| = r/2`.
    #[inline(always)]
    fn area(&self) -> T {
        self.r * T::cst(0.5)
    }

    /// Adds `r̄ ∂r/∂(e1, e2)`: `c̄ = r̄ c/r`, `ē1 += e2×c̄`, `ē2 += c̄×e1`.
    #[inline(always)]
    fn r_adjoint(&self, rbar: T, eb: &mut Edges<T>) {
        let cb = scale(self.c, rbar * self.ir);
        acc(&mut eb[0], cross(self.e[1], cb));
        acc(&mut eb[1], cross(cb, self.e[0]));
    }
}

/// The four first-order densities of one face, each times `√det g`, at base edges `e` along
/// `x`:
///
/// ```text
/// g = αᵀα,  δg = αᵀξ + ξᵀα (+ ξᵀξ),  S = g⁻¹δg,  t = tr S = (g11 δg00 − 2 g01 δg01 + g00 δg11)/det g
/// tr S² = t² − 2 det δg / det g        (2×2: λ1² + λ2² = (λ1 + λ2)² − 2 λ1 λ2)
/// δN = ½(e1×ξ2 + ξ1×e2) (+ ½ ξ1×ξ2),   w = ξ1·e2 − ξ2·e1
/// [a1, b1, c1, d1] = [tr S² √det g,  t² √det g,  |δN|² √det g,  2 w² / √det g]
/// ```
///
/// `√det g` is taken as `|e1×e2|` ([`Base`], without the cancellation of `g00 g11 − g01²`).
/// The bracketed parts are added with `one_sided` (the published inner product's
/// `g(q + h) − g(q)` and `N(q + h) − N(q)`). With `ê = e + x` when `one_sided` (else `e`):
/// `δg00 = (e1 + ê1)·x1`, `δg11 = (e2 + ê2)·x2`, `δg01 = ê1·x2 + e2·x1`, `δN = ½(ê1×x2 + x1×e2)`;
/// `n = 2δN` is kept, so that no product by ½ is formed per face.
struct FirstOrder<T> {
    e1: V3<T>,
    e2: V3<T>,
    x1: V3<T>,
    x2: V3<T>,
    /// `ê1`, `ê2`.
    h1: V3<T>,
    h2: V3<T>,
    /// `ê = e + x` (else `ê = e`).
    one_sided: bool,
    g00: T,
    g01: T,
    g11: T,
    d00: T,
    d01: T,
    d11: T,
    /// `r = √det g`, `1/r`, `1/det g`.
    r: T,
    ir: T,
    id: T,
    /// `tr S`, `det δg`, `n = 2δN`, `w`.
    t: T,
    det_d: T,
    n: V3<T>,
    w: T,
}

impl<T: Scalar> FirstOrder<T> {
    #[inline(always)]
    fn new(base: &Base<T>, x: &Edges<T>, one_sided: bool) -> Self {
        let [e1, e2, x1, x2] = [base.e[0], base.e[1], x[0], x[1]];
        let (h1, h2) = if one_sided {
            (add(e1, x1), add(e2, x2))
        } else {
            (e1, e2)
        };
        let (g00, g01, g11) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let (r, ir) = (base.r, base.ir);
        let id = ir * ir;
        let (d00, d11) = if one_sided {
            (dot(add(e1, h1), x1), dot(add(e2, h2), x2))
        } else {
            let (p, q) = (dot(e1, x1), dot(e2, x2));
            (p + p, q + q)
        };
        let d01 = dot(h1, x2) + dot(e2, x1);
        let p = g01 * d01;
        let t = (g11 * d00 + g00 * d11 - (p + p)) * id;
        let det_d = d00 * d11 - d01 * d01;
        let n = add(cross(h1, x2), cross(x1, e2));
        let w = dot(e2, x1) - dot(e1, x2);
        FirstOrder {
            e1,
            e2,
            x1,
            x2,
            h1,
            h2,
            one_sided,
            g00,
            g01,
            g11,
            d00,
            d01,
            d11,
            r,
            ir,
            id,
            t,
            det_d,
            n,
            w,
        }
    }

    #[inline(always)]
    fn densities(&self) -> [T; 4] {
        let t2 = self.t * self.t;
        let q = self.det_d * self.id;
        let w2 = self.w * self.w * self.ir;
        [
            (t2 - (q + q)) * self.r,
            t2 * self.r,
            dot(self.n, self.n) * self.r * T::cst(0.25),
            w2 + w2,
        ]
    }

    /// Adds the adjoint of `Σ_t weights[t]·density_t` into `ē` and `x̄`. With
    /// `F = (A+B) t² r − 2A det δg / r + C |δN|² r + 2D w² / r` as a function of
    /// `det g`, `N_t = t det g`, `det δg`, `δN` and `w`:
    ///
    /// ```text
    /// ∂F/∂N_t = 2(A+B) t / r      ∂F/∂det δg = −2A / r      ∂F/∂δN = 2C r δN      ∂F/∂w = 4D w / r
    /// ∂F/∂det g = (r (½C|δN|² − 3/2 (A+B) t²) + (A det δg − D w²)/r) / det g
    /// ```
    ///
    /// then through `g00, g01, g11, δg00, δg01, δg11` to the edges, with the factors 2 folded
    /// in: for `f_det = 2∂F/∂det g`, `f_nt = 2∂F/∂N_t`, `f_dd = 2∂F/∂det δg`, `f_det g11 + f_nt δg11`
    /// is `2∂F/∂g00` (what `∂g00/∂e1 = 2e1` multiplies) and `−(f_det g01 + f_nt δg01)` is
    /// `∂F/∂g01`; likewise for `g11` and the `δg`.
    #[inline(always)]
    fn adjoint(&self, k: &FirstOrderWeights<T>, eb: &mut Edges<T>, xb: &mut Edges<T>) {
        let f_nt = k.nt * self.t * self.ir;
        let f_dd = k.dd * self.ir;
        let t2 = self.t * self.t;
        let f_det = (self.r * (k.n2 * dot(self.n, self.n) - k.t2 * t2)
            + (k.det_d * self.det_d - k.w2 * self.w * self.w) * self.ir)
            * self.id;
        // ½ ∂F/∂δN and ∂F/∂w
        let nb = scale(self.n, k.nb * self.r);
        let wb = k.wb * self.w * self.ir;
        // 2∂F/∂g00, 2∂F/∂g11, ∂F/∂g01, and the same for δg
        let g00b = f_det * self.g11 + f_nt * self.d11;
        let g11b = f_det * self.g00 + f_nt * self.d00;
        let g01b = -(f_det * self.g01 + f_nt * self.d01);
        let d00b = f_nt * self.g11 + f_dd * self.d11;
        let d11b = f_nt * self.g00 + f_dd * self.d00;
        let d01b = -(f_nt * self.g01 + f_dd * self.d01);
        let (e1, e2, x1, x2, h1, h2) = (self.e1, self.e2, self.x1, self.x2, self.h1, self.h2);
        let e1b = add(comb(g00b, e1, g01b, e2), comb(d00b, x1, d01b - wb, x2));
        let e2b = add(comb(g11b, e2, g01b, e1), comb(d11b, x2, d01b + wb, x1));
        acc(&mut eb[0], add(e1b, cross(x2, nb)));
        acc(&mut eb[1], add(e2b, cross(nb, x1)));
        let (x1b, x2b) = if self.one_sided {
            (
                add(comb(d00b, h1, d01b, h2), scale(e2, wb)),
                add(comb(d11b, h2, d01b, h1), scale(e1, -wb)),
            )
        } else {
            // ê = e: the terms along e1 and e2 combine
            (comb(d00b, e1, d01b + wb, e2), comb(d11b, e2, d01b - wb, e1))
        };
        acc(&mut xb[0], add(x1b, cross(h2, nb)));
        acc(&mut xb[1], add(x2b, cross(nb, h1)));
    }
}

/// The factors of [`FirstOrder::adjoint`] that depend on the weights `[A, B, C, D]` only,
/// formed once per pass: `4(A+B)`, `−4A`, `C/4`, `3(A+B)`, `2A`, `2D`, `C/2`, `4D`.
pub(super) struct FirstOrderWeights<T> {
    nt: T,
    dd: T,
    n2: T,
    t2: T,
    det_d: T,
    w2: T,
    nb: T,
    wb: T,
}

impl<T: Scalar> FirstOrderWeights<T> {
    pub fn new([a, b, c, d]: [T; 4]) -> Self {
        let ab = a + b;
        FirstOrderWeights {
            nt: T::cst(4.0) * ab,
            dd: T::cst(-4.0) * a,
            n2: T::cst(0.25) * c,
            t2: T::cst(3.0) * ab,
            det_d: T::cst(2.0) * a,
            w2: T::cst(2.0) * d,
            nb: T::cst(0.5) * c,
            wb: T::cst(4.0) * d,
        }
    }
}

/// The densities `[a1, b1, c1, d1]` of one face (see [`FirstOrder`]).
#[inline(always)]
pub(super) fn first_order<T: Scalar>(base: &Base<T>, x: &Edges<T>, one_sided: bool) -> [T; 4] {
    FirstOrder::new(base, x, one_sided).densities()
}

/// Adds the adjoint of `Σ_t weights[t]·density_t` (densities of [`first_order`]) into `ē`, `x̄`.
#[inline(always)]
pub(super) fn first_order_adjoint<T: Scalar>(
    base: &Base<T>,
    x: &Edges<T>,
    one_sided: bool,
    weights: &FirstOrderWeights<T>,
    eb: &mut Edges<T>,
    xb: &mut Edges<T>,
) {
    FirstOrder::new(base, x, one_sided).adjoint(weights, eb, xb);
}

/// Heron's formula as the published code forms it: sides `a = |e3|`, `b = |e2|`, `c = |e1|`,
/// `s = (a + b + c)/2`, `P = s(s−a)(s−b)(s−c)`, area `√max(P, HERON_CLAMP)`.
struct Heron<T> {
    sides: [T; 3],
    /// `s, s − a, s − b, s − c`.
    s: [T; 4],
    product: T,
    /// `√max(P, HERON_CLAMP)`.
    area: T,
}

impl<T: Scalar> Heron<T> {
    #[inline(always)]
    fn new(e: &Edges<T>) -> Self {
        let sides = [
            dot(e[2], e[2]).sqrt(),
            dot(e[1], e[1]).sqrt(),
            dot(e[0], e[0]).sqrt(),
        ];
        let s = (sides[0] + sides[1] + sides[2]) * T::cst(0.5);
        let s = [s, s - sides[0], s - sides[1], s - sides[2]];
        let product = s[0] * s[1] * s[2] * s[3];
        let clamp = T::cst(HERON_CLAMP);
        Heron {
            sides,
            s,
            product,
            area: if product < clamp { clamp } else { product }.sqrt(),
        }
    }

    #[inline(always)]
    fn clamped(&self) -> bool {
        self.product < T::cst(HERON_CLAMP)
    }

    /// Adds `ā ∂area/∂edges` (zero where clamped): `P̄ = ā/(2√P)`; with `∂s/∂side = ½` and
    /// `∂(s − side)/∂side = −½`, `∂P/∂a = ½(uvw − svw + suw + suv)` etc. (`u, v, w = s − a, s − b,
    /// s − c`); then `∂|e|/∂e = e/|e|`.
    #[inline(always)]
    fn adjoint(&self, e: &Edges<T>, abar: T, eb: &mut Edges<T>) {
        if self.clamped() {
            return;
        }
        let pb = abar * T::cst(0.5) / self.area;
        let [s, u, v, w] = self.s;
        // ∂P/∂s, ∂P/∂u, ∂P/∂v, ∂P/∂w
        let [ps, pu, pv, pw] = [u * v * w, s * v * w, s * u * w, s * u * v];
        let half = T::cst(0.5) * pb;
        let side_bars = [
            half * (ps - pu + pv + pw),
            half * (ps + pu - pv + pw),
            half * (ps + pu + pv - pw),
        ];
        for (edge, (&side, bar)) in [2, 1, 0].into_iter().zip(self.sides.iter().zip(side_bars)) {
            if side > T::zero() {
                axpy(&mut eb[edge], bar / side, e[edge]);
            }
        }
    }
}

/// The face's share of the vertex areas before the rule's factor, at the site (`site`, or the
/// base when `None`): `|N_f|` (barycentric) or the clamped Heron area (reference).
#[inline(always)]
pub(super) fn site_area<T: Scalar>(
    rule: VertexAreas,
    base: &Base<T>,
    site: Option<&Edges<T>>,
) -> T {
    match (rule, site) {
        (VertexAreas::Barycentric, None) => base.area(),
        (VertexAreas::Barycentric, Some(s)) => Base::new(*s).area(),
        (VertexAreas::Reference, s) => Heron::new(s.unwrap_or(&base.e)).area,
    }
}

/// Adds `ā ∂(site_area)/∂site` into `s̄` (the site's edge adjoints: `ē` when the site is the
/// base).
#[inline(always)]
pub(super) fn site_area_adjoint<T: Scalar>(
    rule: VertexAreas,
    base: &Base<T>,
    site: Option<&Edges<T>>,
    abar: T,
    sb: &mut Edges<T>,
) {
    match (rule, site) {
        (VertexAreas::Barycentric, None) => base.r_adjoint(abar * T::cst(0.5), sb),
        (VertexAreas::Barycentric, Some(s)) => Base::new(*s).r_adjoint(abar * T::cst(0.5), sb),
        (VertexAreas::Reference, s) => {
            let e = s.unwrap_or(&base.e);
            Heron::new(e).adjoint(e, abar, sb)
        }
    }
}

/// `(share, offset)` of `A_v = share · Σ_{f∋v} site_area_f + offset`.
pub(super) fn vertex_area_rule(rule: VertexAreas) -> (f64, f64) {
    match rule {
        VertexAreas::Barycentric => (1.0 / 3.0, 0.0),
        VertexAreas::Reference => (2.0 / 3.0, crate::mesh::geometry::REFERENCE_AREA_OFFSET),
    }
}

/// Cotangent weights of the edges opposite corners i, j, k, at the base: with squared sides
/// `l_i = |e3|², l_j = |e2|², l_k = |e1|²`, `w_i = (l_j + l_k − l_i)/den` (cyclically),
/// `den = 4 r = 8 |N_f|` (symmetric: `w = ½ cot θ`) or `2 ā_f` with the clamped Heron area
/// (one-sided: `w = 2 cot θ`).
struct CotWeights<T> {
    /// `1/den`.
    inv_den: T,
    w: [T; 3],
    /// The Heron area behind `den` (one-sided), kept for the adjoint; `None` for `den = 4r`.
    heron: Option<Heron<T>>,
}

impl<T: Scalar> CotWeights<T> {
    #[inline(always)]
    fn new(rule: CotLaplacian, base: &Base<T>) -> Self {
        let e = &base.e;
        let [li, lj, lk] = [dot(e[2], e[2]), dot(e[1], e[1]), dot(e[0], e[0])];
        let heron = match rule {
            CotLaplacian::Symmetric => None,
            CotLaplacian::OneSided => Some(Heron::new(e)),
        };
        let inv_den = match &heron {
            None => base.ir * T::cst(0.25),
            Some(h) => (h.area * T::cst(2.0)).recip(),
        };
        CotWeights {
            inv_den,
            w: [
                (lj + lk - li) * inv_den,
                (lk + li - lj) * inv_den,
                (li + lj - lk) * inv_den,
            ],
            heron,
        }
    }

    /// Adds `Σ_c w̄_c ∂w_c/∂e` into `ē`.
    #[inline(always)]
    fn adjoint(&self, base: &Base<T>, wb: [T; 3], eb: &mut Edges<T>) {
        let e = &base.e;
        let nb = [
            wb[0] * self.inv_den,
            wb[1] * self.inv_den,
            wb[2] * self.inv_den,
        ];
        let den_bar = -(wb[0] * self.w[0] + wb[1] * self.w[1] + wb[2] * self.w[2]) * self.inv_den;
        // l̄_i = −n̄_i + n̄_j + n̄_k, cyclically; ∂l/∂e = 2e (l_i on e3, l_j on e2, l_k on e1)
        let two = T::cst(2.0);
        let lb = [
            nb[1] + nb[2] - nb[0],
            nb[2] + nb[0] - nb[1],
            nb[0] + nb[1] - nb[2],
        ];
        for (edge, l) in [2, 1, 0].into_iter().zip(lb) {
            axpy(&mut eb[edge], two * l, e[edge]);
        }
        match &self.heron {
            None => base.r_adjoint(den_bar * T::cst(4.0), eb),
            Some(h) => h.adjoint(e, den_bar * T::cst(2.0), eb),
        }
    }
}

/// The face's contributions to `(LΔ)` at its corners `[i, j, k]`, from the weights at the base
/// and the field edges `x` (`x1 = Δ_j − Δ_i`, `x2 = Δ_k − Δ_i`, `x3 = Δ_k − Δ_j`):
///
/// ```text
/// one-sided:  [ w_j x2,  −w_k x1,  −w_i x3 ]                    (edges k→i, i→j, j→k)
/// symmetric:  [ w_k x1 + w_j x2,  w_i x3 − w_k x1,  −(w_j x2 + w_i x3) ]
/// ```
#[inline(always)]
fn contributions<T: Scalar>(rule: CotLaplacian, w: [T; 3], x: &Edges<T>) -> [V3<T>; 3] {
    let [wi, wj, wk] = w;
    match rule {
        CotLaplacian::OneSided => [scale(x[1], wj), scale(x[0], -wk), scale(x[2], -wi)],
        CotLaplacian::Symmetric => {
            let (ij, ik, jk) = (scale(x[0], wk), scale(x[1], wj), scale(x[2], wi));
            [add(ij, ik), sub(jk, ij), neg(add(ik, jk))]
        }
    }
}

/// The face's contributions to `LΔ` at its corners (see [`contributions`]).
#[inline(always)]
pub(super) fn laplacian<T: Scalar>(rule: CotLaplacian, base: &Base<T>, x: &Edges<T>) -> [V3<T>; 3] {
    contributions(rule, CotWeights::new(rule, base).w, x)
}

/// Adds the adjoint of the corner contributions of [`laplacian`] with adjoints `c̄` (the
/// `L̄Δ` of the corners' vertices) into `ē` (through the weights) and `x̄`.
#[inline(always)]
pub(super) fn laplacian_adjoint<T: Scalar>(
    rule: CotLaplacian,
    base: &Base<T>,
    x: &Edges<T>,
    cb: [V3<T>; 3],
    eb: &mut Edges<T>,
    xb: &mut Edges<T>,
) {
    let weights = CotWeights::new(rule, base);
    let [wi, wj, wk] = weights.w;
    let wb = match rule {
        CotLaplacian::OneSided => {
            axpy(&mut xb[1], wj, cb[0]);
            axpy(&mut xb[0], -wk, cb[1]);
            axpy(&mut xb[2], -wi, cb[2]);
            [-dot(cb[2], x[2]), dot(cb[0], x[1]), -dot(cb[1], x[0])]
        }
        CotLaplacian::Symmetric => {
            // ij enters corners i (+) and j (−), ik: i (+), k (−), jk: j (+), k (−)
            let (ij, ik, jk) = (sub(cb[0], cb[1]), sub(cb[0], cb[2]), sub(cb[1], cb[2]));
            axpy(&mut xb[0], wk, ij);
            axpy(&mut xb[1], wj, ik);
            axpy(&mut xb[2], wi, jk);
            [dot(jk, x[2]), dot(ik, x[1]), dot(ij, x[0])]
        }
    };
    weights.adjoint(base, wb, eb);
}
