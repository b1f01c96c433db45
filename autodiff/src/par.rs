//! Deterministic data parallelism: work is cut into fixed-size blocks that do
//! not depend on the number of threads, and reductions combine block results
//! in block order, so results are bit-identical for any thread count.

use rayon::prelude::*;

use crate::Scalar;

/// Rows per parallel task; also the cut-off below which an op runs serially.
const ROWS_PER_TASK: usize = 2048;
/// Elements per block of a deterministic sum.
const SUM_BLOCK: usize = 4096;

/// Calls `f(row, out_row)` for every row of `out` (row width `width`),
/// in parallel for large arrays.
pub(crate) fn for_rows<T, F>(out: &mut [T], width: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    if width == 0 || out.is_empty() {
        return;
    }
    let task = |(c, chunk): (usize, &mut [T])| {
        for (k, row) in chunk.chunks_exact_mut(width).enumerate() {
            f(c * ROWS_PER_TASK + k, row);
        }
    };
    let chunk = width * ROWS_PER_TASK;
    if out.len() <= chunk {
        task((0, out));
    } else {
        out.par_chunks_mut(chunk).enumerate().for_each(task);
    }
}

/// As [`for_rows`] over two arrays of the same shape: `f(row, a_row, b_row)`.
pub(crate) fn for_rows2<T, F>(a: &mut [T], b: &mut [T], width: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T], &mut [T]) + Sync + Send,
{
    if width == 0 || a.is_empty() {
        return;
    }
    let task = |(c, (a, b)): (usize, (&mut [T], &mut [T]))| {
        let rows = a.chunks_exact_mut(width).zip(b.chunks_exact_mut(width));
        for (k, (ra, rb)) in rows.enumerate() {
            f(c * ROWS_PER_TASK + k, ra, rb);
        }
    };
    let chunk = width * ROWS_PER_TASK;
    if a.len() <= chunk {
        task((0, (a, b)));
    } else {
        let pairs = a.par_chunks_mut(chunk).zip(b.par_chunks_mut(chunk));
        pairs.enumerate().for_each(task);
    }
}

/// `Σ_{i<n} f(i)` summed in fixed blocks, combined in order.
pub(crate) fn sum<T: Scalar, F>(n: usize, f: F) -> T
where
    F: Fn(usize) -> T + Sync + Send,
{
    let block_sum = |b: usize| {
        let end = ((b + 1) * SUM_BLOCK).min(n);
        let mut s = T::zero();
        for i in b * SUM_BLOCK..end {
            s += f(i);
        }
        s
    };
    let blocks = n.div_ceil(SUM_BLOCK);
    if blocks <= 1 {
        return block_sum(0);
    }
    let partial: Vec<T> = (0..blocks).into_par_iter().map(block_sum).collect();
    partial.into_iter().fold(T::zero(), |a, b| a + b)
}
