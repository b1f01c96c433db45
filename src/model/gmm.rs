//! Gaussian mixtures with full covariances, fitted by expectation–maximisation (thesis §7.4.7:
//! the distribution of the training initial velocities that random bodies are drawn from).
//!
//! The density is `p(x) = Σ_k π_k N(x; μ_k, Σ_k)` with
//! `ln N(x; μ, Σ) = −½ (d ln 2π + ln det Σ + (x − μ)ᵀ Σ⁻¹ (x − μ))`; every log-likelihood is
//! summed by log-sum-exp, `ln Σ_k e^{l_k} = l* + ln Σ_k e^{l_k − l*}` with `l* = max_k l_k`.
//!
//! **Ridge.** Each covariance carries the prior `exp(−½ ε tr Σ_k⁻¹)`, so the M-step is
//! `Σ_k = (W_k + ε I) / N_k` with `W_k = Σ_i r_ik (x_i − μ_k)(x_i − μ_k)ᵀ`, `N_k = Σ_i r_ik`:
//! never singular, even with fewer points than dimensions, and EM stays an ascent method for
//! the penalised log-likelihood `L(θ) − ½ ε Σ_k tr Σ_k⁻¹`, which is what [`GmmFit::objective`]
//! records and what the stopping test uses. `ε = ρ · s̄ · n / K` for the relative ridge `ρ`
//! ([`GmmConfig::ridge`]), the mean coordinate variance `s̄` of the data (1 when the data do not
//! vary), `n` points and `K` components: a component of average weight `n / K` gets `ρ s̄`
//! added to its variances.
//!
//! **Initialisation.** k-means++ seeding from a [`StdRng`] seeded by [`GmmConfig::seed`] (the
//! first centre uniform, each next one drawn with probability `∝ D(x)²`, the squared distance
//! to the nearest chosen centre), then Lloyd iterations, then one M-step from the hard
//! assignment. Everything is sequential, so a seed gives the same mixture bit for bit.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::Error;

/// Lloyd iterations after the k-means++ seeding.
const LLOYD_ITERATIONS: usize = 25;

/// Settings of [`fit_gmm`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GmmConfig {
    /// Number of components `K` (at most the number of points).
    pub components: usize,
    /// EM iterations at most.
    pub max_iterations: usize,
    /// Stop when the penalised log-likelihood changes by at most `tolerance · |value|`.
    pub tolerance: f64,
    /// Relative ridge `ρ > 0` (see the module documentation).
    pub ridge: f64,
    /// Seed of the k-means++ initialisation.
    pub seed: u64,
}

impl Default for GmmConfig {
    fn default() -> Self {
        GmmConfig {
            components: 1,
            max_iterations: 500,
            tolerance: 1e-9,
            ridge: 1e-6,
            seed: 0,
        }
    }
}

/// A Cholesky factor `Σ = L Lᵀ` with `ln det Σ`.
#[derive(Clone, Debug)]
struct Factor {
    lower: DMatrix<f64>,
    log_det: f64,
}

impl Factor {
    fn new(covariance: &DMatrix<f64>) -> Option<Factor> {
        let lower = covariance.clone().cholesky()?.unpack();
        let log_det = 2.0 * lower.diagonal().iter().map(|v| v.ln()).sum::<f64>();
        log_det.is_finite().then_some(Factor { lower, log_det })
    }

    /// `tr Σ⁻¹ = ‖L⁻¹‖²_F`.
    fn trace_inverse(&self) -> f64 {
        let d = self.lower.nrows();
        self.lower
            .solve_lower_triangular(&DMatrix::identity(d, d))
            .map_or(f64::INFINITY, |inv| inv.norm_squared())
    }
}

/// A fitted mixture `Σ_k π_k N(μ_k, Σ_k)`.
#[derive(Clone, Debug)]
pub struct Gmm {
    weights: Vec<f64>,
    means: Vec<DVector<f64>>,
    covariances: Vec<DMatrix<f64>>,
    factors: Vec<Factor>,
}

fn bad(message: String) -> Error {
    Error::BadParameter {
        name: "gaussian mixture".into(),
        message,
    }
}

impl Gmm {
    /// A mixture of the given weights (non-negative, summing to 1 within 1e-9), means and
    /// row-major `d × d` covariances (symmetric positive definite).
    ///
    /// # Errors
    /// [`Error::BadParameter`] for mismatched sizes, bad weights or a covariance without a
    /// Cholesky factor.
    pub fn new(
        weights: Vec<f64>,
        means: Vec<Vec<f64>>,
        covariances: Vec<Vec<f64>>,
    ) -> Result<Gmm, Error> {
        let k = weights.len();
        let d = means.first().map_or(0, Vec::len);
        if k == 0 || d == 0 || means.len() != k || covariances.len() != k {
            return Err(bad(format!(
                "{k} weights, {} means, {} covariances (need K ≥ 1 of each, of dimension ≥ 1)",
                means.len(),
                covariances.len()
            )));
        }
        let sum: f64 = weights.iter().sum();
        if weights.iter().any(|w| w.is_nan() || *w < 0.0) || (sum - 1.0).abs() > 1e-9 {
            return Err(bad(format!("weights {weights:?} (need ≥ 0, summing to 1)")));
        }
        if means.iter().any(|m| m.len() != d) || covariances.iter().any(|c| c.len() != d * d) {
            return Err(bad(format!(
                "every mean needs {d} and every covariance {} values",
                d * d
            )));
        }
        let means: Vec<DVector<f64>> = means.into_iter().map(DVector::from_vec).collect();
        let covariances: Vec<DMatrix<f64>> = covariances
            .iter()
            .map(|c| DMatrix::from_row_slice(d, d, c))
            .collect();
        Gmm::from_parts(weights, means, covariances)
            .ok_or_else(|| bad("a covariance is not positive definite".into()))
    }

    fn from_parts(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
    ) -> Option<Gmm> {
        let factors = covariances.iter().map(Factor::new).collect::<Option<_>>()?;
        Some(Gmm {
            weights,
            means,
            covariances,
            factors,
        })
    }

    /// Dimension `d`.
    pub fn dim(&self) -> usize {
        self.means[0].len()
    }

    /// Number of components `K`.
    pub fn components(&self) -> usize {
        self.weights.len()
    }

    /// `π_k`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `μ_k`.
    pub fn mean(&self, k: usize) -> &[f64] {
        self.means[k].as_slice()
    }

    /// `Σ_k`, row-major `d × d` (symmetric).
    pub fn covariance(&self, k: usize) -> &[f64] {
        self.covariances[k].as_slice()
    }

    /// `ln π_k + ln N(x_i; μ_k, Σ_k)` for every row `x_i` of `x` (`−∞` for `π_k = 0`).
    fn component_log_densities(&self, k: usize, x: &DMatrix<f64>) -> Vec<f64> {
        let (n, d) = x.shape();
        if self.weights[k] == 0.0 {
            return vec![f64::NEG_INFINITY; n];
        }
        let mut centred = x.transpose();
        for mut column in centred.column_iter_mut() {
            column -= &self.means[k];
        }
        let f = &self.factors[k];
        let constant =
            self.weights[k].ln() - 0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + f.log_det);
        match f.lower.solve_lower_triangular(&centred) {
            Some(y) => y
                .column_iter()
                .map(|c| constant - 0.5 * c.norm_squared())
                .collect(),
            None => vec![f64::NEG_INFINITY; n],
        }
    }

    /// Per point `ln p(x_i)` and the responsibilities `r_ik = π_k N_k(x_i) / p(x_i)` (row-major
    /// `n × K`).
    fn expectation(&self, x: &DMatrix<f64>) -> (Vec<f64>, Vec<f64>) {
        let n = x.nrows();
        let kk = self.components();
        let per_component: Vec<Vec<f64>> = (0..kk)
            .map(|k| self.component_log_densities(k, x))
            .collect();
        let mut log_p = vec![0.0; n];
        let mut r = vec![0.0; n * kk];
        for i in 0..n {
            let l: Vec<f64> = per_component.iter().map(|c| c[i]).collect();
            let total = log_sum_exp(&l);
            log_p[i] = total;
            for k in 0..kk {
                r[i * kk + k] = if l[k] == f64::NEG_INFINITY {
                    0.0
                } else {
                    (l[k] - total).exp()
                };
            }
        }
        (log_p, r)
    }

    /// `ln p(x)`.
    ///
    /// # Errors
    /// [`Error::BadParameter`] when `x` does not have `d` entries.
    pub fn log_density(&self, x: &[f64]) -> Result<f64, Error> {
        self.log_likelihood(&[x.to_vec()])
    }

    /// `L = Σ_i ln p(x_i)` over `data`.
    ///
    /// # Errors
    /// [`Error::BadParameter`] when a point does not have `d` entries.
    pub fn log_likelihood(&self, data: &[Vec<f64>]) -> Result<f64, Error> {
        if data.is_empty() {
            return Ok(0.0);
        }
        let x = data_matrix(data, Some(self.dim()))?;
        Ok(self.expectation(&x).0.iter().sum())
    }

    /// A draw `(k, x)`: the component `k` with probability `π_k`, then `x = μ_k + L_k z` with
    /// `z` standard normal (Box–Muller) and `Σ_k = L_k L_kᵀ`.
    pub fn sample<R: Rng>(&self, rng: &mut R) -> (usize, Vec<f64>) {
        let u: f64 = rng.random();
        let mut k = self.components() - 1;
        let mut cumulative = 0.0;
        for (j, w) in self.weights.iter().enumerate() {
            cumulative += w;
            if u < cumulative {
                k = j;
                break;
            }
        }
        let z = DVector::from_vec(standard_normals(rng, self.dim()));
        let x = &self.means[k] + &self.factors[k].lower * z;
        (k, x.iter().copied().collect())
    }

    /// The penalty `½ ε Σ_k tr Σ_k⁻¹` over components of positive weight.
    fn penalty(&self, epsilon: f64) -> f64 {
        0.5 * epsilon
            * self
                .factors
                .iter()
                .zip(&self.weights)
                .filter(|(_, w)| **w > 0.0)
                .map(|(f, _)| f.trace_inverse())
                .sum::<f64>()
    }
}

/// `d` independent standard normal numbers by the Box–Muller transform:
/// `(√(−2 ln u₁) cos 2πu₂, √(−2 ln u₁) sin 2πu₂)` for `u₁ ∈ (0, 1]`, `u₂ ∈ [0, 1)`.
pub fn standard_normals<R: Rng>(rng: &mut R, d: usize) -> Vec<f64> {
    let mut z = Vec::with_capacity(d + 1);
    while z.len() < d {
        let u1 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random();
        let radius = (-2.0 * u1.ln()).sqrt();
        let angle = std::f64::consts::TAU * u2;
        z.push(radius * angle.cos());
        z.push(radius * angle.sin());
    }
    z.truncate(d);
    z
}

/// `ln Σ_k e^{l_k}` with the largest term factored out; `−∞` when every term is `−∞`.
pub fn log_sum_exp(l: &[f64]) -> f64 {
    let top = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY || top.is_nan() {
        return top;
    }
    top + l.iter().map(|v| (v - top).exp()).sum::<f64>().ln()
}

/// The `n × d` matrix of `data`, checking equal, finite dimensions (`d` if given).
fn data_matrix(data: &[Vec<f64>], d: Option<usize>) -> Result<DMatrix<f64>, Error> {
    let d = d.unwrap_or_else(|| data.first().map_or(0, Vec::len));
    if d == 0 {
        return Err(bad("points of dimension 0".into()));
    }
    if let Some(i) = data.iter().position(|x| x.len() != d) {
        return Err(bad(format!(
            "point {i} has {} coordinates, need {d}",
            data[i].len()
        )));
    }
    if let Some(i) = data.iter().position(|x| x.iter().any(|v| !v.is_finite())) {
        return Err(bad(format!("point {i} has a non-finite coordinate")));
    }
    Ok(DMatrix::from_fn(data.len(), d, |i, j| data[i][j]))
}

/// A fitted mixture with its history.
#[derive(Clone, Debug)]
pub struct GmmFit {
    pub gmm: Gmm,
    /// `L(θ_t) = Σ_i ln p(x_i)` before each M-step and at the end.
    pub log_likelihood: Vec<f64>,
    /// The penalised `L(θ_t) − ½ ε Σ_k tr Σ_k⁻¹`, non-decreasing (to rounding).
    pub objective: Vec<f64>,
    /// M-steps after the initial one.
    pub iterations: usize,
    /// Whether the relative change fell to the tolerance before `max_iterations`.
    pub converged: bool,
    /// The absolute ridge `ε` used.
    pub epsilon: f64,
}

/// Fits a `config.components`-component mixture to `data` (rows: points) by EM, see the
/// module documentation.
///
/// # Errors
/// [`Error::BadParameter`] for empty or ragged data, non-finite values, fewer points than
/// components, or invalid settings.
pub fn fit_gmm(data: &[Vec<f64>], config: &GmmConfig) -> Result<GmmFit, Error> {
    let x = data_matrix(data, None)?;
    let (n, d) = x.shape();
    let kk = config.components;
    if kk == 0 || kk > n {
        return Err(bad(format!(
            "{kk} components for {n} points (need 1 ≤ K ≤ n)"
        )));
    }
    if config.max_iterations == 0
        || !(config.tolerance >= 0.0 && config.tolerance.is_finite())
        || !(config.ridge > 0.0 && config.ridge.is_finite())
    {
        return Err(bad(format!(
            "max_iterations {}, tolerance {}, ridge {} (need ≥ 1, ≥ 0, > 0)",
            config.max_iterations, config.tolerance, config.ridge
        )));
    }
    let column_means = x.row_mean();
    let spread = (0..d)
        .map(|j| {
            x.column(j)
                .iter()
                .map(|v| (v - column_means[j]).powi(2))
                .sum::<f64>()
                / n as f64
        })
        .sum::<f64>()
        / d as f64;
    let scale = if spread > 0.0 { spread } else { 1.0 };
    let epsilon = config.ridge * scale * n as f64 / kk as f64;

    let mut rng = StdRng::seed_from_u64(config.seed);
    let labels = kmeans(&x, kk, &mut rng);
    let mut hard = vec![0.0; n * kk];
    for (i, &l) in labels.iter().enumerate() {
        hard[i * kk + l] = 1.0;
    }
    let start = Gmm {
        weights: vec![0.0; kk],
        means: vec![DVector::zeros(d); kk],
        covariances: vec![DMatrix::identity(d, d) * scale; kk],
        factors: Vec::new(),
    };
    let mut gmm = maximisation(&x, &hard, &start, epsilon)?;
    let mut log_likelihood = Vec::new();
    let mut objective = Vec::new();
    let mut iterations = 0;
    let mut converged = false;
    loop {
        let (log_p, r) = gmm.expectation(&x);
        let l: f64 = log_p.iter().sum();
        let value = l - gmm.penalty(epsilon);
        if let Some(&previous) = objective.last() {
            let change: f64 = value - previous;
            if change.abs() <= config.tolerance * value.abs() {
                converged = true;
            }
        }
        log_likelihood.push(l);
        objective.push(value);
        if converged || iterations == config.max_iterations {
            break;
        }
        gmm = maximisation(&x, &r, &gmm, epsilon)?;
        iterations += 1;
    }
    Ok(GmmFit {
        gmm,
        log_likelihood,
        objective,
        iterations,
        converged,
        epsilon,
    })
}

/// The M-step from responsibilities `r` (row-major `n × K`): `N_k = Σ_i r_ik`, `π_k = N_k / n`,
/// `μ_k = Σ_i r_ik x_i / N_k`, `Σ_k = (W_k + ε I) / N_k`. A component with `N_k = 0` keeps the
/// parameters of `previous` with weight 0.
fn maximisation(x: &DMatrix<f64>, r: &[f64], previous: &Gmm, epsilon: f64) -> Result<Gmm, Error> {
    let (n, d) = x.shape();
    let kk = previous.components();
    let mut weights = Vec::with_capacity(kk);
    let mut means = Vec::with_capacity(kk);
    let mut covariances = Vec::with_capacity(kk);
    for k in 0..kk {
        let rk: Vec<f64> = (0..n).map(|i| r[i * kk + k]).collect();
        let nk: f64 = rk.iter().sum();
        if nk.is_nan() || nk <= 0.0 {
            weights.push(0.0);
            means.push(previous.means[k].clone());
            covariances.push(previous.covariances[k].clone());
            continue;
        }
        let mu = x.tr_mul(&DVector::from_column_slice(&rk)) / nk;
        let mut scaled = x.clone();
        for (i, mut row) in scaled.row_iter_mut().enumerate() {
            let s = rk[i].sqrt();
            for (v, m) in row.iter_mut().zip(mu.iter()) {
                *v = s * (*v - m);
            }
        }
        let mut sigma = scaled.tr_mul(&scaled);
        for j in 0..d {
            sigma[(j, j)] += epsilon;
        }
        sigma /= nk;
        let sym = (&sigma + sigma.transpose()) * 0.5;
        weights.push(nk / n as f64);
        means.push(mu);
        covariances.push(sym);
    }
    Gmm::from_parts(weights, means, covariances)
        .ok_or_else(|| bad("a covariance lost positive definiteness".into()))
}

/// k-means++ seeding and Lloyd iterations: the cluster of every row of `x`.
fn kmeans(x: &DMatrix<f64>, k: usize, rng: &mut StdRng) -> Vec<usize> {
    let n = x.nrows();
    let distance2 = |i: usize, c: &DVector<f64>| {
        x.row(i)
            .iter()
            .zip(c.iter())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
    };
    let row = |i: usize| x.row(i).transpose();
    let mut centres = vec![row(rng.random_range(0..n))];
    let mut nearest: Vec<f64> = (0..n).map(|i| distance2(i, &centres[0])).collect();
    while centres.len() < k {
        let total: f64 = nearest.iter().sum();
        let pick = if total > 0.0 {
            let u = rng.random::<f64>() * total;
            let mut cumulative = 0.0;
            let mut chosen = n - 1;
            for (i, d2) in nearest.iter().enumerate() {
                cumulative += d2;
                if u < cumulative {
                    chosen = i;
                    break;
                }
            }
            chosen
        } else {
            rng.random_range(0..n)
        };
        let c = row(pick);
        for (i, d2) in nearest.iter_mut().enumerate() {
            *d2 = d2.min(distance2(i, &c));
        }
        centres.push(c);
    }
    let mut labels = vec![0; n];
    for _ in 0..LLOYD_ITERATIONS {
        let mut changed = false;
        for (i, label) in labels.iter_mut().enumerate() {
            let mut best = (f64::INFINITY, 0);
            for (j, c) in centres.iter().enumerate() {
                let d2 = distance2(i, c);
                if d2 < best.0 {
                    best = (d2, j);
                }
            }
            changed |= *label != best.1;
            *label = best.1;
        }
        for (j, c) in centres.iter_mut().enumerate() {
            let members: Vec<usize> = (0..n).filter(|&i| labels[i] == j).collect();
            if !members.is_empty() {
                let sum = members
                    .iter()
                    .fold(DVector::zeros(x.ncols()), |acc, &i| acc + row(i));
                *c = sum / members.len() as f64;
            }
        }
        if !changed {
            break;
        }
    }
    labels
}
