//! Chapter 4: convex-hull descriptors of a mesh `M` (thesis §4.3, §4.4).
//!
//! * breadth (Def 4.3.1) `b(M; u) = max_v u·x_v − min_v u·x_v` (unit; the breadth of the convex
//!   hull in direction `u`);
//! * weighted area (Def 4.3.4) `𝒜(M; u) = Σ_f |u·n_f| a_f = Σ_f |u·N_f|` (unit²; for a closed
//!   convex surface twice the area of its projection on `u^⊥`);
//! * q-breadth (Def 4.4.1) `b_q(M; u) = Q_q(u·x_v) − Q_{1−q}(u·x_v)` with `Q_q` the `q`-quantile
//!   of the vertices' projections (nearest rank), `q = 0.75`: a breadth robust to noise.
//!
//! All three are even in `u`. Descriptors (§4.3.5):
//!
//! * `areas`, `breadths`, `areas-breadths`: the values on the `n × n` direction grid of the
//!   upper hemisphere, `θ_i = (i + ½) π/(2n)`, `φ_j = 2πj/n`, `n = 8` (64 values each;
//!   concatenated for `areas-breadths`); not rotation-invariant;
//! * spectra on [`SphereGrid::thesis`] (1,024 nodes, `L = 7`): `α_l = ‖𝒜_l‖²`, `β_l = ‖b_l‖²`,
//!   `γ_l = ⟨𝒜_l, b_l⟩`, scale-normalised as `φ(α_l/α_0)` with `φ(x) = −sgn(x)/ln|x|` (`φ(0) = 0`,
//!   `|x|` capped below 1), for the even degrees `l = 2, 4, 6` (odd degrees of an even function
//!   vanish): `area-spectrum` (α), `breadth-spectrum` (β), `shape-invariant` (α, β, γ: E₇ˢ),
//!   `q-breadth` (β of `b_q`), `q-shape` (α, β, γ with `b_q`). Rotation- and scale-invariant.
//!
//! A sequence gives one descriptor per frame, filtered over `2K + 1` frames
//! ([`crate::retrieval::sequences`]) and compared by DTW; a mesh is a one-frame curve.

use std::f64::consts::PI;

use serde::Serialize;

use crate::error::Error;
use crate::mesh::Mesh;
use crate::mesh::vec3::Vec3;
use crate::retrieval::Item;
use crate::retrieval::harmonics::SphereGrid;
use crate::retrieval::sequences::filter;

/// Side `n` of the `n × n` hemisphere grid of the direct descriptors.
pub const DIRECTION_GRID: usize = 8;
/// Quantile of the q-breadth.
pub const QUANTILE: f64 = 0.75;
/// Largest `|x|` fed to `φ(x) = −sgn(x)/ln|x|`.
const MAX_RATIO: f64 = 1.0 - 1e-12;

/// The chapter 4 descriptors (their serde and clap names are the `--method` names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Descriptor {
    Areas,
    Breadths,
    AreasBreadths,
    AreaSpectrum,
    BreadthSpectrum,
    ShapeInvariant,
    QBreadth,
    QShape,
}

/// A descriptor and the half-width `K` of its temporal filter (0: none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvexParams {
    pub descriptor: Descriptor,
    pub window: usize,
}

/// Vertex projections and area normals of a mesh in struct-of-arrays form.
struct Projector {
    vertices: [Vec<f64>; 3],
    normals: [Vec<f64>; 3],
}

impl Projector {
    fn new(mesh: &Mesh) -> Self {
        let split = |points: &[Vec3]| [0, 1, 2].map(|k| points.iter().map(|p| p[k]).collect());
        Projector {
            vertices: split(&mesh.vertices),
            normals: split(&mesh.face_area_normals()),
        }
    }

    /// `u·x_v` for every vertex, into `out`.
    fn project(&self, u: Vec3, out: &mut Vec<f64>) {
        let [x, y, z] = &self.vertices;
        out.clear();
        out.extend((0..x.len()).map(|v| u[0] * x[v] + u[1] * y[v] + u[2] * z[v]));
    }

    fn breadth(&self, u: Vec3, scratch: &mut Vec<f64>) -> f64 {
        self.project(u, scratch);
        let (lo, hi) = scratch
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        hi - lo
    }

    fn quantile_breadth(&self, u: Vec3, q: f64, scratch: &mut Vec<f64>) -> f64 {
        self.project(u, scratch);
        let rank = |q: f64| (q * (scratch.len() - 1) as f64).round() as usize;
        let (hi, lo) = (rank(q), rank(1.0 - q));
        let upper = *scratch.select_nth_unstable_by(hi, f64::total_cmp).1;
        let lower = *scratch.select_nth_unstable_by(lo, f64::total_cmp).1;
        upper - lower
    }

    fn weighted_area(&self, u: Vec3) -> f64 {
        let [x, y, z] = &self.normals;
        (0..x.len())
            .map(|f| (u[0] * x[f] + u[1] * y[f] + u[2] * z[f]).abs())
            .sum()
    }
}

/// `b(M; u)` for each direction (unit).
pub fn breadths(mesh: &Mesh, directions: &[Vec3]) -> Vec<f64> {
    let (p, mut scratch) = (Projector::new(mesh), Vec::new());
    directions
        .iter()
        .map(|&u| p.breadth(u, &mut scratch))
        .collect()
}

/// `b_q(M; u)` for each direction (unit), `q ∈ [½, 1]`.
pub fn quantile_breadths(mesh: &Mesh, directions: &[Vec3], q: f64) -> Vec<f64> {
    let (p, mut scratch) = (Projector::new(mesh), Vec::new());
    directions
        .iter()
        .map(|&u| p.quantile_breadth(u, q, &mut scratch))
        .collect()
}

/// `𝒜(M; u)` for each direction (unit²).
pub fn weighted_areas(mesh: &Mesh, directions: &[Vec3]) -> Vec<f64> {
    let p = Projector::new(mesh);
    directions.iter().map(|&u| p.weighted_area(u)).collect()
}

/// The `n × n` upper-hemisphere grid, `θ_i = (i + ½) π/(2n)`, `φ_j = 2πj/n`.
pub fn hemisphere_grid(n: usize) -> Vec<Vec3> {
    (0..n)
        .flat_map(|i| {
            let theta = (i as f64 + 0.5) * PI / (2 * n) as f64;
            (0..n).map(move |j| {
                let phi = 2.0 * PI * j as f64 / n as f64;
                [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ]
            })
        })
        .collect()
}

/// `φ(x) = −sgn(x)/ln|x|`, `φ(0) = 0`, `|x|` capped at `1 − 10⁻¹²`.
pub fn log_scale(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        -x.signum() / x.abs().min(MAX_RATIO).ln()
    }
}

/// `φ(s_l / s_0)` for the even degrees `2 ≤ l ≤ L` of a degree spectrum `s`.
fn normalised(spectrum: &[f64]) -> impl Iterator<Item = f64> + '_ {
    (2..spectrum.len())
        .step_by(2)
        .map(|l| log_scale(spectrum[l] / spectrum[0]))
}

/// The spectral descriptor of an area and/or a breadth function on the grid: the normalised
/// `α` of the area, `β` of the breadth, and `γ` when both are given, in that order.
fn spectra(grid: &SphereGrid, area: Option<&[f64]>, breadth: Option<&[f64]>) -> Vec<f64> {
    let (a, b) = (
        area.map(|f| grid.coefficients(f)),
        breadth.map(|f| grid.coefficients(f)),
    );
    let mut out = Vec::new();
    for (c, d) in [(&a, &a), (&b, &b), (&a, &b)] {
        if let (Some(c), Some(d)) = (c, d) {
            out.extend(normalised(&grid.cross_spectrum(c, d)));
        }
    }
    out
}

/// The descriptor of one mesh.
pub fn descriptor(mesh: &Mesh, descriptor: Descriptor) -> Result<Vec<f64>, Error> {
    mesh.validate()?;
    let grid = SphereGrid::thesis();
    let areas = || grid.even_values(|u| weighted_areas(mesh, u));
    let breadth = || grid.even_values(|u| breadths(mesh, u));
    let q_breadth = || grid.even_values(|u| quantile_breadths(mesh, u, QUANTILE));
    let direct = || hemisphere_grid(DIRECTION_GRID);
    Ok(match descriptor {
        Descriptor::Areas => weighted_areas(mesh, &direct()),
        Descriptor::Breadths => breadths(mesh, &direct()),
        Descriptor::AreasBreadths => {
            let mut out = weighted_areas(mesh, &direct());
            out.extend(breadths(mesh, &direct()));
            out
        }
        Descriptor::AreaSpectrum => spectra(grid, Some(&areas()), None),
        Descriptor::BreadthSpectrum => spectra(grid, None, Some(&breadth())),
        Descriptor::ShapeInvariant => spectra(grid, Some(&areas()), Some(&breadth())),
        Descriptor::QBreadth => spectra(grid, None, Some(&q_breadth())),
        Descriptor::QShape => spectra(grid, Some(&areas()), Some(&q_breadth())),
    })
}

/// The filtered descriptor curve of an item (one vector per frame).
pub fn curve(item: &Item, params: &ConvexParams) -> Result<Vec<Vec<f64>>, Error> {
    let raw = item
        .frames
        .iter()
        .map(|frame| {
            descriptor(frame, params.descriptor).map_err(|e| Error::BadParameter {
                name: "input".to_string(),
                message: format!("{} (manifest line {}): {e}", item.path.display(), item.line),
            })
        })
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(filter(&raw, params.window))
}
