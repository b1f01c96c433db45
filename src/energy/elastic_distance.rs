//! Closed-form elastic distance of registered surfaces: the DeWitt (Ebin) distance of the face
//! metrics plus the angles between the face normals (Su et al. 2020; thesis Thm 6.3.1).
//!
//! **Metric part.** On 2×2 SPD matrices `g` (a face's metric in some chart) the DeWitt metric
//! with parameter `λ > −½` is
//!
//! `⟨h, k⟩_g = (tr(g⁻¹h g⁻¹k) + λ tr(g⁻¹h) tr(g⁻¹k)) √det g`,
//!
//! i.e. `tr((g⁻¹h₀)²) + β (tr g⁻¹h)²` in split form, `β = λ + ½`, with `h₀ = h − ½ tr(g⁻¹h) g`
//! the traceless part of `h` with respect to `g`. Writing `g = μ ĝ` with `μ = √det g` (the area
//! density) and `det ĝ = 1`, and `s = 4√β √μ`, the squared speed is
//! `ṡ² + s² tr((ĝ⁻¹ĝ̇)²) / (16β)`: a Euclidean cone over the hyperbolic plane of unit-determinant
//! matrices (distance `d_H(ĝ₀, ĝ₁) = √2 acosh m`) scaled by `1/(4√β)`. Its distance is the law
//! of cosines of the cone,
//!
//! `d² = s₀² + s₁² − 2 s₀ s₁ cos(min(θ, π))`,
//! `θ = acosh(m) / (2√(2β))`, `m = tr(g₀⁻¹g₁) / (2 √det(g₀⁻¹g₁)) ≥ 1`.
//!
//! For `θ ≥ π` the shortest paths run through the cone point `μ = 0`, a degenerate metric
//! outside the space (the Ebin metric is not complete): the distance saturates at `s₀ + s₁` and
//! is an infimum that no path attains. Integrated over a face (`∫ μ dx` = the face area `a`),
//! the metric part of a face is
//!
//! `d_f² = 16β (a + a′ − 2 √(a a′) cos(min(θ_f, π)))`  (unit²),
//!
//! independent of the chart and of any reference measure.
//!
//! **Normal part.** `Σ_f A_f ∠(n_f, n′_f)²` on the area measure `A_f` of a template of the same
//! connectivity (unit²), the angle formed as `atan2(|N × N′|, N·N′)` (accurate near 0 and π).
//!
//! The distance is `d² = a Σ_f d_f² + c Σ_f A_f ∠_f²` ([`ElasticParams`]).

use crate::energy::srnf::{DEGENERATE_TOL, ensure_registered};
use crate::error::{Defect, Error};
use crate::mesh::vec3::{self, Vec3};
use crate::mesh::{Mesh, degenerate_faces};

/// Coefficients of the elastic distance: `a ≥ 0` (metric part), `λ > −½` (DeWitt parameter),
/// `c ≥ 0` (normal part), all finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticParams {
    pub a: f64,
    pub lambda: f64,
    pub c: f64,
}

impl ElasticParams {
    pub fn validate(&self) -> Result<(), Error> {
        let check = |name: &str, ok: bool, value: f64, requirement: &str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(Error::BadParameter {
                    name: name.to_string(),
                    message: format!("{value} is not finite and {requirement}"),
                })
            }
        };
        check("a", self.a >= 0.0, self.a, ">= 0")?;
        check("lambda", self.lambda > -0.5, self.lambda, "> -1/2")?;
        check("c", self.c >= 0.0, self.c, ">= 0")
    }
}

/// A symmetric 2×2 matrix `[[xx, xy], [xy, yy]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sym2 {
    pub xx: f64,
    pub xy: f64,
    pub yy: f64,
}

impl Sym2 {
    pub fn det(&self) -> f64 {
        self.xx * self.yy - self.xy * self.xy
    }
}

/// The metric `g = [e1 e2]ᵀ[e1 e2]` of a triangle with edges `e1`, `e2`.
fn face_metric(e1: Vec3, e2: Vec3) -> Sym2 {
    Sym2 {
        xx: vec3::dot(e1, e1),
        xy: vec3::dot(e1, e2),
        yy: vec3::dot(e2, e2),
    }
}

/// `(θ, μ₀, μ₁)` of the cone: the angle (unsaturated) and the densities `√det g`.
fn cone_coordinates(g0: &Sym2, g1: &Sym2, lambda: f64) -> (f64, f64, f64) {
    let (d0, d1) = (g0.det(), g1.det());
    let m = (g0.xx * g1.yy + g0.yy * g1.xx - 2.0 * g0.xy * g1.xy) / (2.0 * (d0 * d1).sqrt());
    let theta = m.max(1.0).acosh() / (2.0 * (2.0 * (lambda + 0.5)).sqrt());
    (theta, d0.sqrt(), d1.sqrt())
}

/// `16β (μ₀ + μ₁ − 2 √(μ₀μ₁) cos(min(θ, π)))`.
fn cone_distance2(theta: f64, mu0: f64, mu1: f64, lambda: f64) -> f64 {
    let beta = lambda + 0.5;
    (16.0 * beta * (mu0 + mu1 - 2.0 * (mu0 * mu1).sqrt() * theta.min(std::f64::consts::PI).cos()))
        .max(0.0)
}

/// The squared DeWitt distance of two SPD matrices for the unit reference density
/// (`⟨h,h⟩_g = (tr((g⁻¹h)²) + λ (tr g⁻¹h)²) √det g`, see the module docs). Requires `λ > −½`
/// and `g0`, `g1` positive definite (NaN otherwise).
pub fn dewitt_distance2(g0: &Sym2, g1: &Sym2, lambda: f64) -> f64 {
    let (theta, mu0, mu1) = cone_coordinates(g0, g1, lambda);
    cone_distance2(theta, mu0, mu1, lambda)
}

/// The two parts of an elastic distance, unweighted: `d² = a·metric + c·normals`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticTerms {
    /// `Σ_f d_f²` (unit²).
    pub metric: f64,
    /// `Σ_f A_f ∠_f²` (unit²).
    pub normals: f64,
    /// `a·metric + c·normals`.
    pub distance2: f64,
}

/// The elastic distance on one connectivity, with the template's face areas for the normal part.
#[derive(Clone, Debug)]
pub struct ElasticDistance {
    template: Mesh,
    template_areas: Vec<f64>,
    params: ElasticParams,
}

impl ElasticDistance {
    /// Validates `params` and `template`, whose connectivity the compared shapes must share.
    pub fn new(template: &Mesh, params: ElasticParams) -> Result<Self, Error> {
        params.validate()?;
        template.validate()?;
        Ok(ElasticDistance {
            template: template.clone(),
            template_areas: template.face_areas(),
            params,
        })
    }

    pub fn params(&self) -> &ElasticParams {
        &self.params
    }

    /// The distance of two shapes registered to the template (symmetric in `x`, `y`; zero for
    /// `x = y`). With `c = 0` it only sees the metrics, so it is invariant under rigid motions of
    /// either shape; the normal term (`c > 0`) sees orientations, and only the distance after
    /// Procrustes alignment (`retrieval::elastic`) is rigid-invariant. Degenerate faces of `x`
    /// or `y` are errors.
    pub fn distance2(&self, x: &Mesh, y: &Mesh) -> Result<ElasticTerms, Error> {
        for shape in [x, y] {
            shape.validate()?;
            ensure_registered(&self.template, shape)?;
            if let Some(&face) = degenerate_faces(shape, DEGENERATE_TOL).first() {
                return Err(Error::InvalidData {
                    at: None,
                    defect: Defect::DegenerateFace { face },
                });
            }
        }
        let (mut metric, mut normals) = (0.0, 0.0);
        for (f, &area) in self.template_areas.iter().enumerate() {
            let [p0, p1] = [x, y].map(|m| m.corners(f));
            let edges = |p: [Vec3; 3]| (vec3::sub(p[1], p[0]), vec3::sub(p[2], p[0]));
            let ((a1, a2), (b1, b2)) = (edges(p0), edges(p1));
            let (g0, g1) = (face_metric(a1, a2), face_metric(b1, b2));
            let (theta, mu0, mu1) = cone_coordinates(&g0, &g1, self.params.lambda);
            // μ = √det g = 2 a_f and the edge chart's triangle has area ½
            metric += 0.5 * cone_distance2(theta, mu0, mu1, self.params.lambda);
            let (n0, n1) = (vec3::cross(a1, a2), vec3::cross(b1, b2));
            let angle = vec3::norm(vec3::cross(n0, n1)).atan2(vec3::dot(n0, n1));
            normals += area * angle * angle;
        }
        let distance2 = self.params.a * metric + self.params.c * normals;
        Ok(ElasticTerms {
            metric,
            normals,
            distance2,
        })
    }
}
