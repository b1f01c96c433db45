//! Dual numbers `re + eps·ε` with `ε² = 0`.
//!
//! Running a tape on `Dual<f64>` with inputs `x + ε v` propagates the
//! directional derivative along `v` through every forward *and* backward
//! operation, so the `eps` part of the gradient is the Hessian-vector product
//! `H(x) v` (forward-over-reverse).

use std::cmp::Ordering;
use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use crate::Scalar;

/// A first-order dual number. Comparisons look at the real part only.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual<F> {
    /// Value.
    pub re: F,
    /// Tangent (directional derivative).
    pub eps: F,
}

impl<F: Scalar> Dual<F> {
    /// `re + eps·ε`.
    #[inline(always)]
    pub fn new(re: F, eps: F) -> Self {
        Dual { re, eps }
    }
    /// A constant: zero tangent.
    #[inline(always)]
    pub fn constant(re: F) -> Self {
        Dual { re, eps: F::zero() }
    }
    /// Chain rule for a unary function with value `f` and derivative `df` at `re`.
    #[inline(always)]
    fn chain(self, f: F, df: F) -> Self {
        Dual {
            re: f,
            eps: self.eps * df,
        }
    }
}

impl<F: Scalar> PartialOrd for Dual<F> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        self.re.partial_cmp(&other.re)
    }
}

impl<F: Scalar> Add for Dual<F> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}
impl<F: Scalar> Sub for Dual<F> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}
impl<F: Scalar> Mul for Dual<F> {
    type Output = Self;
    /// `(a + a′ε)(b + b′ε) = ab + (a′b + ab′)ε`.
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Dual::new(self.re * o.re, self.eps * o.re + self.re * o.eps)
    }
}
impl<F: Scalar> Div for Dual<F> {
    type Output = Self;
    /// `q = a/b`, `q′ = (a′ − q b′)/b`.
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = F::one() / o.re;
        let q = self.re * inv;
        Dual::new(q, (self.eps - q * o.eps) * inv)
    }
}
impl<F: Scalar> Neg for Dual<F> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Dual::new(-self.re, -self.eps)
    }
}

macro_rules! assign_op {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl<F: Scalar> $trait for Dual<F> {
            #[inline(always)]
            fn $method(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_op!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl<F: Scalar> Sum for Dual<F> {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::zero(), |a, b| a + b)
    }
}

impl<F: Scalar> Scalar for Dual<F> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Dual::constant(F::cst(x))
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self.re.re()
    }
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.re.all_finite() && self.eps.all_finite()
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.re.ln(), self.re.recip())
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, F::cst(0.5) / s)
    }
    fn abs(self) -> Self {
        if self.re < F::zero() { -self } else { self }
    }
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Self::one();
        }
        let pm1 = self.re.powi(n - 1);
        self.chain(pm1 * self.re, F::cst(n.into()) * pm1)
    }
    fn recip(self) -> Self {
        let r = self.re.recip();
        self.chain(r, -r * r)
    }
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.re.cos(), -self.re.sin())
    }
    fn acos(self) -> Self {
        self.chain(
            self.re.acos(),
            -(F::one() - self.re * self.re).sqrt().recip(),
        )
    }
    fn signum(self) -> Self {
        Dual::constant(self.re.signum())
    }
}
