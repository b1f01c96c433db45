//! Real orthonormal spherical harmonics on a product quadrature grid of the unit sphere, and
//! the degree spectra of functions sampled on it (thesis §4.3.3–4.3.4).
//!
//! **Basis.** With `x = cos θ` and the associated Legendre functions `P_l^m` (no Condon–Shortley
//! phase), `N_lm = √((2l+1)/(4π) · (l−m)!/(l+m)!)`:
//! `Y_l0 = N_l0 P_l(x)`, `Y_lm = √2 N_lm P_l^m(x) cos mφ`, `Y_l,−m = √2 N_lm P_l^m(x) sin mφ`
//! (`0 < m ≤ l`), so `∫_{S²} Y_lm Y_l′m′ = δ_ll′ δ_mm′`.
//!
//! **Grid.** `n_θ` Gauss–Legendre nodes in `x` times `n_φ` equispaced azimuths
//! `φ_j = 2πj/n_φ`, weights `w_i · 2π/n_φ` (sum `4π`). It integrates products of degree
//! `< 2n_θ` in `x` and of trigonometric degree `< n_φ` exactly, so the basis is orthonormal on
//! it to rounding for `2L < min(2n_θ, n_φ)`. The thesis grid is `32 × 32 = 1,024` nodes, `L = 7`.
//! The grid is symmetric under `u ↦ −u` (nodes `x ↔ −x`, `φ ↔ φ + π` for even `n_φ`).
//!
//! **Spectra.** For `f = Σ c_lm Y_lm`, `c_lm = Σ_nodes w f Y_lm`; the degree-`l` energy is
//! `‖f_l‖² = Σ_m c_lm²` and the cross term of `f`, `g` is `⟨f_l, g_l⟩ = Σ_m c_lm d_lm`; both are
//! invariant under rotations of `f` and `g` together.

use std::f64::consts::PI;
use std::sync::OnceLock;

use crate::mesh::vec3::Vec3;

/// Nodes per side of the thesis grid and its highest degree.
pub const GRID_SIDE: usize = 32;
pub const MAX_DEGREE: usize = 7;

/// A product quadrature grid with the real spherical harmonics up to a degree on its nodes.
#[derive(Debug, Clone)]
pub struct SphereGrid {
    /// Unit directions, row `i` (polar) major, azimuth minor.
    pub directions: Vec<Vec3>,
    /// Quadrature weights (sum `4π`).
    pub weights: Vec<f64>,
    n_theta: usize,
    n_phi: usize,
    degree: usize,
    /// `Y_k` at every node, `k = l² + l + m`, node-major.
    basis: Vec<f64>,
}

/// Gauss–Legendre nodes and weights on `[−1, 1]` (Newton on `P_n`, to rounding).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let legendre = |x: f64| {
        let (mut p0, mut p1) = (1.0, x);
        for k in 2..=n {
            let k = k as f64;
            (p0, p1) = (p1, ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k);
        }
        let derivative = n as f64 * (x * p1 - p0) / (x * x - 1.0);
        (p1, derivative)
    };
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(x);
                let step = p / dp;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre(x);
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .unzip()
}

/// `N_lm P_l^m(x)` for `0 ≤ m ≤ l ≤ degree`, at index `l(l+1)/2 + m`.
fn normalised_legendre(x: f64, degree: usize) -> Vec<f64> {
    let s = (1.0 - x * x).max(0.0).sqrt();
    let mut p = vec![0.0; (degree + 1) * (degree + 2) / 2];
    let at = |l: usize, m: usize| l * (l + 1) / 2 + m;
    for m in 0..=degree {
        // P_m^m = (2m − 1)!! s^m
        let pmm: f64 = (1..=m).map(|k| (2 * k - 1) as f64 * s).product();
        p[at(m, m)] = pmm;
        if m < degree {
            p[at(m + 1, m)] = x * (2 * m + 1) as f64 * pmm;
        }
        for l in m + 2..=degree {
            p[at(l, m)] = ((2 * l - 1) as f64 * x * p[at(l - 1, m)]
                - (l + m - 1) as f64 * p[at(l - 2, m)])
                / (l - m) as f64;
        }
    }
    for l in 0..=degree {
        for m in 0..=l {
            let ratio: f64 = ((l - m + 1)..=(l + m)).map(|k| 1.0 / k as f64).product();
            p[at(l, m)] *= ((2 * l + 1) as f64 / (4.0 * PI) * ratio).sqrt();
        }
    }
    p
}

impl SphereGrid {
    /// The `n_theta × n_phi` grid with the harmonics up to `degree`.
    pub fn new(n_theta: usize, n_phi: usize, degree: usize) -> Self {
        let (xs, ws) = gauss_legendre(n_theta);
        let count = (degree + 1) * (degree + 1);
        let (mut directions, mut weights, mut basis) = (Vec::new(), Vec::new(), Vec::new());
        for (&x, &w) in xs.iter().zip(&ws) {
            let legendre = normalised_legendre(x, degree);
            let s = (1.0 - x * x).max(0.0).sqrt();
            for j in 0..n_phi {
                let phi = 2.0 * PI * j as f64 / n_phi as f64;
                directions.push([s * phi.cos(), s * phi.sin(), x]);
                weights.push(w * 2.0 * PI / n_phi as f64);
                let mut row = vec![0.0; count];
                for l in 0..=degree {
                    let plm = |m: usize| legendre[l * (l + 1) / 2 + m];
                    row[l * l + l] = plm(0);
                    for m in 1..=l {
                        let (sin, cos) = (m as f64 * phi).sin_cos();
                        row[l * l + l + m] = std::f64::consts::SQRT_2 * plm(m) * cos;
                        row[l * l + l - m] = std::f64::consts::SQRT_2 * plm(m) * sin;
                    }
                }
                basis.extend(row);
            }
        }
        SphereGrid {
            directions,
            weights,
            n_theta,
            n_phi,
            degree,
            basis,
        }
    }

    /// The thesis grid (`32 × 32`, `L = 7`), built once.
    pub fn thesis() -> &'static SphereGrid {
        static GRID: OnceLock<SphereGrid> = OnceLock::new();
        GRID.get_or_init(|| SphereGrid::new(GRID_SIDE, GRID_SIDE, MAX_DEGREE))
    }

    /// The node of `−u` for the node of `u` (`n_φ` even).
    pub fn antipode(&self, node: usize) -> usize {
        let (i, j) = (node / self.n_phi, node % self.n_phi);
        (self.n_theta - 1 - i) * self.n_phi + (j + self.n_phi / 2) % self.n_phi
    }

    /// The values at all nodes of an even function (`f(−u) = f(u)`) from `f` evaluated on the
    /// nodes of the upper half (`x > 0`, the first `⌊n_θ/2⌋` polar rows are `x > 0` since the
    /// Gauss–Legendre nodes decrease), for even `n_θ` and `n_φ`.
    pub fn even_values(&self, f: impl Fn(&[Vec3]) -> Vec<f64>) -> Vec<f64> {
        let half = self.n_theta / 2 * self.n_phi;
        let upper = f(&self.directions[..half]);
        (0..self.directions.len())
            .map(|node| {
                if node < half {
                    upper[node]
                } else {
                    upper[self.antipode(node)]
                }
            })
            .collect()
    }

    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Number of harmonics, `(L + 1)²`.
    pub fn n_harmonics(&self) -> usize {
        (self.degree + 1) * (self.degree + 1)
    }

    /// `Y_k` at node `node`, `k = l² + l + m`.
    pub fn harmonic(&self, node: usize, k: usize) -> f64 {
        self.basis[node * self.n_harmonics() + k]
    }

    /// The coefficients `c_k = Σ_nodes w f Y_k` of the values `f` at the nodes.
    pub fn coefficients(&self, values: &[f64]) -> Vec<f64> {
        let count = self.n_harmonics();
        let mut c = vec![0.0; count];
        for (node, (&f, &w)) in values.iter().zip(&self.weights).enumerate() {
            let row = &self.basis[node * count..(node + 1) * count];
            for (ck, yk) in c.iter_mut().zip(row) {
                *ck += w * f * yk;
            }
        }
        c
    }

    /// `⟨f_l, g_l⟩ = Σ_m c_lm d_lm` for `l = 0..=L` (the energy `‖f_l‖²` for `c = d`).
    pub fn cross_spectrum(&self, c: &[f64], d: &[f64]) -> Vec<f64> {
        (0..=self.degree)
            .map(|l| (l * l..(l + 1) * (l + 1)).map(|k| c[k] * d[k]).sum())
            .collect()
    }
}
