//! The array API of [`Var`]: its shape and value, a method per built-in op (each records the
//! op on the variable's tape; the ops' rules are in [`crate::ops`]), and the arithmetic
//! operators.

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::Arc;

use crate::ops::Op;
use crate::ops::batched::Batched;
use crate::ops::elementwise::{Binary, Unary};
use crate::ops::linear::{DenseMatrix, Linear};
use crate::{CustomOp, Scalar, Tape, Var};

impl<'t, T: Scalar> Var<'t, T> {
    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        self.tape.node(self.id).view().shape()
    }
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.tape.node(self.id).value.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// A copy of the value, row-major.
    pub fn value(&self) -> Vec<T> {
        self.tape.node(self.id).value.clone()
    }
    /// The value of a `1 × 1` node.
    pub fn item(&self) -> T {
        let (r, c) = self.shape();
        assert!(r * c == 1, "item: node is {r}x{c}, not 1x1");
        self.tape.node(self.id).value[0]
    }
    /// The tape this variable lives on.
    pub fn tape(&self) -> &'t Tape<T> {
        self.tape
    }
    /// Position of the node on its tape.
    pub fn index(&self) -> usize {
        self.id
    }
}

impl<'t, T: Scalar> Var<'t, T> {
    fn binary(self, op: Binary, other: Self) -> Self {
        self.tape.record(Op::Binary(op), &[self, other])
    }
    fn unary(self, op: Unary) -> Self {
        self.tape.record(Op::Unary(op), &[self])
    }
    /// `eˣ` elementwise.
    pub fn exp(self) -> Self {
        self.unary(Unary::Exp)
    }
    /// `ln x` elementwise.
    pub fn ln(self) -> Self {
        self.unary(Unary::Ln)
    }
    /// `√x` elementwise.
    pub fn sqrt(self) -> Self {
        self.unary(Unary::Sqrt)
    }
    /// `|x|` elementwise (derivative 0 at 0).
    pub fn abs(self) -> Self {
        self.unary(Unary::Abs)
    }
    /// `xⁿ` elementwise.
    pub fn powi(self, n: i32) -> Self {
        self.unary(Unary::Powi(n))
    }
    /// `x²` elementwise.
    pub fn square(self) -> Self {
        self.unary(Unary::Powi(2))
    }
    /// `1/x` elementwise.
    pub fn recip(self) -> Self {
        self.unary(Unary::Recip)
    }
    /// `max(x, m)` elementwise (derivative 1 where `x ≥ m`, else 0).
    pub fn clamp_min(self, m: f64) -> Self {
        self.unary(Unary::ClampMin(m))
    }
    /// `c·x` for a constant `c`.
    pub fn scale(self, c: f64) -> Self {
        self.unary(Unary::Scale(c))
    }
    /// `x + c` for a constant `c`.
    pub fn add_scalar(self, c: f64) -> Self {
        self.unary(Unary::AddConst(c))
    }
    pub fn sin(self) -> Self {
        self.unary(Unary::Sin)
    }
    pub fn cos(self) -> Self {
        self.unary(Unary::Cos)
    }
    /// `arccos x` elementwise (derivative −1/√(1−x²)).
    pub fn acos(self) -> Self {
        self.unary(Unary::Acos)
    }
}

macro_rules! operator {
    ($trait:ident, $method:ident, $rhs:ty, |$x:ident, $y:ident| $body:expr) => {
        impl<'t, T: Scalar> $trait<$rhs> for Var<'t, T> {
            type Output = Var<'t, T>;
            fn $method(self, $y: $rhs) -> Var<'t, T> {
                let $x = self;
                $body
            }
        }
    };
}
operator!(Add, add, Var<'t, T>, |x, y| x.binary(Binary::Add, y));
operator!(Sub, sub, Var<'t, T>, |x, y| x.binary(Binary::Sub, y));
operator!(Mul, mul, Var<'t, T>, |x, y| x.binary(Binary::Mul, y));
operator!(Div, div, Var<'t, T>, |x, y| x.binary(Binary::Div, y));
operator!(Mul, mul, f64, |x, c| x.scale(c));
operator!(Add, add, f64, |x, c| x.add_scalar(c));

impl<'t, T: Scalar> Neg for Var<'t, T> {
    type Output = Var<'t, T>;
    fn neg(self) -> Var<'t, T> {
        self.unary(Unary::Neg)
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
    let Some(first) = parts.first() else {
        panic!("{}: no operands", CustomOp::<T>::name(&op));
    };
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

impl<'t, T: Scalar> Var<'t, T> {
    fn batched(op: Batched, inputs: &[Self]) -> Self {
        inputs[0].tape.record(Op::Batched(op), inputs)
    }
    /// Row-wise dot products `y_r = a_r · b_r` → rows×1.
    pub fn row_dot(self, other: Self) -> Self {
        Self::batched(Batched::RowDot, &[self, other])
    }
    /// Row-wise cross products of 3-vectors → rows×3.
    pub fn cross(self, other: Self) -> Self {
        Self::batched(Batched::Cross, &[self, other])
    }
    /// Row-wise `A B` with `A` `p × q` and `B` `q × r`.
    pub fn mat_mul(self, other: Self, p: usize, q: usize, r: usize) -> Self {
        Self::batched(Batched::MatMul { p, q, r, ta: false }, &[self, other])
    }
    /// Row-wise `Aᵀ B` with `A` stored `q × p` and `B` `q × r`.
    pub fn mat_tmul(self, other: Self, p: usize, q: usize, r: usize) -> Self {
        Self::batched(Batched::MatMul { p, q, r, ta: true }, &[self, other])
    }
    /// Row-wise Euclidean norms → rows×1 (derivative 0 at the zero vector).
    pub fn row_norm(self) -> Self {
        Self::batched(Batched::RowNorm, &[self])
    }
    /// Row-wise transposes of `p × q` matrices.
    pub fn mat_transpose(self, p: usize, q: usize) -> Self {
        Self::batched(Batched::Transpose { p, q }, &[self])
    }
    /// Row-wise determinants of 2×2 matrices → rows×1.
    pub fn det2(self) -> Self {
        Self::batched(Batched::Det2, &[self])
    }
    /// Row-wise inverses of 2×2 matrices.
    pub fn inv2(self) -> Self {
        Self::batched(Batched::Inv2, &[self])
    }
    /// Row-wise traces of `k × k` matrices → rows×1.
    pub fn trace(self, k: usize) -> Self {
        Self::batched(Batched::Trace { k }, &[self])
    }
}
