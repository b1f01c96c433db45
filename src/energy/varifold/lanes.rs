//! The arithmetic the pair loop is written in: [`Arith`] (what the kernels need) and [`Pack`]
//! (loads of consecutive faces and the reduction of a sum), implemented by every
//! [`Scalar`] (one face at a time, dual numbers included) and, on x86-64, by the AVX2 vectors
//! of `avx2` (4 `f64` or 8 `f32` faces at a time, fused multiply-adds, polynomial `exp`).

use std::ops::{Add, Mul, Neg, Sub};

#[cfg(target_arch = "x86_64")]
pub(super) use super::avx2::{F32x8, F64x4};

use autodiff::Scalar;

/// What the spatial and orientation kernels compute with.
pub(super) trait Arith:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    fn cst(x: f64) -> Self;
    fn exp(self) -> Self;
    /// `(exp a, exp b)`, interleaved where that helps.
    #[inline(always)]
    fn exp2(a: Self, b: Self) -> (Self, Self) {
        (a.exp(), b.exp())
    }
    fn recip(self) -> Self;
    fn abs(self) -> Self;
    /// ±1 by the sign bit (so ±1 at ±0).
    fn signum(self) -> Self;
    /// `self · b + c` (fused for [`Lanes`], two roundings for scalars).
    fn mul_add(self, b: Self, c: Self) -> Self;

    #[inline(always)]
    fn zero() -> Self {
        Self::cst(0.0)
    }
    #[inline(always)]
    fn one() -> Self {
        Self::cst(1.0)
    }
}

/// `LANES` consecutive faces of a structure-of-arrays column.
pub(super) trait Pack: Arith {
    /// What the columns store.
    type Elem: Copy + Default + Send + Sync;
    /// What sums are carried in across blocks of target faces.
    type Sum: Scalar;
    const LANES: usize;

    /// `column[i..i + LANES]`.
    fn load(column: &[Self::Elem], i: usize) -> Self;
    /// Writes the lanes to `column[i..i + LANES]`.
    fn store(self, column: &mut [Self::Elem], i: usize);
    fn splat(x: Self::Elem) -> Self;
    /// The sum of the lanes.
    fn reduce(self) -> Self::Sum;
    /// An element as a sum.
    fn to_sum(x: Self::Elem) -> Self::Sum;
}

impl<T: Scalar> Arith for T {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Scalar::cst(x)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Scalar::exp(self)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        Scalar::recip(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Scalar::abs(self)
    }
    #[inline(always)]
    fn signum(self) -> Self {
        Scalar::signum(self)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        self * b + c
    }
}

impl<T: Scalar> Pack for T {
    type Elem = T;
    type Sum = T;
    const LANES: usize = 1;

    #[inline(always)]
    fn load(column: &[T], i: usize) -> Self {
        column[i]
    }
    #[inline(always)]
    fn store(self, column: &mut [T], i: usize) {
        column[i] = self;
    }
    #[inline(always)]
    fn splat(x: T) -> Self {
        x
    }
    #[inline(always)]
    fn reduce(self) -> T {
        self
    }
    #[inline(always)]
    fn to_sum(x: T) -> T {
        x
    }
}

/// Two vectors in lockstep: every operation is issued for both halves back to back, so two
/// independent dependency chains overlap (the pair loop is latency-bound otherwise). The pair
/// loops put two first faces of pairs in the halves, against the same vector of second faces.
#[derive(Clone, Copy)]
pub(super) struct Two<P>(P, P);

impl<P: Copy> Two<P> {
    #[inline(always)]
    pub fn new(a: P, b: P) -> Self {
        Two(a, b)
    }
    #[inline(always)]
    pub fn halves(self) -> (P, P) {
        (self.0, self.1)
    }
}

macro_rules! two_binop {
    ($tr:ident, $method:ident) => {
        impl<P: Arith> $tr for Two<P> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                Two(self.0.$method(o.0), self.1.$method(o.1))
            }
        }
    };
}
two_binop!(Add, add);
two_binop!(Sub, sub);
two_binop!(Mul, mul);

impl<P: Arith> Neg for Two<P> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Two(-self.0, -self.1)
    }
}

impl<P: Arith> Arith for Two<P> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Two(P::cst(x), P::cst(x))
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let (a, b) = P::exp2(self.0, self.1);
        Two(a, b)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        Two(self.0.recip(), self.1.recip())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Two(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn signum(self) -> Self {
        Two(self.0.signum(), self.1.signum())
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        Two(self.0.mul_add(b.0, c.0), self.1.mul_add(b.1, c.1))
    }
}
