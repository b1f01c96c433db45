//! Per-row small-vector and small-matrix algebra, for arrays that hold one
//! small object per row (a face's 3-vector, its 3×2 one-form, its 2×2 metric).
//! Matrices are stored **column-major** within a row: a `p × q` matrix `M`
//! occupies `p·q` columns with `M(i, j)` at column `i + j·p`, so the one-form
//! `α = [e1 e2]` is just `concat_cols(&[e1, e2])`.

use crate::ops::add_into;
use crate::par::for_rows;
use crate::{CustomOp, Scalar, View};

/// Row-wise ops of one operand `a` (and a second `b` for the first three);
/// the rules are for `y = op(a, b)` in one row.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Batched {
    /// `y = a · b`; `ā += ȳ b`, `b̄ += ȳ a`.
    RowDot,
    /// `y = a × b` (3-vectors); `ā += b × ȳ`, `b̄ += ȳ × a`.
    Cross,
    /// `C = op(A) B` with `op(A)` `p × q` (`A` stored `q × p` when `ta`) and
    /// `B` `q × r`; `Ā += C̄ Bᵀ` (transposed back when `ta`), `B̄ += op(A)ᵀ C̄`.
    MatMul {
        p: usize,
        q: usize,
        r: usize,
        ta: bool,
    },
    /// `y = |a|`; `ā += ȳ a / y` (0 at the zero vector).
    RowNorm,
    /// `Mᵀ` of a `p × q` matrix; `M̄ += Ȳᵀ`.
    Transpose { p: usize, q: usize },
    /// `det M` of a 2×2 matrix; `M̄ += ȳ cof(M)`.
    Det2,
    /// `Y = M⁻¹` of a 2×2 matrix; `M̄ −= Yᵀ Ȳ Yᵀ`.
    Inv2,
    /// `tr M` of a `k × k` matrix; `M̄_ii += ȳ`.
    Trace { k: usize },
}

impl Batched {
    /// Storage index of `op(A)(i, l)` for [`Batched::MatMul`].
    #[inline(always)]
    fn a_at(ta: bool, p: usize, q: usize, i: usize, l: usize) -> usize {
        if ta { l + i * q } else { i + l * p }
    }

    /// The output width for operand widths `wa`, `wb`, or what the op expects.
    fn out_width(self, wa: usize, wb: usize) -> Result<usize, &'static str> {
        let need = |ok: bool, what| if ok { Ok(()) } else { Err(what) };
        match self {
            Batched::RowDot => need(wa == wb, "rows of equal width").map(|_| 1),
            Batched::Cross => need(wa == 3 && wb == 3, "3-vectors").map(|_| 3),
            Batched::MatMul { p, q, r, .. } => {
                need(wa == p * q && wb == q * r, "widths p·q and q·r").map(|_| p * r)
            }
            Batched::RowNorm => Ok(1),
            Batched::Transpose { p, q } => need(wa == p * q, "width p·q").map(|_| p * q),
            Batched::Det2 => need(wa == 4, "2x2 matrices (width 4)").map(|_| 1),
            Batched::Inv2 => need(wa == 4, "2x2 matrices (width 4)").map(|_| 4),
            Batched::Trace { k } => need(wa == k * k, "k·k").map(|_| 1),
        }
    }

    /// Writes one row `y` of the output (`b` is empty for one-operand ops).
    #[inline(always)]
    fn forward_row<T: Scalar>(self, a: &[T], b: &[T], y: &mut [T]) {
        match self {
            Batched::RowDot => y[0] = a.iter().zip(b).map(|(&x, &z)| x * z).sum(),
            Batched::Cross => y.copy_from_slice(&cross(a, b)),
            Batched::MatMul { p, q, r, ta } => {
                for i in 0..p {
                    for j in 0..r {
                        let mut s = T::zero();
                        for l in 0..q {
                            s += a[Self::a_at(ta, p, q, i, l)] * b[l + j * q];
                        }
                        y[i + j * p] = s;
                    }
                }
            }
            Batched::RowNorm => y[0] = a.iter().map(|&x| x * x).sum::<T>().sqrt(),
            Batched::Transpose { p, q } => {
                for i in 0..p {
                    for j in 0..q {
                        y[j + i * q] = a[i + j * p];
                    }
                }
            }
            Batched::Det2 => y[0] = a[0] * a[3] - a[2] * a[1],
            Batched::Inv2 => {
                let inv = (a[0] * a[3] - a[2] * a[1]).recip();
                y.copy_from_slice(&[a[3] * inv, -a[1] * inv, -a[2] * inv, a[0] * inv]);
            }
            Batched::Trace { k } => y[0] = (0..k).map(|i| a[i + i * k]).sum(),
        }
    }

    /// Adds one row's contribution to the adjoint row `gx` of operand
    /// `operand` (0 for `a`, 1 for `b`; `b` is empty for one-operand ops).
    #[inline(always)]
    fn backward_row<T: Scalar>(
        self,
        operand: usize,
        (a, b, y, g): (&[T], &[T], &[T], &[T]),
        gx: &mut [T],
    ) {
        let scaled =
            |gx: &mut [T], s: T, c: &[T]| gx.iter_mut().zip(c).for_each(|(x, &z)| *x += s * z);
        match self {
            Batched::RowDot => scaled(gx, g[0], if operand == 0 { b } else { a }),
            Batched::Cross if operand == 0 => add_into(gx, &cross(b, g)),
            Batched::Cross => add_into(gx, &cross(g, a)),
            Batched::MatMul { p, q, r, ta } if operand == 0 => {
                for i in 0..p {
                    for l in 0..q {
                        let mut s = T::zero();
                        for j in 0..r {
                            s += g[i + j * p] * b[l + j * q];
                        }
                        gx[Self::a_at(ta, p, q, i, l)] += s;
                    }
                }
            }
            Batched::MatMul { p, q, r, ta } => {
                for l in 0..q {
                    for j in 0..r {
                        let mut s = T::zero();
                        for i in 0..p {
                            s += a[Self::a_at(ta, p, q, i, l)] * g[i + j * p];
                        }
                        gx[l + j * q] += s;
                    }
                }
            }
            Batched::RowNorm => {
                if y[0] > T::zero() {
                    scaled(gx, g[0] / y[0], a);
                }
            }
            Batched::Transpose { p, q } => {
                for i in 0..p {
                    for j in 0..q {
                        gx[i + j * p] += g[j + i * q];
                    }
                }
            }
            Batched::Det2 => {
                gx[0] += g[0] * a[3];
                gx[1] -= g[0] * a[2];
                gx[2] -= g[0] * a[1];
                gx[3] += g[0] * a[0];
            }
            Batched::Inv2 => {
                let (y00, y10, y01, y11) = (y[0], y[1], y[2], y[3]);
                let (g00, g10, g01, g11) = (g[0], g[1], g[2], g[3]);
                // W = Ȳ Yᵀ
                let w00 = g00 * y00 + g01 * y01;
                let w10 = g10 * y00 + g11 * y01;
                let w01 = g00 * y10 + g01 * y11;
                let w11 = g10 * y10 + g11 * y11;
                // Yᵀ W
                gx[0] -= y00 * w00 + y10 * w10;
                gx[1] -= y01 * w00 + y11 * w10;
                gx[2] -= y00 * w01 + y10 * w11;
                gx[3] -= y01 * w01 + y11 * w11;
            }
            Batched::Trace { k } => (0..k).for_each(|i| gx[i + i * k] += g[0]),
        }
    }
}

#[inline(always)]
fn cross<T: Scalar>(a: &[T], b: &[T]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Row `r` of operand `k` (empty when there is none).
#[inline(always)]
fn row<'a, T>(x: &[View<'a, T>], k: usize, r: usize) -> &'a [T] {
    x.get(k).map_or(&[], |v| v.row(r))
}

impl<T: Scalar> CustomOp<T> for Batched {
    fn name(&self) -> &'static str {
        match self {
            Batched::RowDot => "row_dot",
            Batched::Cross => "cross",
            Batched::MatMul { ta: false, .. } => "mat_mul",
            Batched::MatMul { ta: true, .. } => "mat_tmul",
            Batched::RowNorm => "row_norm",
            Batched::Transpose { .. } => "batched_transpose",
            Batched::Det2 => "det2",
            Batched::Inv2 => "inv2",
            Batched::Trace { .. } => "trace",
        }
    }

    fn output_shape(&self, s: &[(usize, usize)]) -> (usize, usize) {
        let ((ra, wa), (rb, wb)) = (s[0], *s.get(1).unwrap_or(&s[0]));
        let name = CustomOp::<T>::name(self);
        match self.out_width(wa, wb) {
            Ok(w) if ra == rb => (ra, w),
            Ok(_) => panic!("{name}: operands {ra}x{wa} and {rb}x{wb} have different row counts"),
            Err(what) => panic!("{name}: operands {ra}x{wa} and {rb}x{wb}: expected {what}"),
        }
    }

    fn forward(&self, x: &[View<'_, T>], out: &mut [T], _: &mut Vec<T>) {
        let w = out.len() / x[0].rows.max(1);
        for_rows(out, w, |r, y| {
            self.forward_row(row(x, 0, r), row(x, 1, r), y)
        });
    }

    fn backward(
        &self,
        x: &[View<'_, T>],
        y: &[T],
        _: &[T],
        g: &[T],
        grads: &mut [Option<&mut [T]>],
    ) {
        let w = y.len() / x[0].rows.max(1);
        // One parallel pass per operand.
        for (k, gk) in grads.iter_mut().enumerate() {
            if let Some(gk) = gk.as_deref_mut() {
                for_rows(gk, x[k].cols, |r, gr| {
                    let out = r * w..(r + 1) * w;
                    let rows = (row(x, 0, r), row(x, 1, r), &y[out.clone()], &g[out]);
                    self.backward_row(k, rows, gr);
                });
            }
        }
    }
}
