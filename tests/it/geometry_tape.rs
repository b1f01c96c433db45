//! Tape geometry (`elastica::mesh::geometry`): values against the plain-`f64` mesh functions and
//! direct per-face formulas, gradients and Hessian-vector products against finite differences
//! (f64, relative error ≤ 1e-6).

use autodiff::check::{CheckOptions, check};
use autodiff::{Function, Scalar, Tape, Var, function};
use elastica::mesh::generators::{Axis, bend, icosphere};
use elastica::mesh::geometry::{CotLaplacian, FaceIndex, HERON_CLAMP, VertexAreas};
use elastica::mesh::{Mesh, vec3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const TOL: f64 = 1e-6;

/// A bent icosphere (level 1) with seeded random vertex perturbations: no symmetry left.
fn shape(seed: u64) -> Mesh {
    let mut mesh = bend(&icosphere(1, 1.0), Axis::X, 1.0);
    let mut rng = StdRng::seed_from_u64(seed);
    for p in &mut mesh.vertices {
        p.iter_mut()
            .for_each(|x| *x += rng.random_range(-0.05..0.05));
    }
    mesh
}

fn index(mesh: &Mesh) -> FaceIndex {
    FaceIndex::new(&mesh.faces, mesh.n_vertices()).expect("valid faces")
}

/// A smooth nonlinear read-out, so that linear quantities get a non-trivial Hessian.
fn fin<'t, T: Scalar>(y: Var<'t, T>) -> Var<'t, T> {
    (y.sin() * y).sum()
}

fn assert_checked<F: Function>(name: &str, f: &F, x: &[f64]) {
    check(f, x, &CheckOptions::default()).assert_below(TOL, name);
}

/// Runs `f` on the positions of `mesh` (as constants) and returns the value of the result.
fn eval(mesh: &Mesh, f: impl for<'t> Fn(&FaceIndex, Var<'t, f64>) -> Var<'t, f64>) -> Vec<f64> {
    let tape = Tape::<f64>::new();
    let q = tape.constant(mesh.n_vertices(), 3, &mesh.positions_flat());
    f(&index(mesh), q).value()
}

fn assert_close(name: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{name}: lengths");
    let scale = want
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        assert!((a - b).abs() <= tol * scale, "{name}[{i}]: {a} vs {b}");
    }
}

#[test]
fn face_quantities_match_the_plain_mesh_functions() {
    let mesh = shape(1);
    let flat = |v: Vec<[f64; 3]>| v.into_iter().flatten().collect::<Vec<f64>>();
    let normals = eval(&mesh, |i, q| i.geometry(q).area_normals());
    assert_close(
        "area normals",
        &normals,
        &flat(mesh.face_area_normals()),
        1e-14,
    );
    let areas = eval(&mesh, |i, q| i.geometry(q).areas());
    assert_close("areas", &areas, &mesh.face_areas(), 1e-14);
    let units = eval(&mesh, |i, q| i.geometry(q).unit_normals());
    assert_close("unit normals", &units, &flat(mesh.face_normals()), 1e-14);
    let centres = eval(&mesh, |i, q| i.geometry(q).centres());
    assert_close("centres", &centres, &flat(mesh.face_centres()), 1e-14);
    let sqrt_det = eval(&mesh, |i, q| i.geometry(q).sqrt_det());
    let twice: Vec<f64> = mesh.face_areas().iter().map(|a| 2.0 * a).collect();
    assert_close("√det g = 2a", &sqrt_det, &twice, 1e-12);
    let heron = eval(&mesh, |i, q| i.geometry(q).heron_areas());
    assert_close("Heron = a (unclamped)", &heron, &mesh.face_areas(), 1e-12);

    // one-forms, metric and its inverse, face by face
    let alpha = eval(&mesh, |i, q| i.geometry(q).one_forms());
    let g = eval(&mesh, |i, q| i.geometry(q).metric());
    let ginv = eval(&mesh, |i, q| i.geometry(q).inverse_metric());
    for f in 0..mesh.n_faces() {
        let [a, b, c] = mesh.corners(f);
        let (e1, e2) = (vec3::sub(b, a), vec3::sub(c, a));
        assert_close("α", &alpha[6 * f..6 * f + 6], &[e1, e2].concat(), 1e-15);
        let want = [
            vec3::dot(e1, e1),
            vec3::dot(e2, e1),
            vec3::dot(e1, e2),
            vec3::dot(e2, e2),
        ];
        assert_close("g", &g[4 * f..4 * f + 4], &want, 1e-15);
        let (m, n) = (&g[4 * f..4 * f + 4], &ginv[4 * f..4 * f + 4]);
        let product = [
            m[0] * n[0] + m[2] * n[1],
            m[1] * n[0] + m[3] * n[1],
            m[0] * n[2] + m[2] * n[3],
            m[1] * n[2] + m[3] * n[3],
        ];
        assert_close("g g⁻¹ = I", &product, &[1.0, 0.0, 0.0, 1.0], 1e-12);
    }
}

#[test]
fn heron_area_is_clamped_like_the_published_code() {
    let sliver = Mesh {
        vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.5, 1e-9, 0.0]],
        faces: vec![[0, 1, 2]],
    };
    let heron = eval(&sliver, |i, q| i.geometry(q).heron_areas());
    assert_eq!(heron, vec![HERON_CLAMP.sqrt()]);
}

#[test]
fn vertex_areas_sum_to_the_surface_area() {
    let mesh = shape(2);
    let area = mesh.area();
    let bary = eval(&mesh, |i, q| {
        i.geometry(q).vertex_areas(VertexAreas::Barycentric)
    });
    assert!((bary.iter().sum::<f64>() - area).abs() <= 1e-12 * area);
    let reference = eval(&mesh, |i, q| {
        i.geometry(q).vertex_areas(VertexAreas::Reference)
    });
    for (r, b) in reference.iter().zip(&bary) {
        assert!(
            (r - 2.0 * b).abs() <= 1e-12 * r,
            "reference A_v = 2·barycentric A_v (unclamped): {r} vs {b}"
        );
    }
}

/// `LΔ` assembled face by face from angles (acos of the corner directions), the independent
/// reading of the two definitions.
fn direct_laplacian(mesh: &Mesh, field: &[[f64; 3]], rule: CotLaplacian) -> Vec<f64> {
    let mut out = vec![[0.0; 3]; mesh.n_vertices()];
    let mut add = |to: u32, from: u32, w: f64| {
        let d = vec3::sub(field[from as usize], field[to as usize]);
        out[to as usize] = vec3::add(out[to as usize], vec3::scale(d, w));
    };
    for face in &mesh.faces {
        for c in 0..3 {
            let (o, u, w) = (face[c], face[(c + 1) % 3], face[(c + 2) % 3]);
            let p = |v: u32| mesh.vertices[v as usize];
            let (x, y) = (vec3::sub(p(u), p(o)), vec3::sub(p(w), p(o)));
            let cot = 1.0
                / (vec3::dot(x, y) / (vec3::norm(x) * vec3::norm(y)))
                    .acos()
                    .tan();
            match rule {
                // directed edge u→w (the edge opposite corner c, in the order (v1,v2),(v2,v0),(v0,v1))
                CotLaplacian::OneSided => add(w, u, 2.0 * cot),
                CotLaplacian::Symmetric => {
                    add(w, u, 0.5 * cot);
                    add(u, w, 0.5 * cot);
                }
            }
        }
    }
    out.into_iter().flatten().collect()
}

#[test]
fn laplacians_match_their_definitions() {
    let mesh = shape(3);
    let mut rng = StdRng::seed_from_u64(9);
    let field: Vec<[f64; 3]> = (0..mesh.n_vertices())
        .map(|_| [0; 3].map(|_| rng.random_range(-1.0..1.0)))
        .collect();
    let flat: Vec<f64> = field.iter().flatten().copied().collect();
    let n = mesh.n_vertices();
    for rule in [CotLaplacian::Symmetric, CotLaplacian::OneSided] {
        let tape = Tape::<f64>::new();
        let idx = index(&mesh);
        let q = tape.constant(n, 3, &mesh.positions_flat());
        let h = tape.constant(n, 3, &flat);
        let ones = tape.constant(n, 3, &vec![1.0; 3 * n]);
        let laplacian = idx.geometry(q).laplacian(rule);
        let got = laplacian.apply(&idx.geometry(h)).value();
        assert_close(
            &format!("{rule:?}"),
            &got,
            &direct_laplacian(&mesh, &field, rule),
            1e-12,
        );
        let constant = laplacian.apply(&idx.geometry(ones)).value();
        assert!(
            constant.iter().all(|x| x.abs() < 1e-12),
            "{rule:?}: L·1 = 0"
        );
    }
    // the symmetric one is a symmetric operator: ⟨u, Lv⟩ = ⟨Lu, v⟩
    let tape = Tape::<f64>::new();
    let idx = index(&mesh);
    let q = tape.constant(n, 3, &mesh.positions_flat());
    let u = tape.constant(n, 3, &flat);
    let v = tape.constant(n, 3, &flat.iter().map(|x| x * x - 0.3).collect::<Vec<_>>());
    let laplacian = idx.geometry(q).laplacian(CotLaplacian::Symmetric);
    let (lu, lv) = (
        laplacian.apply(&idx.geometry(u)),
        laplacian.apply(&idx.geometry(v)),
    );
    let (a, b) = (u.dot(lv).item(), lu.dot(v).item());
    assert!(
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
        "⟨u, Lv⟩ = {a}, ⟨Lu, v⟩ = {b}"
    );
}

#[test]
fn face_index_rejects_out_of_range_corners() {
    let err = FaceIndex::new(&[[0, 1, 2], [0, 2, 5]], 4).unwrap_err();
    assert_eq!(
        err.to_string(),
        "face 1 refers to vertex 5, but there are 4 vertices"
    );
}

#[test]
fn derivatives_of_every_geometry_function() {
    let mesh = shape(4);
    let idx = index(&mesh);
    let x = mesh.positions_flat();
    let n = mesh.n_vertices();
    macro_rules! checked {
        ($name:expr, |$g:ident| $body:expr) => {{
            let f = function!(3 * n; idx: FaceIndex = idx.clone(); |x| {
                let $g = idx.geometry(x.reshape(x.len() / 3, 3));
                fin($body)
            });
            assert_checked($name, &f, &x);
        }};
    }
    checked!("edges", |g| {
        let [e1, e2, e3] = g.edges();
        e1 + e2 * 0.7 - e3 * 1.3
    });
    checked!("one_forms", |g| g.one_forms());
    checked!("metric", |g| g.metric());
    checked!("inverse_metric", |g| g.inverse_metric() * 0.01);
    checked!("sqrt_det", |g| g.sqrt_det());
    checked!("area_normals", |g| g.area_normals());
    checked!("areas", |g| g.areas());
    checked!("unit_normals", |g| g.unit_normals());
    checked!("centres", |g| g.centres());
    checked!("squared_lengths", |g| {
        let [a, b, c] = g.squared_lengths();
        a + b * 0.5 - c
    });
    checked!("heron_areas", |g| g.heron_areas());
    checked!("vertex_areas barycentric", |g| g
        .vertex_areas(VertexAreas::Barycentric));
    checked!("vertex_areas reference", |g| g
        .vertex_areas(VertexAreas::Reference));
    for rule in [CotLaplacian::Symmetric, CotLaplacian::OneSided] {
        let f = function!(3 * n; idx: FaceIndex = idx.clone(), rule: CotLaplacian = rule; |x| {
            let [a, b, c] = idx.geometry(x.reshape(x.len() / 3, 3)).laplacian(*rule).weights();
            fin(a + b * 0.5 - c * 0.25)
        });
        assert_checked(&format!("{rule:?} weights"), &f, &x);
        // L(q) h: differentiable in the positions q and the field h
        let f = function!(6 * n; idx: FaceIndex = idx.clone(), rule: CotLaplacian = rule; |x| {
            let n = x.len() / 6;
            let (q, h) = (x.rows(0, 3 * n).reshape(n, 3), x.rows(3 * n, 3 * n).reshape(n, 3));
            fin(idx.geometry(q).laplacian(*rule).apply(&idx.geometry(h)) * 0.1)
        });
        let mut rng = StdRng::seed_from_u64(5);
        let field: Vec<f64> = (0..3 * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        assert_checked(&format!("{rule:?} apply"), &f, &[x.clone(), field].concat());
    }
}
