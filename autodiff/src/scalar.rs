//! The scalar types a tape can run on.

use std::fmt::Debug;
use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A floating-point scalar the tape can run on: `f64` (default), `f32`, and the
/// dual numbers [`Dual<f64>`](crate::Dual) / [`Dual<f32>`](crate::Dual) used
/// for forward-over-reverse second derivatives.
///
/// Only what the ops and the energies built on them use: field arithmetic,
/// comparisons (for duals: of the real parts) and the functions below, which
/// mean what `f64`'s methods of the same name mean.
pub trait Scalar:
    Copy
    + Send
    + Sync
    + Debug
    + Default
    + PartialOrd
    + Sum
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + 'static
{
    /// A constant (no tangent) from an `f64`.
    fn cst(x: f64) -> Self;
    /// The real part as `f64` (the value itself for plain floats).
    fn re(self) -> f64;
    /// True when every component (value and tangent) is finite.
    fn all_finite(self) -> bool;
    #[inline(always)]
    fn zero() -> Self {
        Self::cst(0.0)
    }
    #[inline(always)]
    fn one() -> Self {
        Self::cst(1.0)
    }
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn powi(self, n: i32) -> Self;
    fn recip(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn acos(self) -> Self;
    /// ±1 by the sign of the real part (a constant).
    fn signum(self) -> Self;
}

macro_rules! float_scalar {
    ($($t:ty),*) => {$(
        impl Scalar for $t {
            #[inline(always)]
            fn cst(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn re(self) -> f64 {
                self.into()
            }
            #[inline(always)]
            fn all_finite(self) -> bool {
                self.is_finite()
            }
            float_scalar!(@forward exp ln sqrt abs recip sin cos acos signum);
            #[inline(always)]
            fn powi(self, n: i32) -> Self {
                <$t>::powi(self, n)
            }
        }
    )*};
    // `Self::f` is the inherent method of the float type.
    (@forward $($f:ident)*) => {$(
        #[inline(always)]
        fn $f(self) -> Self {
            Self::$f(self)
        }
    )*};
}
float_scalar!(f64, f32);
