//! Every op: values against direct formulas, gradients and Hessian-vector
//! products against finite differences (f64, relative error ≤ 1e-6).

use std::sync::Arc;

use autodiff::check::{CheckOptions, check};
use autodiff::{DenseMatrix, Function, Scalar, Tape, Var, concat_cols, concat_rows, function};

const TOL: f64 = 1e-6;

/// A smooth nonlinear read-out so that linear ops get a non-trivial Hessian.
fn fin<'t, T: Scalar>(y: Var<'t, T>) -> Var<'t, T> {
    (y.sin() * y).sum()
}

/// Deterministic pseudo-random values in `[lo, hi)`.
fn values(n: usize, seed: u64, lo: f64, hi: f64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

fn assert_checked<F: Function>(name: &str, f: &F, x: &[f64]) {
    let r = check(f, x, &CheckOptions::default());
    r.assert_below(TOL, name);
}

fn eval(
    x: &[f64],
    rows: usize,
    cols: usize,
    f: impl for<'t> Fn(Var<'t, f64>) -> Var<'t, f64>,
) -> Vec<f64> {
    let tape = Tape::<f64>::new();
    let v = tape.constant(rows, cols, x);
    f(v).value()
}

#[test]
fn elementwise_binary_with_broadcasting() {
    let x = values(24, 1, 0.5, 2.0);
    // same shapes: x = [a (4x3), b (4x3)]
    let f = function!(24, |x| {
        let a = x.rows(0, 12).reshape(4, 3);
        let b = x.rows(12, 12).reshape(4, 3);
        fin(a + b) + fin(a - b) + fin(a * b) + fin(a / b)
    });
    assert_checked("binary same shape", &f, &x);
    // scalar and column broadcast on either side
    let f = function!(17, |x| {
        let a = x.rows(0, 12).reshape(4, 3);
        let s = x.rows(12, 1);
        let col = x.rows(13, 4);
        fin(a * s) + fin(s / a) + fin(a - col) + fin(col / a) + fin(col + s)
    });
    assert_checked("binary broadcast", &f, &x[..17]);
    let y = eval(&x[..17], 17, 1, |v| {
        let a = v.rows(0, 12).reshape(4, 3);
        let col = v.rows(13, 4);
        a / col
    });
    for r in 0..4 {
        for c in 0..3 {
            assert_eq!(y[r * 3 + c], x[r * 3 + c] / x[13 + r]);
        }
    }
}

#[test]
#[should_panic(expected = "mul: shapes 4x3 and 3x4 do not broadcast")]
fn binary_shape_mismatch_names_op_and_shapes() {
    let tape = Tape::<f64>::new();
    let a = tape.constant(4, 3, &[0.0; 12]);
    let b = tape.constant(3, 4, &[0.0; 12]);
    let _ = a * b;
}

#[test]
fn unary_functions() {
    let x = values(10, 2, 0.2, 0.9);
    let f = function!(10, |x| {
        fin(x.exp())
            + fin(x.ln())
            + fin(x.sqrt())
            + fin(x.powi(3))
            + fin(x.powi(-2))
            + fin(x.square())
            + fin(x.recip())
            + fin(-x)
            + fin(x.scale(2.5))
            + fin(x.add_scalar(-0.3))
            + fin(x * 1.5 + 0.25)
            + fin(x.sin())
            + fin(x.cos())
            + fin(x.acos())
            + fin(x.add_scalar(-0.55).abs())
            + fin(x.clamp_min(0.5))
    });
    // keep away from the kinks of abs (0.55) and clamp_min (0.5)
    let x: Vec<f64> = x
        .iter()
        .map(|&v| if (v - 0.5).abs() < 0.08 { v + 0.16 } else { v })
        .collect();
    assert_checked("unary", &f, &x);
    let y = eval(&x, 10, 1, |v| v.clamp_min(0.5));
    for (a, b) in y.iter().zip(&x) {
        assert_eq!(*a, b.max(0.5));
    }
    let y = eval(&x, 10, 1, |v| v.acos());
    for (a, b) in y.iter().zip(&x) {
        assert_eq!(*a, b.acos());
    }
}

#[test]
fn reductions() {
    let x = values(12, 3, -1.0, 1.0);
    let f = function!(12, |x| {
        let a = x.reshape(4, 3);
        let s = a.sum();
        (s * s) + s * s.sin() + a.dot(a.exp())
    });
    assert_checked("reductions", &f, &x);
    let tape = Tape::<f64>::new();
    let a = tape.constant(4, 3, &x);
    assert!((a.sum().item() - x.iter().sum::<f64>()).abs() < 1e-15);
}

#[test]
fn gather_scatter_slice_concat_reshape() {
    let x = values(15, 5, -1.0, 1.0);
    let idx: Arc<[u32]> = vec![4u32, 0, 2, 2, 1, 4].into();
    let f = function!(15; id2: Arc<[u32]> = idx.clone(); |x| {
        let a = x.reshape(5, 3);
        let g = a.gather_rows(id2);
        let s = g.scatter_add_rows(id2, 7);
        let blk = a.slice(1, 1, 3, 2);
        let cat_r = concat_rows(&[a.rows(0, 2), g, a.rows(4, 1)]);
        let cat_c = concat_cols(&[a.cols(2, 1), a, a.cols(0, 2)]);
        fin(g) + fin(s) + fin(blk) + fin(cat_r) + fin(cat_c)
    });
    assert_checked("structural", &f, &x);

    let g = eval(&x, 5, 3, |a| a.gather_rows(&idx));
    assert_eq!(&g[0..3], &x[12..15]);
    assert_eq!(&g[9..12], &x[6..9]);
    let s = eval(&x, 5, 3, |a| a.gather_rows(&idx).scatter_add_rows(&idx, 5));
    // row 2 gathered twice, row 4 twice, row 3 never
    assert_eq!(s[6], 2.0 * x[6]);
    assert_eq!(s[12], 2.0 * x[12]);
    assert_eq!(&s[9..12], &[0.0, 0.0, 0.0]);
    let c = eval(&x, 5, 3, |a| concat_cols(&[a.cols(2, 1), a]));
    assert_eq!(&c[0..4], &[x[2], x[0], x[1], x[2]]);
    let b = eval(&x, 5, 3, |a| a.slice(1, 1, 2, 2));
    assert_eq!(b, vec![x[4], x[5], x[7], x[8]]);
}

#[test]
#[should_panic(expected = "gather_rows: index 5 at position 1 is out of range for 5x3")]
fn gather_out_of_range_is_reported() {
    let tape = Tape::<f64>::new();
    let a = tape.constant(5, 3, &[0.0; 15]);
    let idx: Arc<[u32]> = vec![0u32, 5].into();
    let _ = a.gather_rows(&idx);
}

#[test]
fn dense_matrices() {
    let m = 4;
    let x = values(m * 2, 6, -1.0, 1.0);
    // rows > the dense backward block size so the blocked reduction is exercised
    let n = 2500;
    let dense = Arc::new(DenseMatrix::new(n, m, values(n * m, 7, -0.01, 0.01)));
    let f = function!(m * 2; d2: Arc<DenseMatrix> = dense.clone(); |x| {
        fin(x.reshape(4, 2).dense_matmul(d2))
    });
    assert_checked("dense matmul", &f, &x);

    let y = eval(&x, 4, 2, |a| a.dense_matmul(&dense));
    let expect: f64 = (0..m).map(|j| dense.data[7 * m + j] * x[j * 2 + 1]).sum();
    assert!((y[7 * 2 + 1] - expect).abs() < 1e-15);
}

#[test]
fn batched_vectors() {
    let x = values(24, 8, -1.0, 1.0);
    let f = function!(24, |x| {
        let a = x.rows(0, 12).reshape(4, 3);
        let b = x.rows(12, 12).reshape(4, 3);
        fin(a.row_dot(b))
            + fin(a.cross(b))
            + fin(a.row_norm())
            + fin(a.row_dot(a))
            + fin(a.cross(a.exp()))
    });
    assert_checked("batched vectors", &f, &x);
    let c = eval(&x, 8, 3, |v| v.rows(0, 4).cross(v.rows(4, 4)));
    let (a, b) = (&x[0..3], &x[12..15]);
    assert_eq!(c[0], a[1] * b[2] - a[2] * b[1]);
    assert_eq!(c[1], a[2] * b[0] - a[0] * b[2]);
    assert_eq!(c[2], a[0] * b[1] - a[1] * b[0]);
}

#[test]
fn batched_matrices() {
    let x = values(5 * 6 + 5 * 4, 9, -1.0, 1.0);
    let f = function!(50, |x| {
        let alpha = x.rows(0, 30).reshape(5, 6); // 3x2 per row
        let k = x.rows(30, 20).reshape(5, 4); // 2x2 per row
        let g = alpha.mat_tmul(alpha, 2, 3, 2); // αᵀα, SPD
        let gi = g.inv2();
        let m = gi.mat_mul(k, 2, 2, 2);
        let bt = alpha.mat_mul(alpha.mat_transpose(3, 2), 3, 2, 3); // ααᵀ
        fin(g.det2())
            + fin(gi)
            + fin(m.mat_mul(m, 2, 2, 2).trace(2))
            + fin(k.mat_transpose(2, 2) * k)
            + fin(bt.trace(3))
            + fin(alpha.mat_transpose(3, 2))
    });
    assert_checked("batched matrices", &f, &x);

    // values against nalgebra-free direct formulas (column-major storage)
    let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 3x2: columns (1,2,3), (4,5,6)
    let tape = Tape::<f64>::new();
    let al = tape.constant(1, 6, &a);
    let g = al.mat_tmul(al, 2, 3, 2).value();
    assert_eq!(g, vec![14.0, 32.0, 32.0, 77.0]);
    let m = tape.constant(1, 4, &[2.0, 1.0, 1.0, 3.0]);
    assert_eq!(m.det2().item(), 5.0);
    let inv = m.inv2().value();
    let prod = m.mat_mul(m.inv2(), 2, 2, 2).value();
    for (p, e) in prod.iter().zip([1.0, 0.0, 0.0, 1.0]) {
        assert!((p - e).abs() < 1e-15);
    }
    assert_eq!(inv[1], -0.2);
    assert_eq!(
        al.mat_transpose(3, 2).value(),
        vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0]
    );
    assert_eq!(m.trace(2).item(), 5.0);
}

#[test]
#[should_panic(expected = "mat_mul: operands 5x6 and 5x4: expected widths p·q and q·r")]
fn batched_width_mismatch_is_reported() {
    let tape = Tape::<f64>::new();
    let a = tape.constant(5, 6, &[0.0; 30]);
    let b = tape.constant(5, 4, &[0.0; 20]);
    let _ = a.mat_mul(b, 3, 2, 3);
}
