//! The fast varifold paths against the straightforward ones: the AVX2 lane kernel (f64) pinned
//! to the face-by-face kernel run on dual numbers (values and directional derivatives,
//! ≤ 1e-12), the f32 lanes within their documented tolerance, the certified truncation within
//! its bound, the symmetric self term against the ordered double sum, and all of them
//! identical for 1 and 2 threads.

use autodiff::{Dual, Tape};
use elastica::energy::varifold::{
    Precision, SpatialKernel, VarifoldParams, VarifoldTarget, inner_product, pair_stats, varifold,
    varifold_distance_from_positions,
};
use elastica::mesh::Mesh;
use elastica::mesh::generators::{Axis, bend, icosphere, twist, uv_torus};
use elastica::mesh::geometry::FaceIndex;
use elastica::mesh::read_mesh;
use elastica::mesh::remesh::decimate;

use crate::common;
use common::{ORIENTATIONS, kernel_pairs};

fn source_and_target() -> (Mesh, Mesh) {
    (
        icosphere(3, 0.5),
        twist(
            &bend(&uv_torus(24, 12, 0.45, 0.18), Axis::X, 0.9),
            Axis::Z,
            0.6,
        ),
    )
}

/// The shipped body (Anny, 26,692 faces, metres), decimated to `faces` faces.
fn body(name: &str, faces: usize) -> Mesh {
    let path = format!("{}/data/anny/{name}.ply", env!("CARGO_MANIFEST_DIR"));
    decimate(&read_mesh(path).unwrap(), faces)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(b)
}

/// `D` and `∇D · v` through the face-by-face kernel on dual numbers.
fn dual_value_and_slope(s: &Mesh, t: &Mesh, params: VarifoldParams, v: &[f64]) -> (f64, f64) {
    let target = VarifoldTarget::new(t, params).unwrap();
    let faces = FaceIndex::new(&s.faces, s.n_vertices()).unwrap();
    let tape = Tape::<Dual<f64>>::new();
    let x: Vec<Dual<f64>> = s
        .positions_flat()
        .iter()
        .zip(v)
        .map(|(&a, &b)| Dual::new(a, b))
        .collect();
    let q = tape.var(s.n_vertices(), 3, &x);
    let d = varifold_distance_from_positions(q, &faces, &target).item();
    (d.re, d.eps)
}

fn direction(n: usize) -> Vec<f64> {
    (0..n).map(|i| ((i as f64) * 0.731).sin()).collect()
}

#[test]
fn lane_kernel_matches_the_face_by_face_kernel() {
    let (s, t) = source_and_target();
    let v = direction(3 * s.n_vertices());
    for params in kernel_pairs(0.3) {
        let (d, grad) = varifold(&s, &t, &params).unwrap();
        let (d_ref, slope_ref) = dual_value_and_slope(&s, &t, params, &v);
        let slope: f64 = grad.iter().zip(&v).map(|(g, w)| g * w).sum();
        assert!(
            (d - d_ref).abs() <= 1e-12 * d_ref.abs(),
            "{params:?}: D {d} vs {d_ref}"
        );
        assert!(
            (slope - slope_ref).abs() <= 1e-12 * norm(&grad) * norm(&v),
            "{params:?}: slope {slope} vs {slope_ref}"
        );
    }
}

#[test]
fn f32_lanes_within_their_tolerance() {
    let (s, t) = source_and_target();
    for orientation in ORIENTATIONS {
        let p64 = VarifoldParams {
            orientation,
            ..VarifoldParams::new(0.25)
        };
        let p32 = VarifoldParams {
            precision: Precision::F32,
            ..p64
        };
        let (d64, g64) = varifold(&s, &t, &p64).unwrap();
        let (d32, g32) = varifold(&s, &t, &p32).unwrap();
        assert!(
            (d32 - d64).abs() <= 1e-5 * d64.abs(),
            "{orientation:?}: D f32 {d32} vs f64 {d64}"
        );
        let e = rel_diff(&g32, &g64);
        assert!(e <= 1e-4, "{orientation:?}: gradient relative error {e:e}");
        // D(S, S) is exactly 0 in either precision: ⟨S,S⟩ and ⟨T,T⟩ take the same path.
        let (zero, _) = varifold(&s, &s, &p32).unwrap();
        assert!(zero.abs() <= 1e-6 * d64, "{orientation:?}: D(S,S) = {zero}");
    }
}

#[test]
fn symmetric_self_term_matches_the_ordered_sum() {
    // `VarifoldTarget` sums ⟨S,S⟩ over unordered pairs; `inner_product(S, S)` takes S as a
    // second set and sums all ordered pairs.
    let s = body("s00_p00", 3000);
    for kernels in kernel_pairs(0.05) {
        for (precision, tolerance) in [(Precision::F64, 1e-12), (Precision::F32, 1e-6)] {
            let params = VarifoldParams {
                precision,
                ..kernels
            };
            let ordered = inner_product(&s, &s, &params).unwrap();
            let symmetric = VarifoldTarget::new(&s, params).unwrap().self_term();
            assert!(
                (ordered - symmetric).abs() <= tolerance * ordered.abs(),
                "{params:?}: {symmetric} vs {ordered}"
            );
        }
    }
}

#[test]
fn truncation_stays_within_its_bound_and_skips_pairs() {
    let (s, t) = (body("s00_p00", 6000), body("s00_p01", 6000));
    for spatial in [SpatialKernel::Gaussian, SpatialKernel::Cauchy] {
        let exact = VarifoldParams {
            spatial,
            ..VarifoldParams::new(0.05)
        };
        let stats = pair_stats(&s, &t, &exact).unwrap();
        assert_eq!(stats.covered, stats.total);
        assert_eq!(stats.dropped_bound, 0.0);
        // ⟨S,S⟩ evaluates each unordered pair once (and its leaves of 8 faces with themselves).
        let (ns, nt) = (s.faces.len() as u64, t.faces.len() as u64);
        let self_pairs = stats.evaluated - ns * nt;
        assert!(
            ns * ns / 2 <= self_pairs && self_pairs <= ns * ns / 2 + 8 * ns,
            "{self_pairs} self-term evaluations for {ns} faces"
        );
        let (d, g) = varifold(&s, &t, &exact).unwrap();
        let tau = if spatial == SpatialKernel::Gaussian {
            1e-12
        } else {
            1e-2
        };
        let truncated = VarifoldParams {
            truncation: tau,
            ..exact
        };
        let stats = pair_stats(&s, &t, &truncated).unwrap();
        let (dt, gt) = varifold(&s, &t, &truncated).unwrap();
        assert!(
            (dt - d).abs() <= stats.dropped_bound + 1e-13 * d,
            "{spatial:?}: |{dt} − {d}| > bound {}",
            stats.dropped_bound
        );
        let reduction = stats.total as f64 / stats.covered as f64;
        if spatial == SpatialKernel::Gaussian {
            assert!(reduction >= 3.0, "only {reduction}× fewer pairs");
            assert!(
                stats.dropped_bound <= 1e-9 * d,
                "bound {}",
                stats.dropped_bound
            );
            assert!(
                rel_diff(&gt, &g) <= 1e-9,
                "gradient {:e}",
                rel_diff(&gt, &g)
            );
        }
        assert!(stats.covered < stats.total, "{spatial:?}: nothing skipped");
    }
}

#[test]
fn fast_paths_identical_for_one_and_two_threads() {
    let (s, t) = (body("s00_p00", 3000), body("s00_p01", 3000));
    for (precision, truncation) in [(Precision::F32, 0.0), (Precision::F64, 1e-10)] {
        let params = VarifoldParams {
            precision,
            truncation,
            ..VarifoldParams::new(0.05)
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (d, g) = pool.install(|| varifold(&s, &t, &params).unwrap());
            (
                d.to_bits(),
                g.into_iter().map(f64::to_bits).collect::<Vec<_>>(),
            )
        };
        assert!(run(1) == run(2), "{params:?}: 1 and 2 threads differ");
    }
}

#[test]
fn truncation_outside_zero_one_is_a_typed_error() {
    let (s, t) = source_and_target();
    for tau in [-1e-3, 1.0, f64::NAN] {
        let params = VarifoldParams {
            truncation: tau,
            ..VarifoldParams::new(0.3)
        };
        let err = varifold(&s, &t, &params).unwrap_err().to_string();
        assert!(err.contains("truncation"), "{err}");
        assert!(pair_stats(&s, &t, &params).is_err());
    }
}
