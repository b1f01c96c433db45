//! Descriptor curves of sequences (thesis §4.3.5, §4.4.5): temporal filtering and dynamic time
//! warping. A curve is a list of frames' descriptor vectors (all of one length).
//!
//! * **Filtering** with window `2K + 1`: `x̃_t = mean(x_s : |s − t| ≤ K, 0 ≤ s < T)` (the window
//!   is cut at the ends).
//! * **DTW** with the Euclidean local cost `c(i, j) = |x_i − y_j|`:
//!   `D(i, j) = c(i, j) + min(D(i−1, j), D(i, j−1), D(i−1, j−1))`, `D(0, 0) = c(0, 0)`; the
//!   distance is `D(T−1, T′−1)`, the cost of the cheapest monotone alignment of both curves
//!   end to end. For single frames it is the Euclidean distance.

/// The curve averaged over a centred window of `2k + 1` frames.
pub fn filter(curve: &[Vec<f64>], k: usize) -> Vec<Vec<f64>> {
    let t = curve.len();
    (0..t)
        .map(|s| {
            let window = &curve[s.saturating_sub(k)..(s + k + 1).min(t)];
            let mut mean = vec![0.0; window[0].len()];
            for x in window {
                for (m, v) in mean.iter_mut().zip(x) {
                    *m += v / window.len() as f64;
                }
            }
            mean
        })
        .collect()
}

/// The Euclidean distance of two descriptor vectors.
pub fn euclidean(x: &[f64], y: &[f64]) -> f64 {
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt()
}

/// The DTW distance of two non-empty curves (0 for an empty one).
pub fn dtw(x: &[Vec<f64>], y: &[Vec<f64>]) -> f64 {
    if x.is_empty() || y.is_empty() {
        return 0.0;
    }
    let m = y.len();
    let mut previous = vec![f64::INFINITY; m];
    let mut current = vec![0.0; m];
    for (i, xi) in x.iter().enumerate() {
        for (j, yj) in y.iter().enumerate() {
            let best = match (i, j) {
                (0, 0) => 0.0,
                (0, _) => current[j - 1],
                (_, 0) => previous[0],
                _ => previous[j].min(current[j - 1]).min(previous[j - 1]),
            };
            current[j] = euclidean(xi, yj) + best;
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[m - 1]
}
