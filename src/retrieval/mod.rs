//! Shape, pose and motion retrieval (thesis chapters 4, 5 and 6): a distance matrix over the
//! rows of a manifest, and its nearest-neighbour / first-tier / second-tier scores.
//!
//! * [`manifest`]: the CSV of meshes or frame folders and their labels;
//! * [`convex`], [`harmonics`], [`sequences`]: chapter 4, convex-hull descriptors (breadth and
//!   weighted area on a direction grid, their spherical-harmonic spectra), temporal filtering and
//!   dynamic time warping of descriptor curves;
//! * [`gram_hankel`]: chapter 5, Gram–Hankel matrices of the varifold Gram matrix of a motion;
//! * [`elastic`]: chapter 6, the aligned closed-form elastic distance, and the SRNF and varifold
//!   baselines;
//! * [`scores`], [`mds`], [`pictures`], [`output`]: the scores of §4.4.1, classical MDS, the PNG
//!   pictures and the files of a run.
//!
//! Every method turns each item into a feature (in parallel, one progress tick each) and then
//! forms the `n(n−1)/2` pair distances (in parallel, one tick each); results do not depend on
//! the thread count.

pub mod convex;
pub mod elastic;
pub mod gram_hankel;
pub mod harmonics;
pub mod manifest;
pub mod mds;
pub mod output;
pub mod pictures;
pub mod scores;
pub mod sequences;

use std::path::PathBuf;

use rayon::prelude::*;

use crate::error::Error;
use crate::mesh::Mesh;

pub use convex::{ConvexParams, Descriptor};
pub use elastic::ThesisWeights;
pub use gram_hankel::GramHankelParams;

/// One row of a manifest, loaded: a mesh (one frame) or a sequence of frames.
#[derive(Debug, Clone)]
pub struct Item {
    /// The mesh file or the frame folder.
    pub path: PathBuf,
    /// The manifest line of the row (1-based, the header is line 1).
    pub line: usize,
    /// The frames in time order; one for a mesh file.
    pub frames: Vec<Mesh>,
    /// Whether the row named a folder of frames.
    pub sequence: bool,
}

/// A symmetric `n × n` matrix with a zero diagonal, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    n: usize,
    values: Vec<f64>,
}

impl DistanceMatrix {
    /// The matrix from its row-major values; `Err` unless it is `n × n`, finite, symmetric,
    /// non-negative, with a zero diagonal.
    pub fn new(n: usize, values: Vec<f64>) -> Result<Self, Error> {
        let bad = |message: String| Error::BadParameter {
            name: "distance matrix".to_string(),
            message,
        };
        if values.len() != n * n {
            return Err(bad(format!("{} values for {n} × {n}", values.len())));
        }
        for i in 0..n {
            for j in 0..n {
                let (d, e) = (values[i * n + j], values[j * n + i]);
                if !(d.is_finite() && d >= 0.0 && d == e && (i != j || d == 0.0)) {
                    return Err(bad(format!(
                        "entry ({i}, {j}) = {d} (needs finite, ≥ 0, symmetric, 0 on the diagonal)"
                    )));
                }
            }
        }
        Ok(DistanceMatrix { n, values })
    }

    pub fn n(&self) -> usize {
        self.n
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.values[i * self.n + j]
    }

    /// The row-major values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// The retrieval methods, each with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// Chapter 6: the closed-form elastic distance after Kabsch alignment.
    Elastic(ThesisWeights),
    /// Chapter 6 baseline: the SRNF L² distance after Kabsch alignment.
    Srnf,
    /// Chapter 6 baseline: the varifold distance `√D`.
    Varifold(crate::energy::varifold::VarifoldParams),
    /// Chapter 5: Gram–Hankel matrices of motions.
    GramHankel(GramHankelParams),
    /// Chapter 4: convex-hull descriptors, compared by DTW of their (filtered) curves.
    Convex(ConvexParams),
}

/// Progress ticks of [`distance_matrix`] for `n` items: one per item and one per pair.
pub fn work_units(n: usize) -> u64 {
    (n + n * n.saturating_sub(1) / 2) as u64
}

/// The distance matrix of `items` under `method`; `tick` is called [`work_units`] times.
pub fn distance_matrix(
    items: &[Item],
    method: &Method,
    tick: &(dyn Fn() + Sync),
) -> Result<DistanceMatrix, Error> {
    match method {
        Method::Elastic(weights) => elastic::elastic_distances(items, weights, tick),
        Method::Srnf => elastic::srnf_distances(items, tick),
        Method::Varifold(params) => elastic::varifold_distances(items, params, tick),
        Method::GramHankel(params) => {
            let features = gram_hankel::features(items, params, tick)?;
            gram_hankel::distances(&features, tick)
        }
        Method::Convex(params) => {
            let curves = per_item(items, tick, |item| convex::curve(item, params))?;
            pairwise(curves.len(), tick, |i, j| {
                Ok(sequences::dtw(&curves[i], &curves[j]))
            })
        }
    }
}

/// `feature(item)` for every item, in parallel and in order, one tick each.
pub(crate) fn per_item<T: Send>(
    items: &[Item],
    tick: &(dyn Fn() + Sync),
    feature: impl Fn(&Item) -> Result<T, Error> + Sync,
) -> Result<Vec<T>, Error> {
    items
        .par_iter()
        .map(|item| {
            let value = feature(item);
            tick();
            value
        })
        .collect()
}

/// The distance matrix with entries `distance(i, j)` for `i < j`, mirrored, computed in
/// parallel over the pairs, one tick each.
pub(crate) fn pairwise(
    n: usize,
    tick: &(dyn Fn() + Sync),
    distance: impl Fn(usize, usize) -> Result<f64, Error> + Sync,
) -> Result<DistanceMatrix, Error> {
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .collect();
    let upper = pairs
        .par_iter()
        .map(|&(i, j)| {
            let d = distance(i, j);
            tick();
            d
        })
        .collect::<Result<Vec<f64>, Error>>()?;
    let mut values = vec![0.0; n * n];
    for (&(i, j), &d) in pairs.iter().zip(&upper) {
        values[i * n + j] = d;
        values[j * n + i] = d;
    }
    DistanceMatrix::new(n, values)
}
