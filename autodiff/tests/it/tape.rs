//! Tape mechanics: custom ops, dual numbers, buffer reuse, the finite-value
//! guard, HVPs on a per-face metric term, and thread-count independence.

use std::sync::Arc;

use autodiff::check::{CheckOptions, check};
use autodiff::{
    CustomOp, Dual, Function, Scalar, Tape, Var, View, concat_cols, function, gradient, hvp,
};

/// `Σ_i Σ_j exp(−|p_i − p_j|²)` over points `p` (rows×3): a fused pairwise op.
struct PairKernel;

impl<T: Scalar> CustomOp<T> for PairKernel {
    fn name(&self) -> &'static str {
        "pair_kernel"
    }
    fn output_shape(&self, inputs: &[(usize, usize)]) -> (usize, usize) {
        assert!(
            inputs.len() == 1 && inputs[0].1 == 3,
            "pair_kernel: expected one n x 3 input, got {inputs:?}"
        );
        (1, 1)
    }
    fn forward(&self, inputs: &[View<'_, T>], out: &mut [T], saved: &mut Vec<T>) {
        let p = inputs[0];
        saved.resize(p.data.len(), T::zero());
        let mut total = T::zero();
        for i in 0..p.rows {
            for j in 0..p.rows {
                let (a, b) = (p.row(i), p.row(j));
                let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
                let k = (-(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])).exp();
                total += k;
                // ∂/∂p_i of k(p_i, p_j) + k(p_j, p_i) is −4 k d
                for c in 0..3 {
                    saved[i * 3 + c] -= T::cst(4.0) * k * d[c];
                }
            }
        }
        out[0] = total;
    }
    fn backward(
        &self,
        _: &[View<'_, T>],
        _: &[T],
        saved: &[T],
        g: &[T],
        grads: &mut [Option<&mut [T]>],
    ) {
        if let Some(gp) = grads[0].as_deref_mut() {
            for (x, &s) in gp.iter_mut().zip(saved) {
                *x += g[0] * s;
            }
        }
    }
}

fn pseudo(n: usize, seed: u64) -> Vec<f64> {
    (0..n)
        .map(|i| ((i as f64 + 1.0) * (seed as f64 + 0.618)).sin())
        .collect()
}

#[test]
fn custom_op_gradient_and_hvp() {
    let f = function!(15, |x| {
        let p = x.reshape(5, 3);
        let k = x.tape().custom(Arc::new(PairKernel), &[p]);
        k * k.sqrt() + (p * p).sum()
    });
    check(&f, &pseudo(15, 3), &CheckOptions::default()).assert_below(1e-6, "custom op");
}

#[test]
fn custom_op_with_repeated_input() {
    struct Prod;
    impl<T: Scalar> CustomOp<T> for Prod {
        fn name(&self) -> &'static str {
            "prod"
        }
        fn output_shape(&self, s: &[(usize, usize)]) -> (usize, usize) {
            s[0]
        }
        fn forward(&self, x: &[View<'_, T>], out: &mut [T], _: &mut Vec<T>) {
            for (i, o) in out.iter_mut().enumerate() {
                *o = x[0].data[i] * x[1].data[i];
            }
        }
        fn backward(
            &self,
            x: &[View<'_, T>],
            _: &[T],
            _: &[T],
            g: &[T],
            grads: &mut [Option<&mut [T]>],
        ) {
            for (k, other) in [(0, 1), (1, 0)] {
                if let Some(gk) = grads[k].as_deref_mut() {
                    for i in 0..gk.len() {
                        gk[i] += g[i] * x[other].data[i];
                    }
                }
            }
        }
    }
    let mut tape = Tape::<f64>::new();
    let mut grad = vec![0.0; 4];
    let f = function!(4, |x| x.tape().custom(Arc::new(Prod), &[x, x]).sum());
    gradient(&f, &mut tape, &[1.0, 2.0, 3.0, 4.0], &mut grad);
    assert_eq!(grad, vec![2.0, 4.0, 6.0, 8.0]);
}

#[test]
fn dual_numbers_follow_calculus() {
    let x = Dual::new(0.7f64, 1.0);
    let checks: [(Dual<f64>, f64); 6] = [
        (x.exp(), 0.7f64.exp()),
        (x.ln(), 1.0 / 0.7),
        (x.sqrt(), 0.5 / 0.7f64.sqrt()),
        (x.powi(3), 3.0 * 0.49),
        (x.sin(), 0.7f64.cos()),
        (x.acos(), -1.0 / (1.0 - 0.49f64).sqrt()),
    ];
    for (i, (d, expect)) in checks.iter().enumerate() {
        assert!(
            (d.eps - expect).abs() < 1e-14,
            "case {i}: {} vs {expect}",
            d.eps
        );
    }
    let y = Dual::new(2.0, 0.0);
    assert_eq!((x / y).eps, 0.5);
    assert!(!Dual::new(1.0, f64::NAN).all_finite());
}

#[test]
fn tape_reuse_keeps_buffers_and_results() {
    let f = function!(300, |x| {
        let p = x.reshape(100, 3);
        (p.row_norm() * p.row_dot(p.exp())).sum()
    });
    let x = pseudo(300, 5);
    let mut tape = Tape::<f64>::new();
    let (mut g1, mut g2) = (vec![0.0; 300], vec![0.0; 300]);
    let v1 = gradient(&f, &mut tape, &x, &mut g1);
    let nodes = tape.len();
    let v2 = gradient(&f, &mut tape, &x, &mut g2);
    assert_eq!(v1.to_bits(), v2.to_bits());
    assert_eq!(g1, g2);
    assert_eq!(tape.len(), nodes);
}

#[test]
fn finite_guard_names_op_and_element() {
    let tape = Tape::<f64>::new();
    tape.set_finite_guard(true);
    let x = tape.var(4, 1, &[1.0, 2.0, -3.0, 4.0]);
    let y = x.exp();
    let z = x.ln();
    let _ = (y + z).sum();
    let nf = tape.first_non_finite().expect("ln(-3) is NaN");
    assert_eq!(nf.op, "ln");
    assert_eq!(nf.element, 2);
    assert_eq!(nf.node, z.index());
    assert!(!nf.in_backward);
    assert!(nf.to_string().contains("element 2"));

    let tape = Tape::<f64>::new();
    tape.set_finite_guard(true);
    let x = tape.var(2, 1, &[0.0, 1.0]);
    let y = x.sqrt().sum(); // finite value, infinite derivative at 0
    tape.backward(y);
    let nf = tape.first_non_finite().expect("d sqrt(0) is infinite");
    assert!(nf.in_backward);
    assert_eq!(nf.op, "sqrt");
    assert_eq!(nf.element, 0);
}

/// The H2-like per-face term `Σ_f √det g · tr((g⁻¹δg)²)` on one-forms.
pub struct MetricTerm {
    pub faces: Arc<[u32]>,
    pub n_vertices: usize,
}

impl Function for MetricTerm {
    fn dim(&self) -> usize {
        6 * self.n_vertices
    }
    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let n = self.n_vertices;
        let q0 = x.rows(0, 3 * n).reshape(n, 3);
        let q1 = x.rows(3 * n, 3 * n).reshape(n, 3);
        let one_form = |q: Var<'t, T>| {
            let c = q.gather_rows(&self.faces).reshape(self.faces.len() / 3, 9);
            let (a, b, d) = (c.cols(0, 3), c.cols(3, 3), c.cols(6, 3));
            concat_cols(&[b - a, d - a])
        };
        let (a0, a1) = (one_form(q0), one_form(q1));
        let am = (a0 + a1) * 0.5;
        let xi = a1 - a0;
        let g = am.mat_tmul(am, 2, 3, 2);
        let dg = am.mat_tmul(xi, 2, 3, 2) + xi.mat_tmul(am, 2, 3, 2);
        let m = g.inv2().mat_mul(dg, 2, 2, 2);
        (g.det2().sqrt() * m.mat_mul(m, 2, 2, 2).trace(2)).sum()
    }
}

fn strip(n: usize) -> (Vec<f64>, Arc<[u32]>) {
    // a zig-zag strip of triangles over a wavy surface
    let mut pos = Vec::new();
    for i in 0..n {
        let (u, v) = ((i / 2) as f64, (i % 2) as f64);
        pos.extend([u, v, 0.3 * (u * 0.7).sin() * (v + 0.5)]);
    }
    let mut faces = Vec::new();
    for i in 0..n - 2 {
        if i % 2 == 0 {
            faces.extend([i as u32, i as u32 + 1, i as u32 + 2]);
        } else {
            faces.extend([i as u32 + 1, i as u32, i as u32 + 2]);
        }
    }
    (pos, faces.into())
}

#[test]
fn per_face_metric_term_gradient_and_hvp() {
    let (p0, faces) = strip(12);
    let p1: Vec<f64> = p0
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.1 * ((i as f64) * 1.3).cos())
        .collect();
    let f = MetricTerm {
        faces,
        n_vertices: 12,
    };
    let x: Vec<f64> = p0.into_iter().chain(p1).collect();
    check(&f, &x, &CheckOptions::default()).assert_below(1e-6, "metric term");
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let n = 30_000;
    let (p0, faces) = strip(n);
    let p1: Vec<f64> = p0
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.05 * ((i as f64) * 0.37).sin())
        .collect();
    let f = MetricTerm {
        faces,
        n_vertices: n,
    };
    let x: Vec<f64> = p0.into_iter().chain(p1).collect();
    let v: Vec<f64> = (0..x.len()).map(|i| ((i as f64) * 0.11).cos()).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        pool.install(|| {
            let mut tape = Tape::<f64>::new();
            let mut dtape = Tape::<Dual<f64>>::new();
            let mut g = vec![0.0; x.len()];
            let mut hv = vec![0.0; x.len()];
            let val = gradient(&f, &mut tape, &x, &mut g);
            hvp(&f, &mut dtape, &x, &v, &mut hv, None);
            (
                val.to_bits(),
                g.iter().map(|a| a.to_bits()).collect::<Vec<_>>(),
                hv.iter().map(|a| a.to_bits()).collect::<Vec<_>>(),
            )
        })
    };
    let one = run(1);
    let two = run(2);
    assert!(one == two, "1-thread and 2-thread results differ");
}
