//! Helpers shared by several integration-test modules (`use crate::common;`).

use elastica::energy::h2::H2Coefficients;
use elastica::energy::varifold::{OrientationKernel, SpatialKernel, VarifoldParams};

/// Every orientation kernel, with the parameters the varifold tests use.
#[allow(dead_code)]
pub const ORIENTATIONS: [OrientationKernel; 6] = [
    OrientationKernel::Current,
    OrientationKernel::Absolute,
    OrientationKernel::Unoriented,
    OrientationKernel::Oriented { sigma_n: 0.8 },
    OrientationKernel::UnorientedGaussian { sigma_n: 0.6 },
    OrientationKernel::Constant,
];

/// Every spatial × orientation kernel pair at scale `sigma`, other parameters the defaults.
#[allow(dead_code)]
pub fn kernel_pairs(sigma: f64) -> impl Iterator<Item = VarifoldParams> {
    [SpatialKernel::Gaussian, SpatialKernel::Cauchy]
        .into_iter()
        .flat_map(move |spatial| {
            ORIENTATIONS
                .into_iter()
                .map(move |orientation| VarifoldParams {
                    spatial,
                    orientation,
                    ..VarifoldParams::new(sigma)
                })
        })
}

/// The rotation by `angle` (radians) about `axis` (any length but zero), row-major (Rodrigues:
/// `R = cos θ I + sin θ [a]× + (1 − cos θ) a aᵀ` for the unit axis `a`).
#[allow(dead_code)]
pub fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = angle.sin_cos();
    let norm = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
    let [x, y, z] = axis.map(|a| a / norm);
    [
        [
            c + x * x * (1.0 - c),
            x * y * (1.0 - c) - z * s,
            x * z * (1.0 - c) + y * s,
        ],
        [
            y * x * (1.0 - c) + z * s,
            c + y * y * (1.0 - c),
            y * z * (1.0 - c) - x * s,
        ],
        [
            z * x * (1.0 - c) - y * s,
            z * y * (1.0 - c) + x * s,
            c + z * z * (1.0 - c),
        ],
    ]
}

/// H2 coefficient sets: every term alone (b′ = (b1 − a1)/8 alone as b1 = 8), then all six.
pub fn coefficient_sets() -> Vec<(H2Coefficients, &'static str)> {
    let mut sets: Vec<(H2Coefficients, &'static str)> = ["a0", "a1", "b1", "c1", "d1", "a2"]
        .iter()
        .enumerate()
        .map(|(t, &name)| {
            let mut c = [0.0; 6];
            c[t] = 1.0;
            if t == 2 {
                // b′ = (b1 − a1)/8 alone
                c[2] = 8.0;
            }
            (
                H2Coefficients::new(c[0], c[1], c[2], c[3], c[4], c[5]),
                name,
            )
        })
        .collect();
    sets.push((
        H2Coefficients::new(1.0, 1000.0, 100.0, 1.0, 1.0, 1.0),
        "thesis",
    ));
    sets
}
