//! Linear maps with constant coefficients: the total sum, gathering,
//! scattering, slicing, reshaping and concatenating rows or columns, and a
//! constant dense matrix `A` applied as `Y = A X`. The backward rule of each is
//! its transpose. Totals are summed in fixed blocks (bit-identical for any
//! thread count).
//!
//! All but the sum and the dense product only move rows ([`RowMap`]): the
//! forward pass copies them one way, the backward pass adds adjoint rows back.

use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;

use crate::ops::add_into;
use crate::par::{for_rows, sum};
use crate::{CustomOp, Scalar, View};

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
    let j = idx.iter().position(|&i| i as usize >= n)?;
    Some((j, idx[j]))
}

/// How a row-moving op pairs rows: row `j` (`width` wide) of its *packed*
/// array — the output of a gather or slice, each input of the other ops — is
/// at flat index `start + stride·i` of the *spread* array on the other side,
/// with `i = idx[j]` for a gather or scatter and `i = j` otherwise.
#[derive(Clone, Copy)]
struct RowMap<'a> {
    start: usize,
    stride: usize,
    width: usize,
    idx: Option<&'a [u32]>,
}

impl RowMap<'_> {
    /// The elements of the spread array paired with packed row `j`.
    fn at(self, j: usize) -> Range<usize> {
        let s = self.start + self.stride * self.idx.map_or(j, |idx| idx[j] as usize);
        s..s + self.width
    }

    /// `packed_j ⊕= spread[at(j)]` for every row `j`, in parallel; `op`
    /// copies (`copy_from_slice`) or adds ([`add_into`]).
    fn pull<T: Scalar>(
        self,
        packed: &mut [T],
        spread: &[T],
        op: impl Fn(&mut [T], &[T]) + Sync + Send,
    ) {
        for_rows(packed, self.width, |j, row| op(row, &spread[self.at(j)]));
    }

    /// `spread[at(j)] ⊕= packed_j` for every row `j`, in order of `j` (rows of
    /// a scatter may land on the same place).
    fn push<T: Scalar>(self, packed: &[T], spread: &mut [T], op: impl Fn(&mut [T], &[T])) {
        // (`packed` is empty when `width` is 0)
        for (j, row) in packed.chunks_exact(self.width.max(1)).enumerate() {
            op(&mut spread[self.at(j)], row);
        }
    }
}

impl Linear {
    /// The row maps of a row-moving op, one per input (none for the sum and
    /// the dense product).
    fn row_maps<'a, T>(&'a self, x: &[View<'_, T>]) -> Vec<RowMap<'a>> {
        let cols = x[0].cols;
        // (in field order)
        let map = |start, stride, width, idx| RowMap {
            start,
            stride,
            width,
            idx,
        };
        match self {
            Linear::Sum | Linear::Dense(_) => vec![],
            Linear::Gather(idx) | Linear::ScatterAdd(idx, _) => vec![map(0, cols, cols, Some(idx))],
            &Linear::Slice {
                row0,
                col0,
                cols: w,
                ..
            } => vec![map(row0 * cols + col0, cols, w, None)],
            Linear::Reshape(..) | Linear::ConcatRows | Linear::ConcatCols => {
                // input `p` is the block of the output after those of inputs `..p`
                let by_cols = matches!(self, Linear::ConcatCols);
                let stride = if by_cols {
                    x.iter().map(|v| v.cols).sum()
                } else {
                    cols
                };
                let mut start = 0;
                x.iter()
                    .map(|v| {
                        let m = map(start, stride, v.cols, None);
                        start += if by_cols { v.cols } else { v.rows * cols };
                        m
                    })
                    .collect()
            }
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
        let copy = <[T]>::copy_from_slice;
        match self {
            Linear::Sum => out[0] = sum(xv.len(), |i| xv[i]),
            Linear::Gather(_) | Linear::Slice { .. } => self.row_maps(x)[0].pull(out, xv, copy),
            Linear::ScatterAdd(..) => {
                out.fill(T::zero());
                self.row_maps(x)[0].push(xv, out, add_into);
            }
            Linear::Reshape(..) => out.copy_from_slice(xv), // (one block)
            Linear::ConcatRows | Linear::ConcatCols => {
                for (v, m) in x.iter().zip(self.row_maps(x)) {
                    m.push(v.data, out, copy);
                }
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
        // a row move's transpose: what the forward pass pulled is pushed back
        let pulled = matches!(self, Linear::Gather(_) | Linear::Slice { .. });
        for (m, gv) in self.row_maps(x).into_iter().zip(grads.iter_mut()) {
            match gv.as_deref_mut() {
                Some(gv) if pulled => m.push(g, gv, add_into),
                Some(gv) => m.pull(gv, g, add_into),
                None => {}
            }
        }
        match (self, grads[0].as_deref_mut()) {
            (Linear::Sum, Some(gx)) => {
                for_rows(gx, cols, |_, row| row.iter_mut().for_each(|v| *v += g[0]))
            }
            (Linear::Dense(a), Some(gx)) => {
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
                partial.iter().for_each(|p| add_into(gx, p));
            }
            _ => {} // a row move (done above) or no gradient needed
        }
    }
}
