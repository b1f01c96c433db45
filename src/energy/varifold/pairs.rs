//! The pieces the pair loops share: the ordered cross term `Σ_f Σ_g K(f, g)` in `op` and the
//! unordered self term in `symmetric`.
//!
//! For a first face `f` and a second face `g` (scaled centres, unit normals and areas, see
//! `layout`) a pair has `d = c_f − c_g`, `ρ = |d|²`, `u = n_f·n_g` and the kernel
//! `K(f, g) = a_f a_g k(ρ) ζ(u)` (see `kernels`). The loops take two first faces at a time (the
//! halves of a [`Two`], [`First`]) against one vector of second faces ([`Pair`]), over tiles of
//! at most [`TILE`] second slots, keep the sums of each first face in [`Sums`] and write one
//! gradient row of [`ROW`] values per source slot; [`Work`] counts what a pass visits.

use std::ops::Range;

use super::kernels::{Orientation, Spatial};
use super::lanes::{Arith, Pack, Two};
use super::layout::Faces;

/// What a pass does: kernel evaluations (real faces only), the ordered pairs whose kernel
/// values it sums (twice the evaluations of the symmetric self term) and the bound on what the
/// truncation drops from the weighted value, `Σ |w_v| k(d²) M_P M_Q`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Work {
    pub pairs: u64,
    pub covered: u64,
    pub dropped_bound: f64,
}

impl Work {
    pub fn add(&mut self, other: Work) {
        self.pairs += other.pairs;
        self.covered += other.covered;
        self.dropped_bound += other.dropped_bound;
    }
}

/// Per source slot: value, ∂/∂c (3), ∂/∂N (3).
pub(super) const ROW: usize = 7;
/// Target slots summed in the pair loop's arithmetic before the sums are added in `Sum`
/// (`f64` for lanes) — also the block kept in cache across a leaf's faces.
const TILE: usize = 512;

/// `run` cut into pieces of at most [`TILE`] slots.
pub(super) fn tiles(run: Range<usize>) -> impl Iterator<Item = Range<usize>> {
    run.clone()
        .step_by(TILE)
        .map(move |start| start..(start + TILE).min(run.end))
}

/// Sets `tile` to the next pieces of `pieces` holding up to [`TILE`] slots (whole pieces, the
/// last one crossing the limit); false when none is left. A tile of target slots stays in
/// cache across the faces of a source leaf, and sums over a tile stay in the pair loop's
/// arithmetic.
pub(super) fn next_tile(
    pieces: &mut impl Iterator<Item = Range<usize>>,
    tile: &mut Vec<Range<usize>>,
) -> bool {
    tile.clear();
    let mut size = 0;
    for piece in pieces.by_ref() {
        size += piece.len();
        tile.push(piece);
        if size >= TILE {
            break;
        }
    }
    !tile.is_empty()
}

/// Over a run of faces `g` (`ρ`, `d`, `u` of the pair with the source face): `Σ k a_g ζ`,
/// `Σ k' a_g ζ d`, `Σ k a_g ζ' n_g` and `Σ k a_g (ζ − u ζ')` (see `kernels`).
#[derive(Clone, Copy)]
pub(super) struct Sums<P> {
    pub value: P,
    pub dc: [P; 3],
    pub dn: [P; 3],
    pub da: P,
}

impl<P: Arith> Sums<P> {
    #[inline(always)]
    pub fn zero() -> Self {
        Sums {
            value: P::zero(),
            dc: [P::zero(); 3],
            dn: [P::zero(); 3],
            da: P::zero(),
        }
    }
}

impl<P: Pack> Sums<Two<P>> {
    /// The sums of the two first faces (the halves) added to theirs.
    #[inline(always)]
    pub fn split_into(self, (s0, s1): (&mut Sums<P::Sum>, &mut Sums<P::Sum>)) {
        macro_rules! split {
            ($($field:tt)*) => {{
                let (x, y) = self.$($field)*.halves();
                s0.$($field)* += x.reduce();
                s1.$($field)* += y.reduce();
            }};
        }
        split!(value);
        split!(da);
        for i in 0..3 {
            split!(dc[i]);
            split!(dn[i]);
        }
    }
}

/// Two first faces of pairs, broadcast in the halves of a [`Two`]: scaled centres, unit
/// normals and areas times their share (1; ½ on a leaf's own block in the self term; 0 for a
/// missing face).
pub(super) struct First<P> {
    pub c: [Two<P>; 3],
    pub n: [Two<P>; 3],
    pub a: Two<P>,
}

impl<P: Pack> First<P> {
    /// Faces `f.0` and `f.1` of `faces`, their areas times `share`.
    #[inline(always)]
    pub fn new(faces: &Faces<P::Elem>, f: (usize, usize), share: (P, P)) -> Self {
        // (No closures: they would not inherit the caller's target features.)
        macro_rules! both {
            ($column:expr) => {
                Two::new(P::splat($column[f.0]), P::splat($column[f.1]))
            };
        }
        let (a0, a1) = both!(faces.area).halves();
        First {
            c: [both!(faces.c[0]), both!(faces.c[1]), both!(faces.c[2])],
            n: [both!(faces.n[0]), both!(faces.n[1]), both!(faces.n[2])],
            a: Two::new(a0 * share.0, a1 * share.1),
        }
    }
}

/// The first faces of a leaf taken two at a time from `slot` (`left` real faces from there)
/// and their shares: `(slot, slot + 1)`, or `slot` twice with the second share `none`.
#[inline(always)]
pub(super) fn first_pair<P: Copy>(
    slot: usize,
    left: usize,
    share: P,
    none: P,
) -> ((usize, usize), (P, P)) {
    if left >= 2 {
        ((slot, slot + 1), (share, share))
    } else {
        ((slot, slot), (share, none))
    }
}

/// The first slot and the count (2, or 1 for the last of an odd leaf) of each [`first_pair`]
/// of a leaf from `slot` with `n_real` real faces.
pub(super) fn first_faces(slot: usize, n_real: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n_real)
        .step_by(2)
        .map(move |i| (slot + i, (n_real - i).min(2)))
}

/// One vector of second faces read from `column` at `g`, in both halves.
#[inline(always)]
fn load_both<P: Pack>(column: &[P::Elem], g: usize) -> Two<P> {
    let v = P::load(column, g);
    Two::new(v, v)
}

/// The arguments of the kernels for two first faces against one vector of second faces at
/// `g`: `d = c_f − c_g` (scaled), `ρ = |d|²`, the second faces' normals, their cosine `u` with
/// the first faces' normals, and their areas.
pub(super) struct Geometry<B> {
    pub d: [Two<B>; 3],
    pub rho: Two<B>,
    pub ng: [Two<B>; 3],
    pub u: Two<B>,
    pub area: Two<B>,
}

impl<B: Pack> Geometry<B> {
    #[inline(always)]
    pub fn new(f: &First<B>, set: &Faces<B::Elem>, g: usize) -> Self {
        macro_rules! load {
            ($column:expr) => {
                load_both::<B>(&$column, g)
            };
        }
        let d = [
            f.c[0] - load!(set.c[0]),
            f.c[1] - load!(set.c[1]),
            f.c[2] - load!(set.c[2]),
        ];
        let rho = d[0].mul_add(d[0], d[1].mul_add(d[1], d[2] * d[2]));
        let ng = [load!(set.n[0]), load!(set.n[1]), load!(set.n[2])];
        let u = f.n[0].mul_add(ng[0], f.n[1].mul_add(ng[1], f.n[2] * ng[2]));
        Geometry {
            d,
            rho,
            ng,
            u,
            area: load!(set.area),
        }
    }
}

/// What the pair loops with a gradient share for two first faces against one vector of second
/// faces at `g`: the [`Geometry`]'s `d`, normals and areas, `(k, k'/k)` at `ρ` and
/// `(ζ, ζ', ζ − u ζ')` at `u`.
pub(super) struct Pair<B> {
    pub d: [Two<B>; 3],
    pub k: Two<B>,
    pub ratio: Two<B>,
    pub ng: [Two<B>; 3],
    pub zeta: Two<B>,
    pub dzeta: Two<B>,
    pub tangential: Two<B>,
    pub area: Two<B>,
}

impl<B: Pack> Pair<B> {
    #[inline(always)]
    pub fn new<K: Spatial, Z: Orientation>(
        k: K,
        z: Z,
        f: &First<B>,
        set: &Faces<B::Elem>,
        g: usize,
    ) -> Self {
        let Geometry {
            d,
            rho,
            ng,
            u,
            area,
        } = Geometry::new(f, set, g);
        let (k, ratio) = k.eval(rho);
        let (zeta, dzeta, tangential) = z.eval(u);
        Pair {
            d,
            k,
            ratio,
            ng,
            zeta,
            dzeta,
            tangential,
            area,
        }
    }
}
