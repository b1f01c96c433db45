//! The assembled metric matrix `G_q` (`H2Metric::matrix_values`): `G_q h = ½ ∇_h ‖h‖²_q` and
//! `hᵀ G_q h = ‖h‖²_q` against the tape (standard discretisation, where the inner product is
//! bilinear), for every term alone and all together; symmetric positive definite and
//! factorisable in both discretisations.

use autodiff::{Function, Scalar, Tape, Var};
use elastica::energy::Discretization;
use elastica::energy::h2::{H2Coefficients, H2Metric};
use elastica::mesh::generators::{Axis, bend, icosphere};
use rand::rngs::StdRng;

use crate::common;
use rand::{Rng, SeedableRng};

/// `‖h‖²_q` as a function of `h` at a fixed shape `q`.
struct NormAt<'a> {
    metric: &'a H2Metric,
    q: &'a [f64],
}

impl Function for NormAt<'_> {
    fn dim(&self) -> usize {
        self.q.len()
    }

    fn eval<'t, T: Scalar>(&self, h: Var<'t, T>) -> Var<'t, T> {
        let n = self.q.len() / 3;
        let q = h.tape().constant_f64(n, 3, self.q);
        self.metric.squared_norm(q, h.reshape(n, 3))
    }
}

fn bent_sphere(seed: u64) -> (Vec<[u32; 3]>, Vec<f64>) {
    let sphere = icosphere(2, 1.0);
    let mut rng = StdRng::seed_from_u64(seed);
    let q = bend(&sphere, Axis::X, 0.7)
        .positions_flat()
        .into_iter()
        .map(|x| x + rng.random_range(-0.02..0.02))
        .collect();
    (sphere.faces, q)
}

#[test]
fn matrix_is_the_quadratic_form_of_the_inner_product() {
    let (faces, q) = bent_sphere(3);
    let n = q.len() / 3;
    let mut rng = StdRng::seed_from_u64(9);
    let h: Vec<f64> = (0..3 * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    for (coefficients, name) in common::coefficient_sets() {
        let metric = H2Metric::new(&faces, n, coefficients, Discretization::Standard).unwrap();
        let pattern = metric.matrix_pattern().unwrap();
        let values = metric.matrix_values(&pattern, &q);
        let mut gh = vec![0.0; 3 * n];
        pattern.multiply(&values, &h, &mut gh);
        let mut grad = vec![0.0; 3 * n];
        let norm = autodiff::gradient(
            &NormAt {
                metric: &metric,
                q: &q,
            },
            &mut Tape::new(),
            &h,
            &mut grad,
        );
        let quadratic: f64 = h.iter().zip(&gh).map(|(a, b)| a * b).sum();
        assert!(
            (quadratic - norm).abs() <= 1e-12 * norm.abs(),
            "{name}: hᵀGh = {quadratic}, ‖h‖² = {norm}"
        );
        let scale = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        for (i, (a, g)) in gh.iter().zip(&grad).enumerate() {
            assert!(
                (a - 0.5 * g).abs() <= 1e-11 * scale,
                "{name}: (Gh)_{i} = {a}, ½∂‖h‖²/∂h_{i} = {}",
                0.5 * g
            );
        }
    }
}

#[test]
fn matrix_factorises_and_solves_in_both_discretisations() {
    let (faces, q) = bent_sphere(5);
    let n = q.len() / 3;
    let coefficients = H2Coefficients::new(1.0, 1000.0, 100.0, 1.0, 1.0, 1.0);
    for mode in [Discretization::Standard, Discretization::Reference] {
        let metric = H2Metric::new(&faces, n, coefficients, mode).unwrap();
        let pattern = metric.matrix_pattern().unwrap();
        let values = metric.matrix_values(&pattern, &q);
        let factor = pattern.factor(&values).unwrap();
        assert_eq!(
            factor.shift(),
            0.0,
            "{mode}: a0 > 0 makes G positive definite"
        );
        let x: Vec<f64> = (0..3 * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; 3 * n];
        pattern.multiply(&values, &x, &mut b);
        factor.solve_in_place(&mut b);
        let error = b
            .iter()
            .zip(&x)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(error < 1e-8, "{mode}: solve error {error}");
    }
}

#[test]
fn singular_matrix_is_shifted_and_reported() {
    // without a0 every translation is in the kernel of G: the factorisation needs a shift
    let (faces, q) = bent_sphere(7);
    let n = q.len() / 3;
    let coefficients = H2Coefficients::new(0.0, 1.0, 1.0, 1.0, 1.0, 1.0);
    let metric = H2Metric::new(&faces, n, coefficients, Discretization::Standard).unwrap();
    let pattern = metric.matrix_pattern().unwrap();
    let factor = pattern.factor(&metric.matrix_values(&pattern, &q)).unwrap();
    assert!(factor.shift() > 0.0, "a singular G needs a shift");
    let mut values = metric.matrix_values(&pattern, &q);
    values[0] = f64::NAN;
    let error = pattern.factor(&values).unwrap_err().to_string();
    assert!(error.contains("not finite"), "{error}");
}
