//! SRNF distance: derivatives, values, invariances and errors.

use autodiff::check::{CheckOptions, check};
use autodiff::function;
use elastica::energy::srnf::{SrnfTarget, srnf_distance, srnf_distance2, srnf_values};
use elastica::mesh::Mesh;
use elastica::mesh::generators::{Axis, bend, icosphere, twist, uv_torus};
use elastica::{Defect, Error};

fn pair() -> (Mesh, Mesh) {
    let a = twist(&uv_torus(9, 6, 0.5, 0.2), Axis::Z, 0.7);
    (a.clone(), bend(&a, Axis::X, 0.9))
}

#[test]
fn gradient_and_hvp() {
    let (a, b) = pair();
    let target = SrnfTarget::new(&b).unwrap();
    let f = function!(3 * a.n_vertices(); target: SrnfTarget = target; |x| {
        srnf_distance(x.reshape(target.faces().n_vertices(), 3), target)
    });
    check(&f, &a.positions_flat(), &CheckOptions::default()).assert_below(1e-6, "srnf");
}

#[test]
fn values_match_the_definition() {
    let (a, b) = pair();
    let (d, grad) = srnf_distance2(&a, &b).unwrap();
    let (qa, qb) = (srnf_values(&a), srnf_values(&b));
    let expected: f64 = qa
        .iter()
        .zip(&qb)
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>())
        .sum();
    assert!(
        (d - expected).abs() <= 1e-13 * expected,
        "{d} vs {expected}"
    );
    // |q|² is the face area
    for (q, area) in qa.iter().zip(a.face_areas()) {
        assert!((q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - area).abs() <= 1e-15);
    }
    let (zero, zero_grad) = srnf_distance2(&a, &a).unwrap();
    assert_eq!(zero, 0.0);
    assert!(zero_grad.iter().all(|&g| g == 0.0));
    assert!(grad.iter().any(|&g| g != 0.0));
    // invariant under translating both; scaling both by s multiplies d² by s²
    let moved = |m: &Mesh, s: f64| Mesh {
        vertices: m
            .vertices
            .iter()
            .map(|p| [s * p[0] + 1.0, s * p[1] - 2.0, s * p[2] + 0.5])
            .collect(),
        faces: m.faces.clone(),
    };
    let (dm, _) = srnf_distance2(&moved(&a, 1.0), &moved(&b, 1.0)).unwrap();
    assert!((dm - d).abs() <= 1e-12 * d);
    let (ds, _) = srnf_distance2(&moved(&a, 3.0), &moved(&b, 3.0)).unwrap();
    assert!((ds - 9.0 * d).abs() <= 1e-12 * ds);
}

#[test]
fn unregistered_and_degenerate_meshes_are_errors() {
    let (a, _) = pair();
    let sphere = icosphere(1, 1.0);
    assert!(matches!(
        srnf_distance2(&a, &sphere),
        Err(Error::InvalidData {
            defect: Defect::FrameVertexCount { .. },
            ..
        })
    ));
    let mut swapped = a.clone();
    swapped.faces.swap(3, 4);
    assert!(matches!(
        srnf_distance2(&a, &swapped),
        Err(Error::InvalidData {
            defect: Defect::FrameFaces { face: 3, .. },
            ..
        })
    ));
    // a corner moved to the midpoint of the opposite edge: (numerically) zero area
    let mut flat = a.clone();
    let [i, j, k] = flat.faces[5].map(|v| v as usize);
    let (p, q) = (flat.vertices[i], flat.vertices[j]);
    flat.vertices[k] = [0, 1, 2].map(|c| 0.5 * (p[c] + q[c]));
    let degenerate = srnf_distance2(&flat, &a);
    assert!(
        matches!(
            degenerate,
            Err(Error::InvalidData {
                defect: Defect::DegenerateFace { .. },
                ..
            })
        ),
        "{degenerate:?}"
    );
}
