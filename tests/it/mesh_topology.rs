//! Topology (genus, χ, boundaries, manifold defects, components, orientation), decimation,
//! subdivision and the subdivision transfer map.

use std::path::Path;

use elastica::mesh::generators::{
    Axis, bend, capped_cylinder, icosphere, relabel, twist, uv_torus,
};
use elastica::mesh::remesh::{Subdivision, decimate, subdivide_loop, subdivide_midpoint};
use elastica::mesh::topology::Topology;
use elastica::mesh::vec3::{distance, norm};
use elastica::mesh::{Mesh, read_mesh};

/// Vertices and faces of `b` appended to `a`.
fn union(a: &Mesh, b: &Mesh) -> Mesh {
    let offset = a.n_vertices() as u32;
    let mut mesh = a.clone();
    mesh.vertices.extend(&b.vertices);
    mesh.faces
        .extend(b.faces.iter().map(|f| f.map(|v| v + offset)));
    mesh
}

/// `mesh` without the faces at vertex `v`.
fn with_hole(mesh: &Mesh, v: u32) -> Mesh {
    Mesh {
        vertices: mesh.vertices.clone(),
        faces: mesh
            .faces
            .iter()
            .copied()
            .filter(|f| !f.contains(&v))
            .collect(),
    }
}

/// Largest distance from a vertex of `a` to its nearest vertex of `b`.
fn nearest_vertex_distance(a: &Mesh, b: &Mesh) -> f64 {
    a.vertices
        .iter()
        .map(|&p| {
            b.vertices
                .iter()
                .map(|&q| distance(p, q))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

fn radius_spread(mesh: &Mesh) -> f64 {
    let radii: Vec<f64> = mesh.vertices.iter().map(|&p| norm(p)).collect();
    let (lo, hi) = radii.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
        (lo.min(r), hi.max(r))
    });
    2.0 * (hi - lo) / (hi + lo)
}

#[test]
fn closed_generators_have_their_genus_and_euler_characteristic() {
    for (mesh, chi, genus) in [
        (icosphere(0, 1.0), 2, 0),
        (icosphere(3, 2.5), 2, 0),
        (capped_cylinder(12, 4, 0.5, 3.0), 2, 0),
        (uv_torus(24, 12, 1.0, 0.3), 0, 1),
    ] {
        let summary = Topology::new(&mesh).summary();
        assert_eq!(summary.euler_characteristic, chi);
        assert_eq!(summary.genus, Some(genus));
        assert_eq!(summary.components, 1);
        assert!(summary.boundary_loops.is_empty());
        assert_eq!(
            (summary.non_manifold_edges, summary.non_manifold_vertices),
            (0, 0)
        );
        assert!(summary.orientation.consistent && summary.orientation.orientable);
        // Every edge has two faces: E = 3F/2.
        assert_eq!(2 * summary.n_edges, 3 * mesh.n_faces());
    }
    let sphere = icosphere(2, 1.0);
    assert_eq!((sphere.n_vertices(), sphere.n_faces()), (162, 320));
}

#[test]
fn a_hole_is_one_boundary_loop() {
    let sphere = icosphere(2, 1.0);
    let summary = Topology::new(&with_hole(&sphere, 0)).summary();
    // Vertex 0 is an icosahedron corner (valence 5); it is left unreferenced.
    assert_eq!(summary.boundary_loops.len(), 1);
    assert_eq!(summary.boundary_loops[0].len(), 5);
    assert_eq!(summary.unreferenced_vertices, 1);
    assert_eq!(summary.euler_characteristic, 1);
    assert_eq!(summary.genus, Some(0));
    // Two holes far apart: two loops, still genus 0.
    let two = with_hole(&with_hole(&sphere, 0), 3);
    let summary = Topology::new(&two).summary();
    assert_eq!(summary.boundary_loops.len(), 2);
    assert_eq!(summary.genus, Some(0));
}

#[test]
fn a_fin_is_a_non_manifold_edge_and_a_bowtie_a_non_manifold_vertex() {
    let mut fin = icosphere(1, 1.0);
    let [a, b, _] = fin.faces[0];
    fin.vertices.push([3.0, 3.0, 3.0]);
    fin.faces.push([a, b, fin.n_vertices() as u32 - 1]);
    let topology = Topology::new(&fin);
    let bad = topology.non_manifold_edges();
    assert_eq!(bad.len(), 1);
    assert_eq!(topology.edges()[bad[0]], [a.min(b), a.max(b)]);
    assert_eq!(topology.edge_faces(bad[0]).len(), 3);
    assert_eq!(topology.genus(), None);

    let bowtie = Mesh {
        vertices: vec![
            [0.0; 3],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ],
        faces: vec![[0, 1, 2], [0, 3, 4]],
    };
    let topology = Topology::new(&bowtie);
    assert_eq!(topology.non_manifold_vertices(), vec![0]);
    assert!(topology.non_manifold_edges().is_empty());
    assert_eq!(topology.components().count, 1);
    assert_eq!(topology.genus(), None);
}

#[test]
fn components_add_up() {
    let sphere = icosphere(1, 1.0);
    let torus = uv_torus(16, 8, 1.0, 0.25);
    let both = union(&union(&sphere, &torus), &icosphere(0, 0.5));
    let topology = Topology::new(&both);
    let components = topology.components();
    assert_eq!(components.count, 3);
    assert_eq!(components.of_face[0], 0);
    assert_eq!(components.of_face[sphere.n_faces()], 1);
    assert_eq!(*components.of_face.last().unwrap(), 2);
    // Sphere 2, torus 0, sphere 2.
    assert_eq!(topology.euler_characteristic(), 4);
    assert_eq!(topology.genus(), Some(1));
}

#[test]
fn orientation_consistency_and_orientability() {
    let mut sphere = icosphere(1, 1.0);
    let [a, b, c] = sphere.faces[5];
    sphere.faces[5] = [a, c, b];
    let orientation = Topology::new(&sphere).orientation();
    assert!(!orientation.consistent);
    assert!(orientation.orientable);
    assert_eq!(Topology::new(&sphere).genus(), Some(0));

    // A Möbius strip: a 6 × 1 band whose ends are glued with a half turn.
    let n = 6u32;
    let vertices = (0..2 * n)
        .map(|i| {
            let (s, t) = (f64::from(i % n), f64::from(i / n));
            let angle = std::f64::consts::TAU * s / f64::from(n);
            let w = (t - 0.5) * 0.4;
            let (half_sin, half_cos) = (angle / 2.0).sin_cos();
            [
                (1.0 + w * half_cos) * angle.cos(),
                (1.0 + w * half_cos) * angle.sin(),
                w * half_sin,
            ]
        })
        .collect();
    let mut faces = Vec::new();
    for s in 0..n {
        let (a, b) = (s, s + n);
        let (c, d) = if s + 1 < n {
            (s + 1, s + 1 + n)
        } else {
            (n, 0)
        };
        faces.push([a, c, b]);
        faces.push([b, c, d]);
    }
    let mobius = Mesh { vertices, faces };
    let summary = Topology::new(&mobius).summary();
    assert!(!summary.orientation.orientable);
    assert_eq!(summary.boundary_loops.len(), 1);
    assert_eq!(summary.euler_characteristic, 0);
    assert_eq!(summary.genus, None);
}

#[test]
fn topology_is_invariant_under_relabelling() {
    let torus = with_hole(&uv_torus(20, 10, 1.0, 0.4), 7);
    let relabelled = relabel(&torus, 3);
    let (a, b) = (
        Topology::new(&torus).summary(),
        Topology::new(&relabelled.mesh).summary(),
    );
    assert_eq!(a.euler_characteristic, b.euler_characteristic);
    assert_eq!(a.genus, b.genus);
    assert_eq!(a.boundary_loops.len(), b.boundary_loops.len());
    assert_eq!(a.orientation, b.orientation);
    assert_eq!(
        relabelled.vertex_field(&torus.vertices),
        relabelled.mesh.vertices
    );
    assert!((torus.area() - relabelled.mesh.area()).abs() < 1e-12);
}

#[test]
fn decimation_reaches_the_target_and_keeps_shape_and_genus() {
    let sphere = icosphere(4, 1.0);
    for target in [2000, 500] {
        let coarse = decimate(&sphere, target);
        assert!(coarse.n_faces() <= target && coarse.n_faces() >= target - 1);
        coarse.validate().unwrap();
        let summary = Topology::new(&coarse).summary();
        assert_eq!(summary.genus, Some(0));
        assert!(summary.orientation.consistent);
        assert_eq!(
            (summary.non_manifold_edges, summary.non_manifold_vertices),
            (0, 0)
        );
        // Near the sphere, and every original vertex near a kept one.
        let worst_radius = coarse
            .vertices
            .iter()
            .map(|&p| (norm(p) - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_radius < 0.01,
            "{target}: radius off by {worst_radius}"
        );
        let spacing = (4.0 * std::f64::consts::PI / target as f64).sqrt();
        let gap = nearest_vertex_distance(&sphere, &coarse);
        assert!(
            gap < 1.2 * spacing,
            "{target}: gap {gap} vs spacing {spacing}"
        );
    }
    let torus = uv_torus(40, 20, 1.0, 0.3);
    let coarse = decimate(&relabel(&torus, 1).mesh, 300);
    assert!(coarse.n_faces() <= 300);
    assert_eq!(Topology::new(&coarse).genus(), Some(1));
}

#[test]
fn decimation_keeps_boundaries_exactly() {
    let open = with_hole(&with_hole(&icosphere(3, 1.0), 0), 5);
    let before = Topology::new(&open).summary();
    let coarse = decimate(&open, 300);
    let after = Topology::new(&coarse).summary();
    assert!(coarse.n_faces() <= 300);
    assert_eq!(after.boundary_loops.len(), 2);
    assert_eq!(after.genus, Some(0));
    let loop_points = |mesh: &Mesh, loops: &[Vec<u32>]| {
        let mut points: Vec<[u64; 3]> = loops
            .iter()
            .flatten()
            .map(|&v| mesh.vertices[v as usize].map(f64::to_bits))
            .collect();
        points.sort_unstable();
        points
    };
    assert_eq!(
        loop_points(&open, &before.boundary_loops),
        loop_points(&coarse, &after.boundary_loops)
    );
}

#[test]
fn decimating_a_full_resolution_body_keeps_it_closed_and_genus_zero() {
    let anny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/anny");
    if !anny.is_dir() {
        println!("skipped: {} is absent", anny.display());
        return;
    }
    let body = read_mesh(anny.join("grid_full/s00_p00.ply")).unwrap();
    let coarse = decimate(&body, 2454);
    assert!(coarse.n_faces() <= 2454);
    let summary = Topology::new(&coarse).summary();
    assert_eq!(summary.genus, Some(0));
    assert!(summary.boundary_loops.is_empty() && summary.orientation.consistent);
    // As close to the full body as Anny's own low-resolution topology with the same budget.
    let low = read_mesh(anny.join("grid/s00_p00.ply")).unwrap();
    let ours = nearest_vertex_distance(&body, &coarse);
    let reference = nearest_vertex_distance(&body, &low);
    println!(
        "largest gap to a kept vertex: decimated {ours:.4} m, Anny low resolution {reference:.4} m"
    );
    assert!(ours < reference);
}

#[test]
fn loop_subdivision_of_an_icosphere_converges_to_a_round_surface() {
    let mut mesh = icosphere(2, 1.0);
    let mut spreads = vec![radius_spread(&mesh)];
    for _ in 0..3 {
        mesh = subdivide_loop(&mesh).mesh;
        spreads.push(radius_spread(&mesh));
    }
    // Successive changes shrink geometrically (Loop converges), to a surface round within 0.6 %.
    let steps: Vec<f64> = spreads.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    assert!(steps.windows(2).all(|s| s[1] < 0.5 * s[0]), "{spreads:?}");
    assert!(*spreads.last().unwrap() < 0.006, "{spreads:?}");
    assert_eq!(mesh.n_faces(), 320 * 64);
    assert_eq!(Topology::new(&mesh).genus(), Some(0));
}

#[test]
fn subdivision_keeps_topology_and_boundaries() {
    let open = with_hole(&icosphere(1, 1.0), 0);
    for fine in [subdivide_loop(&open).mesh, subdivide_midpoint(&open).mesh] {
        let summary = Topology::new(&fine).summary();
        assert_eq!(summary.genus, Some(0));
        assert_eq!(summary.boundary_loops.len(), 1);
        assert_eq!(summary.boundary_loops[0].len(), 10);
        assert!(summary.orientation.consistent);
    }
    // A flat patch stays flat.
    let flat = Mesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 0.0],
        ],
        faces: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
    };
    let fine = subdivide_loop(&subdivide_loop(&flat).mesh).mesh;
    assert!(fine.vertices.iter().all(|p| p[2] == 0.0));
}

#[test]
fn transfer_reproduces_subdivided_coordinates_exactly() {
    let coarse = relabel(&icosphere(1, 1.0), 11).mesh;
    let deformed = bend(&twist(&coarse, Axis::Z, 1.0), Axis::X, 0.8);
    let rules: [fn(&Mesh) -> Subdivision; 2] = [subdivide_loop, subdivide_midpoint];
    for subdivide in rules {
        let subdivision = subdivide(&coarse);
        let map = &subdivision.map;
        assert_eq!(
            (map.n_coarse(), map.n_fine()),
            (coarse.n_vertices(), subdivision.mesh.n_vertices())
        );
        assert_eq!(
            map.apply_positions(&coarse.vertices),
            subdivision.mesh.vertices
        );
        assert_eq!(
            map.apply(&coarse.positions_flat(), 3),
            subdivision.mesh.positions_flat()
        );
        // Weights depend on connectivity only: the map subdivides any deformation exactly.
        let direct = subdivide(&deformed);
        assert_eq!(
            map.apply_positions(&deformed.vertices),
            direct.mesh.vertices
        );
        assert_eq!(direct.mesh.faces, subdivision.mesh.faces);
        // Any width; rows are affine combinations, so constants are kept.
        let field: Vec<f64> = (0..5 * coarse.n_vertices())
            .map(|i| if i % 5 == 2 { 1.0 } else { i as f64 })
            .collect();
        let fine = map.apply(&field, 5);
        assert_eq!(fine.len(), 5 * map.n_fine());
        assert!(
            fine.iter()
                .skip(2)
                .step_by(5)
                .all(|&x| (x - 1.0).abs() < 1e-14)
        );
    }
}

#[test]
fn shared_data_topology_matches_its_readme() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !root.is_dir() {
        println!("skipped: {} is absent", root.display());
        return;
    }
    let summary = |name: &str| Topology::new(&read_mesh(root.join(name)).unwrap()).summary();
    for name in [
        "anny/grid/s00_p00.ply",
        "anny/grid_full/s01_p05.ply",
        "anny/motions/squat_s03/frame_010.ply",
        "h2sm-testdata/genus/sphere.ply",
    ] {
        let s = summary(name);
        assert_eq!(
            (s.genus, s.components, s.boundary_loops.len()),
            (Some(0), 1, 0),
            "{name}"
        );
        assert!(s.orientation.consistent, "{name}");
    }
    assert_eq!(summary("h2sm-testdata/genus/torus.ply").genus, Some(1));
    // Scans: genus 0 with the README's number of holes.
    for (scan, holes) in [3, 1, 3, 2, 3, 1, 1, 3, 2, 1].into_iter().enumerate() {
        let s = summary(&format!("anny/scans/scan_{scan:02}.ply"));
        assert_eq!(
            (s.genus, s.boundary_loops.len()),
            (Some(0), holes),
            "scan {scan}"
        );
    }
}
