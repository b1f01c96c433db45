//! Random bodies (`elastica::model::sample`): mixtures of the training velocities, shots from
//! the template in the latent space, the nearest training body; reproducible for a seed.

use elastica::config::Config;
use elastica::model::Model;
use elastica::model::build::{BuildConfig, build};
use elastica::model::sample::{
    SampleConfig, component_count, draw, fit_mixtures, sample, training_velocities,
};
use elastica::problem::shooting::ShootingConfig;

use crate::model_fixtures::training_set;

fn model() -> Model {
    build(&training_set(4, 3, 2, 14), &BuildConfig::default()).unwrap()
}

fn shooting() -> ShootingConfig {
    ShootingConfig {
        steps: 4,
        ..ShootingConfig::default()
    }
}

#[test]
fn same_seed_same_samples_and_distinct_samples() {
    let m = model();
    let metric = Config::default()
        .metric(&m.template.faces, m.n_vertices())
        .unwrap();
    let config = SampleConfig {
        count: 3,
        seed: 42,
        ..SampleConfig::default()
    };
    let a = sample(&m, &metric, &config, &shooting()).unwrap();
    let b = sample(&m, &metric, &config, &shooting()).unwrap();
    assert_eq!(a.samples.len(), 3);
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.draw, y.draw);
        assert_eq!(x.code, y.code);
        assert_eq!(x.mesh, y.mesh);
        assert_eq!(x.nearest, y.nearest);
    }
    for (i, x) in a.samples.iter().enumerate() {
        assert!(
            x.worst_residual < 1e-6,
            "sample {i}: residual {}",
            x.worst_residual
        );
        let nearest = x.nearest.as_ref().unwrap();
        assert!(nearest.index < m.training.len());
        assert!(nearest.chamfer.chamfer.is_finite() && nearest.chamfer.chamfer >= 0.0);
        for y in &a.samples[i + 1..] {
            assert_ne!(x.code, y.code);
        }
    }
    let other = SampleConfig { seed: 43, ..config };
    let c = sample(&m, &metric, &other, &shooting()).unwrap();
    assert_ne!(c.samples[0].code, a.samples[0].code);
}

#[test]
fn mixtures_follow_the_parts_and_the_training_size() {
    let m = model();
    let velocities = training_velocities(&m);
    assert_eq!(velocities.len(), m.training.len());
    assert_eq!(velocities[3], m.training[3].code);
    let fits = fit_mixtures(&m, &velocities, &SampleConfig::default()).unwrap();
    let pose = fits.pose.as_ref().unwrap();
    let shape = fits.shape.as_ref().unwrap();
    assert_eq!(pose.gmm.dim(), m.n_pose);
    assert_eq!(shape.gmm.dim(), m.n_shape);
    // 40 training shapes: 10 and 6 components fit (at least 3 points each on average)
    assert_eq!((pose.gmm.components(), shape.gmm.components()), (10, 6));
    assert_eq!(component_count(10, 12), 4);
    assert_eq!(component_count(10, 2), 1);
    let draws = draw(&fits, 5, 1);
    assert!(draws.iter().all(|d| d.velocity.len() == m.dim()));
    assert_eq!(draws, draw(&fits, 5, 1));
    // a pose-only model has no shape mixture
    let pose_only = build(
        &training_set(4, 3, 2, 14),
        &BuildConfig {
            shape_dims: Some(0),
            ..BuildConfig::default()
        },
    )
    .unwrap();
    let fits = fit_mixtures(
        &pose_only,
        &training_velocities(&pose_only),
        &SampleConfig::default(),
    )
    .unwrap();
    assert!(fits.shape.is_none() && fits.pose.is_some());
    assert!(
        draw(&fits, 2, 0)
            .iter()
            .all(|d| d.shape_component.is_none())
    );
}
