//! # autodiff — a reverse-mode tape on array nodes
//!
//! * Nodes hold whole arrays (`rows × cols`, row-major): a mesh energy is tens
//!   of nodes, not millions; per-element work runs inside each op, in
//!   parallel (rayon) with results independent of the thread count.
//! * Generic scalars ([`Scalar`]): `f64` by default, `f32`, and [`Dual`]
//!   numbers — running the same tape on duals gives Hessian-vector products
//!   (forward-over-reverse), see [`hvp`].
//! * User-defined fused ops with their own backward: [`CustomOp`], the same
//!   interface the built-in ops implement.
//! * A public gradient checker: [`check`].
//!
//! Shape mismatches are programming errors: ops panic with a message naming
//! the op and both shapes.
//!
//! ## Ops at a glance
//! | group | methods on [`Var`] |
//! | --- | --- |
//! | elementwise | `+ − × ÷` with 2-D broadcasting (`1×1` or `rows×1` against `rows×k`), `-x`, `x * c`, `x + c`, `scale`, `add_scalar`, `exp ln sqrt abs powi square recip clamp_min sin cos acos` |
//! | linear maps | `sum` (→1×1), `dot`, `gather_rows`, `scatter_add_rows`, `slice`, `rows`, `cols`, `reshape`, [`concat_rows`], [`concat_cols`], `dense_matmul` ([`DenseMatrix`]) |
//! | per-row algebra | `row_dot`, `cross`, `row_norm`, `mat_mul`, `mat_tmul`, `mat_transpose`, `det2`, `inv2`, `trace` |
//!
//! Small matrices are stored **column-major within a row**: the one-form
//! `α = [e1 e2]` of a face is `concat_cols(&[e1, e2])` (width 6) and its metric
//! `g = αᵀα` is `alpha.mat_tmul(alpha, 2, 3, 2)`, stored `[g00, g10, g01, g11]`.
//!
//! Functions of a flat vector implement [`Function`] (or use the
//! [`function!`] macro); [`value`], [`gradient`] and [`hvp`] evaluate them and
//! [`check::check`] verifies them. A custom op implements [`CustomOp`] for all
//! scalars and is recorded with [`Tape::custom`]; its `backward` accumulates
//! (`+=`) into the inputs' adjoints. See `tests/tape.rs` for examples.

pub mod check;
mod custom;
mod dual;
mod function;
mod ops;
mod par;
mod scalar;
mod tape;
mod var;

pub use custom::{CustomOp, View};
pub use dual::Dual;
pub use function::{Function, gradient, hvp, value};
pub use ops::DenseMatrix;
pub use scalar::Scalar;
pub use tape::{NonFinite, Tape, Var};
pub use var::{concat_cols, concat_rows};
