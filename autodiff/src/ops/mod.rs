//! The built-in operations, grouped by kind. Each group is an enum that
//! implements [`CustomOp`] — output shape, forward pass, vector-Jacobian
//! product — like any user-defined op, so there is one VJP signature and the
//! table from an op to its backward rule is the group's `backward` match.
//! Adding a primitive is a variant plus its rows, and its method in
//! `var.rs`; an elementwise function is one row of [`elementwise::Unary::eval`]
//! (value and derivative).

pub(crate) mod batched;
pub(crate) mod elementwise;
pub(crate) mod linear;

use std::sync::Arc;

use crate::{CustomOp, Scalar};

pub use linear::DenseMatrix;

/// What produced a node.
pub(crate) enum Op<T> {
    /// An input variable or a constant.
    Leaf,
    Binary(elementwise::Binary),
    Unary(elementwise::Unary),
    Linear(linear::Linear),
    Batched(batched::Batched),
    Custom(Arc<dyn CustomOp<T>>),
}

impl<T: Scalar> Op<T> {
    /// The op's rules (`None` for a leaf).
    pub fn rule(&self) -> Option<&dyn CustomOp<T>> {
        Some(match self {
            Op::Leaf => return None,
            Op::Binary(r) => r,
            Op::Unary(r) => r,
            Op::Linear(r) => r,
            Op::Batched(r) => r,
            Op::Custom(r) => r.as_ref(),
        })
    }
}

/// `dst += src`, element by element.
pub(crate) fn add_into<T: Scalar>(dst: &mut [T], src: &[T]) {
    dst.iter_mut().zip(src).for_each(|(d, &s)| *d += s);
}
