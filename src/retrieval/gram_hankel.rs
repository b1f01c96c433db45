//! Chapter 5: motions compared by the Gram–Hankel matrices of their varifold Gram matrices
//! (thesis eq. 5.1, §5.3, Def 5.3.1).
//!
//! For frames `S_0 … S_{T−1}` of a motion:
//!
//! * `J_ab = ⟨S_a, S_b⟩`, the varifold inner product with the Gaussian kernel
//!   `exp(−|x−y|²/σ²)` and an orientation kernel: `current` `u`, `absolute` `|u|` or `oriented`
//!   `exp(2(u − 1)/σ_o²)`, `σ_o = 0.5` (eq. 5.1; unit⁴ for areas in unit²);
//! * centroid normalisation: each frame is translated so that its area-weighted centroid is at
//!   the origin; inner-product normalisation: `J_ab ← J_ab / √(J_aa J_bb)` (each frame of unit
//!   norm; dimensionless); both on by default (§5.3);
//! * the `r × r` Gram–Hankel matrix `G_ij = Σ_{k=0}^{T−r} J_{i+k, j+k}` (`i, j < r`, 0-based
//!   frames: `G = H Hᵀ` for the block-Hankel matrix `H` of `r` rows and `T − r + 1` columns),
//!   then `G ← G / ‖G‖_F` (Def 5.3.1);
//! * the distance `‖G − G′‖_F`, or the log-Euclidean `‖log(G + εI) − log(G′ + εI)‖_F`
//!   (`lerm`, `ε = 10⁻⁶`).
//!
//! Only the band `|a − b| < r` of `J` is formed. `G` is invariant to a time shift of a periodic
//! motion over whole periods and, through the Frobenius normalisation, to the number of periods.
//!
//! Against the published code of the ECCV 2022 paper (Pierson, Daoudi, Arguillère): the same
//! centroid and inner-product normalisations, Frobenius normalisation and distance; its Hankel
//! sum has `T − r` terms (the last frame unused) where `G = H Hᵀ` here has `T − r + 1`; its
//! oriented kernel is `exp(u/0.5) ∝ exp(2(u − 1))`, i.e. `σ_o = 1` in the parametrisation above;
//! it chooses σ and r per data set by the best test score over a grid (`σ ∈ 10^[−3, 1]`,
//! `r ≤ 50…140` for sequences of hundreds of frames).
//!
//! The frames are prepared once ([`VarifoldSurfaces`]: faces, clusters of the truncation), then
//! each entry of the band is one pair loop of the varifold module's fused kernels, the pairs of
//! the band in parallel.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

use rayon::prelude::*;

use crate::energy::varifold::{OrientationKernel, VarifoldParams, VarifoldSurfaces};
use crate::error::Error;
use crate::mesh::Mesh;
use crate::mesh::align::{Centring, centred};
use crate::retrieval::scores::{ClassScores, Scores};
use crate::retrieval::sequences::euclidean;
use crate::retrieval::{DistanceMatrix, Item, pairwise, per_item};

/// Regularisation `ε` of the log-Euclidean distance (dimensionless, `G` has unit norm).
pub const LERM_EPSILON: f64 = 1e-6;

/// How two Gram–Hankel matrices are compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum GramDistance {
    /// `‖G − G′‖_F`.
    Frobenius,
    /// `‖log(G + εI) − log(G′ + εI)‖_F`.
    Lerm,
}

/// Parameters of the Gram–Hankel method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GramHankelParams {
    /// The varifold of `J` (σ in the meshes' unit, orientation kernel).
    pub varifold: VarifoldParams,
    /// Rows `r ≥ 1` of the Hankel matrix (`G` is `r × r`).
    pub rank: usize,
    /// Translate each frame's area-weighted centroid to the origin.
    pub centre: bool,
    /// Normalise `J` to unit diagonal.
    pub normalise: bool,
    pub distance: GramDistance,
}

impl GramHankelParams {
    /// The thesis' oriented kernel `σ_o = 0.5` at scale `sigma`, centred and normalised,
    /// Frobenius distance.
    pub fn new(sigma: f64, rank: usize) -> Self {
        GramHankelParams {
            varifold: VarifoldParams {
                orientation: OrientationKernel::Oriented { sigma_n: 0.5 },
                ..VarifoldParams::new(sigma)
            },
            rank,
            centre: true,
            normalise: true,
            distance: GramDistance::Frobenius,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        self.varifold.validate()?;
        if self.rank == 0 {
            return Err(Error::BadParameter {
                name: "rank".to_string(),
                message: "must be at least 1".to_string(),
            });
        }
        Ok(())
    }
}

/// The band `|a − b| < width` of the Gram matrix `J` of `frames` (row-major `T × T`, zero
/// outside the band), centred and normalised as `params` says: the frames prepared once, then
/// one [`VarifoldSurfaces::inner_product`] per pair, the pairs in parallel (the values do not
/// depend on the thread count).
pub fn gram_band(
    frames: &[Mesh],
    params: &GramHankelParams,
    width: usize,
) -> Result<Vec<f64>, Error> {
    let t = frames.len();
    let moved: Vec<Mesh> = if params.centre {
        frames
            .iter()
            .map(|f| centred(f, Centring::AreaWeighted).0)
            .collect()
    } else {
        frames.to_vec()
    };
    let pairs: Vec<(usize, usize)> = (0..t)
        .flat_map(|a| (a..t.min(a + width)).map(move |b| (a, b)))
        .collect();
    let surfaces = VarifoldSurfaces::new(&moved, params.varifold)?;
    let values: Vec<f64> = pairs
        .par_iter()
        .map(|&(a, b)| surfaces.inner_product(a, b))
        .collect();
    let mut j = vec![0.0; t * t];
    for (&(a, b), &value) in pairs.iter().zip(&values) {
        j[a * t + b] = value;
        j[b * t + a] = value;
    }
    if params.normalise {
        normalise(&mut j, t);
    }
    Ok(j)
}

/// `J_ab ← J_ab / √(J_aa J_bb)`.
fn normalise(j: &mut [f64], t: usize) {
    let diagonal: Vec<f64> = (0..t).map(|a| j[a * t + a]).collect();
    for a in 0..t {
        for b in 0..t {
            j[a * t + b] /= (diagonal[a] * diagonal[b]).sqrt();
        }
    }
}

/// `G_ij = Σ_{k=0}^{T−r} J_{i+k, j+k}` (`r × r`, row-major) of a `T × T` Gram matrix
/// (`T ≥ r`), divided by its Frobenius norm.
pub fn gram_hankel(j: &[f64], t: usize, r: usize) -> Vec<f64> {
    let mut g = vec![0.0; r * r];
    for i in 0..r {
        for l in 0..r {
            g[i * r + l] = (0..=t - r).map(|k| j[(i + k) * t + l + k]).sum();
        }
    }
    let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
    g.iter().map(|x| x / norm).collect()
}

/// `log(G + εI)` of a symmetric `r × r` matrix (row-major).
fn matrix_log(g: &[f64], r: usize) -> Vec<f64> {
    let eigen = SymmetricEigen::new(
        DMatrix::from_row_slice(r, r, g) + DMatrix::identity(r, r) * LERM_EPSILON,
    );
    let logs = eigen.eigenvalues.map(|l| l.max(LERM_EPSILON).ln());
    let m = &eigen.eigenvectors * DMatrix::from_diagonal(&logs) * eigen.eigenvectors.transpose();
    (0..r * r).map(|k| m[(k / r, k % r)]).collect()
}

/// The frame count of `item`, `Err` unless it is at least `r`.
fn frame_count(item: &Item, r: usize) -> Result<usize, Error> {
    let t = item.frames.len();
    if t < r {
        return Err(Error::BadParameter {
            name: "rank".to_string(),
            message: format!(
                "{} (manifest line {}) has {t} frame(s); rank {r} needs at least {r}",
                item.path.display(),
                item.line
            ),
        });
    }
    Ok(t)
}

/// The compared feature of each item: `G`, or `log(G + εI)` for `lerm` (`r × r`).
pub fn features(
    items: &[Item],
    params: &GramHankelParams,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<f64>>, Error> {
    params.validate()?;
    per_item(items, tick, |item| {
        let t = frame_count(item, params.rank)?;
        let g = gram_hankel(
            &gram_band(&item.frames, params, params.rank)?,
            t,
            params.rank,
        );
        Ok(feature(g, params))
    })
}

fn feature(g: Vec<f64>, params: &GramHankelParams) -> Vec<f64> {
    match params.distance {
        GramDistance::Frobenius => g,
        GramDistance::Lerm => matrix_log(&g, params.rank),
    }
}

/// The Frobenius distances of the features (`‖G − G′‖_F`, or the log-Euclidean distance of
/// `lerm` features).
pub fn distances(features: &[Vec<f64>], tick: &(dyn Fn() + Sync)) -> Result<DistanceMatrix, Error> {
    pairwise(features.len(), tick, |a, b| {
        Ok(euclidean(&features[a], &features[b]))
    })
}

/// One point of a [`sweep`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SweepPoint {
    pub sigma: f64,
    pub rank: usize,
    #[serde(flatten)]
    pub scores: ClassScores,
}

/// The scores for every `(σ, r)` of `sigmas × ranks` (other parameters from `params`): `J` is
/// formed once per `σ` for the largest rank. `tick` is called once per item and `σ`.
pub fn sweep(
    items: &[Item],
    labels: &[String],
    params: &GramHankelParams,
    sigmas: &[f64],
    ranks: &[usize],
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, Error> {
    let widest = ranks.iter().copied().max().unwrap_or(1);
    let mut points = Vec::new();
    for &sigma in sigmas {
        let at = GramHankelParams {
            varifold: VarifoldParams {
                sigma,
                ..params.varifold
            },
            rank: widest,
            ..*params
        };
        at.validate()?;
        let bands = per_item(items, tick, |item| {
            let t = frame_count(item, widest)?;
            Ok((t, gram_band(&item.frames, &at, widest)?))
        })?;
        for &rank in ranks {
            let at = GramHankelParams { rank, ..at };
            at.validate()?;
            let features: Vec<Vec<f64>> = bands
                .iter()
                .map(|(t, j)| feature(gram_hankel(j, *t, rank), &at))
                .collect();
            let d = distances(&features, &|| ())?;
            points.push(SweepPoint {
                sigma,
                rank,
                scores: Scores::new(&d, labels)?.overall,
            });
        }
    }
    Ok(points)
}
