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
}

/// Constant: `ζ = 1` (the measure of the centres only).
#[derive(Clone, Copy)]
pub(super) struct Constant;

impl Orientation for Constant {
    #[inline(always)]
    fn eval<T: Arith>(&self, _: T) -> (T, T, T) {
        (T::one(), T::zero(), T::one())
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
