//! Sparse symmetric positive-definite systems on a fixed pattern, solved by a sparse Cholesky
//! factorisation (`faer`): the pattern, its value order and the fill-reducing symbolic analysis
//! (approximate minimum degree) are computed once; each new set of values is only a numeric
//! factorisation.
//!
//! A matrix is given by its lower-triangle entries as `(row, column)` index pairs with
//! `row ≥ column`; an index pair may repeat, its values are then summed (so per-element
//! contributions can be listed as they come). Every diagonal entry must be listed, which the
//! diagonal shift of [`SymmetricPattern::factor`] relies on.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};

/// Why a symmetric system could not be factorised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SparseError {
    /// An index pair lies above the diagonal or outside the matrix.
    #[error("entry {entry} at ({row}, {col}) is not in the lower triangle of a {n} × {n} matrix")]
    BadEntry {
        entry: usize,
        row: usize,
        col: usize,
        n: usize,
    },
    /// Some diagonal entry is not in the pattern.
    #[error("diagonal entry {index} is missing from the pattern")]
    MissingDiagonal { index: usize },
    /// The values do not match the pattern.
    #[error("{values} values for a pattern of {entries} entries")]
    ValueCount { values: usize, entries: usize },
    /// A value is NaN or infinite.
    #[error("value {entry} is not finite")]
    NonFinite { entry: usize },
    /// No Cholesky factorisation of `A + μ·diag` succeeded up to the largest shift tried.
    #[error(
        "singular or indefinite system: no factorisation with a diagonal shift up to {shift:e}"
    )]
    SingularSystem { shift: f64 },
    /// `faer` could not allocate or analyse the pattern.
    #[error("sparse factorisation: {0}")]
    Faer(String),
}

/// The lower-triangle pattern of a symmetric `n × n` matrix with its symbolic Cholesky analysis.
#[derive(Debug, Clone)]
pub struct SymmetricPattern {
    n: usize,
    entries: usize,
    symbolic: SymbolicSparseColMat<usize>,
    order: Argsort<usize>,
    analysis: SymbolicLlt<usize>,
    /// For every diagonal index, one entry (position in the entry list) that holds it.
    diagonal: Vec<usize>,
}

impl SymmetricPattern {
    /// The pattern of the entries `(row, col)`, `row ≥ col` (repeats allowed).
    pub fn new(n: usize, entries: &[(usize, usize)]) -> Result<Self, SparseError> {
        let mut diagonal = vec![usize::MAX; n];
        for (k, &(row, col)) in entries.iter().enumerate() {
            if row < col || row >= n {
                return Err(SparseError::BadEntry {
                    entry: k,
                    row,
                    col,
                    n,
                });
            }
            if row == col && diagonal[row] == usize::MAX {
                diagonal[row] = k;
            }
        }
        if let Some(index) = diagonal.iter().position(|&k| k == usize::MAX) {
            return Err(SparseError::MissingDiagonal { index });
        }
        let pairs: Vec<Pair<usize, usize>> = entries
            .iter()
            .map(|&(row, col)| Pair::new(row, col))
            .collect();
        let (symbolic, order) = SymbolicSparseColMat::try_new_from_indices(n, n, &pairs)
            .map_err(|e| SparseError::Faer(format!("{e:?}")))?;
        let analysis = SymbolicLlt::try_new(symbolic.as_ref(), Side::Lower)
            .map_err(|e| SparseError::Faer(format!("{e:?}")))?;
        Ok(SymmetricPattern {
            n,
            entries: entries.len(),
            symbolic,
            order,
            analysis,
            diagonal,
        })
    }

    /// The matrix size `n`.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The number of listed entries (with repeats), the length of a value array.
    pub fn entries(&self) -> usize {
        self.entries
    }

    /// Nonzeros of the lower triangle after summing repeats.
    pub fn nonzeros(&self) -> usize {
        self.symbolic.compute_nnz()
    }

    /// Factorises the matrix with these `values` (one per listed entry). When the plain
    /// factorisation fails (a pivot ≤ 0), retries with `A + μ·D`, `D = diag(|A_ii|)` (the
    /// Levenberg–Marquardt shift, unit-free), `μ = 10⁻¹⁰, 10⁻⁸, …, 10²`.
    pub fn factor(&self, values: &[f64]) -> Result<CholeskyFactor, SparseError> {
        if values.len() != self.entries {
            return Err(SparseError::ValueCount {
                values: values.len(),
                entries: self.entries,
            });
        }
        if let Some(entry) = values.iter().position(|v| !v.is_finite()) {
            return Err(SparseError::NonFinite { entry });
        }
        let matrix = |values: &[f64]| {
            SparseColMat::new_from_argsort(self.symbolic.clone(), &self.order, values)
                .map_err(|e| SparseError::Faer(format!("{e:?}")))
        };
        let attempt = |a: &SparseColMat<usize, f64>| {
            Llt::try_new_with_symbolic(self.analysis.clone(), a.as_ref(), Side::Lower).ok()
        };
        if let Some(llt) = attempt(&matrix(values)?) {
            return Ok(CholeskyFactor { llt, shift: 0.0 });
        }
        // |A_ii| after summing repeats
        let a = matrix(values)?;
        let diagonal_sum: Vec<f64> = (0..self.n).map(|i| diagonal_entry(&a, i).abs()).collect();
        let scale = diagonal_sum.iter().cloned().fold(0.0, f64::max);
        let mut shifted = values.to_vec();
        let mut mu = 1e-10;
        while mu <= 1e2 {
            shifted.copy_from_slice(values);
            for (&k, &d) in self.diagonal.iter().zip(&diagonal_sum) {
                // a zero diagonal is shifted relative to the largest one
                shifted[k] += mu * if d > 0.0 { d } else { scale.max(1.0) };
            }
            if let Some(llt) = attempt(&matrix(&shifted)?) {
                return Ok(CholeskyFactor { llt, shift: mu });
            }
            mu *= 100.0;
        }
        Err(SparseError::SingularSystem { shift: mu / 100.0 })
    }
}

/// `A_ii` of a lower-triangle column-major matrix.
fn diagonal_entry(a: &SparseColMat<usize, f64>, i: usize) -> f64 {
    let rows = a.row_idx_of_col_raw(i);
    let values = a.val_of_col(i);
    rows.iter().position(|&r| r == i).map_or(0.0, |k| values[k])
}

/// A numeric Cholesky factorisation `P(A + μD)Pᵀ = LLᵀ`.
#[derive(Debug, Clone)]
pub struct CholeskyFactor {
    llt: Llt<usize, f64>,
    shift: f64,
}

impl CholeskyFactor {
    /// The relative diagonal shift `μ` that was needed (0 for none).
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// Overwrites `b` with `(A + μD)⁻¹ b`.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = b.len();
        self.llt
            .solve_in_place(MatMut::from_column_major_slice_mut(b, n, 1));
    }
}
