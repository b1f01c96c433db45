//! Deformation bases: .npy and PLY-folder loading, PCA, motion increments.

use elastica::mesh::generators::icosphere;
use elastica::mesh::write_mesh;
use elastica::model::basis::{
    from_columns, motion_increments, pca, read_basis_folder, read_basis_npy, write_basis_npy,
};

fn columns(n3: usize, m: usize) -> Vec<Vec<f64>> {
    (0..m)
        .map(|j| {
            (0..n3)
                .map(|r| ((r * 7 + j * 13) as f64 * 0.1).sin())
                .collect()
        })
        .collect()
}

/// A minimal .npy writer for fixtures in other dtypes and orders (header v1.0).
fn npy(descr: &str, fortran: bool, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let shape_txt = shape
        .iter()
        .map(|d| d.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': ({shape_txt},), }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

#[test]
fn npy_round_trip_and_layouts() {
    let dir = tempfile::tempdir().unwrap();
    let (n, m) = (5, 3);
    let b = from_columns(&columns(3 * n, m));
    let p = dir.path().join("basis.npy");
    write_basis_npy(&p, &b).unwrap();
    assert_eq!(read_basis_npy(&p, n).unwrap(), b);

    // m × 3n, f4, Fortran order: element (j, r) stored at r·m + j
    let mut bytes = Vec::new();
    for r in 0..3 * n {
        for j in 0..m {
            bytes.extend((b.data[r * m + j] as f32).to_le_bytes());
        }
    }
    let p = dir.path().join("f4.npy");
    std::fs::write(&p, npy("<f4", true, &[m, 3 * n], &bytes)).unwrap();
    let c = read_basis_npy(&p, n).unwrap();
    for (x, y) in c.data.iter().zip(&b.data) {
        assert!((x - y).abs() < 1e-6);
    }
}

#[test]
fn npy_errors_name_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad_shape.npy");
    std::fs::write(&p, npy("<f8", false, &[2, 7], &[0u8; 2 * 7 * 8])).unwrap();
    let e = read_basis_npy(&p, 5).unwrap_err().to_string();
    assert!(e.contains("bad_shape.npy") && e.contains("shape"), "{e}");
    let p = dir.path().join("truncated.npy");
    std::fs::write(&p, npy("<f8", false, &[2, 15], &[0u8; 100])).unwrap();
    let e = read_basis_npy(&p, 5).unwrap_err().to_string();
    assert!(e.contains("truncated.npy"), "{e}");
    let p = dir.path().join("garbage.npy");
    std::fs::write(&p, b"not numpy").unwrap();
    assert!(
        read_basis_npy(&p, 5)
            .unwrap_err()
            .to_string()
            .contains("garbage.npy")
    );
    let p = dir.path().join("ints.npy");
    std::fs::write(&p, npy("<i4", false, &[1, 15], &[0u8; 60])).unwrap();
    assert!(
        read_basis_npy(&p, 5)
            .unwrap_err()
            .to_string()
            .contains("dtype")
    );
}

#[test]
fn ply_folder_basis() {
    let dir = tempfile::tempdir().unwrap();
    let t = icosphere(1, 1.0);
    let cols = columns(3 * t.n_vertices(), 2);
    for (j, c) in cols.iter().enumerate() {
        write_mesh(dir.path().join(format!("d{j}.ply")), &t.with_positions(c)).unwrap();
    }
    assert_eq!(
        read_basis_folder(dir.path(), &t).unwrap(),
        from_columns(&cols)
    );
    write_mesh(dir.path().join("d9.ply"), &icosphere(0, 1.0)).unwrap();
    assert!(
        read_basis_folder(dir.path(), &t)
            .unwrap_err()
            .to_string()
            .contains("d9.ply")
    );
}

#[test]
fn pca_recovers_planted_directions() {
    // samples = mean + a_i·u + b_i·v with orthonormal u, v and variance 4 > 1
    let d = 12;
    let u: Vec<f64> = (0..d).map(|r| if r < 4 { 0.5 } else { 0.0 }).collect();
    let v: Vec<f64> = (0..d).map(|r| if r >= 8 { 0.5 } else { 0.0 }).collect();
    let mean: Vec<f64> = (0..d).map(|r| r as f64).collect();
    let samples: Vec<Vec<f64>> = (0..20)
        .map(|i| {
            let (a, b) = (2.0 * ((i as f64) * 1.3).sin(), ((i as f64) * 0.7).cos());
            (0..d).map(|r| mean[r] + a * u[r] + b * v[r]).collect()
        })
        .collect();
    let p = pca(&samples, 5, true).unwrap();
    assert_eq!(p.basis.cols, 2, "two directions span the samples");
    assert!(p.variances[0] > p.variances[1]);
    // the directions are orthonormal and span {u, v}: projecting u and v onto them keeps their norm
    let dot = |x: &[f64], j: usize| (0..d).map(|r| x[r] * p.basis.data[r * 2 + j]).sum::<f64>();
    for w in [&u, &v] {
        let projected = dot(w, 0).powi(2) + dot(w, 1).powi(2);
        assert!(
            (projected - 1.0).abs() < 1e-9,
            "projection keeps {projected} of a unit vector"
        );
    }
    let cross = (0..d)
        .map(|r| p.basis.data[r * 2] * p.basis.data[r * 2 + 1])
        .sum::<f64>();
    assert!(cross.abs() < 1e-12);
    assert!(pca(&samples[..1], 2, true).is_err());
    let inc = motion_increments(&samples, 10);
    assert_eq!(inc.len(), 10);
    assert_eq!(inc[3][5], samples[13][5] - samples[3][5]);
}
