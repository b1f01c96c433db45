//! Classical (Torgerson) multidimensional scaling of a distance matrix.
//!
//! `B = −½ J D⁽²⁾ J` with `D⁽²⁾` the squared distances and `J = I − 11ᵀ/n`; the coordinates
//! along axis `k` are `√max(λ_k, 0) v_k` for the `k`-th largest eigenpair `(λ_k, v_k)` of `B`
//! (the unit of the distances). Each eigenvector's sign is fixed so that its entry of largest
//! magnitude is positive, which makes the embedding deterministic.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::retrieval::DistanceMatrix;

/// The `dims`-dimensional classical MDS embedding, one row per item (`dims ≤ n`).
pub fn classical_mds(distances: &DistanceMatrix, dims: usize) -> Vec<Vec<f64>> {
    let n = distances.n();
    let d2 = DMatrix::from_fn(n, n, |i, j| distances.get(i, j).powi(2));
    let row_means: Vec<f64> = (0..n).map(|i| d2.row(i).mean()).collect();
    let total = d2.mean();
    let b = DMatrix::from_fn(n, n, |i, j| {
        -0.5 * (d2[(i, j)] - row_means[i] - row_means[j] + total)
    });
    let eigen = SymmetricEigen::new(b);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let axes: Vec<Vec<f64>> = order
        .iter()
        .take(dims)
        .map(|&k| {
            let v = eigen.eigenvectors.column(k);
            let peak = v
                .iter()
                .copied()
                .fold(0.0f64, |p, x| if x.abs() > p.abs() { x } else { p });
            let scale = eigen.eigenvalues[k].max(0.0).sqrt() * peak.signum();
            v.iter().map(|x| x * scale).collect()
        })
        .collect();
    (0..n)
        .map(|i| axes.iter().map(|a| a[i]).collect())
        .collect()
}
