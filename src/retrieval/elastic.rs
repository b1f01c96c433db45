//! Chapter 6 retrieval on registered meshes: the closed-form elastic distance (thesis §6.3,
//! Thm 6.3.1) after Procrustes alignment, and the SRNF and varifold distances as baselines.
//!
//! **Alignment.** For a pair `(x, y)` of meshes on one connectivity, `y` is moved by the rigid
//! motion `(R, t)` minimising `Σ_v |R y_v + t − x_v|²` (Kabsch, uniform weights,
//! [`crate::mesh::align::kabsch`]). The elastic distance is not rigid-invariant when `c > 0`
//! (its normal part compares normals face by face); the aligned distance is.
//!
//! **Thesis convention.** The thesis writes the split DeWitt metric
//! `a (tr((g⁻¹h₀)²) + λ (tr g⁻¹h)²) √det g` with the traceless part `h₀`, and weights
//! `(a, λ, c)`, `λ > 0`. [`crate::energy::elastic_distance`] uses the unsplit parameter, so
//! thesis `λ` = ours `+ ½` ([`ThesisWeights::params`]); thesis `(1, 10⁻⁴, 0)` is ours
//! `λ = −0.4999`.
//!
//! * `elastic`: `d = √(a Σ_f d_f² + c Σ_f A_f ∠_f²)` with the template areas `A_f` of the first
//!   item (unit);
//! * `srnf`: `d = √(Σ_f |q_f − R q′_f|²)`, `q = N/√|N|` (unit; `q` of `R y + t` is `R q(y)`);
//! * `varifold`: `d = √max(D, 0)`, `D = ⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩` (unit², no alignment).

use rayon::prelude::*;
use serde::Serialize;

use crate::energy::elastic_distance::{ElasticDistance, ElasticParams};
use crate::energy::srnf::srnf_values;
use crate::energy::varifold::{VarifoldParams, VarifoldSurfaces};
use crate::error::Error;
use crate::mesh::Mesh;
use crate::mesh::align::kabsch;
use crate::mesh::vec3;
use crate::retrieval::{DistanceMatrix, Item, pairwise, per_item};

/// Weights `(a, λ, c)` of the elastic distance in the thesis' convention: `a ≥ 0` on the
/// metric part, `λ` on the squared trace of the split metric (`> 0` when `a > 0`; unused when
/// `a = 0`), `c ≥ 0` on the normals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ThesisWeights {
    pub a: f64,
    pub lambda: f64,
    pub c: f64,
}

impl ThesisWeights {
    /// The parameters of [`ElasticDistance`]: `λ_ours = λ_thesis − ½`. With `a = 0` the metric
    /// part has no weight and `λ_ours = ½` (thesis 1) stands in for the unused value.
    pub fn params(&self) -> Result<ElasticParams, Error> {
        let bad = |message: String| Error::BadParameter {
            name: "weights".to_string(),
            message,
        };
        if !(self.a.is_finite() && self.lambda.is_finite() && self.c.is_finite()) {
            return Err(bad(format!(
                "({}, {}, {}) are not all finite",
                self.a, self.lambda, self.c
            )));
        }
        if self.a > 0.0 && self.lambda <= 0.0 {
            return Err(bad(format!(
                "thesis λ = {} must be > 0 when a > 0 (it is ours + 1/2)",
                self.lambda
            )));
        }
        if self.a == 0.0 && self.c == 0.0 {
            return Err(bad("a = c = 0 weighs nothing".to_string()));
        }
        let lambda = if self.a > 0.0 { self.lambda - 0.5 } else { 0.5 };
        let params = ElasticParams {
            a: self.a,
            lambda,
            c: self.c,
        };
        params.validate()?;
        Ok(params)
    }
}

/// The single meshes of `items`; `Err` for a sequence, or (with `registered`) for a mesh whose
/// vertex count or faces differ from the first item's.
fn meshes<'a>(items: &'a [Item], method: &str, registered: bool) -> Result<Vec<&'a Mesh>, Error> {
    let bad = |item: &Item, message: String| Error::BadParameter {
        name: format!("input for {method}"),
        message: format!(
            "{} (manifest line {}): {message}",
            item.path.display(),
            item.line
        ),
    };
    let first = items.first().map(|i| &i.frames[0]);
    items
        .iter()
        .map(|item| {
            let mesh = &item.frames[0];
            if item.sequence {
                return Err(bad(item, format!("is a sequence; {method} compares single meshes")));
            }
            if let Some(f) = first.filter(|f| registered && (f.n_vertices() != mesh.n_vertices() || f.faces != mesh.faces)) {
                return Err(bad(
                    item,
                    format!(
                        "{} vertices, {} faces: not registered to the first row's {} vertices, {} faces (same face list needed)",
                        mesh.n_vertices(),
                        mesh.n_faces(),
                        f.n_vertices(),
                        f.n_faces()
                    ),
                ));
            }
            Ok(mesh)
        })
        .collect()
}

/// `y` moved onto `x` by the Kabsch motion of their vertices.
pub fn aligned(x: &Mesh, y: &Mesh) -> Mesh {
    kabsch(&y.vertices, &x.vertices, None).apply_to_mesh(y)
}

/// The aligned elastic distances of registered meshes (template: the first item).
pub fn elastic_distances(
    items: &[Item],
    weights: &ThesisWeights,
    tick: &(dyn Fn() + Sync),
) -> Result<DistanceMatrix, Error> {
    let shapes = meshes(items, "elastic", true)?;
    let template = shapes.first().ok_or(Error::NoFiles)?;
    let distance = ElasticDistance::new(template, weights.params()?)?;
    per_item(items, tick, |_| Ok(()))?;
    pairwise(shapes.len(), tick, |i, j| {
        let terms = distance.distance2(shapes[i], &aligned(shapes[i], shapes[j]))?;
        Ok(terms.distance2.max(0.0).sqrt())
    })
}

/// The aligned SRNF distances of registered meshes.
pub fn srnf_distances(items: &[Item], tick: &(dyn Fn() + Sync)) -> Result<DistanceMatrix, Error> {
    let shapes = meshes(items, "srnf", true)?;
    for shape in &shapes {
        shape.validate()?;
    }
    let q = per_item(items, tick, |item| Ok(srnf_values(&item.frames[0])))?;
    pairwise(shapes.len(), tick, |i, j| {
        let r = kabsch(&shapes[j].vertices, &shapes[i].vertices, None).rotation;
        let d2: f64 = q[i]
            .iter()
            .zip(&q[j])
            .map(|(&a, &b)| {
                let rotated = r.map(|row| vec3::dot(row, b));
                let d = vec3::sub(a, rotated);
                vec3::dot(d, d)
            })
            .sum();
        Ok(d2.sqrt())
    })
}

/// The varifold distances of single meshes of any connectivity, the meshes prepared once
/// ([`VarifoldSurfaces`]).
pub fn varifold_distances(
    items: &[Item],
    params: &VarifoldParams,
    tick: &(dyn Fn() + Sync),
) -> Result<DistanceMatrix, Error> {
    params.validate()?;
    let surfaces = VarifoldSurfaces::new(&meshes(items, "varifold", false)?, *params)?;
    let selves: Vec<f64> = (0..surfaces.len())
        .into_par_iter()
        .map(|i| {
            let value = surfaces.inner_product(i, i);
            tick();
            value
        })
        .collect();
    pairwise(surfaces.len(), tick, |i, j| {
        let cross = surfaces.inner_product(i, j);
        Ok((selves[i] - 2.0 * cross + selves[j]).max(0.0).sqrt())
    })
}
