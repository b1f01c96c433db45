//! Elementwise arithmetic with 2-D broadcasting (a dimension of size 1
//! stretches to the other operand's) and elementwise functions of one argument.

use crate::par::{for_rows, for_rows2};
use crate::{CustomOp, Scalar, View};

/// `x ∘ y` with broadcasting; the rules below are for `z = x ∘ y`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Binary {
    /// `x̄ += z̄`, `ȳ += z̄`.
    Add,
    /// `x̄ += z̄`, `ȳ −= z̄`.
    Sub,
    /// `x̄ += z̄ y`, `ȳ += z̄ x`.
    Mul,
    /// `x̄ += z̄ / y`, `ȳ −= z̄ x / y²`.
    Div,
}

/// Maps an output element `(r, c)` to the flat index of a broadcast operand.
#[derive(Clone, Copy)]
struct Bcast {
    row_stride: usize,
    col_stride: usize,
}

impl Bcast {
    fn of<T>(x: &View<'_, T>) -> Self {
        Bcast {
            row_stride: if x.rows == 1 { 0 } else { x.cols },
            col_stride: usize::from(x.cols != 1),
        }
    }
    #[inline(always)]
    fn at(self, r: usize, c: usize) -> usize {
        r * self.row_stride + c * self.col_stride
    }
}

fn broadcast_shape(op: &str, a: (usize, usize), b: (usize, usize)) -> (usize, usize) {
    let dim = |x: usize, y: usize| match (x, y) {
        _ if x == y || y == 1 => Some(x),
        (1, _) => Some(y),
        _ => None,
    };
    match (dim(a.0, b.0), dim(a.1, b.1)) {
        (Some(r), Some(c)) => (r, c),
        _ => panic!(
            "{op}: shapes {}x{} and {}x{} do not broadcast",
            a.0, a.1, b.0, b.1
        ),
    }
}

/// Adds `contrib(r, c)` for every output element `(r, c)` (output `rows × cols`)
/// into the adjoint `gx` of the operand `x` (parallel when not broadcast).
fn accumulate<T: Scalar>(
    gx: &mut [T],
    x: &View<'_, T>,
    (rows, cols): (usize, usize),
    contrib: impl Fn(usize, usize) -> T + Sync + Send,
) {
    if x.shape() == (rows, cols) {
        for_rows(gx, cols, |r, row| {
            for (c, v) in row.iter_mut().enumerate() {
                *v += contrib(r, c);
            }
        });
    } else {
        let map = Bcast::of(x);
        for r in 0..rows {
            for c in 0..cols {
                gx[map.at(r, c)] += contrib(r, c);
            }
        }
    }
}

impl<T: Scalar> CustomOp<T> for Binary {
    fn name(&self) -> &'static str {
        match self {
            Binary::Add => "add",
            Binary::Sub => "sub",
            Binary::Mul => "mul",
            Binary::Div => "div",
        }
    }

    fn output_shape(&self, s: &[(usize, usize)]) -> (usize, usize) {
        broadcast_shape(CustomOp::<T>::name(self), s[0], s[1])
    }

    fn forward(&self, x: &[View<'_, T>], out: &mut [T], _: &mut Vec<T>) {
        let (a, b) = (x[0], x[1]);
        let (ma, mb) = (Bcast::of(&a), Bcast::of(&b));
        let cols = broadcast_shape("", a.shape(), b.shape()).1;
        for_rows(out, cols, |r, row| {
            for (c, o) in row.iter_mut().enumerate() {
                let (p, q) = (a.data[ma.at(r, c)], b.data[mb.at(r, c)]);
                *o = match self {
                    Binary::Add => p + q,
                    Binary::Sub => p - q,
                    Binary::Mul => p * q,
                    Binary::Div => p / q,
                };
            }
        });
    }

    fn backward(
        &self,
        x: &[View<'_, T>],
        _: &[T],
        _: &[T],
        g: &[T],
        grads: &mut [Option<&mut [T]>],
    ) {
        let (a, b) = (x[0], x[1]);
        let (ma, mb) = (Bcast::of(&a), Bcast::of(&b));
        let shape = broadcast_shape("", a.shape(), b.shape());
        let go = |r: usize, c: usize| g[r * shape.1 + c];
        let (av, bv) = (|r, c| a.data[ma.at(r, c)], |r, c| b.data[mb.at(r, c)]);
        if let Some(ga) = grads[0].as_deref_mut() {
            match self {
                Binary::Add | Binary::Sub => accumulate(ga, &a, shape, go),
                Binary::Mul => accumulate(ga, &a, shape, |r, c| go(r, c) * bv(r, c)),
                Binary::Div => accumulate(ga, &a, shape, |r, c| go(r, c) / bv(r, c)),
            }
        }
        if let Some(gb) = grads[1].as_deref_mut() {
            match self {
                Binary::Add => accumulate(gb, &b, shape, go),
                Binary::Sub => accumulate(gb, &b, shape, |r, c| -go(r, c)),
                Binary::Mul => accumulate(gb, &b, shape, |r, c| go(r, c) * av(r, c)),
                Binary::Div => accumulate(gb, &b, shape, |r, c| {
                    let y = bv(r, c);
                    -go(r, c) * av(r, c) / (y * y)
                }),
            }
        }
    }
}

/// Elementwise functions of one argument (constants are `f64`), each given as
/// a scalar op by its value and derivative ([`Unary::eval`]): the forward pass
/// keeps `f′(x)` (when the output needs a gradient) and the backward rule of
/// every one of them is `x̄ += ȳ · f′(x)`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Unary {
    Neg,
    Exp,
    Ln,
    Sqrt,
    Abs,
    Powi(i32),
    /// `max(x, m)`.
    ClampMin(f64),
    /// `c·x`.
    Scale(f64),
    /// `x + c`.
    AddConst(f64),
    Recip,
    Sin,
    Cos,
    Acos,
}

impl Unary {
    /// `(f(x), f′(x))`.
    #[inline(always)]
    fn eval<T: Scalar>(self, x: T) -> (T, T) {
        let (zero, one) = (T::zero(), T::one());
        match self {
            Unary::Neg => (-x, -one),
            Unary::Exp => {
                let y = x.exp();
                (y, y)
            }
            Unary::Ln => (x.ln(), x.recip()),
            Unary::Sqrt => {
                let y = x.sqrt();
                (y, T::cst(0.5) / y)
            }
            Unary::Abs if x > zero => (x.abs(), one),
            Unary::Abs if x < zero => (x.abs(), -one),
            Unary::Abs => (x.abs(), zero), // at 0 (and NaN)
            Unary::Powi(0) => (x.powi(0), zero),
            Unary::Powi(n) => (x.powi(n), T::cst(n.into()) * x.powi(n - 1)),
            // derivative 1 where x ≥ m
            Unary::ClampMin(m) if x < T::cst(m) => (T::cst(m), zero),
            Unary::ClampMin(_) => (x, one),
            Unary::Scale(c) => (x * T::cst(c), T::cst(c)),
            Unary::AddConst(c) => (x + T::cst(c), one),
            Unary::Recip => {
                let y = x.recip();
                (y, -y * y)
            }
            Unary::Sin => (x.sin(), x.cos()),
            Unary::Cos => (x.cos(), -x.sin()),
            Unary::Acos => (x.acos(), -(one - x * x).sqrt().recip()),
        }
    }
}

impl<T: Scalar> CustomOp<T> for Unary {
    fn name(&self) -> &'static str {
        match self {
            Unary::Neg => "neg",
            Unary::Exp => "exp",
            Unary::Ln => "ln",
            Unary::Sqrt => "sqrt",
            Unary::Abs => "abs",
            Unary::Powi(_) => "powi",
            Unary::ClampMin(_) => "clamp_min",
            Unary::Scale(_) => "scale",
            Unary::AddConst(_) => "add_const",
            Unary::Recip => "recip",
            Unary::Sin => "sin",
            Unary::Cos => "cos",
            Unary::Acos => "acos",
        }
    }

    fn output_shape(&self, s: &[(usize, usize)]) -> (usize, usize) {
        s[0]
    }

    /// `saved` comes from the tape with the output's length when a gradient is
    /// needed (it receives `f′(x)`), empty otherwise.
    fn forward(&self, x: &[View<'_, T>], out: &mut [T], saved: &mut Vec<T>) {
        let (x, w) = (x[0].data, x[0].cols);
        if saved.is_empty() {
            for_rows(out, w, |r, row| {
                for (c, y) in row.iter_mut().enumerate() {
                    *y = self.eval(x[r * w + c]).0;
                }
            });
        } else {
            for_rows2(out, saved, w, |r, row, ders| {
                for (c, (y, d)) in row.iter_mut().zip(ders).enumerate() {
                    (*y, *d) = self.eval(x[r * w + c]);
                }
            });
        }
    }

    fn backward(
        &self,
        x: &[View<'_, T>],
        _: &[T],
        d: &[T],
        g: &[T],
        grads: &mut [Option<&mut [T]>],
    ) {
        let w = x[0].cols;
        if let Some(gx) = grads[0].as_deref_mut() {
            for_rows(gx, w, |r, row| {
                for (c, v) in row.iter_mut().enumerate() {
                    *v += g[r * w + c] * d[r * w + c];
                }
            });
        }
    }
}
