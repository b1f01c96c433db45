//! Gradient and Hessian-vector product checks of the fused varifold op, for every spatial ×
//! orientation kernel pair and both discretisations, with respect to the source's vertices.

use autodiff::check::{CheckOptions, check};
use autodiff::function;
use elastica::energy::Discretization;
use elastica::energy::varifold::{
    OrientationKernel, VarifoldParams, VarifoldTarget, varifold_distance_from_positions,
};
use elastica::mesh::Mesh;
use elastica::mesh::generators::{Axis, bend, icosphere, uv_torus};
use elastica::mesh::geometry::FaceIndex;

use crate::common;
use common::kernel_pairs;

/// A wavy height field over `[0, 1]²` on an `n × n` grid, every normal within 60° of +z.
fn wavy_grid(n: usize, amplitude: f64, phase: f64) -> Mesh {
    let mut vertices = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            vertices.push([x, y, amplitude * (3.0 * x + phase).sin() * (2.0 * y).cos()]);
        }
    }
    let id = |i: usize, j: usize| (i * (n + 1) + j) as u32;
    let mut faces = Vec::new();
    for i in 0..n {
        for j in 0..n {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh { vertices, faces }
}

/// Vertex positions moved off the symmetric generator positions.
fn jitter(mesh: &Mesh, amount: f64) -> Vec<f64> {
    let mut x = mesh.positions_flat();
    for (i, v) in x.iter_mut().enumerate() {
        *v += amount * ((i as f64) * 1.618).sin();
    }
    x
}

fn assert_derivatives(source: &Mesh, x: &[f64], target: &Mesh, params: VarifoldParams, what: &str) {
    let target = VarifoldTarget::new(target, params).expect("valid target");
    let faces = FaceIndex::new(&source.faces, source.n_vertices()).expect("valid source");
    let n = source.n_vertices();
    let f = function!(3 * n; target: VarifoldTarget = target, faces: FaceIndex = faces; |x| {
        varifold_distance_from_positions(x.reshape(faces.n_vertices(), 3), faces, target)
    });
    check(&f, x, &CheckOptions::default()).assert_below(1e-6, what);
}

#[test]
fn every_kernel_pair_on_closed_surfaces() {
    let source = icosphere(1, 0.5);
    let x = jitter(&source, 0.03);
    let target = bend(&uv_torus(10, 6, 0.45, 0.2), Axis::Z, 0.8);
    // |u| is not differentiable where normals are orthogonal: checked on height fields below
    for params in kernel_pairs(0.4).filter(|p| p.orientation != OrientationKernel::Absolute) {
        let label = format!("{:?} {:?}", params.spatial, params.orientation);
        assert_derivatives(&source, &x, &target, params, &label);
    }
}

#[test]
fn every_kernel_pair_on_height_fields() {
    let source = wavy_grid(5, 0.15, 0.0);
    let x = jitter(&source, 0.02);
    let target = wavy_grid(7, 0.2, 0.7);
    for params in kernel_pairs(0.3) {
        let label = format!("grid {:?} {:?}", params.spatial, params.orientation);
        assert_derivatives(&source, &x, &target, params, &label);
    }
}

#[test]
fn reference_discretization_clamped_and_unclamped() {
    // radius 0.05: every face area ≈ 4e-4 < 1e-3 (clamped); radius 0.5: ≈ 4e-2 (not clamped)
    for (radius, clamped) in [(0.05, true), (0.5, false)] {
        let source = icosphere(1, radius);
        let areas = source.face_areas();
        assert!(
            areas
                .iter()
                .all(|&a| (a < 0.8e-3) == clamped && (a > 1.2e-3) != clamped)
        );
        let x = jitter(&source, 0.02 * radius);
        let target = uv_torus(8, 5, 0.9 * radius, 0.4 * radius);
        for orientation in [
            OrientationKernel::Unoriented,
            OrientationKernel::Oriented { sigma_n: 0.7 },
        ] {
            let params = VarifoldParams {
                orientation,
                discretization: Discretization::Reference,
                ..VarifoldParams::new(0.8 * radius)
            };
            assert_derivatives(
                &source,
                &x,
                &target,
                params,
                &format!("reference r={radius} {orientation:?}"),
            );
        }
    }
}
