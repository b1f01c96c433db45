//! Random bodies from a model (thesis §7.4.7): one Gaussian mixture is fitted to the pose parts
//! `h[..n_pose]` and one to the shape parts `h[n_pose..]` of the training initial velocities; a
//! sampled velocity `h = (h_R, h_S)` is shot from the template's code `α = 0` in the latent
//! space with the pulled-back H2 metric ([`shoot`] with the model's [`LatentModel`] as the
//! frame map), over unit time, and the last frame `F(α(1))` is the sample.
//!
//! **Training velocities.** The thesis uses the initial velocity of the latent geodesic from the
//! template's code to each training code. Solving those boundary problems costs far more than
//! the rest of the pipeline together (measured on the visible Anny set, 1,060 training shapes, a
//! 47-dimensional latent space: one latent geodesic with the default schedule took 35–60 s, so
//! 10–17 hours in all), so [`training_velocities`] uses the velocity of the linear path
//! `t ↦ t α_i` instead, which is the code `α_i` itself (per unit time; code units are those of
//! `√⟨·,·⟩_A`, m² for metres).
//!
//! Mixtures get `min(requested, ⌊k / 3⌋)` components (at least 1) for `k` training shapes, so
//! that each has three points on average. Everything is sequential or reduced in a fixed order,
//! so a seed gives the same samples bit for bit.
//!
//! [`LatentModel`]: crate::energy::latent::LatentModel

use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::eval::{ChamferReport, chamfer};
use crate::mesh::Mesh;
use crate::problem::path::PathEnergy;
use crate::problem::shooting::{ShootingConfig, shoot};

use super::Model;
use super::gmm::{GmmConfig, GmmFit, fit_gmm};

/// Points per mixture component, on average, at least.
const POINTS_PER_COMPONENT: usize = 3;

/// Settings of [`sample`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleConfig {
    /// Number of samples.
    pub count: usize,
    /// Seed of the mixtures' initialisation and of the draws.
    pub seed: u64,
    /// Components of the pose mixture (thesis: 10), fewer for few training shapes.
    pub pose_components: usize,
    /// Components of the shape mixture (thesis: 6), fewer for few training shapes.
    pub shape_components: usize,
    /// EM iterations at most ([`GmmConfig::max_iterations`]).
    pub max_iterations: usize,
    /// EM relative stopping tolerance ([`GmmConfig::tolerance`]).
    pub tolerance: f64,
    /// Relative covariance ridge ([`GmmConfig::ridge`]).
    pub ridge: f64,
}

impl Default for SampleConfig {
    fn default() -> Self {
        let gmm = GmmConfig::default();
        SampleConfig {
            count: 1,
            seed: 0,
            pose_components: 10,
            shape_components: 6,
            max_iterations: gmm.max_iterations,
            tolerance: gmm.tolerance,
            ridge: gmm.ridge,
        }
    }
}

/// The initial velocity (per unit time) of the linear path from the template's code 0 to every
/// training code: the codes themselves (see the module documentation).
pub fn training_velocities(model: &Model) -> Vec<Vec<f64>> {
    model.training.iter().map(|t| t.code.clone()).collect()
}

/// `min(requested, ⌊points / 3⌋)`, at least 1.
pub fn component_count(requested: usize, points: usize) -> usize {
    requested.min(points / POINTS_PER_COMPONENT).max(1)
}

/// The mixtures of the pose and shape parts (`None` for a part with no column).
#[derive(Clone, Debug)]
pub struct Mixtures {
    pub pose: Option<GmmFit>,
    pub shape: Option<GmmFit>,
}

/// Fits the two mixtures to the pose and shape parts of `velocities` (one per training shape,
/// each of length `n_pose + n_shape`).
///
/// # Errors
/// [`Error::BadParameter`] without velocities or for ragged ones; the fit's errors.
pub fn fit_mixtures(
    model: &Model,
    velocities: &[Vec<f64>],
    config: &SampleConfig,
) -> Result<Mixtures, Error> {
    if velocities.is_empty() || velocities.iter().any(|v| v.len() != model.dim()) {
        return Err(Error::BadParameter {
            name: "training velocities".into(),
            message: format!(
                "need at least one, each with {} entries (the model has {} training shapes)",
                model.dim(),
                model.training.len()
            ),
        });
    }
    let fit = |range: std::ops::Range<usize>, requested: usize, seed: u64| {
        if range.is_empty() {
            return Ok(None);
        }
        let part: Vec<Vec<f64>> = velocities
            .iter()
            .map(|v| v[range.clone()].to_vec())
            .collect();
        let gmm = GmmConfig {
            components: component_count(requested, part.len()),
            max_iterations: config.max_iterations,
            tolerance: config.tolerance,
            ridge: config.ridge,
            seed,
        };
        fit_gmm(&part, &gmm).map(Some)
    };
    let (p, m) = (model.n_pose, model.dim());
    Ok(Mixtures {
        pose: fit(0..p, config.pose_components, config.seed)?,
        shape: fit(p..m, config.shape_components, config.seed.wrapping_add(1))?,
    })
}

/// The training body nearest to a sample.
#[derive(Clone, Debug, PartialEq)]
pub struct NearestTraining {
    /// Index into [`Model::training`].
    pub index: usize,
    /// Chamfer distances between the sample and `F(α_index)`, the training body as the model
    /// represents it (the unit of the positions).
    pub chamfer: ChamferReport,
}

/// The training body `F(α_i)` with the smallest symmetric Chamfer distance to `mesh` (the first
/// one on ties); `None` for a model without training shapes.
///
/// # Errors
/// [`Error::InvalidData`] when `mesh` or a training body is not a valid mesh.
pub fn nearest_training(model: &Model, mesh: &Mesh) -> Result<Option<NearestTraining>, Error> {
    let reports = model
        .training
        .par_iter()
        .map(|t| chamfer(mesh, &model.mesh(&t.code)))
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(reports.into_iter().enumerate().fold(
        None,
        |best: Option<NearestTraining>, (index, chamfer)| match best {
            Some(b) if b.chamfer.chamfer <= chamfer.chamfer => Some(b),
            _ => Some(NearestTraining { index, chamfer }),
        },
    ))
}

/// A velocity drawn from the mixtures.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// The pose and shape components drawn from (`None` for a part with no column).
    pub pose_component: Option<usize>,
    pub shape_component: Option<usize>,
    /// The initial velocity `h = (h_R, h_S)` (code units per unit time).
    pub velocity: Vec<f64>,
}

/// `count` velocities from one [`StdRng`] seeded by `seed`: per draw the pose part, then the
/// shape part (a part without a mixture is empty).
pub fn draw(mixtures: &Mixtures, count: usize, seed: u64) -> Vec<Draw> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let pose = mixtures.pose.as_ref().map(|f| f.gmm.sample(&mut rng));
            let shape = mixtures.shape.as_ref().map(|f| f.gmm.sample(&mut rng));
            let mut velocity = Vec::new();
            velocity.extend(pose.as_ref().map_or(&[][..], |p| &p.1));
            velocity.extend(shape.as_ref().map_or(&[][..], |s| &s.1));
            Draw {
                pose_component: pose.map(|p| p.0),
                shape_component: shape.map(|s| s.0),
                velocity,
            }
        })
        .collect()
}

/// One random body.
#[derive(Clone, Debug)]
pub struct Sample {
    pub draw: Draw,
    /// The code `α(duration)` reached by the shot.
    pub code: Vec<f64>,
    /// `F(α)`.
    pub mesh: Mesh,
    /// Worst relative residual `|Φ| / |∂_b W|` of the shot's steps.
    pub worst_residual: f64,
    pub nearest: Option<NearestTraining>,
}

/// Shoots `draw.velocity` from the template's code 0 with `energy` (the H2 metric of the
/// template's connectivity) and `shooting` through the model's latent map, and finds the
/// nearest training body of the result.
///
/// # Errors
/// The shot's and the Chamfer distances' errors.
pub fn shoot_draw<E: PathEnergy>(
    model: &Model,
    energy: &E,
    draw: Draw,
    shooting: &ShootingConfig,
) -> Result<Sample, Error> {
    let start = vec![0.0; model.dim()];
    let shot = shoot(energy, &model.latent, &start, &draw.velocity, shooting)?;
    let code = shot.coordinates.last().cloned().unwrap_or(start);
    let mesh = model.mesh(&code);
    let nearest = nearest_training(model, &mesh)?;
    Ok(Sample {
        draw,
        code,
        mesh,
        worst_residual: shot.worst_residual,
        nearest,
    })
}

/// The result of [`sample`]: the mixtures and the samples.
#[derive(Clone, Debug)]
pub struct SampleSet {
    pub mixtures: Mixtures,
    pub samples: Vec<Sample>,
}

/// Draws `config.count` random bodies (see the module documentation): [`fit_mixtures`] to
/// [`training_velocities`], [`draw`] with `config.seed`, then [`shoot_draw`] each, where
/// `shooting.duration` is the time covered (1 reaches `exp(h)`).
///
/// # Errors
/// [`Error::BadParameter`] for a model without training shapes or `count = 0`; the fits',
/// the shots' and the Chamfer distances' errors.
pub fn sample<E: PathEnergy>(
    model: &Model,
    energy: &E,
    config: &SampleConfig,
    shooting: &ShootingConfig,
) -> Result<SampleSet, Error> {
    if config.count == 0 {
        return Err(Error::BadParameter {
            name: "count".into(),
            message: "0 (need at least 1 sample)".into(),
        });
    }
    let mixtures = fit_mixtures(model, &training_velocities(model), config)?;
    let samples = draw(&mixtures, config.count, config.seed)
        .into_iter()
        .map(|d| shoot_draw(model, energy, d, shooting))
        .collect::<Result<_, _>>()?;
    Ok(SampleSet { mixtures, samples })
}
