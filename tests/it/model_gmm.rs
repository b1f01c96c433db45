//! Gaussian mixtures (`elastica::model::gmm`): EM recovers a planted mixture, the (penalised)
//! log-likelihood never decreases, fits and draws are deterministic for a seed, sampling
//! follows the mixture, and bad input is refused.

use elastica::Error;
use elastica::model::gmm::{Gmm, GmmConfig, fit_gmm, log_sum_exp};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Three well separated 3-D components with full covariances.
fn planted() -> Gmm {
    let cov = |a: f64, b: f64, c: f64| vec![a, 0.3 * a, 0.0, 0.3 * a, b, 0.1 * b, 0.0, 0.1 * b, c];
    Gmm::new(
        vec![0.5, 0.3, 0.2],
        vec![
            vec![0.0, 0.0, 0.0],
            vec![6.0, 1.0, -2.0],
            vec![-3.0, 7.0, 4.0],
        ],
        vec![cov(1.0, 0.5, 0.8), cov(0.6, 1.2, 0.4), cov(0.9, 0.7, 1.1)],
    )
    .unwrap()
}

fn draws(gmm: &Gmm, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n).map(|_| gmm.sample(&mut rng).1).collect()
}

fn config(components: usize, seed: u64) -> GmmConfig {
    GmmConfig {
        components,
        seed,
        ..GmmConfig::default()
    }
}

#[test]
fn em_recovers_a_planted_mixture() {
    let truth = planted();
    let data = draws(&truth, 1500, 11);
    let fit = fit_gmm(&data, &config(3, 5)).unwrap();
    assert!(fit.converged, "{} iterations", fit.iterations);
    for k in 0..3 {
        let (best, distance) = (0..3)
            .map(|j| {
                let d = truth
                    .mean(k)
                    .iter()
                    .zip(fit.gmm.mean(j))
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                (j, d)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(distance < 0.15, "mean {k} recovered within {distance}");
        let w = fit.gmm.weights()[best];
        assert!((w - truth.weights()[k]).abs() < 0.04, "weight {w}");
        for (a, b) in truth.covariance(k).iter().zip(fit.gmm.covariance(best)) {
            assert!((a - b).abs() < 0.2, "covariance {a} vs {b}");
        }
    }
    // the fit explains the data at least as well as the truth, per point
    let n = data.len() as f64;
    let fitted = fit.gmm.log_likelihood(&data).unwrap() / n;
    let planted = truth.log_likelihood(&data).unwrap() / n;
    assert!(fitted >= planted - 1e-3, "{fitted} < {planted}");
    let last = fit.log_likelihood.last().copied().unwrap();
    assert!(
        (last / n - fitted).abs() < 1e-12,
        "{last} vs {}",
        fitted * n
    );
}

#[test]
fn log_likelihood_never_decreases() {
    // overlapping components and more components than the truth: many EM iterations
    let data = draws(&planted(), 400, 3);
    for (k, seed) in [(4, 1), (5, 2), (8, 9)] {
        let fit = fit_gmm(&data, &config(k, seed)).unwrap();
        assert!(
            fit.objective.len() >= 3,
            "{k} components: {} values",
            fit.objective.len()
        );
        for w in fit.objective.windows(2) {
            assert!(
                w[1] >= w[0] - 1e-9 * w[0].abs(),
                "objective fell {} -> {}",
                w[0],
                w[1]
            );
        }
        for w in fit.log_likelihood.windows(2) {
            assert!(
                w[1] >= w[0] - 1e-6 * w[0].abs(),
                "log-likelihood fell {} -> {}",
                w[0],
                w[1]
            );
        }
    }
}

#[test]
fn fits_and_draws_are_deterministic_for_a_seed() {
    let data = draws(&planted(), 300, 4);
    let a = fit_gmm(&data, &config(4, 17)).unwrap();
    let b = fit_gmm(&data, &config(4, 17)).unwrap();
    assert_eq!(a.objective, b.objective);
    for k in 0..4 {
        assert_eq!(a.gmm.mean(k), b.gmm.mean(k));
        assert_eq!(a.gmm.covariance(k), b.gmm.covariance(k));
    }
    assert_eq!(draws(&a.gmm, 20, 8), draws(&b.gmm, 20, 8));
    assert_ne!(draws(&a.gmm, 20, 8), draws(&a.gmm, 20, 9));
}

#[test]
fn sampling_follows_the_mixture() {
    let truth = planted();
    let mut rng = StdRng::seed_from_u64(21);
    let n = 20000;
    let mut counts = [0usize; 3];
    let mut mean = [0.0; 3];
    for _ in 0..n {
        let (k, x) = truth.sample(&mut rng);
        counts[k] += 1;
        mean.iter_mut()
            .zip(&x)
            .for_each(|(m, v)| *m += v / n as f64);
    }
    for (k, count) in counts.iter().enumerate() {
        let share = *count as f64 / n as f64;
        assert!(
            (share - truth.weights()[k]).abs() < 0.015,
            "component {k}: {share}"
        );
    }
    let expected: Vec<f64> = (0..3)
        .map(|c| (0..3).map(|k| truth.weights()[k] * truth.mean(k)[c]).sum())
        .collect();
    for (m, e) in mean.iter().zip(&expected) {
        assert!((m - e).abs() < 0.08, "mean {m} vs {e}");
    }
    // one component: the density is the Gaussian's
    let g = Gmm::new(
        vec![1.0],
        vec![vec![1.0, 2.0]],
        vec![vec![4.0, 0.0, 0.0, 1.0]],
    )
    .unwrap();
    let expected = -(2.0 * std::f64::consts::PI).ln() - 0.5 * 4f64.ln() - 0.5 * 0.25;
    assert!((g.log_density(&[2.0, 2.0]).unwrap() - expected).abs() < 1e-12);
}

#[test]
fn log_sum_exp_is_stable() {
    assert!((log_sum_exp(&[-1000.0, -1000.0]) - (-1000.0 + 2f64.ln())).abs() < 1e-12);
    assert!((log_sum_exp(&[800.0, 0.0]) - 800.0).abs() < 1e-12);
    assert_eq!(
        log_sum_exp(&[f64::NEG_INFINITY, f64::NEG_INFINITY]),
        f64::NEG_INFINITY
    );
}

#[test]
fn bad_input_is_refused() {
    let data = vec![vec![0.0, 1.0], vec![1.0, 0.0]];
    let bad = |r: Result<_, Error>| assert!(matches!(r, Err(Error::BadParameter { .. })));
    bad(fit_gmm(&data, &config(3, 0)).map(|_| ()));
    bad(fit_gmm(&data, &config(0, 0)).map(|_| ()));
    bad(fit_gmm(&[vec![0.0, 1.0], vec![1.0]], &config(1, 0)).map(|_| ()));
    bad(fit_gmm(&[vec![0.0, f64::NAN]], &config(1, 0)).map(|_| ()));
    bad(fit_gmm(&[], &config(1, 0)).map(|_| ()));
    bad(Gmm::new(vec![0.5], vec![vec![0.0]], vec![vec![1.0]]).map(|_| ()));
    bad(Gmm::new(vec![1.0], vec![vec![0.0]], vec![vec![-1.0]]).map(|_| ()));
    // identical points: one component, a tiny but positive covariance
    let same = vec![vec![2.0, 3.0]; 5];
    let fit = fit_gmm(&same, &config(1, 0)).unwrap();
    assert_eq!(fit.gmm.mean(0), &[2.0, 3.0]);
    assert!(fit.gmm.covariance(0)[0] > 0.0);
}
