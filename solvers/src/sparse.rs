//! Sparse linear systems on a fixed pattern (`faer`): symmetric positive-definite ones by a
//! sparse Cholesky factorisation ([`SymmetricPattern`]), general square ones by a sparse LU
//! factorisation with partial pivoting ([`GeneralPattern`]). The pattern, its value order and the
//! fill-reducing symbolic analysis (approximate minimum degree for Cholesky, COLAMD for LU) are
//! computed once; each new set of values is only a numeric factorisation.
//!
//! A matrix is given by its entries as `(row, column)` index pairs; an index pair may repeat, its
//! values are then summed (so per-element contributions can be listed as they come). A symmetric
//! matrix lists its lower triangle only (`row ≥ column`) and every diagonal entry, which the
//! diagonal shift of [`SymmetricPattern::factor`] relies on.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::LuError;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};

use crate::objective::assert_len;

/// The Levenberg–Marquardt shifts `μ` tried by [`SymmetricPattern::factor`], in order.
const SHIFTS: [f64; 7] = [1e-10, 1e-8, 1e-6, 1e-4, 1e-2, 1.0, 1e2];

/// Why a sparse system could not be set up, factorised or solved.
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
    /// An index pair lies outside the matrix.
    #[error("entry {entry} at ({row}, {col}) is outside a {n} × {n} matrix")]
    OutOfRange {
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
    /// LU: a zero pivot, a solve with a non-finite result (`condition = ∞`), or a matrix
    /// singular to working precision, with an estimated `κ₁(A) = ‖A‖₁‖A⁻¹‖₁ ≥ 1/ε`.
    #[error("singular matrix: estimated condition number {condition:e} is at least 1/ε")]
    SingularMatrix { condition: f64 },
    /// `faer` could not allocate or analyse the pattern.
    #[error("sparse factorisation: {0}")]
    Faer(String),
}

/// The entry list of an `n × n` pattern: the summed symbolic structure and the order that maps
/// listed values (repeats included) onto it.
#[derive(Debug, Clone)]
struct Layout {
    n: usize,
    entries: usize,
    symbolic: SymbolicSparseColMat<usize>,
    order: Argsort<usize>,
}

impl Layout {
    /// The layout of `entries` (already checked to lie in the matrix).
    fn new(n: usize, entries: &[(usize, usize)]) -> Result<Self, SparseError> {
        let pairs: Vec<Pair<usize, usize>> = entries
            .iter()
            .map(|&(row, col)| Pair::new(row, col))
            .collect();
        let (symbolic, order) = SymbolicSparseColMat::try_new_from_indices(n, n, &pairs)
            .map_err(|e| SparseError::Faer(format!("{e:?}")))?;
        Ok(Layout {
            n,
            entries: entries.len(),
            symbolic,
            order,
        })
    }

    /// The matrix with these values (one per listed entry, all finite), repeats summed.
    fn matrix(&self, values: &[f64]) -> Result<SparseColMat<usize, f64>, SparseError> {
        if values.len() != self.entries {
            return Err(SparseError::ValueCount {
                values: values.len(),
                entries: self.entries,
            });
        }
        if let Some(entry) = values.iter().position(|v| !v.is_finite()) {
            return Err(SparseError::NonFinite { entry });
        }
        SparseColMat::new_from_argsort(self.symbolic.clone(), &self.order, values)
            .map_err(|e| SparseError::Faer(format!("{e:?}")))
    }
}

/// The lower-triangle pattern of a symmetric `n × n` matrix with its symbolic Cholesky analysis.
#[derive(Debug, Clone)]
pub struct SymmetricPattern {
    layout: Layout,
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
        let layout = Layout::new(n, entries)?;
        let analysis = SymbolicLlt::try_new(layout.symbolic.as_ref(), Side::Lower)
            .map_err(|e| SparseError::Faer(format!("{e:?}")))?;
        Ok(SymmetricPattern {
            layout,
            analysis,
            diagonal,
        })
    }

    /// The matrix size `n`.
    pub fn dim(&self) -> usize {
        self.layout.n
    }

    /// The number of listed entries (with repeats), the length of a value array.
    pub fn entries(&self) -> usize {
        self.layout.entries
    }

    /// Nonzeros of the lower triangle after summing repeats.
    pub fn nonzeros(&self) -> usize {
        self.layout.symbolic.compute_nnz()
    }

    /// Factorises the matrix with these `values` (one per listed entry). When the plain
    /// factorisation fails (a pivot ≤ 0), retries with `A + μ·D`, `D = diag(|A_ii|)` (the
    /// Levenberg–Marquardt shift, unit-free), `μ = 10⁻¹⁰, 10⁻⁸, …, 10²`.
    pub fn factor(&self, values: &[f64]) -> Result<CholeskyFactor, SparseError> {
        let a = self.layout.matrix(values)?;
        match Llt::try_new_with_symbolic(self.analysis.clone(), a.as_ref(), Side::Lower) {
            Ok(llt) => Ok(CholeskyFactor { llt, shift: 0.0 }),
            Err(_) => self.factor_shifted(values, &a, 0.0),
        }
    }

    /// Factorises `A + μ·D` (as [`factor`](Self::factor)) with the first `μ` of
    /// `10⁻¹⁰, 10⁻⁸, …, 10²` that is larger than `shift` and gives a factorisation: a retry with
    /// a larger shift than a previous factor's [`CholeskyFactor::shift`].
    pub fn factor_shift_above(
        &self,
        values: &[f64],
        shift: f64,
    ) -> Result<CholeskyFactor, SparseError> {
        self.factor_shifted(values, &self.layout.matrix(values)?, shift)
    }

    /// `y = A x` for the symmetric matrix with these `values` (repeats summed).
    pub fn multiply(&self, values: &[f64], x: &[f64], y: &mut [f64]) -> Result<(), SparseError> {
        let n = self.layout.n;
        assert_len("SymmetricPattern::multiply", "x", x.len(), n);
        assert_len("SymmetricPattern::multiply", "y", y.len(), n);
        let a = self.layout.matrix(values)?;
        y.iter_mut().for_each(|v| *v = 0.0);
        for col in 0..n {
            for (&row, &v) in a.row_idx_of_col_raw(col).iter().zip(a.val_of_col(col)) {
                y[row] += v * x[col];
                if row != col {
                    y[col] += v * x[row];
                }
            }
        }
        Ok(())
    }

    /// The first factorisation of `A + μD` for the shifts `μ` of [`SHIFTS`] above `shift`; `a`
    /// is the matrix of `values`.
    fn factor_shifted(
        &self,
        values: &[f64],
        a: &SparseColMat<usize, f64>,
        shift: f64,
    ) -> Result<CholeskyFactor, SparseError> {
        // |A_ii| after summing repeats
        let diagonal_sum: Vec<f64> = (0..self.layout.n)
            .map(|i| diagonal_entry(a, i).abs())
            .collect();
        let scale = diagonal_sum.iter().cloned().fold(0.0, f64::max);
        let mut shifted = values.to_vec();
        for &mu in SHIFTS.iter().filter(|&&mu| mu > shift) {
            shifted.copy_from_slice(values);
            for (&k, &d) in self.diagonal.iter().zip(&diagonal_sum) {
                // a zero diagonal is shifted relative to the largest one
                shifted[k] += mu * if d > 0.0 { d } else { scale.max(1.0) };
            }
            let a = self.layout.matrix(&shifted)?;
            if let Ok(llt) =
                Llt::try_new_with_symbolic(self.analysis.clone(), a.as_ref(), Side::Lower)
            {
                return Ok(CholeskyFactor { llt, shift: mu });
            }
        }
        Err(SparseError::SingularSystem {
            shift: SHIFTS[SHIFTS.len() - 1],
        })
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

/// The pattern of a general square `n × n` matrix with its symbolic LU analysis.
#[derive(Debug, Clone)]
pub struct GeneralPattern {
    layout: Layout,
    analysis: SymbolicLu<usize>,
}

impl GeneralPattern {
    /// The pattern of the entries `(row, col)`, both `< n` (repeats allowed).
    pub fn new(n: usize, entries: &[(usize, usize)]) -> Result<Self, SparseError> {
        if let Some(entry) = entries.iter().position(|&(row, col)| row >= n || col >= n) {
            let (row, col) = entries[entry];
            return Err(SparseError::OutOfRange { entry, row, col, n });
        }
        let layout = Layout::new(n, entries)?;
        let analysis = SymbolicLu::try_new(layout.symbolic.as_ref())
            .map_err(|e| SparseError::Faer(format!("{e:?}")))?;
        Ok(GeneralPattern { layout, analysis })
    }

    /// The matrix size `n`.
    pub fn dim(&self) -> usize {
        self.layout.n
    }

    /// The number of listed entries (with repeats), the length of a value array.
    pub fn entries(&self) -> usize {
        self.layout.entries
    }

    /// Nonzeros after summing repeats.
    pub fn nonzeros(&self) -> usize {
        self.layout.symbolic.compute_nnz()
    }

    /// Factorises the matrix with these `values` (one per listed entry): `PAQ = LU` with the
    /// column order `Q` of the analysis and row pivoting `P`. Fails with
    /// [`SparseError::SingularMatrix`] on a zero pivot or when the estimated condition number
    /// `κ₁(A) = ‖A‖₁‖A⁻¹‖₁` ([`LuFactor::condition`]) is at least `1/ε`; the estimate costs
    /// at most 11 solves with the factors.
    pub fn factor(&self, values: &[f64]) -> Result<LuFactor, SparseError> {
        let n = self.layout.n;
        let a = self.layout.matrix(values)?;
        let lu = match Lu::try_new_with_symbolic(self.analysis.clone(), a.as_ref()) {
            Ok(lu) => lu,
            Err(LuError::SymbolicSingular { .. }) => {
                return Err(SparseError::SingularMatrix {
                    condition: f64::INFINITY,
                });
            }
            Err(LuError::Generic(e)) => return Err(SparseError::Faer(format!("{e:?}"))),
        };
        let norm = (0..n)
            .map(|j| a.val_of_col(j).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let condition = match inverse_norm_estimate(&lu, n) {
            Some(inverse) if norm > 0.0 => norm * inverse,
            Some(_) if n == 0 => 0.0,
            _ => f64::INFINITY,
        };
        if condition * f64::EPSILON >= 1.0 {
            return Err(SparseError::SingularMatrix { condition });
        }
        Ok(LuFactor { lu, n, condition })
    }
}

/// A numeric LU factorisation `PAQ = LU` of a [`GeneralPattern`] matrix.
#[derive(Debug, Clone)]
pub struct LuFactor {
    lu: Lu<usize, f64>,
    n: usize,
    condition: f64,
}

impl LuFactor {
    /// The estimated condition number `κ₁(A) = ‖A‖₁‖A⁻¹‖₁`: a lower bound, usually within a
    /// factor 3 of it, below `1/ε`.
    pub fn condition(&self) -> f64 {
        self.condition
    }

    /// Overwrites `b` with `A⁻¹b`. On an error `b` is left unchanged: `NonFinite` for a
    /// non-finite entry of `b`, `SingularMatrix` (condition ∞) when the solution overflows.
    ///
    /// # Panics
    /// If `b.len() != n`.
    pub fn solve_in_place(&self, b: &mut [f64]) -> Result<(), SparseError> {
        self.solve("LuFactor::solve_in_place", b, false)
    }

    /// Overwrites `b` with `A⁻ᵀb`, otherwise as [`solve_in_place`](Self::solve_in_place).
    ///
    /// # Panics
    /// If `b.len() != n`.
    pub fn solve_transpose_in_place(&self, b: &mut [f64]) -> Result<(), SparseError> {
        self.solve("LuFactor::solve_transpose_in_place", b, true)
    }

    fn solve(&self, function: &str, b: &mut [f64], transpose: bool) -> Result<(), SparseError> {
        assert_len(function, "b", b.len(), self.n);
        if let Some(entry) = b.iter().position(|v| !v.is_finite()) {
            return Err(SparseError::NonFinite { entry });
        }
        let mut x = b.to_vec();
        let m = MatMut::from_column_major_slice_mut(&mut x, self.n, 1);
        if transpose {
            self.lu.solve_transpose_in_place(m);
        } else {
            self.lu.solve_in_place(m);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SparseError::SingularMatrix {
                condition: f64::INFINITY,
            });
        }
        b.copy_from_slice(&x);
        Ok(())
    }
}

/// A lower bound of `‖A⁻¹‖₁` from the LU factors by Hager's method with Higham's extra test
/// vector (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., Algorithm 15.4,
/// LAPACK `dlacon`): at most 5 steps of `y = A⁻¹x`, `z = A⁻ᵀ sign(y)`, `x = e_j` with
/// `|z_j| = ‖z‖∞` while `‖z‖∞ > zᵀx`, the estimate `‖y‖₁`; then the larger of it and
/// `2‖A⁻¹b‖₁ / 3n`, `b_i = (−1)^i (1 + i/(n − 1))`. Usually within a factor 3 of the true norm;
/// `None` when a solve is not finite (a zero pivot).
fn inverse_norm_estimate(lu: &Lu<usize, f64>, n: usize) -> Option<f64> {
    if n == 0 {
        return Some(0.0);
    }
    let solve = |v: &mut [f64], transpose: bool| {
        let m = MatMut::from_column_major_slice_mut(v, n, 1);
        if transpose {
            lu.solve_transpose_in_place(m);
        } else {
            lu.solve_in_place(m);
        }
        v.iter().all(|vi| vi.is_finite())
    };
    let mut x = vec![1.0 / n as f64; n];
    let mut y = vec![0.0; n];
    let mut z = vec![0.0; n];
    let mut estimate: f64 = 0.0;
    for _ in 0..5 {
        y.copy_from_slice(&x);
        if !solve(&mut y, false) {
            return None;
        }
        estimate = estimate.max(y.iter().map(|v| v.abs()).sum());
        for (zi, yi) in z.iter_mut().zip(&y) {
            *zi = if *yi >= 0.0 { 1.0 } else { -1.0 };
        }
        if !solve(&mut z, true) {
            return None;
        }
        let (j, zj) = z
            .iter()
            .map(|v| v.abs())
            .enumerate()
            .fold(
                (0, -1.0),
                |best, (i, v)| if v > best.1 { (i, v) } else { best },
            );
        let ztx: f64 = z.iter().zip(&x).map(|(zi, xi)| zi * xi).sum();
        if zj <= ztx {
            break;
        }
        x.fill(0.0);
        x[j] = 1.0;
    }
    let denominator = (n.max(2) - 1) as f64;
    let mut b: Vec<f64> = (0..n)
        .map(|i| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            sign * (1.0 + i as f64 / denominator)
        })
        .collect();
    if !solve(&mut b, false) {
        return None;
    }
    let alternative = 2.0 * b.iter().map(|v| v.abs()).sum::<f64>() / (3.0 * n as f64);
    Some(estimate.max(alternative))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64*: uniform values in [−1, 1) and indices, reproducible without a dependency.
    struct Random(u64);

    impl Random {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        fn uniform(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        fn index(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    /// The dense `n × n` matrix of the entries, repeats summed.
    fn dense(n: usize, entries: &[(usize, usize)], values: &[f64]) -> Vec<Vec<f64>> {
        let mut a = vec![vec![0.0; n]; n];
        for (&(row, col), v) in entries.iter().zip(values) {
            a[row][col] += v;
        }
        a
    }

    /// `‖A x − b‖₂ / ‖b‖₂`, with `Aᵀ` when `transpose`.
    fn relative_residual(a: &[Vec<f64>], x: &[f64], b: &[f64], transpose: bool) -> f64 {
        let n = b.len();
        let mut r2 = 0.0;
        for i in 0..n {
            let ax: f64 = (0..n)
                .map(|j| if transpose { a[j][i] } else { a[i][j] } * x[j])
                .sum();
            r2 += (ax - b[i]).powi(2);
        }
        (r2 / b.iter().map(|v| v * v).sum::<f64>()).sqrt()
    }

    /// A random nonsymmetric `n × n` matrix with about 6 entries a row and a strictly dominant
    /// diagonal, listed in random order.
    fn random_dominant(n: usize, random: &mut Random) -> (Vec<(usize, usize)>, Vec<f64>) {
        let mut entries = Vec::new();
        let mut values = Vec::new();
        for row in 0..n {
            let mut off = 0.0;
            for _ in 0..5 {
                let col = random.index(n);
                if col != row {
                    let v = random.uniform();
                    off += v.abs();
                    entries.push((row, col));
                    values.push(v);
                }
            }
            entries.push((row, row));
            values.push(off + 0.5 + random.uniform().abs());
        }
        (entries, values)
    }

    #[test]
    fn lu_solves_a_random_nonsymmetric_system() {
        let n = 200;
        let mut random = Random(0x9e37_79b9_7f4a_7c15);
        let (entries, values) = random_dominant(n, &mut random);
        let pattern = GeneralPattern::new(n, &entries).unwrap();
        assert_eq!((pattern.dim(), pattern.entries()), (n, entries.len()));
        assert!(pattern.nonzeros() <= entries.len() && pattern.nonzeros() > n);
        let lu = pattern.factor(&values).unwrap();
        assert!(
            lu.condition() >= 1.0 && lu.condition() < 1e3,
            "{}",
            lu.condition()
        );
        let a = dense(n, &entries, &values);
        let b: Vec<f64> = (0..n).map(|_| random.uniform()).collect();
        let mut x = b.clone();
        lu.solve_in_place(&mut x).unwrap();
        let r = relative_residual(&a, &x, &b, false);
        assert!(r <= 1e-12, "relative residual {r:e}");
        let mut y = b.clone();
        lu.solve_transpose_in_place(&mut y).unwrap();
        let r = relative_residual(&a, &y, &b, true);
        assert!(r <= 1e-12, "transpose relative residual {r:e}");
        assert!(x != y, "the matrix is not symmetric");
    }

    #[test]
    fn lu_sums_repeated_entries_and_solves_the_transpose() {
        // A = [[2, 1, 0], [0, 3, 1], [1, 0, 4]], with A₀₀ = 1.5 + 0.5 and A₁₂ = 2 − 1.
        let entries = [
            (0, 0),
            (0, 1),
            (1, 1),
            (1, 2),
            (2, 0),
            (2, 2),
            (0, 0),
            (1, 2),
        ];
        let values = [1.5, 1.0, 3.0, 2.0, 1.0, 4.0, 0.5, -1.0];
        let pattern = GeneralPattern::new(3, &entries).unwrap();
        assert_eq!((pattern.entries(), pattern.nonzeros()), (8, 6));
        let lu = pattern.factor(&values).unwrap();
        // A·(1, 2, 3) = (4, 9, 13), Aᵀ·(1, 2, 3) = (5, 7, 14)
        let mut b = [4.0, 9.0, 13.0];
        lu.solve_in_place(&mut b).unwrap();
        let mut c = [5.0, 7.0, 14.0];
        lu.solve_transpose_in_place(&mut c).unwrap();
        for (got, want) in b.iter().chain(&c).zip([1.0, 2.0, 3.0, 1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-14, "{b:?} {c:?}");
        }
    }

    #[test]
    fn lu_reports_singular_matrices() {
        let singular =
            |n: usize, entries: &[(usize, usize)], values: &[f64]| match GeneralPattern::new(
                n, entries,
            )
            .unwrap()
            .factor(values)
            {
                Err(SparseError::SingularMatrix { condition }) => condition,
                other => panic!("expected a singular matrix, got {other:?}"),
            };
        // Two equal rows: an exact zero pivot.
        let entries = [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2)];
        assert!(singular(3, &entries, &[1.0, 2.0, 1.0, 2.0, 1.0]).is_infinite());
        // Column 1 is empty: structurally singular.
        assert!(singular(2, &[(0, 0), (1, 0)], &[1.0, 1.0]).is_infinite());
        // All values zero.
        assert!(singular(2, &[(0, 0), (1, 1)], &[0.0, 0.0]).is_infinite());
        // Row n−1 = 0.1·row 0 + 0.3·row 1 in rounded arithmetic: singular to working precision.
        let n = 200;
        let mut random = Random(7);
        let (entries, values) = random_dominant(n, &mut random);
        let (mut entries, mut values): (Vec<_>, Vec<_>) = entries
            .into_iter()
            .zip(values)
            .filter(|&((row, _), _)| row != n - 1)
            .unzip();
        for i in 0..entries.len() {
            let (row, col) = entries[i];
            let weight = match row {
                0 => 0.1,
                1 => 0.3,
                _ => continue,
            };
            entries.push((n - 1, col));
            values.push(weight * values[i]);
        }
        let condition = singular(n, &entries, &values);
        assert!(condition * f64::EPSILON >= 1.0, "{condition:e}");
        // The error names the problem.
        let message = SparseError::SingularMatrix { condition }.to_string();
        assert!(message.contains("singular"), "{message}");
    }

    #[test]
    fn lu_rejects_bad_input_without_panicking() {
        assert_eq!(
            GeneralPattern::new(2, &[(0, 0), (0, 2)]).err(),
            Some(SparseError::OutOfRange {
                entry: 1,
                row: 0,
                col: 2,
                n: 2
            })
        );
        let pattern = GeneralPattern::new(2, &[(0, 0), (1, 1), (0, 1)]).unwrap();
        assert_eq!(
            pattern.factor(&[1.0, 1.0]).err(),
            Some(SparseError::ValueCount {
                values: 2,
                entries: 3
            })
        );
        assert_eq!(
            pattern.factor(&[1.0, f64::NAN, 0.0]).err(),
            Some(SparseError::NonFinite { entry: 1 })
        );
        let lu = pattern.factor(&[1.0, 1.0, 0.5]).unwrap();
        let mut b = [1.0, f64::INFINITY];
        assert_eq!(
            lu.solve_in_place(&mut b),
            Err(SparseError::NonFinite { entry: 1 })
        );
        assert_eq!(b[0], 1.0, "b is unchanged on an error");
        // Overflow: A⁻¹b exceeds the largest float.
        let tiny = GeneralPattern::new(1, &[(0, 0)]).unwrap();
        let lu = tiny.factor(&[1e-300]).unwrap();
        let mut b = [1e300];
        assert!(matches!(
            lu.solve_in_place(&mut b),
            Err(SparseError::SingularMatrix { .. })
        ));
        assert_eq!(b, [1e300]);
    }

    #[test]
    fn cholesky_shift_above_a_previous_one() {
        // SPD: the plain factorisation succeeds; retries start above the given shift.
        let pattern = SymmetricPattern::new(2, &[(0, 0), (1, 0), (1, 1)]).unwrap();
        let values = [2.0, -1.0, 2.0];
        assert_eq!(pattern.factor(&values).unwrap().shift(), 0.0);
        assert_eq!(
            pattern.factor_shift_above(&values, 0.0).unwrap().shift(),
            1e-10
        );
        assert_eq!(
            pattern.factor_shift_above(&values, 1e-4).unwrap().shift(),
            1e-2
        );
        assert_eq!(
            pattern.factor_shift_above(&values, 1e2).err(),
            Some(SparseError::SingularSystem { shift: 1e2 })
        );
        // Indefinite (eigenvalues −2, 4): A + μ·diag|A| = [[1 + μ, 3], [3, 1 + μ]] needs μ > 2.
        let indefinite = [1.0, 3.0, 1.0];
        assert_eq!(pattern.factor(&indefinite).unwrap().shift(), 1e2);
        assert_eq!(
            pattern.factor_shift_above(&indefinite, f64::NAN).err(),
            Some(SparseError::SingularSystem { shift: 1e2 })
        );
    }
}
