//! `elastica::retrieval`: descriptors against closed forms, spherical-harmonic orthonormality,
//! rotation invariance, DTW, Gram–Hankel invariances, scores on hand-made matrices, the thesis
//! λ convention, and the manifest parser's errors.

use std::path::Path;

use elastica::energy::elastic_distance::{ElasticDistance, ElasticParams};
use elastica::energy::varifold::{Precision, inner_product};
use elastica::mesh::Mesh;
use elastica::mesh::align::{Centring, RigidMotion, centred};
use elastica::mesh::generators::{Axis, bend, capped_cylinder, icosphere, twist, uv_torus};
use elastica::retrieval::convex::{
    DIRECTION_GRID, Descriptor, breadths, descriptor, direction_grid, distinct_up_to_sign,
    quantile_breadths, weighted_areas,
};
use elastica::retrieval::elastic::{ThesisWeights, aligned};
use elastica::retrieval::gram_hankel::{GramHankelParams, gram_band, gram_hankel};
use elastica::retrieval::harmonics::{SphereGrid, gauss_legendre};
use elastica::retrieval::manifest::Manifest;
use elastica::retrieval::scores::Scores;
use elastica::retrieval::sequences::{dtw, filter};
use elastica::retrieval::{DistanceMatrix, Item, Method, distance_matrix};

use crate::common::rotation;

/// The box `[0, a] × [0, b] × [0, c]`, 12 outward triangles.
fn cuboid(a: f64, b: f64, c: f64) -> Mesh {
    let vertices = (0..8)
        .map(|k| {
            [
                a * (k & 1) as f64,
                b * (k >> 1 & 1) as f64,
                c * (k >> 2 & 1) as f64,
            ]
        })
        .collect();
    let faces = vec![
        [0, 2, 1],
        [1, 2, 3], // z = 0
        [4, 5, 6],
        [5, 7, 6], // z = c
        [0, 1, 4],
        [1, 5, 4], // y = 0
        [2, 6, 3],
        [3, 6, 7], // y = b
        [0, 4, 2],
        [2, 4, 6], // x = 0
        [1, 3, 5],
        [3, 7, 5], // x = a
    ];
    Mesh::new(vertices, faces).unwrap()
}

fn rotated(mesh: &Mesh, r: [[f64; 3]; 3]) -> Mesh {
    RigidMotion {
        rotation: r,
        translation: [0.3, -0.2, 0.5],
    }
    .apply_to_mesh(mesh)
}

fn directions() -> Vec<[f64; 3]> {
    let mut u = direction_grid(8);
    u.extend(SphereGrid::thesis().directions.iter().step_by(37));
    u
}

#[test]
fn breadth_and_area_measure_of_a_box() {
    let (a, b, c) = (1.0, 2.0, 0.5);
    let mesh = cuboid(a, b, c);
    assert!(mesh.validate().is_ok());
    let u = directions();
    for ((u, breadth), area) in u
        .iter()
        .zip(breadths(&mesh, &u))
        .zip(weighted_areas(&mesh, &u))
    {
        let abs = u.map(f64::abs);
        // b(u) = a|u_x| + b|u_y| + c|u_z|; 𝒜(u) = 2 (bc|u_x| + ac|u_y| + ab|u_z|)
        assert!((breadth - (a * abs[0] + b * abs[1] + c * abs[2])).abs() < 1e-12);
        let expected = 2.0 * (b * c * abs[0] + a * c * abs[1] + a * b * abs[2]);
        assert!((area - expected).abs() < 1e-12, "{area} vs {expected}");
    }
    // the unit cube: 𝒜(u) = 2 (|u_x| + |u_y| + |u_z|), 2 on the axes, 2√3 on a diagonal
    let cube = cuboid(1.0, 1.0, 1.0);
    let d = 1.0 / 3f64.sqrt();
    let areas = weighted_areas(&cube, &[[0.0, 0.0, 1.0], [d, d, d]]);
    assert!((areas[0] - 2.0).abs() < 1e-12 && (areas[1] - 2.0 * 3f64.sqrt()).abs() < 1e-12);
}

#[test]
fn breadth_of_a_sphere_and_quantile_breadth() {
    let r = 0.7;
    let sphere = icosphere(4, r);
    let u = directions();
    for b in breadths(&sphere, &u) {
        // vertices on the sphere, every direction within 0.05 rad of one at level 4
        assert!(
            b <= 2.0 * r + 1e-12 && b >= 2.0 * r * (0.05f64).cos(),
            "{b}"
        );
    }
    // along a vertex the breadth is the diameter (the icosphere holds antipodal vertices)
    let at_vertices: Vec<[f64; 3]> = sphere
        .vertices
        .iter()
        .step_by(97)
        .map(|p| p.map(|x| x / r))
        .collect();
    for b in breadths(&sphere, &at_vertices) {
        assert!((b - 2.0 * r).abs() < 1e-12, "{b}");
    }
    // q = 1 is the breadth; q = 0.75 of a uniform sphere's vertices is about r (the
    // projections of uniform points on a sphere are uniform on [−r, r])
    let full = breadths(&sphere, &u);
    for (q1, b) in quantile_breadths(&sphere, &u, 1.0).iter().zip(&full) {
        assert!((q1 - b).abs() < 1e-15);
    }
    for q in quantile_breadths(&sphere, &u, 0.75) {
        assert!((q - r).abs() < 0.03 * r, "{q}");
    }
}

#[test]
fn direction_grid_and_direct_descriptors() {
    let n = DIRECTION_GRID;
    let grid = direction_grid(n);
    assert_eq!(grid.len(), n * n);
    // θ_i = iπ/n, φ_j = 2πj/n: row 0 is the pole n times, row n/2 the equator
    for j in 0..n {
        assert_eq!(grid[j], [0.0, 0.0, 1.0]);
        let phi = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
        let e = grid[n / 2 * n + j];
        assert!((e[0] - phi.cos()).abs() < 1e-15 && (e[1] - phi.sin()).abs() < 1e-15);
        assert!(e[2].abs() < 1e-15);
    }
    // up to sign: 1 pole + rows 1..n/2 − 1 (paired with n − i) + half the equator
    let (distinct, index) = distinct_up_to_sign(&grid);
    assert_eq!(distinct.len(), 1 + (n / 2 - 1) * n + n / 2);
    for (u, &k) in grid.iter().zip(&index) {
        let d = distinct[k];
        let same = |s: f64| (0..3).all(|c| (u[c] - s * d[c]).abs() < 1e-12);
        assert!(same(1.0) || same(-1.0));
    }
    // the descriptors are the grid values over their norms: each half of unit norm, the same
    // for a scaled copy, and equal to the values on the whole grid (every direction evaluated)
    let shape = bend(&capped_cylinder(12, 6, 0.3, 1.2), Axis::X, 0.7);
    let scaled = Mesh {
        vertices: shape.vertices.iter().map(|p| p.map(|x| 3.0 * x)).collect(),
        faces: shape.faces.clone(),
    };
    let unit = |v: Vec<f64>| {
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.into_iter().map(|x| x / norm).collect::<Vec<_>>()
    };
    let mut expected = unit(weighted_areas(&shape, &grid));
    expected.extend(unit(breadths(&shape, &grid)));
    let ab = descriptor(&shape, Descriptor::AreasBreadths).unwrap();
    assert_eq!(ab.len(), 2 * n * n);
    for ((a, b), c) in ab
        .iter()
        .zip(&expected)
        .zip(descriptor(&scaled, Descriptor::AreasBreadths).unwrap())
    {
        assert!(
            (a - b).abs() < 1e-14 && (a - c).abs() < 1e-14,
            "{a} {b} {c}"
        );
    }
    let half = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((half(&ab[..n * n]) - 1.0).abs() < 1e-14 && (half(&ab[n * n..]) - 1.0).abs() < 1e-14);
    assert_eq!(descriptor(&shape, Descriptor::Areas).unwrap(), ab[..n * n]);
    assert_eq!(
        descriptor(&shape, Descriptor::Breadths).unwrap(),
        ab[n * n..]
    );
    // a block of directions that does not fill the lanes: the plain projections
    let odd = &grid[9..16];
    for (u, b) in odd.iter().zip(breadths(&shape, odd)) {
        let p: Vec<f64> = shape
            .vertices
            .iter()
            .map(|x| u[0] * x[0] + u[1] * x[1] + u[2] * x[2])
            .collect();
        let range = p.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - p.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((b - range).abs() < 1e-15);
    }
}

#[test]
fn gauss_legendre_and_harmonics_are_orthonormal_on_the_grid() {
    let (x, w) = gauss_legendre(32);
    assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
    // exact for x^62
    let m62: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(62)).sum();
    assert!((m62 - 2.0 / 63.0).abs() < 1e-14);
    let grid = SphereGrid::thesis();
    assert_eq!(grid.directions.len(), 1024);
    let k = grid.n_harmonics();
    assert_eq!(k, 64);
    let mut worst: f64 = 0.0;
    for a in 0..k {
        for b in 0..k {
            let ip: f64 = (0..1024)
                .map(|n| grid.weights[n] * grid.harmonic(n, a) * grid.harmonic(n, b))
                .sum();
            worst = worst.max((ip - f64::from(u8::from(a == b))).abs());
        }
    }
    assert!(worst < 1e-12, "{worst}");
    // Y_00 = 1/√(4π), Y_10 = √(3/(4π)) z
    for n in [0, 100, 700] {
        let z = grid.directions[n][2];
        assert!((grid.harmonic(n, 0) - 0.5 / std::f64::consts::PI.sqrt()).abs() < 1e-14);
        assert!(
            (grid.harmonic(n, 2) - (3.0 / (4.0 * std::f64::consts::PI)).sqrt() * z).abs() < 1e-14
        );
        let a = grid.antipode(n);
        assert!((0..3).all(|i| (grid.directions[a][i] + grid.directions[n][i]).abs() < 1e-14));
    }
}

#[test]
fn spectra_are_rotation_and_scale_invariant() {
    let shape = bend(
        &twist(&capped_cylinder(24, 12, 0.3, 1.5), Axis::Z, 0.8),
        Axis::X,
        0.9,
    );
    let spectral = [
        Descriptor::AreaSpectrum,
        Descriptor::BreadthSpectrum,
        Descriptor::ShapeInvariant,
        Descriptor::QBreadth,
        Descriptor::QShape,
    ];
    // a rotation about z by one azimuth step maps the grid onto itself: exact
    let step = rotation([0.0, 0.0, 1.0], 2.0 * std::f64::consts::PI / 32.0);
    // any rotation (and a scaling): up to the quadrature's aliasing error
    let any = rotation([0.3, -1.0, 0.6], 1.1);
    let scaled = Mesh {
        vertices: shape.vertices.iter().map(|p| p.map(|x| 2.5 * x)).collect(),
        faces: shape.faces.clone(),
    };
    for d in spectral {
        let base = descriptor(&shape, d).unwrap();
        assert_eq!(
            base.len(),
            if matches!(d, Descriptor::ShapeInvariant | Descriptor::QShape) {
                9
            } else {
                3
            }
        );
        let exact = descriptor(&rotated(&shape, step), d).unwrap();
        let close = descriptor(&rotated(&shape, any), d).unwrap();
        let scale = descriptor(&scaled, d).unwrap();
        for k in 0..base.len() {
            assert!(
                (exact[k] - base[k]).abs() < 1e-9,
                "{d:?} {k}: {} vs {}",
                exact[k],
                base[k]
            );
            assert!((scale[k] - base[k]).abs() < 1e-9, "{d:?} {k}: scale");
            assert!(
                (close[k] - base[k]).abs() < 0.02 * base[k].abs().max(0.05),
                "{d:?} {k}: {} vs {}",
                close[k],
                base[k]
            );
        }
    }
    // the direct descriptors are not rotation-invariant, but are translation-invariant
    let moved = rotated(&shape, rotation([1.0, 0.0, 0.0], 0.0));
    assert_eq!(
        descriptor(&shape, Descriptor::AreasBreadths).unwrap().len(),
        128
    );
    for (a, b) in descriptor(&shape, Descriptor::AreasBreadths)
        .unwrap()
        .iter()
        .zip(descriptor(&moved, Descriptor::AreasBreadths).unwrap())
    {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn dtw_and_temporal_filter_on_known_sequences() {
    let c = |v: &[f64]| v.iter().map(|&x| vec![x]).collect::<Vec<_>>();
    // a repeated sample costs nothing
    assert_eq!(
        dtw(&c(&[0.0, 1.0, 2.0]), &c(&[0.0, 0.0, 1.0, 2.0, 2.0])),
        0.0
    );
    // [0, 1] against [2]: both samples match the single one, |0 − 2| + |1 − 2|
    assert_eq!(dtw(&c(&[0.0, 1.0]), &c(&[2.0])), 3.0);
    // [0, 2, 0] against [0, 0]: 0 + |2 − 0| + 0 (the middle sample has to match a 0)
    assert_eq!(dtw(&c(&[0.0, 2.0, 0.0]), &c(&[0.0, 0.0])), 2.0);
    let (x, y) = (c(&[1.0, 3.0, 4.0, 9.0]), c(&[1.0, 4.0, 9.0, 9.0, 2.0]));
    assert_eq!(dtw(&x, &y), dtw(&y, &x));
    // Euclidean local cost in 2-D: one sample each
    assert_eq!(dtw(&[vec![0.0, 0.0]], &[vec![3.0, 4.0]]), 5.0);
    // window 3 (K = 1), cut at the ends
    assert_eq!(
        filter(&c(&[0.0, 3.0, 6.0, 0.0]), 1),
        c(&[1.5, 3.0, 3.0, 3.0])
    );
    assert_eq!(filter(&c(&[1.0, 2.0]), 0), c(&[1.0, 2.0]));
}

/// A periodic motion of `frames` frames: a sphere bent back and forth with period 4 frames,
/// starting at phase `phase`.
fn periodic(frames: usize, phase: usize) -> Vec<Mesh> {
    let base = capped_cylinder(8, 4, 0.3, 1.0);
    (0..frames)
        .map(|t| {
            let angle = [0.0, 0.5, 0.9, 0.4][(t + phase) % 4];
            twist(&bend(&base, Axis::X, angle), Axis::Z, 0.3 * angle)
        })
        .collect()
}

fn gram(frames: &[Mesh], r: usize) -> Vec<f64> {
    let params = GramHankelParams::new(0.5, r);
    gram_hankel(&gram_band(frames, &params, r).unwrap(), frames.len(), r)
}

#[test]
fn gram_hankel_is_invariant_to_time_shift_and_duration() {
    let r = 3;
    // T − r + 1 = 8 windows: two whole periods
    let g = gram(&periodic(10, 0), r);
    let norm: f64 = g.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-12);
    for phase in 1..4 {
        let shifted = gram(&periodic(10, phase), r);
        for (a, b) in g.iter().zip(&shifted) {
            assert!((a - b).abs() < 1e-12, "shift {phase}: {a} vs {b}");
        }
    }
    // four periods instead of two: the sum doubles, the normalised matrix is the same
    let longer = gram(&periodic(18, 1), r);
    for (a, b) in g.iter().zip(&longer) {
        assert!((a - b).abs() < 1e-12);
    }
    // a rigid motion of every frame: centring removes the translation, the kernels are
    // rotation-invariant
    let moved: Vec<Mesh> = periodic(10, 0)
        .iter()
        .map(|m| rotated(m, rotation([1.0, 2.0, 0.0], 0.7)))
        .collect();
    for (a, b) in g.iter().zip(&gram(&moved, r)) {
        assert!((a - b).abs() < 1e-9);
    }
    // a different motion differs
    let other: Vec<Mesh> = (0..10)
        .map(|t| bend(&capped_cylinder(8, 4, 0.3, 1.0), Axis::Y, 0.1 * t as f64))
        .collect();
    let d: f64 = g
        .iter()
        .zip(&gram(&other, r))
        .map(|(a, b)| (a - b).powi(2))
        .sum();
    assert!(d.sqrt() > 1e-3);
}

#[test]
fn gram_band_equals_the_per_pair_inner_products_on_any_thread_count() {
    // frames prepared once against one varifold `inner_product` per pair of centred frames:
    // σ small against the 1-long cylinder, so the truncation skips blocks
    let base = capped_cylinder(24, 12, 0.3, 1.0);
    let frames: Vec<Mesh> = (0..7)
        .map(|t| {
            twist(
                &bend(&base, Axis::X, 0.15 * t as f64),
                Axis::Z,
                0.1 * t as f64,
            )
        })
        .collect();
    let moved: Vec<Mesh> = frames
        .iter()
        .map(|f| centred(f, Centring::AreaWeighted).0)
        .collect();
    let (t, width) = (frames.len(), 3);
    for (precision, tolerance) in [(Precision::F64, 1e-12), (Precision::F32, 1e-5)] {
        let mut params = GramHankelParams::new(0.1, width);
        params.normalise = false;
        params.varifold.precision = precision;
        params.varifold.truncation = 1e-6;
        let band = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| gram_band(&frames, &params, width).unwrap())
        };
        let j = band(1);
        assert_eq!(j, band(2), "{precision:?}: the thread count changes J");
        for a in 0..t {
            for b in 0..t {
                let value = j[a * t + b];
                if a.abs_diff(b) >= width {
                    assert_eq!(value, 0.0);
                    continue;
                }
                let (s, r) = (a.min(b), a.max(b));
                let expected = inner_product(&moved[s], &moved[r], &params.varifold).unwrap();
                assert!(
                    (value - expected).abs() <= tolerance * expected.abs(),
                    "{precision:?} J[{a}][{b}] = {value}, per pair {expected}"
                );
            }
        }
    }
}

fn matrix(rows: &[&[f64]]) -> DistanceMatrix {
    DistanceMatrix::new(
        rows.len(),
        rows.iter().flat_map(|r| r.iter().copied()).collect(),
    )
    .unwrap()
}

fn labels(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn scores_on_hand_made_matrices() {
    // classes a = {0, 1, 2}, b = {3, 4}
    let d = matrix(&[
        &[0.0, 1.0, 5.0, 2.0, 9.0],
        &[1.0, 0.0, 3.0, 4.0, 9.0],
        &[5.0, 3.0, 0.0, 6.0, 7.0],
        &[2.0, 4.0, 6.0, 0.0, 8.0],
        &[9.0, 9.0, 7.0, 8.0, 0.0],
    ]);
    let s = Scores::new(&d, &labels(&["a", "a", "a", "b", "b"])).unwrap();
    // rankings: 0 → 1 3 2 4; 1 → 0 2 3 4; 2 → 1 0 3 4; 3 → 0 1 2 4; 4 → 2 3 0 1
    // NN: 1 1 1 0 0; FT (K = 2, 2, 2, 1, 1): ½ 1 1 0 0; ST (2K = 4, 4, 4, 2, 2): 1 1 1 0 1
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(s.overall.nn, 60.0));
    assert!(close(s.overall.ft, 100.0 * 2.5 / 5.0));
    assert!(close(s.overall.st, 80.0));
    assert!(close(s.per_class["b"].st, 50.0));
    assert!(close(s.per_class["a"].ft, 100.0 * 2.5 / 3.0) && close(s.per_class["a"].nn, 100.0));
    assert!(close(s.per_class["b"].nn, 0.0) && s.per_class["b"].n == 2);
    assert_eq!(s.classes, labels(&["a", "b"]));
    assert_eq!(s.confusion, vec![vec![3, 0], vec![2, 0]]);
    // a perfect matrix, and ties broken by index
    let perfect = matrix(&[
        &[0.0, 1.0, 1.0, 1.0],
        &[1.0, 0.0, 1.0, 1.0],
        &[1.0, 1.0, 0.0, 1.0],
        &[1.0, 1.0, 1.0, 0.0],
    ]);
    let s = Scores::new(&perfect, &labels(&["x", "x", "y", "y"])).unwrap();
    // all ties: 0 retrieves 1 first (same), 1 retrieves 0 (same), 2 retrieves 0, 3 retrieves 0
    assert!(close(s.overall.nn, 50.0));
    // one class only, or a mismatch of counts, is an error
    assert!(
        Scores::new(&perfect, &labels(&["x", "x", "x", "x"]))
            .unwrap_err()
            .to_string()
            .contains("two classes")
    );
    assert!(Scores::new(&perfect, &labels(&["x", "y"])).is_err());
    // invalid matrices are refused
    assert!(DistanceMatrix::new(2, vec![0.0, 1.0, 2.0, 0.0]).is_err());
    assert!(DistanceMatrix::new(2, vec![0.0, f64::NAN, f64::NAN, 0.0]).is_err());
}

#[test]
fn thesis_lambda_convention_and_aligned_elastic_distance() {
    let w = ThesisWeights {
        a: 1.0,
        lambda: 1e-4,
        c: 0.0,
    };
    let p = w.params().unwrap();
    assert!((p.lambda - (-0.4999)).abs() < 1e-15);
    assert_eq!((p.a, p.c), (1.0, 0.0));
    let p = ThesisWeights {
        a: 2.0,
        lambda: 1.5,
        c: 0.3,
    }
    .params()
    .unwrap();
    assert_eq!(
        p,
        ElasticParams {
            a: 2.0,
            lambda: 1.0,
            c: 0.3
        }
    );
    // λ ≤ 0 with a > 0 is out of range; with a = 0 it is unused
    assert!(
        ThesisWeights {
            a: 1.0,
            lambda: 0.0,
            c: 0.0
        }
        .params()
        .is_err()
    );
    assert!(
        ThesisWeights {
            a: 0.0,
            lambda: 0.0,
            c: 1.0
        }
        .params()
        .is_ok()
    );
    assert!(
        ThesisWeights {
            a: 0.0,
            lambda: 1.0,
            c: 0.0
        }
        .params()
        .is_err()
    );
    assert!(
        ThesisWeights {
            a: f64::NAN,
            lambda: 1.0,
            c: 0.0
        }
        .params()
        .is_err()
    );

    // the aligned distance is rigid-invariant with c > 0; the unaligned one is not
    let x = icosphere(2, 1.0);
    let y = bend(&x, Axis::X, 0.6);
    let moved = rotated(&y, rotation([0.2, 1.0, -0.4], 0.9));
    let params = ThesisWeights {
        a: 1.0,
        lambda: 0.5,
        c: 1.0,
    }
    .params()
    .unwrap();
    let distance = ElasticDistance::new(&x, params).unwrap();
    let d = |a: &Mesh, b: &Mesh| distance.distance2(a, b).unwrap().distance2;
    let (plain, aligned_moved) = (d(&x, &aligned(&x, &y)), d(&x, &aligned(&x, &moved)));
    assert!(
        (plain - aligned_moved).abs() < 1e-9 * plain,
        "{plain} vs {aligned_moved}"
    );
    assert!((d(&x, &moved) - d(&x, &y)).abs() > 1e-3);
}

fn item(frames: Vec<Mesh>, sequence: bool) -> Item {
    Item {
        path: "generated".into(),
        line: 2,
        frames,
        sequence,
    }
}

#[test]
fn methods_separate_generated_shapes_and_reject_bad_input() {
    // two "subjects" (sizes) × three "poses" (bends of a thin cylinder, nearly isometric) on
    // one connectivity
    let items: Vec<Item> = [1.0, 1.5]
        .iter()
        .flat_map(|&r| {
            [0.0, 0.4, 0.8].map(|a| {
                item(
                    vec![bend(&capped_cylinder(12, 6, 0.05 * r, 1.2 * r), Axis::X, a)],
                    false,
                )
            })
        })
        .collect();
    let (subjects, poses) = (
        labels(&["s0", "s0", "s0", "s1", "s1", "s1"]),
        labels(&["p0", "p1", "p2", "p0", "p1", "p2"]),
    );
    let none = || ();
    let scores = |m: &Method, l: &[String]| {
        Scores::new(&distance_matrix(&items, m, &none).unwrap(), l)
            .unwrap()
            .overall
    };
    assert_eq!(
        scores(
            &Method::Elastic(ThesisWeights {
                a: 1.0,
                lambda: 1.0,
                c: 0.0
            }),
            &subjects
        )
        .nn,
        100.0
    );
    assert_eq!(
        scores(
            &Method::Elastic(ThesisWeights {
                a: 0.0,
                lambda: 0.0,
                c: 1.0
            }),
            &poses
        )
        .nn,
        100.0
    );
    // the SRNF distance of a rigidly moved copy is 0 after alignment
    let copies = vec![
        items[1].clone(),
        item(
            vec![rotated(&items[1].frames[0], rotation([1.0, 1.0, 0.0], 2.0))],
            false,
        ),
    ];
    assert!(
        distance_matrix(&copies, &Method::Srnf, &none)
            .unwrap()
            .get(0, 1)
            < 1e-9
    );
    let convex = |descriptor| {
        Method::Convex(elastica::retrieval::ConvexParams {
            descriptor,
            window: 0,
        })
    };
    // scale-invariant: the same pose of the other subject is at distance 0
    assert_eq!(
        scores(&convex(Descriptor::BreadthSpectrum), &poses).nn,
        100.0
    );

    // a sequence for a mesh method, a mesh of another connectivity
    let mut mixed = items.clone();
    mixed.push(item(vec![icosphere(1, 1.0)], false));
    let error = distance_matrix(&mixed, &Method::Srnf, &none)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("not registered") && error.contains("manifest line 2"),
        "{error}"
    );
    let mut with_sequence = items.clone();
    with_sequence.push(item(periodic(3, 0), true));
    let error = distance_matrix(
        &with_sequence,
        &Method::Elastic(ThesisWeights {
            a: 1.0,
            lambda: 1.0,
            c: 0.0,
        }),
        &none,
    )
    .unwrap_err()
    .to_string();
    assert!(error.contains("is a sequence"), "{error}");
    // a motion shorter than the rank
    let short = vec![item(periodic(2, 0), true), item(periodic(5, 0), true)];
    let error = distance_matrix(
        &short,
        &Method::GramHankel(GramHankelParams::new(0.5, 3)),
        &none,
    )
    .unwrap_err()
    .to_string();
    assert!(error.contains("2 frame(s); rank 3"), "{error}");
    // sequences under DTW: the same motion shifted by whole periods is closer than another motion
    let motions = vec![
        item(periodic(8, 0), true),
        item(periodic(8, 4), true),
        item(uv_torus_frames(), true),
    ];
    let d = distance_matrix(&motions, &convex(Descriptor::BreadthSpectrum), &none).unwrap();
    assert!(d.get(0, 1) < 1e-12 && d.get(0, 2) > 0.0);
}

fn uv_torus_frames() -> Vec<Mesh> {
    (0..6)
        .map(|t| bend(&uv_torus(12, 6, 0.5, 0.2), Axis::Y, 0.2 * t as f64))
        .collect()
}

#[test]
fn manifest_parser_reports_lines() {
    let file = Path::new("/data/set/m.csv");
    let m = Manifest::parse(
        "path,subject,pose\n\na.ply,s0,p0\n\"b,c.ply\",s1,\"p \"\"1\"\"\"\n",
        file,
    )
    .unwrap();
    assert_eq!(m.columns, labels(&["path", "subject", "pose"]));
    assert_eq!(m.rows.len(), 2);
    assert_eq!((m.rows[0].line, m.rows[1].line), (3, 4));
    assert_eq!(m.rows[1].path, Path::new("/data/set/b,c.ply"));
    assert_eq!(m.labels("pose").unwrap(), labels(&["p0", "p \"1\""]));
    let error = m.labels("class").unwrap_err().to_string();
    assert!(
        error.starts_with("/data/set/m.csv: line 1:") && error.contains("\"class\""),
        "{error}"
    );
    assert!(m.labels("path").is_err());

    let err = |text: &str| Manifest::parse(text, file).unwrap_err().to_string();
    assert!(err("file,subject\na.ply,s0\n").contains("line 1"));
    assert!(err("path,subject\na.ply,s0\nb.ply\n").contains("line 3"));
    assert!(err("path,subject\na.ply,s0\n\"b.ply,s1\n").contains("line 3"));
    assert!(err("path,path\n").contains("line 1"));
    // a duplicated column is named with its line, also in a wide header
    let wide: Vec<String> = (0..2000).map(|k| format!("c{k}")).collect();
    let error = err(&format!("\npath,{},c1234\n", wide.join(",")));
    assert!(
        error.contains("line 2") && error.contains("\"c1234\"") && error.contains("already"),
        "{error}"
    );
    assert!(err("path,,subject\n").contains("non-empty column name"));
    assert!(err("path,subject\n").contains("at least one data line"));
    assert!(err("").contains("line 1"));

    // a missing file names its line; an empty folder is a sequence with no frames
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    elastica::mesh::write_mesh(dir.path().join("a.ply"), &icosphere(1, 1.0)).unwrap();
    let manifest = dir.path().join("m.csv");
    let load = |text: &str| {
        std::fs::write(&manifest, text).unwrap();
        Manifest::read(&manifest).unwrap().load()
    };
    let error = load("path,c\na.ply,x\nmissing.ply,y\n")
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("m.csv: line 3") && error.contains("missing.ply"),
        "{error}"
    );
    let error = load("path,c\na.ply,x\nempty,y\n").unwrap_err().to_string();
    assert!(
        error.contains("empty") && error.contains("no frames"),
        "{error}"
    );
    let items = load("path,c\na.ply,x\n").unwrap();
    assert_eq!(
        (items.len(), items[0].sequence, items[0].line),
        (1, false, 2)
    );
}
