//! Linear maps with constant coefficients: the total sum, gathering,
//! scattering, slicing, reshaping and concatenating rows or columns, and a
//! constant dense matrix `A` applied as `Y = A X`. The backward rule of each is
//! its transpose. Totals are summed in fixed blocks (bit-identical for any
//! thread count).

use std::sync::Arc;

use rayon::prelude::*;

use crate::ops::Op;
use crate::par::{for_rows, sum};
use crate::{CustomOp, Scalar, Var, View};

/// A dense row-major `rows × cols` matrix of constants.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseMatrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

impl DenseMatrix {
    /// Panics when `data.len() != rows·cols`.
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Self {
        assert!(
            data.len() == rows * cols,
            "DenseMatrix: {rows}x{cols} needs {} values, got {}",
            rows * cols,
            data.len()
        );
        DenseMatrix { rows, cols, data }
    }
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }
}

/// The rules are for `y = op(x)` (several `x_p` for a concatenation).
#[derive(Clone, Debug)]
pub(crate) enum Linear {
    /// `y = Σ_i x_i` → 1×1; `x̄_i += ȳ`.
    Sum,
    /// `y_j = x_{idx[j]}` (rows); `x̄_{idx[j]} += ȳ_j`.
    Gather(Arc<[u32]>),
    /// `y_i = Σ_{j: idx[j] = i} x_j` (rows) into `n` rows; `x̄_j += ȳ_{idx[j]}`.
    ScatterAdd(Arc<[u32]>, usize),
    /// `y = x[row0 .. row0 + rows, col0 .. col0 + cols]`; `x̄[block] += ȳ`.
    Slice {
        row0: usize,
        col0: usize,
        rows: usize,
        cols: usize,
    },
    /// The same data as `rows × cols`; `x̄ += ȳ`.
    Reshape(usize, usize),
    /// `y = [x_1; x_2; …]`; `x̄_p += ȳ[rows of x_p]`.
    ConcatRows,
    /// `y = [x_1 x_2 …]`; `x̄_p += ȳ[columns of x_p]`.
    ConcatCols,
    /// `Y = A X`; `X̄ += Aᵀ Ȳ` (summed over blocks of rows of `A`, in order).
    Dense(Arc<DenseMatrix>),
}

/// Rows of `A` per partial product in `Aᵀ Ȳ` (fixed, so sums are deterministic).
const DENSE_BLOCK: usize = 1024;

/// The first `(position, index)` with an index outside `0..n`.
fn out_of_range(idx: &[u32], n: usize) -> Option<(usize, u32)> {
    idx.iter()
        .copied()
        .enumerate()
        .find(|&(_, i)| i as usize >= n)
}

/// Calls `f(part, first row, first column)` for each part of a concatenation.
fn parts<T>(x: &[View<'_, T>], rows_axis: bool, mut f: impl FnMut(usize, usize, usize)) {
    let mut offset = 0;
    for (p, v) in x.iter().enumerate() {
        if rows_axis {
            f(p, offset, 0);
            offset += v.rows;
        } else {
            f(p, 0, offset);
            offset += v.cols;
        }
    }
}

impl<T: Scalar> CustomOp<T> for Linear {
    fn name(&self) -> &'static str {
        match self {
            Linear::Sum => "sum",
            Linear::Gather(_) => "gather_rows",
            Linear::ScatterAdd(..) => "scatter_add_rows",
            Linear::Slice { .. } => "slice",
            Linear::Reshape(..) => "reshape",
            Linear::ConcatRows => "concat_rows",
            Linear::ConcatCols => "concat_cols",
            Linear::Dense(_) => "dense_matmul",
        }
    }

    fn output_shape(&self, s: &[(usize, usize)]) -> (usize, usize) {
        let name = CustomOp::<T>::name(self);
        let (r, c) = s[0];
        match self {
            Linear::Sum => (1, 1),
            Linear::Gather(idx) => {
                if let Some((j, i)) = out_of_range(idx, r) {
                    panic!("{name}: index {i} at position {j} is out of range for {r}x{c}");
                }
                (idx.len(), c)
            }
            Linear::ScatterAdd(idx, n) => {
                assert!(idx.len() == r, "{name}: {} indices for {r}x{c}", idx.len());
                if let Some((j, i)) = out_of_range(idx, *n) {
                    panic!("{name}: index {i} at position {j} is out of range for {n} output rows");
                }
                (*n, c)
            }
            &Linear::Slice {
                row0,
                col0,
                rows,
                cols,
            } => {
                assert!(
                    row0 + rows <= r && col0 + cols <= c,
                    "{name}: block {rows}x{cols} at ({row0}, {col0}) exceeds {r}x{c}"
                );
                (rows, cols)
            }
            &Linear::Reshape(rows, cols) => {
                assert!(
                    rows * cols == r * c,
                    "{name}: cannot view {r}x{c} as {rows}x{cols}"
                );
                (rows, cols)
            }
            Linear::ConcatRows => {
                if let Some(t) = s.iter().find(|t| t.1 != c) {
                    panic!(
                        "{name}: shapes {r}x{c} and {}x{} have different column counts",
                        t.0, t.1
                    );
                }
                (s.iter().map(|t| t.0).sum(), c)
            }
            Linear::ConcatCols => {
                if let Some(t) = s.iter().find(|t| t.0 != r) {
                    panic!(
                        "{name}: shapes {r}x{c} and {}x{} have different row counts",
                        t.0, t.1
                    );
                }
                (r, s.iter().map(|t| t.1).sum())
            }
            Linear::Dense(a) => {
                assert!(
                    r == a.cols,
                    "{name}: matrix {}x{} cannot multiply {r}x{c}",
                    a.rows,
                    a.cols
                );
                (a.rows, c)
            }
        }
    }

    fn forward(&self, x: &[View<'_, T>], out: &mut [T], _: &mut Vec<T>) {
        let (xv, cols) = (x[0].data, x[0].cols);
        match self {
            Linear::Sum => out[0] = sum(xv.len(), |i| xv[i]),
            Linear::Gather(idx) => for_rows(out, cols, |j, row| {
                row.copy_from_slice(x[0].row(idx[j] as usize));
            }),
            Linear::ScatterAdd(idx, _) => {
                out.fill(T::zero());
                for (j, &i) in idx.iter().enumerate() {
                    let i = i as usize;
                    for c in 0..cols {
                        out[i * cols + c] += xv[j * cols + c];
                    }
                }
            }
            &Linear::Slice {
                row0,
                col0,
                cols: w,
                ..
            } => for_rows(out, w, |i, row| {
                let s = (row0 + i) * cols + col0;
                row.copy_from_slice(&xv[s..s + w]);
            }),
            Linear::Reshape(..) => out.copy_from_slice(xv),
            Linear::ConcatRows | Linear::ConcatCols => {
                let width = x.iter().map(|v| v.cols).sum::<usize>();
                let width = if matches!(self, Linear::ConcatRows) {
                    cols
                } else {
                    width
                };
                parts(x, matches!(self, Linear::ConcatRows), |p, r0, c0| {
                    let v = x[p];
                    for r in 0..v.rows {
                        let s = (r0 + r) * width + c0;
                        out[s..s + v.cols].copy_from_slice(v.row(r));
                    }
                });
            }
            Linear::Dense(a) => for_rows(out, cols, |i, row| {
                row.fill(T::zero());
                for (j, &aij) in a.row(i).iter().enumerate() {
                    let aij = T::cst(aij);
                    for (c, o) in row.iter_mut().enumerate() {
                        *o += aij * xv[j * cols + c];
                    }
                }
            }),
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
        let cols = x[0].cols;
        if let Linear::ConcatRows | Linear::ConcatCols = self {
            let rows_axis = matches!(self, Linear::ConcatRows);
            let width = if rows_axis {
                cols
            } else {
                x.iter().map(|v| v.cols).sum()
            };
            return parts(x, rows_axis, |p, r0, c0| {
                if let Some(gp) = grads[p].as_deref_mut() {
                    let w = x[p].cols;
                    for_rows(gp, w, |r, row| {
                        let s = (r0 + r) * width + c0;
                        row.iter_mut().zip(&g[s..s + w]).for_each(|(v, &y)| *v += y);
                    });
                }
            });
        }
        let Some(gx) = grads[0].as_deref_mut() else {
            return;
        };
        match self {
            Linear::Sum => for_rows(gx, cols, |_, row| row.iter_mut().for_each(|v| *v += g[0])),
            Linear::Gather(idx) => {
                for (j, &i) in idx.iter().enumerate() {
                    let i = i as usize;
                    for c in 0..cols {
                        gx[i * cols + c] += g[j * cols + c];
                    }
                }
            }
            Linear::ScatterAdd(idx, _) => for_rows(gx, cols, |j, row| {
                let i = idx[j] as usize;
                for (c, v) in row.iter_mut().enumerate() {
                    *v += g[i * cols + c];
                }
            }),
            &Linear::Slice {
                row0,
                col0,
                rows,
                cols: w,
            } => {
                for r in 0..rows {
                    for c in 0..w {
                        gx[(row0 + r) * cols + col0 + c] += g[r * w + c];
                    }
                }
            }
            Linear::Reshape(..) => for_rows(gx, cols, |r, row| {
                for (c, v) in row.iter_mut().enumerate() {
                    *v += g[r * cols + c];
                }
            }),
            Linear::Dense(a) => {
                // Aᵀ Ȳ = Σ_blocks A_bᵀ Ȳ_b, blocks of rows combined in order.
                let partial: Vec<Vec<T>> = (0..a.rows.div_ceil(DENSE_BLOCK))
                    .into_par_iter()
                    .map(|b| {
                        let mut acc = vec![T::zero(); a.cols * cols];
                        for i in b * DENSE_BLOCK..((b + 1) * DENSE_BLOCK).min(a.rows) {
                            let gi = &g[i * cols..(i + 1) * cols];
                            for (j, &aij) in a.row(i).iter().enumerate() {
                                let aij = T::cst(aij);
                                for c in 0..cols {
                                    acc[j * cols + c] += aij * gi[c];
                                }
                            }
                        }
                        acc
                    })
                    .collect();
                for p in partial {
                    gx.iter_mut().zip(p).for_each(|(v, y)| *v += y);
                }
            }
            Linear::ConcatRows | Linear::ConcatCols => unreachable!("handled above"),
        }
    }
}

impl<'t, T: Scalar> Var<'t, T> {
    fn linear(self, op: Linear) -> Self {
        self.tape.record(Op::Linear(op), &[self])
    }
    /// `Σ_i x_i` over all elements → 1×1.
    pub fn sum(self) -> Self {
        self.linear(Linear::Sum)
    }
    /// `Σ_i x_i y_i` over all elements (same shapes) → 1×1.
    pub fn dot(self, other: Var<'t, T>) -> Self {
        assert!(
            self.shape() == other.shape(),
            "dot: shapes {:?} and {:?} differ",
            self.shape(),
            other.shape()
        );
        (self * other).sum()
    }
    /// Rows `idx[0], idx[1], …` of `self` → `idx.len() × cols`.
    pub fn gather_rows(self, idx: &Arc<[u32]>) -> Self {
        self.linear(Linear::Gather(idx.clone()))
    }
    /// Adds row `j` of `self` into row `idx[j]` of an `n_rows × cols` zero array.
    pub fn scatter_add_rows(self, idx: &Arc<[u32]>, n_rows: usize) -> Self {
        self.linear(Linear::ScatterAdd(idx.clone(), n_rows))
    }
    /// The block of `rows × cols` starting at `(row0, col0)`.
    pub fn slice(self, row0: usize, col0: usize, rows: usize, cols: usize) -> Self {
        self.linear(Linear::Slice {
            row0,
            col0,
            rows,
            cols,
        })
    }
    /// Rows `row0 .. row0 + rows` (all columns).
    pub fn rows(self, row0: usize, rows: usize) -> Self {
        let c = self.shape().1;
        self.slice(row0, 0, rows, c)
    }
    /// Columns `col0 .. col0 + cols` (all rows).
    pub fn cols(self, col0: usize, cols: usize) -> Self {
        let r = self.shape().0;
        self.slice(0, col0, r, cols)
    }
    /// The same row-major data viewed as `rows × cols`.
    pub fn reshape(self, rows: usize, cols: usize) -> Self {
        self.linear(Linear::Reshape(rows, cols))
    }
    /// `A X` for a constant dense `A` (`n × m`) and this `m × k` variable.
    pub fn dense_matmul(self, a: &Arc<DenseMatrix>) -> Self {
        self.linear(Linear::Dense(a.clone()))
    }
}

fn concat<'t, T: Scalar>(parts: &[Var<'t, T>], op: Linear) -> Var<'t, T> {
    let name = CustomOp::<T>::name(&op);
    let first = parts
        .first()
        .unwrap_or_else(|| panic!("{name}: no operands"));
    first.tape.record(Op::Linear(op), parts)
}

/// Stacks arrays with equal column counts on top of each other.
pub fn concat_rows<'t, T: Scalar>(parts: &[Var<'t, T>]) -> Var<'t, T> {
    concat(parts, Linear::ConcatRows)
}

/// Places arrays with equal row counts side by side.
pub fn concat_cols<'t, T: Scalar>(parts: &[Var<'t, T>]) -> Var<'t, T> {
    concat(parts, Linear::ConcatCols)
}
