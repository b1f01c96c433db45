//! The one interface every operation implements — the built-in ones (see
//! [`crate::ops`]) and user-defined ones, e.g. a fused, parallel pairwise
//! kernel. Implement [`CustomOp`] for every scalar
//! (`impl<T: Scalar> CustomOp<T> for MyOp`) so that the same op also runs on
//! dual numbers and yields Hessian-vector products.

use std::sync::Arc;

use crate::ops::Op;
use crate::{Scalar, Tape, Var};

/// A read-only view of an input array (row-major).
#[derive(Clone, Copy, Debug)]
pub struct View<'a, T> {
    pub data: &'a [T],
    pub rows: usize,
    pub cols: usize,
}

impl<'a, T> View<'a, T> {
    /// `(rows, cols)`.
    pub(crate) fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// Row `r`.
    pub fn row(&self, r: usize) -> &'a [T] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }
}

/// An operation on the tape: its output shape, forward pass and
/// vector-Jacobian product.
pub trait CustomOp<T: Scalar>: Send + Sync {
    /// Name used in error messages and non-finite reports.
    fn name(&self) -> &'static str;

    /// The output shape for input shapes `inputs`. Panic with a message naming
    /// the op and the shapes when they do not fit (a programming error).
    fn output_shape(&self, inputs: &[(usize, usize)]) -> (usize, usize);

    /// Writes every element of `out`. `saved` (empty on entry) may keep
    /// anything the backward pass needs, e.g. gradients formed in the same pass.
    fn forward(&self, inputs: &[View<'_, T>], out: &mut [T], saved: &mut Vec<T>);

    /// Adds `grad_outᵀ ∂out/∂input_i` into `grad_inputs[i]` for each input
    /// that needs a gradient (`None` for the others: skip their work). A
    /// custom op's buffers start at zero (one per input, even when inputs
    /// repeat); the tape adds them into the adjoints afterwards.
    fn backward(
        &self,
        inputs: &[View<'_, T>],
        out: &[T],
        saved: &[T],
        grad_out: &[T],
        grad_inputs: &mut [Option<&mut [T]>],
    );
}

impl<T: Scalar> Tape<T> {
    /// Records `op` applied to `inputs`.
    pub fn custom<'t>(&'t self, op: Arc<dyn CustomOp<T>>, inputs: &[Var<'t, T>]) -> Var<'t, T> {
        self.record(Op::Custom(op), inputs)
    }
}
