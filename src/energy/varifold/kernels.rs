//! The spatial kernels `k` and orientation kernels `ζ` of the varifold inner product, as small
//! types the pair loop is monomorphised over (one loop, no per-pair branches on the kernel
//! choice). These are the implementations, not names: the user-facing kernel values are
//! [`SpatialKernel`] and [`OrientationKernel`] (see `params`), and [`dispatch`] is the one place
//! that maps them to these types.
//!
//! The pair loop works on centres scaled by `1/σ` (so the spatial kernels take `ρ = r²/σ²`) and
//! on unit normals `n = N/a` with areas `a`: the pair weight is `a_f a_g ζ(u)`, `u = n_f·n_g`,
//! and since `∂u/∂N_f = (n_g − u ∂a_f/∂N_f)/a_f`, its gradient with respect to `N_f` is
//! `a_g ζ'(u) n_g + a_g (ζ − u ζ') ∂a_f/∂N_f` — no division in the loop.

use super::lanes::Arith;
use super::{OrientationKernel, SpatialKernel, VarifoldParams};

/// A radial kernel `k(ρ)` of `ρ = |x − y|²/σ²`.
pub(super) trait Spatial: Copy + Send + Sync {
    /// `(k, k'/k)`: the kernel and the ratio of its derivative `dk/dρ` to it.
    fn eval<T: Arith>(&self, rho: T) -> (T, T);
    /// `1/σ²`.
    fn inv_sigma2(&self) -> f64;
    /// `k` at squared distance `r2` (unscaled), for the bound on what a truncation drops.
    fn bound(&self, r2: f64) -> f64 {
        self.eval(r2 * self.inv_sigma2()).0
    }
    /// The squared distance at which `k` falls to `tau ∈ (0, 1)` (`k` decreases with `ρ`).
    fn cutoff2(&self, tau: f64) -> f64;
    /// `ln k(ρ)` when `k` is an exponential `exp(ℓ(ρ))` (see [`product`]), else `None`.
    #[inline(always)]
    fn exponent<T: Arith>(&self, _rho: T) -> Option<T> {
        None
    }
}

/// `k = exp(−ρ)`, `k'/k = −1`.
#[derive(Clone, Copy)]
pub(super) struct Gaussian {
    pub inv_sigma2: f64,
}

impl Spatial for Gaussian {
    #[inline(always)]
    fn eval<T: Arith>(&self, rho: T) -> (T, T) {
        ((-rho).exp(), T::cst(-1.0))
    }
    #[inline(always)]
    fn exponent<T: Arith>(&self, rho: T) -> Option<T> {
        Some(-rho)
    }
    fn inv_sigma2(&self) -> f64 {
        self.inv_sigma2
    }
    fn cutoff2(&self, tau: f64) -> f64 {
        -tau.ln() / self.inv_sigma2
    }
}

/// `k = 1 / (1 + ρ)`, `k'/k = −k`.
#[derive(Clone, Copy)]
pub(super) struct Cauchy {
    pub inv_sigma2: f64,
}

impl Spatial for Cauchy {
    #[inline(always)]
    fn eval<T: Arith>(&self, rho: T) -> (T, T) {
        let k = (T::one() + rho).recip();
        (k, -k)
    }
    fn inv_sigma2(&self) -> f64 {
        self.inv_sigma2
    }
    fn cutoff2(&self, tau: f64) -> f64 {
        (1.0 / tau - 1.0) / self.inv_sigma2
    }
}

/// An orientation kernel `ζ(u)` of the cosine `u = n_f·n_g`.
pub(super) trait Orientation: Copy + Send + Sync {
    /// `(ζ, ζ', ζ − u ζ')`.
    fn eval<T: Arith>(&self, u: T) -> (T, T, T);
    /// `ln ζ(u)` when `ζ` is an exponential `exp(ℓ(u))` (see [`product`]), else `None`.
    #[inline(always)]
    fn exponent<T: Arith>(&self, _u: T) -> Option<T> {
        None
    }
}

/// The pair weight's kernel factor `k(ρ) ζ(u)`: one `exp(ln k + ln ζ)` when both kernels are
/// exponentials (Gaussian × oriented, unoriented Gaussian or constant), else the product of
/// their values. (The choice is made per kernel type, so it costs nothing in the pair loop.)
#[inline(always)]
pub(super) fn product<T: Arith, K: Spatial, Z: Orientation>(k: K, z: Z, rho: T, u: T) -> T {
    match (k.exponent(rho), z.exponent(u)) {
        (Some(a), Some(b)) => (a + b).exp(),
        _ => k.eval(rho).0 * z.eval(u).0,
    }
}

/// Current: `ζ(u) = u` (`a_f a_g ζ = N_f·N_g`).
#[derive(Clone, Copy)]
pub(super) struct Current;

impl Orientation for Current {
    #[inline(always)]
    fn eval<T: Arith>(&self, u: T) -> (T, T, T) {
        (u, T::one(), T::zero())
    }
}

/// Absolute: `ζ(u) = |u|`.
#[derive(Clone, Copy)]
pub(super) struct Absolute;

impl Orientation for Absolute {
    #[inline(always)]
    fn eval<T: Arith>(&self, u: T) -> (T, T, T) {
        (u.abs(), u.signum(), T::zero())
    }
}

/// Unoriented (Binet): `ζ(u) = u²`.
#[derive(Clone, Copy)]
pub(super) struct Unoriented;

impl Orientation for Unoriented {
    #[inline(always)]
    fn eval<T: Arith>(&self, u: T) -> (T, T, T) {
        let zeta = u * u;
        (zeta, u + u, -zeta)
    }
}

/// Oriented Gaussian: `ζ(u) = exp(c (u − 1))` with `c = 2/σ_n²`.
#[derive(Clone, Copy)]
pub(super) struct Oriented {
    pub c: f64,
}

impl Orientation for Oriented {
    #[inline(always)]
    fn eval<T: Arith>(&self, u: T) -> (T, T, T) {
        let c = T::cst(self.c);
        let cu = c * u;
        let e = (cu - c).exp();
        (e, c * e, e - cu * e)
    }
    #[inline(always)]
    fn exponent<T: Arith>(&self, u: T) -> Option<T> {
        let c = T::cst(self.c);
        Some(c * u - c)
    }
}

/// Unoriented Gaussian: `ζ(u) = exp(c (u² − 1))` with `c = 2/σ_n²`.
#[derive(Clone, Copy)]
pub(super) struct UnorientedGaussian {
    pub c: f64,
}

impl Orientation for UnorientedGaussian {
    #[inline(always)]
    fn eval<T: Arith>(&self, u: T) -> (T, T, T) {
        let c = T::cst(self.c);
        let cu = c * u;
        let e = (cu * u - c).exp();
        let slope = (cu + cu) * e;
        (e, slope, e - slope * u)
    }
    #[inline(always)]
    fn exponent<T: Arith>(&self, u: T) -> Option<T> {
        let c = T::cst(self.c);
        Some(c * u * u - c)
    }
}

/// Constant: `ζ = 1` (the measure of the centres only).
#[derive(Clone, Copy)]
pub(super) struct Constant;

impl Orientation for Constant {
    #[inline(always)]
    fn eval<T: Arith>(&self, _: T) -> (T, T, T) {
        (T::one(), T::zero(), T::one())
    }
    #[inline(always)]
    fn exponent<T: Arith>(&self, _: T) -> Option<T> {
        Some(T::zero())
    }
}

/// Work generic over the kernel pair, run by [`dispatch`] on the types the parameters select.
pub(super) trait KernelPass {
    type Output;
    fn run<K: Spatial, Z: Orientation>(self, spatial: K, orientation: Z) -> Self::Output;
}

/// Runs `pass` monomorphised for the kernels of `params` (which must be valid).
pub(super) fn dispatch<P: KernelPass>(params: &VarifoldParams, pass: P) -> P::Output {
    let inv_sigma2 = 1.0 / (params.sigma * params.sigma);
    match params.spatial {
        SpatialKernel::Gaussian => with_orientation(Gaussian { inv_sigma2 }, params, pass),
        SpatialKernel::Cauchy => with_orientation(Cauchy { inv_sigma2 }, params, pass),
    }
}

fn with_orientation<K: Spatial, P: KernelPass>(
    k: K,
    params: &VarifoldParams,
    pass: P,
) -> P::Output {
    let c = |sigma_n: f64| 2.0 / (sigma_n * sigma_n);
    match params.orientation {
        OrientationKernel::Current => pass.run(k, Current),
        OrientationKernel::Absolute => pass.run(k, Absolute),
        OrientationKernel::Unoriented => pass.run(k, Unoriented),
        OrientationKernel::Oriented { sigma_n } => pass.run(k, Oriented { c: c(sigma_n) }),
        OrientationKernel::UnorientedGaussian { sigma_n } => {
            pass.run(k, UnorientedGaussian { c: c(sigma_n) })
        }
        OrientationKernel::Constant => pass.run(k, Constant),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::varifold::lanes::Pack;

    /// Every kernel pair (σ_n = 0.5 where there is one).
    fn every_pair() -> Vec<VarifoldParams> {
        let orientations = [
            OrientationKernel::Current,
            OrientationKernel::Absolute,
            OrientationKernel::Unoriented,
            OrientationKernel::Oriented { sigma_n: 0.5 },
            OrientationKernel::UnorientedGaussian { sigma_n: 0.5 },
            OrientationKernel::Constant,
        ];
        [SpatialKernel::Gaussian, SpatialKernel::Cauchy]
            .into_iter()
            .flat_map(|spatial| {
                orientations.map(|orientation| VarifoldParams {
                    spatial,
                    orientation,
                    ..VarifoldParams::new(1.0)
                })
            })
            .collect()
    }

    /// `(ρ, u)` spread over `[0, 40] × [−1, 1]` (a fixed sequence, 64 of them).
    fn inputs() -> Vec<(f64, f64)> {
        (0..64)
            .map(|i| {
                let t = (i as f64 * 0.618_033_988_749_895).fract();
                (40.0 * (i as f64 / 63.0).powi(2), 2.0 * t - 1.0)
            })
            .collect()
    }

    /// The largest `|product − k ζ| / (k ζ)` over [`inputs`] in units of
    /// `ε (1 + ρ + 16)` (`ε` of the arithmetic: the exponent's rounding, `|ln ζ| ≤ 16` here),
    /// in `f64`, `F64x4` and `F32x8` (the lanes only where the CPU has them).
    struct Worst;

    impl KernelPass for Worst {
        type Output = [f64; 3];
        fn run<K: Spatial, Z: Orientation>(self, k: K, z: Z) -> [f64; 3] {
            let inputs = inputs();
            let relative = |fused: f64, two: f64, rho: f64, eps: f64| {
                (fused - two).abs() / two.abs().max(f64::MIN_POSITIVE) / (eps * (17.0 + rho))
            };
            let mut worst = [0.0f64; 3];
            for &(rho, u) in &inputs {
                let two = k.eval(rho).0 * z.eval(u).0;
                worst[0] = worst[0].max(relative(product(k, z, rho, u), two, rho, f64::EPSILON));
            }
            #[cfg(target_arch = "x86_64")]
            if crate::energy::varifold::op::has_lanes() {
                use crate::energy::varifold::lanes::{F32x8, F64x4};
                fn lanes<P: Pack, K: Spatial, Z: Orientation>(
                    k: K,
                    z: Z,
                    rho: &[P::Elem],
                    u: &[P::Elem],
                ) -> Vec<(P::Elem, P::Elem)> {
                    let (mut fused, mut two) = (rho.to_vec(), rho.to_vec());
                    for i in (0..rho.len()).step_by(P::LANES) {
                        let (r, c) = (P::load(rho, i), P::load(u, i));
                        product(k, z, r, c).store(&mut fused, i);
                        (k.eval(r).0 * z.eval(c).0).store(&mut two, i);
                    }
                    fused.into_iter().zip(two).collect()
                }
                let (rho, u): (Vec<f64>, Vec<f64>) = inputs.iter().copied().unzip();
                let wide = lanes::<F64x4, K, Z>(k, z, &rho, &u);
                for (&(rho, _), (fused, two)) in inputs.iter().zip(wide) {
                    worst[1] = worst[1].max(relative(fused, two, rho, f64::EPSILON));
                }
                let narrow = |x: &[f64]| x.iter().map(|&x| x as f32).collect::<Vec<_>>();
                let narrow = lanes::<F32x8, K, Z>(k, z, &narrow(&rho), &narrow(&u));
                for (&(rho, _), (fused, two)) in inputs.iter().zip(narrow) {
                    let eps = f32::EPSILON as f64;
                    worst[2] = worst[2].max(relative(fused as f64, two as f64, rho, eps));
                }
            }
            worst
        }
    }

    #[test]
    fn one_exponential_is_the_product_of_the_two_to_rounding() {
        for params in every_pair() {
            let worst = dispatch(&params, Worst);
            assert!(
                worst.iter().all(|&w| w <= 4.0),
                "{:?} × {:?}: {worst:?} (units of ε (1 + ρ + 16))",
                params.spatial,
                params.orientation
            );
        }
    }
}
