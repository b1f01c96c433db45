//! Deformation bases for the latent model `F(α) = f̄ + Bα`: loading them
//! (NumPy `.npy` of shape `m × n × 3` or `m × 3n`, or a folder of PLY files
//! with one deformation per file) and building them by PCA (of motion
//! increments `m_{t+τ} − m_t` for pose, of subject differences for shape),
//! plain or in the template's lumped area inner product
//! `⟨u, v⟩_A = Σ_i A_i u_i · v_i` ([`weighted_pca`], [`a_orthonormalize`]).
//!
//! A basis is a [`DenseMatrix`] of `3n` rows (a deformation flattened
//! row-major as `n × 3`, the layout of a frame) and one column per element.

use std::path::Path;

use autodiff::DenseMatrix;

use crate::error::Error;
use crate::mesh::{Mesh, read_mesh};

fn bad(path: &Path, message: String) -> Error {
    Error::BadParameter {
        name: format!("basis {}", path.display()),
        message,
    }
}

/// Reads a basis of `m` deformations of an `n_vertices` mesh from a `.npy`
/// file of shape `m × n × 3` or `m × 3n` (`f8` or `f4`, C or Fortran order).
pub fn read_basis_npy(path: &Path, n_vertices: usize) -> Result<DenseMatrix, Error> {
    let (shape, data) = crate::npy::read_f8(path)?;
    let n3 = 3 * n_vertices;
    let m = match shape.as_slice() {
        [m, n, 3] if *n == n_vertices => *m,
        [m, k] if *k == n3 => *m,
        _ => {
            return Err(bad(
                path,
                format!("shape {shape:?}: expected (m, {n_vertices}, 3) or (m, {n3})"),
            ));
        }
    };
    // element (j, r) of the m × 3n view is at j·3n + r in C order
    let mut out = vec![0.0; n3 * m];
    for (j, column) in data.chunks_exact(n3).enumerate() {
        for (r, &v) in column.iter().enumerate() {
            out[r * m + j] = v;
        }
    }
    Ok(DenseMatrix::new(n3, m, out))
}

/// Writes a basis as a C-order `m × n × 3` `f8` `.npy` file.
pub fn write_basis_npy(path: &Path, basis: &DenseMatrix) -> Result<(), Error> {
    let (n3, m) = (basis.rows, basis.cols);
    let values: Vec<f64> = (0..m)
        .flat_map(|j| (0..n3).map(move |r| basis.data[r * m + j]))
        .collect();
    crate::npy::write_f8(path, &[m, n3 / 3, 3], &values)
}

/// Reads a basis from a folder of PLY/OBJ files, one deformation per file
/// (its vertex positions are the deformation vectors), in file-name order;
/// every file must have `template`'s connectivity.
pub fn read_basis_folder(dir: &Path, template: &Mesh) -> Result<DenseMatrix, Error> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .is_some_and(|x| x.eq_ignore_ascii_case("ply") || x.eq_ignore_ascii_case("obj"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(bad(dir, "no .ply or .obj files".into()));
    }
    let columns = files
        .iter()
        .map(|f| {
            let mesh = read_mesh(f)?;
            if mesh.faces != template.faces || mesh.n_vertices() != template.n_vertices() {
                return Err(bad(f, "connectivity differs from the template's".into()));
            }
            Ok(mesh.positions_flat())
        })
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(from_columns(&columns))
}

/// The `3n × m` matrix whose columns are `columns`.
pub fn from_columns(columns: &[Vec<f64>]) -> DenseMatrix {
    let (n3, m) = (columns.first().map_or(0, Vec::len), columns.len());
    let mut data = vec![0.0; n3 * m];
    for (j, c) in columns.iter().enumerate() {
        assert!(
            c.len() == n3,
            "from_columns: column {j} has {} values, column 0 has {n3}",
            c.len()
        );
        for (r, v) in c.iter().enumerate() {
            data[r * m + j] = *v;
        }
    }
    DenseMatrix::new(n3, m, data)
}

/// Principal components of a set of vectors.
pub struct Pca {
    /// The mean vector.
    pub mean: Vec<f64>,
    /// Orthonormal principal directions as columns (`3n × k`), by decreasing variance.
    pub basis: DenseMatrix,
    /// Variance along each direction (`σ_j² / (s − 1)`).
    pub variances: Vec<f64>,
}

/// PCA of `samples` (each of the same length), keeping `k` components
/// (fewer if the samples span fewer dimensions). With `center = false` the
/// directions are those of the raw vectors (use it for increments and
/// tangent vectors, whose natural origin is zero).
pub fn pca(samples: &[Vec<f64>], k: usize, center: bool) -> Result<Pca, Error> {
    let s = samples.len();
    let d = samples.first().map_or(0, Vec::len);
    if s < 2 || d == 0 || k == 0 || samples.iter().any(|x| x.len() != d) {
        return Err(Error::BadParameter {
            name: "pca".into(),
            message: format!(
                "need at least 2 samples of equal, non-zero length and k ≥ 1 (got {s} samples, k = {k})"
            ),
        });
    }
    let mut mean = vec![0.0; d];
    if center {
        for x in samples {
            mean.iter_mut().zip(x).for_each(|(m, v)| *m += v / s as f64);
        }
    }
    // d × s data matrix; its thin SVD U Σ Vᵀ gives the directions U.
    let x = nalgebra::DMatrix::from_fn(d, s, |r, c| samples[c][r] - mean[r]);
    let svd = x.svd(true, false);
    let u = svd.u.expect("requested U");
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let top = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let keep: Vec<usize> = order
        .into_iter()
        .filter(|&j| svd.singular_values[j] > 1e-12 * top)
        .take(k)
        .collect();
    let columns: Vec<Vec<f64>> = keep
        .iter()
        .map(|&j| u.column(j).iter().copied().collect())
        .collect();
    let variances = keep
        .iter()
        .map(|&j| svd.singular_values[j].powi(2) / (s - 1) as f64)
        .collect();
    Ok(Pca {
        mean,
        basis: from_columns(&columns),
        variances,
    })
}

/// Motion increments `m_{t+τ} − m_t` of a sequence of frames (flat coordinates).
pub fn motion_increments(frames: &[Vec<f64>], tau: usize) -> Vec<Vec<f64>> {
    (0..frames.len().saturating_sub(tau))
        .map(|t| {
            frames[t + tau]
                .iter()
                .zip(&frames[t])
                .map(|(a, b)| a - b)
                .collect()
        })
        .collect()
}

/// Lumped vertex areas of a mesh (m² for positions in metres): `A_i = Σ_{f ∋ i} a_f / 3`, a
/// third of the area of every face at vertex `i` (0 for a vertex on no face).
pub fn lumped_vertex_areas(mesh: &Mesh) -> Vec<f64> {
    let mut areas = vec![0.0; mesh.n_vertices()];
    for (face, area) in mesh.faces.iter().zip(mesh.face_areas()) {
        for &v in face {
            areas[v as usize] += area / 3.0;
        }
    }
    areas
}

/// `⟨u, v⟩_A = Σ_i A_i u_i · v_i` of flat `n × 3` vectors `u`, `v` (`areas` has `n` entries;
/// m⁴ for displacements in metres and areas in m²).
pub fn area_inner(u: &[f64], v: &[f64], areas: &[f64]) -> f64 {
    u.chunks_exact(3)
        .zip(v.chunks_exact(3))
        .zip(areas)
        .map(|((a, b), w)| w * (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]))
        .sum()
}

/// PCA in `⟨·,·⟩_A` of uncentred `samples` (flat `n × 3` vectors, e.g. increments or
/// differences, whose natural origin is zero): the plain PCA of `D^{1/2} x` (`D` the vertex
/// areas, each repeated for the three coordinates), its directions mapped back by `D^{−1/2}`,
/// so the columns are `A`-orthonormal. Every component with a non-negligible singular value is
/// kept, by decreasing variance `σ_j² / (s − 1)` (m⁴ for metres).
///
/// # Errors
/// [`Error::BadParameter`] for fewer than two samples, samples of another length than `3n`, or
/// a non-positive area.
pub fn weighted_pca(samples: &[Vec<f64>], areas: &[f64]) -> Result<Pca, Error> {
    let n3 = 3 * areas.len();
    if let Some(i) = areas.iter().position(|a| !(*a > 0.0 && a.is_finite())) {
        return Err(Error::BadParameter {
            name: "weighted pca".into(),
            message: format!("vertex {i} has area {} (need a positive area)", areas[i]),
        });
    }
    if samples.iter().any(|x| x.len() != n3) {
        return Err(Error::BadParameter {
            name: "weighted pca".into(),
            message: format!("every sample needs {n3} coordinates"),
        });
    }
    let root: Vec<f64> = areas.iter().map(|a| a.sqrt()).collect();
    let scaled: Vec<Vec<f64>> = samples
        .iter()
        .map(|x| x.iter().enumerate().map(|(r, v)| v * root[r / 3]).collect())
        .collect();
    let mut p = pca(&scaled, samples.len(), false)?;
    let m = p.basis.cols;
    for (r, row) in p.basis.data.chunks_exact_mut(m.max(1)).enumerate() {
        row.iter_mut().for_each(|b| *b /= root[r / 3]);
    }
    Ok(p)
}

/// Modified Gram–Schmidt in `⟨·,·⟩_A`, run twice ("twice is enough"), in column order: the
/// result spans what the first `k` columns span for every `k` and is `A`-orthonormal to
/// rounding.
///
/// # Errors
/// [`Error::BadParameter`] when a column is (numerically) in the span of the ones before it:
/// its `A`-norm falls below `1e-10` of its original norm.
pub fn a_orthonormalize(columns: &mut [Vec<f64>], areas: &[f64]) -> Result<(), Error> {
    for j in 0..columns.len() {
        let (done, rest) = columns.split_at_mut(j);
        let c = &mut rest[0];
        let original = area_inner(c, c, areas).sqrt();
        for _ in 0..2 {
            for d in done.iter() {
                let p = area_inner(c, d, areas);
                c.iter_mut().zip(d).for_each(|(x, y)| *x -= p * y);
            }
        }
        let norm = area_inner(c, c, areas).sqrt();
        if !(norm > 1e-10 * original && norm.is_finite()) {
            return Err(Error::BadParameter {
                name: "basis".into(),
                message: format!(
                    "column {j} is linearly dependent on the columns before it (A-norm {norm:e} of {original:e})"
                ),
            });
        }
        c.iter_mut().for_each(|x| *x /= norm);
    }
    Ok(())
}

/// The largest entry of `|BᵀAB − I|` (`A` the diagonal of vertex areas, each repeated for the
/// three coordinates), with its row and column: 0 for an `A`-orthonormal basis.
pub fn orthonormality_defect(basis: &DenseMatrix, areas: &[f64]) -> (f64, usize, usize) {
    let m = basis.cols;
    let mut gram = vec![0.0; m * m];
    if m > 0 {
        for (r, row) in basis.data.chunks_exact(m).enumerate() {
            let w = areas.get(r / 3).copied().unwrap_or(0.0);
            for i in 0..m {
                let wi = w * row[i];
                for j in i..m {
                    gram[i * m + j] += wi * row[j];
                }
            }
        }
    }
    let mut worst = (0.0, 0, 0);
    for i in 0..m {
        for j in i..m {
            let target = if i == j { 1.0 } else { 0.0 };
            let e = (gram[i * m + j] - target).abs();
            if e.is_nan() || e > worst.0 {
                worst = (e, i, j);
            }
        }
    }
    worst
}
