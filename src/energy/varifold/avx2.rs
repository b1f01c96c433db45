//! AVX2 + FMA vectors for the pair loop: [`F64x4`] (4 faces in `f64`) and [`F32x8`]
//! (8 faces in `f32`, sums reduced in `f64`).
//!
//! Every method is `#[inline(always)]` and only meaningful inlined into a function compiled
//! with `#[target_feature(enable = "avx2,fma")]`, which the caller must only run after
//! checking the CPU (`op::has_lanes`). The intrinsics are `unsafe` for that reason alone: they
//! touch no memory but the checked slices of [`Pack::load`].
//!
//! `exp(x)` (for `x ≤ 0` up to rounding; smaller than the least normal result clamps there):
//! `x = k ln 2 + r` with `k = round(x / ln 2)` and `|r| ≤ ln 2 / 2` (ln 2 split in two parts),
//! a polynomial in `r` (Chebyshev fits: degree 10 for `f64`, relative error 3.3e-16; degree 6
//! for `f32`, 2.1e-8) evaluated by Estrin's scheme (short dependency chains),
//! times `2^k` assembled in the exponent bits.

use std::arch::x86_64::*;
use std::ops::{Add, Mul, Neg, Sub};

use super::lanes::{Arith, Pack};

/// 4 `f64` lanes.
#[derive(Clone, Copy)]
pub(in crate::energy::varifold) struct F64x4(__m256d);

/// 8 `f32` lanes.
#[derive(Clone, Copy)]
pub(in crate::energy::varifold) struct F32x8(__m256);

/// The operations both vectors share, by intrinsic name.
macro_rules! vector_ops {
    ($t:ident, $e:ty, $add:ident, $sub:ident, $mul:ident, $div:ident, $xor:ident,
     $and:ident, $or:ident, $fmadd:ident, $set1:ident) => {
        impl Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $add(self.0, o.0) })
            }
        }
        impl Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $sub(self.0, o.0) })
            }
        }
        impl Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $mul(self.0, o.0) })
            }
        }
        impl Neg for $t {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $xor(self.0, $set1(-0.0)) })
            }
        }
        impl Arith for $t {
            #[inline(always)]
            fn cst(x: f64) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $set1(x as $e) })
            }
            #[inline(always)]
            fn exp(self) -> Self {
                let [e] = $t::exp_n([self]);
                e
            }
            #[inline(always)]
            fn exp2(a: Self, b: Self) -> (Self, Self) {
                let [ea, eb] = $t::exp_n([a, b]);
                (ea, eb)
            }
            #[inline(always)]
            fn recip(self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $div($set1(1.0), self.0) })
            }
            #[inline(always)]
            fn abs(self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $xor(self.0, $and(self.0, $set1(-0.0))) })
            }
            #[inline(always)]
            fn signum(self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $or($and(self.0, $set1(-0.0)), $set1(1.0)) })
            }
            #[inline(always)]
            fn mul_add(self, b: Self, c: Self) -> Self {
                // SAFETY: see the module documentation.
                $t(unsafe { $fmadd(self.0, b.0, c.0) })
            }
        }
    };
}

vector_ops!(
    F64x4,
    f64,
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    _mm256_div_pd,
    _mm256_xor_pd,
    _mm256_and_pd,
    _mm256_or_pd,
    _mm256_fmadd_pd,
    _mm256_set1_pd
);
vector_ops!(
    F32x8,
    f32,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_div_ps,
    _mm256_xor_ps,
    _mm256_and_ps,
    _mm256_or_ps,
    _mm256_fmadd_ps,
    _mm256_set1_ps
);

impl F64x4 {
    /// `exp` of `N` vectors, each step issued for all of them back to back.
    #[inline(always)]
    fn exp_n<const N: usize>(xs: [Self; N]) -> [Self; N] {
        // 1.5 · 2^52: adding it rounds to an integer held in the low mantissa bits.
        const SHIFT: f64 = 6_755_399_441_055_744.0;
        const LN2_HI: f64 = 6.931_471_803_691_238e-1;
        const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
        /// exp(r) ≈ Σ Cₙ rⁿ on |r| ≤ ln 2 / 2: Chebyshev fit of degree 10, max relative
        /// error 3.3e-16 (coefficients rounded to f64).
        const C: [f64; 11] = [
            1.0,
            1.000_000_000_000_006_7,
            0.500_000_000_000_000_6,
            0.166_666_666_665_544_06,
            0.041_666_666_666_573_14,
            0.008_333_333_385_667_782,
            0.001_388_888_893_248_86,
            0.000_198_411_702_704_400_67,
            2.480_150_434_699_768_6e-5,
            2.764_018_079_620_985e-6,
            2.762_635_724_144_722_3e-7,
        ];
        // SAFETY: see the module documentation.
        unsafe {
            // (No closures here: they would not inherit the caller's target features.)
            macro_rules! each {
                ($i:ident => $e:expr) => {{
                    let mut out = [_mm256_setzero_pd(); N];
                    for $i in 0..N {
                        out[$i] = $e;
                    }
                    out
                }};
            }
            macro_rules! c {
                ($n:expr) => {
                    _mm256_set1_pd(C[$n])
                };
            }
            let shift = _mm256_set1_pd(SHIFT);
            let x = each!(i => _mm256_max_pd(xs[i].0, _mm256_set1_pd(-708.0)));
            let t =
                each!(i => _mm256_fmadd_pd(x[i], _mm256_set1_pd(std::f64::consts::LOG2_E), shift));
            let k = each!(i => _mm256_sub_pd(t[i], shift));
            let r = each!(i => _mm256_fnmadd_pd(k[i], _mm256_set1_pd(LN2_HI), x[i]));
            let r = each!(i => _mm256_fnmadd_pd(k[i], _mm256_set1_pd(LN2_LO), r[i]));
            // Estrin's scheme: depth 4 instead of 10.
            let r2 = each!(i => _mm256_mul_pd(r[i], r[i]));
            let r4 = each!(i => _mm256_mul_pd(r2[i], r2[i]));
            let r8 = each!(i => _mm256_mul_pd(r4[i], r4[i]));
            let p0 = each!(i => _mm256_fmadd_pd(c!(1), r[i], c!(0)));
            let p2 = each!(i => _mm256_fmadd_pd(c!(3), r[i], c!(2)));
            let p4 = each!(i => _mm256_fmadd_pd(c!(5), r[i], c!(4)));
            let p6 = each!(i => _mm256_fmadd_pd(c!(7), r[i], c!(6)));
            let p8 = each!(i => _mm256_fmadd_pd(c!(9), r[i], c!(8)));
            let b0 = each!(i => _mm256_fmadd_pd(p2[i], r2[i], p0[i]));
            let b1 = each!(i => _mm256_fmadd_pd(p6[i], r2[i], p4[i]));
            let b2 = each!(i => _mm256_fmadd_pd(c!(10), r2[i], p8[i]));
            let q0 = each!(i => _mm256_fmadd_pd(b1[i], r4[i], b0[i]));
            let p = each!(i => _mm256_fmadd_pd(b2[i], r8[i], q0[i]));
            let one_bias = _mm256_set1_epi64x(1023);
            let mut out = [F64x4(_mm256_setzero_pd()); N];
            for i in 0..N {
                let bits = _mm256_add_epi64(_mm256_castpd_si256(t[i]), one_bias);
                let scale = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(bits));
                out[i] = F64x4(_mm256_mul_pd(p[i], scale));
            }
            out
        }
    }
}

impl F32x8 {
    /// `exp` of `N` vectors, each step issued for all of them back to back.
    #[inline(always)]
    fn exp_n<const N: usize>(xs: [Self; N]) -> [Self; N] {
        const SHIFT: f32 = 12_582_912.0;
        const LN2_HI: f32 = 0.693_145_75;
        const LN2_LO: f32 = 1.428_606_8e-6;
        /// exp(r) ≈ Σ Cₙ rⁿ on |r| ≤ ln 2 / 2: Chebyshev fit of degree 6, max relative
        /// error 2.1e-8 (below half an f32 ulp).
        const C: [f32; 7] = [
            1.0,
            1.0,
            0.5,
            0.166_664_15,
            0.041_666_35,
            0.008_375_126,
            0.001_394_110_8,
        ];
        // SAFETY: see the module documentation.
        unsafe {
            macro_rules! each {
                ($i:ident => $e:expr) => {{
                    let mut out = [_mm256_setzero_ps(); N];
                    for $i in 0..N {
                        out[$i] = $e;
                    }
                    out
                }};
            }
            macro_rules! c {
                ($n:expr) => {
                    _mm256_set1_ps(C[$n])
                };
            }
            let shift = _mm256_set1_ps(SHIFT);
            let x = each!(i => _mm256_max_ps(xs[i].0, _mm256_set1_ps(-87.0)));
            let t =
                each!(i => _mm256_fmadd_ps(x[i], _mm256_set1_ps(std::f32::consts::LOG2_E), shift));
            let k = each!(i => _mm256_sub_ps(t[i], shift));
            let r = each!(i => _mm256_fnmadd_ps(k[i], _mm256_set1_ps(LN2_HI), x[i]));
            let r = each!(i => _mm256_fnmadd_ps(k[i], _mm256_set1_ps(LN2_LO), r[i]));
            let r2 = each!(i => _mm256_mul_ps(r[i], r[i]));
            let r4 = each!(i => _mm256_mul_ps(r2[i], r2[i]));
            let p0 = each!(i => _mm256_fmadd_ps(c!(1), r[i], c!(0)));
            let p2 = each!(i => _mm256_fmadd_ps(c!(3), r[i], c!(2)));
            let p4 = each!(i => _mm256_fmadd_ps(c!(5), r[i], c!(4)));
            let b0 = each!(i => _mm256_fmadd_ps(p2[i], r2[i], p0[i]));
            let b1 = each!(i => _mm256_fmadd_ps(c!(6), r2[i], p4[i]));
            let p = each!(i => _mm256_fmadd_ps(b1[i], r4[i], b0[i]));
            let one_bias = _mm256_set1_epi32(127);
            let mut out = [F32x8(_mm256_setzero_ps()); N];
            for i in 0..N {
                let bits = _mm256_add_epi32(_mm256_castps_si256(t[i]), one_bias);
                let scale = _mm256_castsi256_ps(_mm256_slli_epi32::<23>(bits));
                out[i] = F32x8(_mm256_mul_ps(p[i], scale));
            }
            out
        }
    }
}

impl Pack for F64x4 {
    type Elem = f64;
    type Sum = f64;
    const LANES: usize = 4;

    #[inline(always)]
    fn load(column: &[f64], i: usize) -> Self {
        let lanes = &column[i..i + 4];
        // SAFETY: `lanes` holds the 4 values read.
        F64x4(unsafe { _mm256_loadu_pd(lanes.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, column: &mut [f64], i: usize) {
        let lanes = &mut column[i..i + 4];
        // SAFETY: `lanes` holds the 4 values written.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: see the module documentation.
        F64x4(unsafe { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn reduce(self) -> f64 {
        // SAFETY: see the module documentation.
        unsafe {
            let half = _mm_add_pd(
                _mm256_castpd256_pd128(self.0),
                _mm256_extractf128_pd::<1>(self.0),
            );
            _mm_cvtsd_f64(_mm_add_sd(half, _mm_unpackhi_pd(half, half)))
        }
    }
    #[inline(always)]
    fn to_sum(x: f64) -> f64 {
        x
    }
}

impl Pack for F32x8 {
    type Elem = f32;
    type Sum = f64;
    const LANES: usize = 8;

    #[inline(always)]
    fn load(column: &[f32], i: usize) -> Self {
        let lanes = &column[i..i + 8];
        // SAFETY: `lanes` holds the 8 values read.
        F32x8(unsafe { _mm256_loadu_ps(lanes.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, column: &mut [f32], i: usize) {
        let lanes = &mut column[i..i + 8];
        // SAFETY: `lanes` holds the 8 values written.
        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn splat(x: f32) -> Self {
        // SAFETY: see the module documentation.
        F32x8(unsafe { _mm256_set1_ps(x) })
    }
    #[inline(always)]
    fn reduce(self) -> f64 {
        // SAFETY: see the module documentation.
        unsafe {
            let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(self.0));
            let hi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(self.0));
            F64x4(_mm256_add_pd(lo, hi)).reduce()
        }
    }
    #[inline(always)]
    fn to_sum(x: f32) -> f64 {
        x as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `f` only where the vectors can run.
    fn on_avx2(f: impl FnOnce()) {
        if super::super::op::has_lanes() {
            f()
        }
    }

    fn lanes64(v: F64x4) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: `out` holds 4 values.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v.0) };
        out
    }

    fn lanes32(v: F32x8) -> [f32; 8] {
        let mut out = [0.0; 8];
        // SAFETY: `out` holds 8 values.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v.0) };
        out
    }

    #[test]
    fn polynomial_exp_is_accurate() {
        on_avx2(|| {
            let (mut worst64, mut worst32) = (0.0f64, 0.0f64);
            let n = 200_000;
            for i in (0..n).step_by(8) {
                let x: Vec<f64> = (i..i + 8).map(|j| -708.0 * j as f64 / n as f64).collect();
                for (c, chunk) in x.chunks(4).enumerate() {
                    let e = lanes64(F64x4::load(chunk, 0).exp());
                    for (l, &xv) in chunk.iter().enumerate() {
                        let rel = (e[l] - xv.exp()).abs() / xv.exp();
                        assert!(rel.is_finite(), "x = {xv}, lane {l} of chunk {c}");
                        worst64 = worst64.max(rel);
                    }
                }
                let x32: Vec<f32> = x.iter().map(|&v| (v / 708.0 * 87.0) as f32).collect();
                let e = lanes32(F32x8::load(&x32, 0).exp());
                for (l, &xv) in x32.iter().enumerate() {
                    let exact = (xv as f64).exp();
                    worst32 = worst32.max((e[l] as f64 - exact).abs() / exact);
                }
            }
            assert!(worst64 <= 1e-15, "f64 exp relative error {worst64:e}");
            assert!(worst32 <= 5e-7, "f32 exp relative error {worst32:e}");
            let edge = lanes64(F64x4::load(&[0.0, -1000.0, -1e-300, -708.0], 0).exp());
            assert_eq!(edge[0], 1.0);
            assert!(edge[1] > 0.0 && edge[1] < 1e-307);
            assert_eq!(edge[2], 1.0);
            assert!((edge[3] / (-708f64).exp() - 1.0).abs() < 1e-15);
        });
    }

    #[test]
    fn vector_arithmetic_matches_scalars() {
        on_avx2(|| {
            let a = F64x4::load(&[0.5, -1.25, 3.0, -0.0], 0);
            let b = F64x4::load(&[2.0, 4.0, -0.5, 1.0], 0);
            let c = F64x4::cst(1.0);
            assert_eq!(lanes64(a.mul_add(b, c)), [2.0, -4.0, -0.5, 1.0]);
            assert_eq!(lanes64(a.abs()), [0.5, 1.25, 3.0, 0.0]);
            assert_eq!(lanes64(a.signum()), [1.0, -1.0, 1.0, -1.0]);
            assert_eq!(lanes64(b.recip()), [0.5, 0.25, -2.0, 1.0]);
            assert_eq!(lanes64(-a - b * c), [-2.5, -2.75, -2.5, -1.0]);
            assert_eq!((a + b).reduce(), 0.5 - 1.25 + 3.0 + 2.0 + 4.0 - 0.5 + 1.0);
            let v: Vec<f32> = (1..=8).map(|i| i as f32 * 0.5).collect();
            let x = F32x8::load(&v, 0);
            let expected: [f32; 8] = std::array::from_fn(|i| v[i] * v[i] - v[i]);
            assert_eq!(lanes32(x * x - x), expected);
            assert_eq!(x.reduce(), 18.0);
            assert_eq!(F32x8::to_sum(0.5), 0.5);
        });
    }
}
