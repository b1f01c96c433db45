//! Face layout: a face set as structure-of-arrays in the order of its [`Clusters`], in the
//! frame of the pair loop.
//!
//! Face `f` (centre `c_f`, unit; area-normal `N_f`, unit²) is stored as its scaled centre
//! `(c_f − origin)/σ` (dimensionless), unit normal `n_f = N_f / a_f`, area `a_f = |N_f|`
//! (unit²) and area slope `s_f`, `∂a_f/∂N_f = s_f N_f` (`1/a_f`; 0 for a zero area, and where
//! [`Discretization::Reference`] clamps the area below at `10⁻³`). [`prepare`] builds the
//! clusters of a face set and gathers its faces into their slots.

use autodiff::Scalar;

use super::VarifoldParams;
use super::clusters::Clusters;
use crate::energy::Discretization;

/// Squared area below which `reference` mode clamps (areas below 1e-3).
const REFERENCE_MIN_AREA2: f64 = 1e-6;

/// Faces in slot order as structure-of-arrays: centres `c` relative to an origin in units of σ,
/// normals `n = N/a` (unit, or shorter where `reference` clamps the area; 0 for a zero area),
/// areas `a` and the slope `s` of the area, `∂a/∂N = s N`. Padding slots are faces of zero area
/// at the origin.
pub(super) struct Faces<E> {
    pub c: [Vec<E>; 3],
    pub n: [Vec<E>; 3],
    pub area: Vec<E>,
    pub slope: Vec<E>,
}

/// Areas of row-major area-normals: `standard`: `a = |N|`; `reference`: `a = max(|N|, 10⁻³)`
/// as the published code (`√(max(|N|², 10⁻⁶))`, no slope when clamped). `(a, 1/a, slope)`.
fn area_of<T: Scalar>(m: &[T], discretization: Discretization) -> (T, T, T) {
    let n2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
    if discretization == Discretization::Reference && n2 < T::cst(REFERENCE_MIN_AREA2) {
        let a = T::cst(REFERENCE_MIN_AREA2.sqrt());
        (a, Scalar::recip(a), T::zero())
    } else if n2 > T::zero() {
        let a = Scalar::sqrt(n2);
        let inv = Scalar::recip(a);
        (a, inv, inv)
    } else {
        (T::zero(), T::zero(), T::zero())
    }
}

impl Faces<f64> {
    /// The same faces in another scalar type.
    pub fn cast<U: Scalar>(&self) -> Faces<U> {
        let conv = |v: &Vec<f64>| v.iter().map(|&x| U::cst(x)).collect();
        Faces {
            c: std::array::from_fn(|i| conv(&self.c[i])),
            n: std::array::from_fn(|i| conv(&self.n[i])),
            area: conv(&self.area),
            slope: conv(&self.slope),
        }
    }
}

impl<E: Copy + Default> Faces<E> {
    /// From row-major `F × 3` centres and area-normals in original order, `convert` taking each
    /// value (centres as `(c − origin)/σ`) to the stored type.
    fn gather<T: Scalar>(
        centres: &[T],
        normals: &[T],
        frame: &Frame,
        order: &[u32],
        convert: impl Fn(T) -> E,
    ) -> Self {
        let s = order.len();
        let mut faces = Faces {
            c: std::array::from_fn(|_| vec![E::default(); s]),
            n: std::array::from_fn(|_| vec![E::default(); s]),
            area: vec![E::default(); s],
            slope: vec![E::default(); s],
        };
        for (slot, &f) in order.iter().enumerate() {
            if f == u32::MAX {
                continue;
            }
            let f = f as usize;
            let m = &normals[3 * f..3 * f + 3];
            let (a, inv, slope) = area_of(m, frame.discretization);
            let inv_sigma = T::cst(frame.inv_sigma);
            for i in 0..3 {
                let c = (centres[3 * f + i] - T::cst(frame.origin[i])) * inv_sigma;
                faces.c[i][slot] = convert(c);
                faces.n[i][slot] = convert(m[i] * inv);
            }
            faces.area[slot] = convert(a);
            faces.slope[slot] = convert(slope);
        }
        faces
    }
}

/// Face centres and areas in `f64` (for the clusters), from row-major inputs of any scalar.
fn centres_and_areas<T: Scalar>(
    centres: &[T],
    normals: &[T],
    discretization: Discretization,
) -> (Vec<[f64; 3]>, Vec<f64>) {
    let c = centres
        .chunks_exact(3)
        .map(|c| [c[0].re(), c[1].re(), c[2].re()])
        .collect();
    let a = normals
        .chunks_exact(3)
        .map(|m| area_of(&[m[0].re(), m[1].re(), m[2].re()], discretization).0)
        .collect();
    (c, a)
}

/// A face set: its clusters and its faces in slot order.
pub(super) struct Set<'a, E> {
    pub clusters: &'a Clusters,
    pub faces: &'a Faces<E>,
}

/// A prepared face set of one precision: its faces and clusters.
pub(super) struct Prepared<E> {
    pub clusters: Clusters,
    pub faces: Faces<E>,
}

impl<E> Prepared<E> {
    pub fn set(&self) -> Set<'_, E> {
        Set {
            clusters: &self.clusters,
            faces: &self.faces,
        }
    }
}

/// Where a pass puts its faces: centres become `(c − origin)/σ`; areas by `discretization`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Frame {
    pub origin: [f64; 3],
    pub inv_sigma: f64,
    pub discretization: Discretization,
}

impl Frame {
    pub fn new(params: &VarifoldParams, origin: [f64; 3]) -> Self {
        Frame {
            origin,
            inv_sigma: params.sigma.recip(),
            discretization: params.discretization,
        }
    }
}

/// Prepares row-major centres and area-normals of any scalar in `E`.
pub(super) fn prepare<T: Scalar, E: Copy + Default>(
    centres: &[T],
    normals: &[T],
    frame: &Frame,
    convert: impl Fn(T) -> E,
) -> Prepared<E> {
    let (c, a) = centres_and_areas(centres, normals, frame.discretization);
    let clusters = Clusters::new(&c, &a);
    let faces = Faces::gather(centres, normals, frame, &clusters.order, convert);
    Prepared { clusters, faces }
}
