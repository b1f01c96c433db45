//! The exact sparse Hessian of an H2 path energy `E = Σ_s E_s(q^s, q^{s+1})` with respect to
//! the interior frames `q¹ … q^{N−2}` (the endpoints fixed): block tridiagonal in time, with
//! diagonal blocks `∂²_Y E_{s−1} + ∂²_X E_s` and sub-diagonal blocks `∂_Y ∂_X E_s` of the step
//! Hessians ([`StepHessian`]), each on the vertex 2-ring. The lower-triangle pattern and its
//! symbolic Cholesky analysis are built once per frame count; each point only fills values,
//! two step Hessians at a time.

use std::sync::Arc;

use solvers::sparse::SymmetricPattern;

use crate::energy::h2::{H2Metric, PairPattern, StepHessian};
use crate::error::Error;
use crate::problem::solve::ExactHessian;

/// The Hessian of the registered path problem of `n_frames` frames between fixed endpoints.
pub struct PathHessian<'m> {
    metric: &'m H2Metric,
    pairs: Arc<PairPattern>,
    start: Vec<f64>,
    end: Vec<f64>,
    n_frames: usize,
    pattern: SymmetricPattern,
}

/// Which part of a step Hessian's 6 × 6 block a matrix block takes: `(row input, column
/// input)`, 0 for `X = q^s`, 1 for `Y = q^{s+1}`.
type Part = (usize, usize);

/// Calls `entry(row, col, part_block_index)` over the lower-triangle entries of a frame's
/// diagonal block (`diagonal`) or of the full sub-diagonal block, in a fixed order; `row` and
/// `col` are within the frame(s), `k` the index `3k + l` into the 3 × 3 vertex-pair block.
fn block_entries(
    pairs: &PairPattern,
    diagonal: bool,
    mut entry: impl FnMut(usize, usize, usize, usize),
) {
    for u in 0..pairs.n_vertices() {
        for (slot, &w) in (pairs.row_start(u)..).zip(pairs.row(u)) {
            let w = w as usize;
            for k in 0..3 {
                for l in 0..3 {
                    let (row, col) = (3 * u + k, 3 * w + l);
                    if !diagonal || row >= col {
                        entry(row, col, slot, 3 * k + l);
                    }
                }
            }
        }
    }
}

impl<'m> PathHessian<'m> {
    /// The pattern for `n_frames ≥ 3` frames from `start` to `end` (row-major `n × 3`).
    pub fn new(
        metric: &'m H2Metric,
        start: &[f64],
        end: &[f64],
        n_frames: usize,
    ) -> Result<Self, Error> {
        let pairs = metric.pair_pattern();
        let m = 3 * pairs.n_vertices();
        let free = n_frames.saturating_sub(2);
        let mut entries = Vec::new();
        for s in 0..free {
            block_entries(&pairs, true, |row, col, _, _| {
                entries.push((s * m + row, s * m + col));
            });
            if s + 1 < free {
                block_entries(&pairs, false, |row, col, _, _| {
                    entries.push(((s + 1) * m + row, s * m + col));
                });
            }
        }
        let pattern =
            SymmetricPattern::new(free * m, &entries).map_err(|e| Error::BadParameter {
                name: "path hessian".into(),
                message: e.to_string(),
            })?;
        Ok(PathHessian {
            metric,
            pairs,
            start: start.to_vec(),
            end: end.to_vec(),
            n_frames,
            pattern,
        })
    }

    /// The step Hessian of step `s` (frames `s`, `s + 1`) for the interior frames `x`.
    fn step(&self, x: &[f64], s: usize) -> StepHessian {
        let m = 3 * self.pairs.n_vertices();
        let frame = |i: usize| -> &[f64] {
            if i == 0 {
                &self.start
            } else if i == self.n_frames - 1 {
                &self.end
            } else {
                &x[(i - 1) * m..i * m]
            }
        };
        let tau = self.metric.tau(self.n_frames);
        self.metric
            .step_hessian(&self.pairs, frame(s), frame(s + 1), tau)
    }
}

/// Writes the sums of the `parts` of the step Hessians' blocks into `values` from `next` on,
/// in the order of [`block_entries`]; returns the position after them.
fn fill(
    pairs: &PairPattern,
    diagonal: bool,
    parts: &[(&StepHessian, Part)],
    values: &mut [f64],
    mut next: usize,
) -> usize {
    block_entries(pairs, diagonal, |_, _, slot, kl| {
        let (k, l) = (kl / 3, kl % 3);
        values[next] = parts
            .iter()
            .map(|(h, (a, b))| h.blocks()[slot][6 * (3 * a + k) + 3 * b + l])
            .sum();
        next += 1;
    });
    next
}

impl ExactHessian for PathHessian<'_> {
    fn pattern(&self) -> &SymmetricPattern {
        &self.pattern
    }

    fn values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        if values.len() != self.pattern.entries() {
            return false;
        }
        let free = self.n_frames.saturating_sub(2);
        let mut at = 0;
        let mut previous = self.step(x, 0);
        for s in 0..free {
            // free frame s is path frame s + 1, between steps s and s + 1
            let next = self.step(x, s + 1);
            let diagonal = [(&previous, (1, 1)), (&next, (0, 0))];
            at = fill(&self.pairs, true, &diagonal, values, at);
            if s + 1 < free {
                at = fill(&self.pairs, false, &[(&next, (1, 0))], values, at);
            }
            previous = next;
        }
        values.iter().all(|v| v.is_finite())
    }
}
