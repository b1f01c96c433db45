//! Surface distances for evaluation: closest points on triangles against brute-force sampling in
//! every Voronoi region, the bounding-volume hierarchy against trying every face, and Hausdorff
//! and Chamfer distances on shapes with known answers.

use elastica::eval::{Region, SurfaceIndex, chamfer, closest_point_on_triangle, hausdorff};
use elastica::mesh::Mesh;
use elastica::mesh::align::RigidMotion;
use elastica::mesh::generators::{Axis, bend, icosphere, twist, uv_torus};
use elastica::mesh::vec3::{self, Vec3};
use elastica::{Defect, Error};
use rand::{Rng, SeedableRng, rngs::StdRng};

use crate::common;

fn random_point(rng: &mut StdRng, half_width: f64) -> Vec3 {
    [0; 3].map(|_| rng.random_range(-half_width..half_width))
}

fn random_unit(rng: &mut StdRng) -> Vec3 {
    loop {
        let p = random_point(rng, 1.0);
        let n = vec3::norm(p);
        if n > 0.1 && n <= 1.0 {
            return vec3::scale(p, 1.0 / n);
        }
    }
}

fn squared_distance(p: Vec3, q: Vec3) -> f64 {
    let d = vec3::sub(p, q);
    vec3::dot(d, d)
}

/// `a + v (b − a) + w (c − a)`.
fn barycentric(tri: [Vec3; 3], v: f64, w: f64) -> Vec3 {
    let [a, b, c] = tri;
    vec3::add(
        a,
        vec3::add(
            vec3::scale(vec3::sub(b, a), v),
            vec3::scale(vec3::sub(c, a), w),
        ),
    )
}

/// Smallest squared distance from `p` to the points `a + (i/n)(b − a) + (j/n)(c − a)`,
/// `i + j ≤ n`, of the triangle.
fn sampled_squared_distance(p: Vec3, tri: [Vec3; 3], n: usize) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..=n {
        for j in 0..=n - i {
            let q = barycentric(tri, i as f64 / n as f64, j as f64 / n as f64);
            best = best.min(squared_distance(p, q));
        }
    }
    best
}

/// A random triangle with angles bounded away from 0 (so every region has room).
fn random_triangle(rng: &mut StdRng) -> [Vec3; 3] {
    loop {
        let tri = [(); 3].map(|_| random_point(rng, 1.0));
        let [a, b, c] = tri;
        let edges = [vec3::sub(b, a), vec3::sub(c, b), vec3::sub(a, c)];
        let twice_area = vec3::norm(vec3::cross(edges[0], edges[1]));
        let longest = edges.iter().map(|&e| vec3::dot(e, e)).fold(0.0, f64::max);
        if twice_area > 0.3 * longest {
            return tri;
        }
    }
}

/// A point whose closest point on `tri` lies in `region`, with that closest point.
fn point_in_region(rng: &mut StdRng, tri: [Vec3; 3], region: Region) -> (Vec3, Vec3) {
    let normal = vec3::normalized(vec3::cross(
        vec3::sub(tri[1], tri[0]),
        vec3::sub(tri[2], tri[0]),
    ));
    let lift = vec3::scale(normal, rng.random_range(-1.0..1.0));
    match region {
        Region::Face => {
            let (v, w) = loop {
                let (v, w) = (rng.random_range(0.05..0.9), rng.random_range(0.05..0.9));
                if v + w < 0.95 {
                    break (v, w);
                }
            };
            let q = barycentric(tri, v, w);
            (vec3::add(q, lift), q)
        }
        Region::Vertex(i) => {
            // Minus the sum of the unit edge directions leaving corner i lies in its normal cone.
            let q = tri[i];
            let out = [1, 2].map(|k| vec3::normalized(vec3::sub(tri[(i + k) % 3], q)));
            let away = vec3::scale(vec3::add(out[0], out[1]), -rng.random_range(0.1..1.0));
            (vec3::add(vec3::add(q, away), lift), q)
        }
        Region::Edge(i) => {
            // The in-plane normal of edge (i, i+1) pointing away from the opposite corner.
            let (s, e) = (tri[i], tri[(i + 1) % 3]);
            let along = vec3::normalized(vec3::sub(e, s));
            let outward = vec3::cross(along, normal);
            let to_opposite = vec3::sub(tri[(i + 2) % 3], s);
            let outward = if vec3::dot(outward, to_opposite) > 0.0 {
                vec3::scale(outward, -1.0)
            } else {
                outward
            };
            let t = rng.random_range(0.05..0.95);
            let q = vec3::add(s, vec3::scale(vec3::sub(e, s), t));
            let away = vec3::scale(outward, rng.random_range(0.05..1.0));
            (vec3::add(vec3::add(q, away), lift), q)
        }
    }
}

const REGIONS: [Region; 7] = [
    Region::Face,
    Region::Vertex(0),
    Region::Vertex(1),
    Region::Vertex(2),
    Region::Edge(0),
    Region::Edge(1),
    Region::Edge(2),
];

#[test]
fn closest_point_is_in_the_expected_region_and_beats_sampling() {
    let mut rng = StdRng::seed_from_u64(1);
    let n = 60;
    for _ in 0..40 {
        let tri = random_triangle(&mut rng);
        let [a, b, c] = tri;
        // Sample spacing bound: the grid's cells have diameter ≤ longest edge / n.
        let longest = [(a, b), (b, c), (c, a)]
            .iter()
            .map(|&(x, y)| vec3::distance(x, y))
            .fold(0.0, f64::max);
        for region in REGIONS {
            let (p, expected) = point_in_region(&mut rng, tri, region);
            let closest = closest_point_on_triangle(p, a, b, c);
            assert_eq!(closest.region, region, "p = {p:?}, triangle {tri:?}");
            assert!(
                vec3::distance(closest.point, expected) < 1e-12,
                "{region:?}: {:?} vs {expected:?}",
                closest.point
            );
            if let Region::Vertex(i) = region {
                assert_eq!(closest.point, tri[i]);
            }
            let d2 = closest.distance_squared;
            assert!((d2 - squared_distance(p, closest.point)).abs() <= 1e-15);
            let sampled = sampled_squared_distance(p, tri, n);
            assert!(
                d2 <= sampled + 1e-15,
                "{region:?}: {d2} > sampled {sampled}"
            );
            assert!(
                d2.sqrt() >= sampled.sqrt() - longest / n as f64,
                "{region:?}: {d2} far below sampled {sampled}"
            );
        }
    }
}

#[test]
fn closest_point_of_random_points_beats_sampling() {
    let mut rng = StdRng::seed_from_u64(2);
    let n = 60;
    for _ in 0..300 {
        let tri = [(); 3].map(|_| random_point(&mut rng, 1.0));
        let [a, b, c] = tri;
        let p = random_point(&mut rng, 2.0);
        let closest = closest_point_on_triangle(p, a, b, c);
        let sampled = sampled_squared_distance(p, tri, n);
        let longest = vec3::distance(a, b)
            .max(vec3::distance(b, c))
            .max(vec3::distance(c, a));
        assert!(closest.distance_squared <= sampled + 1e-15);
        assert!(closest.distance_squared.sqrt() >= sampled.sqrt() - longest / n as f64);
    }
}

/// Smallest squared distance from `p` to the points `a + (i/n)(b − a)`, `0 ≤ i ≤ n`.
fn sampled_segment_squared_distance(p: Vec3, a: Vec3, b: Vec3, n: usize) -> f64 {
    (0..=n)
        .map(|i| squared_distance(p, barycentric([a, b, a], i as f64 / n as f64, 0.0)))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn closest_point_on_degenerate_triangles() {
    let mut rng = StdRng::seed_from_u64(3);
    let n = 20_000;
    for _ in 0..200 {
        let (a, b) = (random_point(&mut rng, 1.0), random_point(&mut rng, 1.0));
        let p = random_point(&mut rng, 2.0);
        let segment = sampled_segment_squared_distance(p, a, b, n);
        let spacing = vec3::distance(a, b) / n as f64;
        let matches_segment =
            |d2: f64| d2 <= segment + 1e-15 && d2.sqrt() >= segment.sqrt() - spacing;
        // Collinear corners, and a repeated corner: the triangle is the segment from a to b.
        let c = barycentric([a, b, a], rng.random_range(0.0..1.0), 0.0);
        for [x, y, z] in [[a, b, c], [c, a, b], [a, c, b], [a, b, b], [a, a, b]] {
            let closest = closest_point_on_triangle(p, x, y, z);
            assert!(
                matches_segment(closest.distance_squared),
                "{closest:?} vs {segment}"
            );
            assert_ne!(closest.region, Region::Face);
        }
        // Three coincident corners: a point.
        let point = closest_point_on_triangle(p, a, a, a);
        assert_eq!((point.point, point.region), (a, Region::Vertex(0)));
        assert_eq!(point.distance_squared, squared_distance(p, a));
    }
}

/// Random triangles in a box, some of them degenerate: a worst case for the hierarchy.
fn triangle_soup(rng: &mut StdRng, n_faces: usize) -> Mesh {
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for f in 0..n_faces {
        let centre = random_point(rng, 5.0);
        let size = rng.random_range(0.01..1.0);
        let mut corners = [(); 3].map(|_| vec3::add(centre, random_point(rng, size)));
        if f.is_multiple_of(17) {
            corners[2] = barycentric(corners, 0.3, 0.0);
        }
        let base = vertices.len() as u32;
        vertices.extend(corners);
        faces.push([base, base + 1, base + 2]);
    }
    Mesh { vertices, faces }
}

fn brute_force_distance(mesh: &Mesh, p: Vec3) -> f64 {
    (0..mesh.n_faces())
        .map(|f| {
            let [a, b, c] = mesh.corners(f);
            closest_point_on_triangle(p, a, b, c).distance_squared
        })
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

#[test]
fn hierarchy_query_equals_brute_force() {
    let mut rng = StdRng::seed_from_u64(4);
    let meshes = [
        twist(&uv_torus(48, 24, 1.0, 0.3), Axis::Z, 1.0),
        icosphere(3, 1.0),
        triangle_soup(&mut rng, 3000),
        triangle_soup(&mut rng, 3),
    ];
    for mesh in &meshes {
        let index = SurfaceIndex::new(mesh).unwrap();
        let mut points: Vec<Vec3> = (0..400).map(|_| random_point(&mut rng, 3.0)).collect();
        points.extend((0..100).map(|_| random_point(&mut rng, 50.0)));
        points.extend(mesh.vertices.iter().take(50).copied());
        let distances = index.distances(&points);
        for (&p, &d) in points.iter().zip(&distances) {
            let expected = brute_force_distance(mesh, p);
            assert!((d - expected).abs() <= 1e-12, "{d} vs {expected} at {p:?}");
            let nearest = index.nearest(p);
            let [a, b, c] = mesh.corners(nearest.face);
            let on_face = closest_point_on_triangle(p, a, b, c);
            assert_eq!(on_face.point, nearest.point);
            assert_eq!(on_face.distance_squared, nearest.distance_squared);
            assert_eq!(nearest.distance_squared.sqrt(), d);
        }
    }
}

#[test]
fn concentric_spheres_are_a_tenth_apart() {
    let (inner, outer) = (icosphere(4, 1.0), icosphere(4, 1.1));
    let h = hausdorff(&inner, &outer).unwrap();
    // Rays from the origin meet the outer (star-shaped) surface at radius ≤ 1.1, and the inner
    // surface lies in the unit ball: h(inner, outer) ≤ 0.1 ≤ h(outer, inner).
    assert!(h.a_to_b <= 0.1 + 1e-12, "{h:?}");
    assert!(h.b_to_a >= 0.1 - 1e-12, "{h:?}");
    // Faces sag below the sphere by at most R (1 − cos θ) with θ ≈ the edge angle (≈ 0.06).
    let tolerance = 1.1 * (1.0 - 0.06f64.cos());
    for d in [h.a_to_b, h.b_to_a, h.hausdorff] {
        assert!((d - 0.1).abs() <= tolerance, "{h:?}, tolerance {tolerance}");
    }
    assert_eq!(h.hausdorff, h.a_to_b.max(h.b_to_a));
    let c = chamfer(&inner, &outer).unwrap();
    for d in [c.a_to_b, c.b_to_a, c.chamfer] {
        assert!((d - 0.1).abs() <= tolerance, "{c:?}");
    }
    for d2 in [c.a_to_b_squared, c.b_to_a_squared, c.chamfer_squared] {
        assert!((d2.sqrt() - 0.1).abs() <= tolerance, "{c:?}");
    }
    // Means are at most the maxima (up to rounding: the distances are nearly all equal here).
    assert!(c.a_to_b <= h.a_to_b + 1e-12 && c.b_to_a <= h.b_to_a + 1e-12);
}

#[test]
fn distances_are_symmetric() {
    let a = uv_torus(40, 20, 1.0, 0.3);
    let b = bend(&icosphere(3, 0.8), Axis::X, 0.7);
    let (ab, ba) = (hausdorff(&a, &b).unwrap(), hausdorff(&b, &a).unwrap());
    assert_eq!(
        (ab.a_to_b, ab.b_to_a, ab.hausdorff),
        (ba.b_to_a, ba.a_to_b, ba.hausdorff)
    );
    assert!(ab.a_to_b != ab.b_to_a);
    let (ab, ba) = (chamfer(&a, &b).unwrap(), chamfer(&b, &a).unwrap());
    assert_eq!((ab.a_to_b, ab.b_to_a), (ba.b_to_a, ba.a_to_b));
    assert_eq!(ab.chamfer, ba.chamfer);
    assert_eq!(ab.chamfer_squared, ba.chamfer_squared);
}

#[test]
fn distances_vanish_for_identical_meshes() {
    for mesh in [uv_torus(30, 12, 1.0, 0.4), icosphere(2, 2.0)] {
        let h = hausdorff(&mesh, &mesh).unwrap();
        assert_eq!((h.a_to_b, h.b_to_a, h.hausdorff), (0.0, 0.0, 0.0));
        let c = chamfer(&mesh, &mesh).unwrap();
        assert_eq!((c.chamfer, c.chamfer_squared), (0.0, 0.0));
    }
}

/// The rotation by `angle` about the unit `axis`, then a translation.
fn rigid_motion(axis: Vec3, angle: f64, translation: Vec3) -> RigidMotion {
    RigidMotion {
        rotation: common::rotation(axis, angle),
        translation,
    }
}

#[test]
fn distances_are_invariant_under_rigid_motion() {
    let mut rng = StdRng::seed_from_u64(5);
    let a = twist(&uv_torus(40, 16, 1.0, 0.35), Axis::Z, 0.8);
    let b = bend(&uv_torus(36, 18, 1.05, 0.3), Axis::X, 0.5);
    let (h, c) = (hausdorff(&a, &b).unwrap(), chamfer(&a, &b).unwrap());
    for _ in 0..3 {
        let motion = rigid_motion(
            random_unit(&mut rng),
            rng.random_range(0.0..6.0),
            random_point(&mut rng, 10.0),
        );
        let (ma, mb) = (motion.apply_to_mesh(&a), motion.apply_to_mesh(&b));
        let (hm, cm) = (hausdorff(&ma, &mb).unwrap(), chamfer(&ma, &mb).unwrap());
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-10 * (1.0 + x.abs());
        assert!(
            close(h.a_to_b, hm.a_to_b) && close(h.b_to_a, hm.b_to_a),
            "{h:?} vs {hm:?}"
        );
        assert!(close(h.hausdorff, hm.hausdorff));
        assert!(
            close(c.a_to_b, cm.a_to_b) && close(c.b_to_a, cm.b_to_a),
            "{c:?} vs {cm:?}"
        );
        assert!(close(c.chamfer_squared, cm.chamfer_squared));
    }
}

#[test]
fn unreferenced_vertices_are_not_samples() {
    let sphere = icosphere(2, 1.0);
    let mut with_stray = sphere.clone();
    with_stray.vertices.push([100.0, 0.0, 0.0]);
    let h = hausdorff(&with_stray, &sphere).unwrap();
    assert_eq!(h.hausdorff, 0.0);
    assert_eq!(chamfer(&with_stray, &sphere).unwrap().chamfer, 0.0);
}

#[test]
fn invalid_meshes_are_typed_errors() {
    let sphere = icosphere(1, 1.0);
    let empty = Mesh::default();
    let mut non_finite = sphere.clone();
    non_finite.vertices[3][1] = f64::NAN;
    let mut out_of_range = sphere.clone();
    out_of_range.faces[2][0] = 1000;
    let expected_empty = Defect::Empty {
        n_vertices: 0,
        n_faces: 0,
    };
    let cases = [
        (&empty, expected_empty),
        (&non_finite, Defect::NonFiniteVertex { vertex: 3 }),
        (
            &out_of_range,
            Defect::IndexOutOfRange {
                face: 2,
                index: 1000,
                n_vertices: sphere.n_vertices(),
            },
        ),
    ];
    for (bad, expected) in cases {
        for result in [
            hausdorff(bad, &sphere).map(|_| ()),
            hausdorff(&sphere, bad).map(|_| ()),
            chamfer(bad, &sphere).map(|_| ()),
            chamfer(&sphere, bad).map(|_| ()),
            SurfaceIndex::new(bad).map(|_| ()),
        ] {
            match result {
                Err(Error::InvalidData { at: None, defect }) => assert_eq!(defect, expected),
                other => panic!("expected {expected:?}, got {other:?}"),
            }
        }
    }
    // Every face of zero area: the Hausdorff distance exists, the area-weighted mean does not.
    let flat = Mesh {
        vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        faces: vec![[0, 1, 2]],
    };
    assert_eq!(hausdorff(&flat, &flat).unwrap().hausdorff, 0.0);
    match chamfer(&flat, &sphere) {
        Err(Error::InvalidData { at: None, defect }) => {
            assert_eq!(defect, Defect::DegenerateFace { face: 0 })
        }
        other => panic!("expected a degenerate-face error, got {other:?}"),
    }
}
