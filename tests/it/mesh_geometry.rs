//! Plain geometry of meshes, the generators and deformations, and rigid alignment.

use std::f64::consts::{FRAC_PI_2, PI};

use approx::assert_relative_eq;
use elastica::error::Defect;
use elastica::mesh::Mesh;
use elastica::mesh::align::{Centring, RigidMotion, centre, centred, kabsch};
use elastica::mesh::generators::{
    Axis, bend, capped_cylinder, icosphere, relabel, twist, uv_torus,
};
use elastica::mesh::vec3::{cross, dot, norm, sub};

use crate::common;

/// `Σ_f q_i · (q_j × q_k) / 6`: the enclosed volume, positive when oriented outward.
fn signed_volume(mesh: &Mesh) -> f64 {
    (0..mesh.n_faces())
        .map(|f| {
            let [a, b, c] = mesh.corners(f);
            dot(a, cross(b, c)) / 6.0
        })
        .sum()
}

fn angle_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

#[test]
fn generators_are_closed_outward_and_measure_right() {
    let sphere = icosphere(4, 2.0);
    assert!(
        sphere
            .vertices
            .iter()
            .all(|&p| (norm(p) - 2.0).abs() < 1e-14)
    );
    assert_relative_eq!(sphere.area(), 16.0 * PI, max_relative = 3e-3);
    assert_relative_eq!(signed_volume(&sphere), 32.0 * PI / 3.0, max_relative = 5e-3);

    let torus = uv_torus(96, 48, 1.0, 0.25);
    assert_relative_eq!(torus.area(), 4.0 * PI * PI * 0.25, max_relative = 2e-3);
    assert_relative_eq!(
        signed_volume(&torus),
        2.0 * PI * PI * 0.25 * 0.25,
        max_relative = 5e-3
    );

    let cylinder = capped_cylinder(128, 6, 0.5, 3.0);
    assert_relative_eq!(
        cylinder.area(),
        2.0 * PI * 0.5 * 3.0 + 2.0 * PI * 0.25,
        max_relative = 1e-3
    );
    assert_relative_eq!(
        signed_volume(&cylinder),
        PI * 0.25 * 3.0,
        max_relative = 1e-3
    );
    let bbox = cylinder.bounding_box();
    assert_eq!((bbox.min[2], bbox.max[2]), (-1.5, 1.5));
    assert_relative_eq!(
        bbox.diagonal(),
        (1.0f64 + 1.0 + 9.0).sqrt(),
        epsilon = 1e-12
    );
}

#[test]
fn per_face_quantities_agree() {
    let mesh = twist(&icosphere(2, 1.0), Axis::Y, 0.7);
    let (areas, normals, area_normals) = (
        mesh.face_areas(),
        mesh.face_normals(),
        mesh.face_area_normals(),
    );
    let centres = mesh.face_centres();
    for f in 0..mesh.n_faces() {
        assert_relative_eq!(norm(area_normals[f]), areas[f], max_relative = 1e-14);
        assert_relative_eq!(norm(normals[f]), 1.0, epsilon = 1e-14);
        let [a, b, c] = mesh.corners(f);
        for k in 0..3 {
            assert_relative_eq!(centres[f][k], (a[k] + b[k] + c[k]) / 3.0, epsilon = 1e-15);
        }
        // Outward on a sphere-like surface.
        assert!(dot(normals[f], centres[f]) > 0.0);
    }
    assert_relative_eq!(mesh.area(), areas.iter().sum::<f64>());
    let flat = mesh.positions_flat();
    assert_eq!(flat.len(), 3 * mesh.n_vertices());
    assert_eq!(mesh.with_positions(&flat), mesh);
    assert_eq!(flat[3..6], mesh.vertices[1]);
}

#[test]
fn mesh_new_validates() {
    let vertices = vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    assert!(Mesh::new(vertices.clone(), vec![[0, 1, 2]]).is_ok());
    assert_eq!(
        Mesh::new(vertices.clone(), vec![[0, 1, 3]]),
        Err(Defect::IndexOutOfRange {
            face: 0,
            index: 3,
            n_vertices: 3
        })
    );
    assert_eq!(
        Mesh::new(vertices.clone(), vec![[0, 1, 2], [1, 1, 2]]),
        Err(Defect::RepeatedVertex { face: 1, vertex: 1 })
    );
    assert_eq!(
        Mesh::new(vertices, vec![]),
        Err(Defect::Empty {
            n_vertices: 3,
            n_faces: 0
        })
    );
    assert_eq!(
        Mesh::new(
            vec![[f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2]]
        ),
        Err(Defect::NonFiniteVertex { vertex: 0 })
    );
}

#[test]
fn bending_turns_the_ends_by_the_angle_and_keeps_the_tube_area() {
    let (n_around, n_height) = (64, 40);
    let cylinder = capped_cylinder(n_around, n_height, 0.25, 3.0);
    let first_cap = 2 * n_around * n_height;
    assert_eq!(bend(&cylinder, Axis::X, 0.0), cylinder);
    for angle in [FRAC_PI_2, -1.0, PI] {
        let bent = bend(&cylinder, Axis::X, angle);
        let normals = bent.face_normals();
        let (bottom, top) = (normals[first_cap], normals[first_cap + 1]);
        // Ends turn by ±angle/2 about x: the angle between the outward end normals is π − |angle|.
        assert_relative_eq!(angle_between(top, bottom), PI - angle.abs(), epsilon = 1e-9);
        assert!(top[0].abs() < 1e-12 && bottom[0].abs() < 1e-12);
        // Pappus: bending a tube about an axis outside it keeps its lateral area.
        let lateral = |m: &Mesh| m.face_areas()[..first_cap].iter().sum::<f64>();
        assert_relative_eq!(lateral(&bent), lateral(&cylinder), max_relative = 1e-3);
        assert!(signed_volume(&bent) > 0.0);
    }
}

#[test]
fn twisting_turns_the_ends_by_half_the_angle_each_way() {
    let cylinder = capped_cylinder(24, 10, 0.5, 2.0);
    let angle = 1.2;
    let twisted = twist(&cylinder, Axis::Z, angle);
    for (p, q) in cylinder.vertices.iter().zip(&twisted.vertices) {
        assert_relative_eq!(p[2], q[2]);
        assert_relative_eq!(p[0].hypot(p[1]), q[0].hypot(q[1]), epsilon = 1e-14);
        if p[0].hypot(p[1]) > 0.0 {
            let turn = q[1].atan2(q[0]) - p[1].atan2(p[0]);
            let turn = (turn + 3.0 * PI).rem_euclid(2.0 * PI) - PI;
            assert_relative_eq!(turn, angle * p[2] / 2.0, epsilon = 1e-12);
        }
    }
    let back = twist(&twisted, Axis::Z, -angle);
    for (p, q) in cylinder.vertices.iter().zip(&back.vertices) {
        assert!(norm(sub(*p, *q)) < 1e-14);
    }
}

#[test]
fn relabelling_permutes_and_keeps_orientation() {
    let mesh = uv_torus(10, 6, 1.0, 0.3);
    let relabelled = relabel(&mesh, 42);
    assert_ne!(relabelled.mesh, mesh);
    assert_eq!(relabelled, relabel(&mesh, 42));
    assert_relative_eq!(
        signed_volume(&relabelled.mesh),
        signed_volume(&mesh),
        max_relative = 1e-12
    );
    for (new, &old) in relabelled.old_face.iter().enumerate() {
        let mut expected = mesh.faces[old as usize].map(|v| relabelled.new_vertex[v as usize]);
        let got = relabelled.mesh.faces[new];
        let rotations = (0..3).filter(|_| {
            expected.rotate_left(1);
            expected == got
        });
        assert_eq!(rotations.count(), 1);
    }
}

#[test]
fn kabsch_recovers_a_rigid_motion() {
    let source = bend(&twist(&icosphere(1, 1.0), Axis::Z, 0.9), Axis::X, 0.6).vertices;
    let motion = RigidMotion {
        rotation: common::rotation([2.0 / 3.0, -1.0 / 3.0, 2.0 / 3.0], 2.1),
        translation: [0.3, -1.2, 4.0],
    };
    let target: Vec<_> = source.iter().map(|&p| motion.apply(p)).collect();
    let weights: Vec<f64> = (0..source.len()).map(|i| 1.0 + (i % 7) as f64).collect();
    for found in [
        kabsch(&source, &target, None),
        kabsch(&source, &target, Some(&weights)),
    ] {
        for i in 0..3 {
            for j in 0..3 {
                assert_relative_eq!(found.rotation[i][j], motion.rotation[i][j], epsilon = 1e-12);
            }
            assert_relative_eq!(found.translation[i], motion.translation[i], epsilon = 1e-12);
        }
    }
    let back = motion.inverse();
    for &p in &source {
        assert!(norm(sub(back.apply(motion.apply(p)), p)) < 1e-13);
    }
    // A mirror image has no rotation onto it: the result is still proper (det = +1).
    let mirrored: Vec<_> = source.iter().map(|&[x, y, z]| [-x, y, z]).collect();
    let r = kabsch(&source, &mirrored, None).rotation;
    let det = dot(r[0], cross(r[1], r[2]));
    assert_relative_eq!(det, 1.0, epsilon = 1e-12);
    assert_eq!(
        RigidMotion::identity().apply([1.0, 2.0, 3.0]),
        [1.0, 2.0, 3.0]
    );
}

#[test]
fn centring_by_vertex_mean_and_by_area() {
    let offset = [0.5, -2.0, 7.0];
    let sphere = RigidMotion {
        rotation: RigidMotion::identity().rotation,
        translation: offset,
    }
    .apply_to_mesh(&icosphere(2, 1.0));
    for centring in [Centring::VertexMean, Centring::AreaWeighted] {
        let c = centre(&sphere, centring);
        assert!(norm(sub(c, offset)) < 1e-12, "{centring:?}: {c:?}");
    }
    // Extra vertices on one side move the vertex mean, not the surface centroid.
    let mut lopsided = icosphere(2, 1.0);
    lopsided
        .vertices
        .extend((0..50).map(|i| [1.0, 0.0, 1e-3 * f64::from(i)]));
    let (moved, c) = centred(&lopsided, Centring::AreaWeighted);
    assert!(norm(c) < 1e-12);
    assert!(norm(sub(moved.vertices[0], lopsided.vertices[0])) < 1e-12);
    assert!(centre(&lopsided, Centring::VertexMean)[0] > 0.1);
}
