//! Rigid (optionally similarity) pre-alignment of a source mesh to a target of any
//! connectivity, before unregistered matching.
//!
//! Finds `x ↦ s R x + t` (`R` a rotation, `t` a translation in metres, `s > 0` a uniform scale,
//! fixed to 1 for a rigid motion) minimising the varifold distance `D(s R S + t, T)` (see
//! [`crate::energy::varifold`]), in three steps:
//!
//! 1. **Starts.** Both meshes are centred at their area-weighted centroids `c_S`, `c_T`; their
//!    principal axes are the eigenvectors of the surface's second moments
//!    `M = ∫ (x − c)(x − c)ᵀ dA` (exact per triangle), ordered by decreasing eigenvalue, in
//!    matrices `V_S`, `V_T`. The starts are the identity rotation (only the centroids matched:
//!    many scans are moved only slightly) and every proper `R₀ = V_T P V_Sᵀ`, `P` a signed
//!    permutation with `det R₀ = +1`: the 4 sign patterns of the ordered axes, and the axis
//!    permutations between axes whose RMS extents `√(λ/A)` are within
//!    [`PrealignOptions::axis_tolerance`] of each other (relatively) in either mesh. Each start
//!    maps `c_S` onto `c_T` (with `s₀ = ρ_T / ρ_S` for a similarity, `ρ = √(tr M / A)` the RMS
//!    radius).
//! 2. **Coarse search.** From each start, L-BFGS over the rotation vector `ω` (exponential map,
//!    composed on the start's rotation about `c_T`), the translation and, for a similarity,
//!    `ln s`, with `D` at `σ₀ = coarse_sigma · ρ_T` on decimated copies of both meshes
//!    (all on the autodiff tape). The start of lowest final distance is kept.
//! 3. **Refinement.** From the best coarse pose, the same search at the finer
//!    `σ₁ = fine_sigma · ρ_T`, which locates the surfaces more sharply. When the pose found
//!    does not lower `D` at `σ₁` on the full meshes below that of the source as given, the
//!    identity is returned (the source is already as well placed as the search can tell).
//!
//! `ρ_T` depends on the target's shape only, not on how it is rotated (unlike its bounding box);
//! for a standing adult it is about 0.5 m, so the default `σ₀ = ρ_T` is close to the first σ of
//! the matching schedule (0.4 m).

use std::fmt;
use std::str::FromStr;
use std::time::Instant;

use nalgebra::{Matrix3, SymmetricEigen};
use serde::{Deserialize, Serialize};

use autodiff::{Function, Scalar, Var, concat_cols};
use solvers::{Lbfgs, Minimizer, MinimizerOptions, NoObserver, Objective, StopCriteria};

use crate::energy::varifold::{
    VarifoldParams, VarifoldTarget, varifold, varifold_distance_from_positions,
};
use crate::error::{Error, parse_name};
use crate::mesh::Mesh;
use crate::mesh::align::{Centring, RigidMotion, centre};
use crate::mesh::geometry::FaceIndex;
use crate::mesh::remesh::decimate;
use crate::mesh::vec3::{self, Vec3};
use crate::objective::TapeObjective;

/// Which pre-alignment [`crate::problem::matching::match_meshes`] runs on the source.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Prealign {
    /// The source is used as it is.
    None,
    /// A rigid motion `x ↦ R x + t` (default).
    #[default]
    Rigid,
    /// A similarity `x ↦ s R x + t` (rigid motion and uniform scale).
    Similarity,
}

impl FromStr for Prealign {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        parse_name("prealign", s)
    }
}

impl fmt::Display for Prealign {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Prealign::None => "none",
            Prealign::Rigid => "rigid",
            Prealign::Similarity => "similarity",
        })
    }
}

/// Settings of [`prealign`]. Scales are relative to the target's RMS radius `ρ_T` (see the
/// module documentation), so they suit any unit.
#[derive(Clone, Debug, PartialEq)]
pub struct PrealignOptions {
    /// Also fit a uniform scale `s` (a similarity); otherwise `s = 1`.
    pub similarity: bool,
    /// Kernels and discretisation of the varifold; its σ is replaced by the search's.
    pub varifold: VarifoldParams,
    /// `σ₀ / ρ_T` of the coarse search from every start (default 1).
    pub coarse_sigma: f64,
    /// `σ₁ / ρ_T` of the refinement of the best start (default 0.25).
    pub fine_sigma: f64,
    /// Both meshes are decimated to at most this many faces for the coarse search (default
    /// 1000); the refinement uses [`PrealignOptions::fine_faces`].
    pub coarse_faces: usize,
    /// Face budget of the refinement's meshes (default 4000).
    pub fine_faces: usize,
    /// Two principal axes whose RMS extents differ by at most this fraction of the larger one
    /// (in the source or the target) may be swapped by a start (default 0.25).
    pub axis_tolerance: f64,
    /// L-BFGS iterations of each coarse search (default 60).
    pub coarse_iterations: usize,
    /// L-BFGS iterations of the refinement (default 100).
    pub fine_iterations: usize,
}

impl Default for PrealignOptions {
    fn default() -> Self {
        PrealignOptions {
            similarity: false,
            varifold: VarifoldParams::new(1.0),
            coarse_sigma: 1.0,
            fine_sigma: 0.25,
            coarse_faces: 1000,
            fine_faces: 4000,
            axis_tolerance: 0.25,
            coarse_iterations: 60,
            fine_iterations: 100,
        }
    }
}

impl PrealignOptions {
    fn validate(&self) -> Result<(), Error> {
        let bad = |name: &str, message: String| {
            Err(Error::BadParameter {
                name: format!("prealign.{name}"),
                message,
            })
        };
        for (name, value) in [
            ("coarse_sigma", self.coarse_sigma),
            ("fine_sigma", self.fine_sigma),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(name, format!("{value} is not a finite number > 0"));
            }
        }
        if !(self.axis_tolerance.is_finite() && self.axis_tolerance >= 0.0) {
            return bad(
                "axis_tolerance",
                format!("{} is not a finite number >= 0", self.axis_tolerance),
            );
        }
        for (name, faces) in [
            ("coarse_faces", self.coarse_faces),
            ("fine_faces", self.fine_faces),
        ] {
            if faces < 4 {
                return bad(name, format!("{faces}: at least 4 faces are needed"));
            }
        }
        Ok(())
    }
}

/// The pre-alignment found by [`prealign`]: `x ↦ s R x + t`, with `R = motion.rotation`,
/// `t = motion.translation` (metres, or the meshes' unit) and `s = scale` (1 for a rigid
/// motion). It moves the source into the target's frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Prealignment {
    pub motion: RigidMotion,
    pub scale: f64,
    /// The kernel scale σ₁ of the refinement, at which the two distances are measured.
    pub sigma: f64,
    /// `D(S, T)` of the source as given, at `sigma`, on the full meshes (unit⁴).
    pub distance_before: f64,
    /// `D(s R S + t, T)` at `sigma`, on the full meshes (unit⁴).
    pub distance_after: f64,
    /// Number of starts searched.
    pub starts: usize,
    /// Wall time (s).
    pub seconds: f64,
}

impl Prealignment {
    /// `s R x + t`.
    pub fn apply(&self, x: Vec3) -> Vec3 {
        pose_apply(&self.motion, self.scale, x)
    }

    /// The mesh with every vertex moved.
    pub fn apply_to_mesh(&self, mesh: &Mesh) -> Mesh {
        Mesh {
            vertices: mesh.vertices.iter().map(|&x| self.apply(x)).collect(),
            faces: mesh.faces.clone(),
        }
    }
}

/// `s R x + t`.
fn pose_apply(motion: &RigidMotion, scale: f64, x: Vec3) -> Vec3 {
    let rotated = motion.rotation.map(|row| scale * vec3::dot(row, x));
    vec3::add(rotated, motion.translation)
}

/// Aligns `source` to `target` (see the module documentation).
///
/// # Errors
/// [`Error::InvalidData`] when either mesh is invalid (empty, non-finite coordinates, bad
/// faces) and [`Error::BadParameter`] when a mesh has zero area or an option is out of range.
pub fn prealign(
    source: &Mesh,
    target: &Mesh,
    options: &PrealignOptions,
) -> Result<Prealignment, Error> {
    let started = Instant::now();
    options.validate()?;
    let (source_frame, target_frame) = (Frame::of(source, "source")?, Frame::of(target, "target")?);
    let sigma0 = options.coarse_sigma * target_frame.radius;
    let sigma1 = options.fine_sigma * target_frame.radius;
    let with_sigma = |sigma| VarifoldParams {
        sigma,
        ..options.varifold
    };
    let scale0 = if options.similarity {
        target_frame.radius / source_frame.radius
    } else {
        1.0
    };

    let coarse = Search::new(
        source,
        target,
        options.coarse_faces,
        with_sigma(sigma0),
        &target_frame,
        options.similarity,
    )?;
    let starts = starts(&source_frame, &target_frame, options.axis_tolerance);
    let mut best: Option<(f64, RigidMotion, f64)> = None;
    for rotation in &starts {
        let moved_centre = rotation.map(|row| scale0 * vec3::dot(row, source_frame.centre));
        let start = RigidMotion {
            rotation: *rotation,
            translation: vec3::sub(target_frame.centre, moved_centre),
        };
        let (value, motion, scale) = coarse.minimise(&start, scale0, options.coarse_iterations);
        if best.is_none_or(|(v, ..)| value < v) {
            best = Some((value, motion, scale));
        }
    }
    let (_, motion, scale) = best.expect("the identity is always a start");
    let fine = Search::new(
        source,
        target,
        options.fine_faces,
        with_sigma(sigma1),
        &target_frame,
        options.similarity,
    )?;
    let (_, motion, scale) = fine.minimise(&motion, scale, options.fine_iterations);

    let (distance_before, _) = varifold(source, target, &with_sigma(sigma1))?;
    let mut found = Prealignment {
        motion,
        scale,
        sigma: sigma1,
        distance_before,
        distance_after: 0.0,
        starts: starts.len(),
        seconds: 0.0,
    };
    found.distance_after = varifold(&found.apply_to_mesh(source), target, &with_sigma(sigma1))?.0;
    if found.distance_after >= distance_before {
        // The search ran on decimated meshes: on the full ones, keep the source as given when
        // it is not improved on.
        found.motion = RigidMotion::identity();
        found.scale = 1.0;
        found.distance_after = distance_before;
    }
    found.seconds = started.elapsed().as_secs_f64();
    Ok(found)
}

/// The extents of `mesh` along its principal axes (max − min of the vertices' projections,
/// by decreasing second moment): its bounding box in its own principal frame, hence
/// independent of how the mesh is rotated (for an upright body, the first is its height).
///
/// # Errors
/// As [`prealign`] for an invalid or zero-area mesh.
pub fn principal_extents(mesh: &Mesh) -> Result<[f64; 3], Error> {
    let frame = Frame::of(mesh, "mesh")?;
    Ok([0, 1, 2].map(|i| {
        let axis: Vec3 = frame.axes.column(i).into_owned().into();
        let (lo, hi) =
            mesh.vertices
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                    let t = vec3::dot(axis, x);
                    (lo.min(t), hi.max(t))
                });
        hi - lo
    }))
}

/// A mesh's area-weighted centroid, principal axes and RMS radius.
struct Frame {
    centre: Vec3,
    /// Principal axes as columns, by decreasing eigenvalue.
    axes: Matrix3<f64>,
    /// RMS extents along the axes, `√(λ_i / A)`.
    extents: [f64; 3],
    /// `ρ = √(tr M / A)`.
    radius: f64,
}

impl Frame {
    fn of(mesh: &Mesh, role: &str) -> Result<Self, Error> {
        mesh.validate()?;
        let area = mesh.area();
        if !(area.is_finite() && area > 0.0) {
            return Err(Error::BadParameter {
                name: format!("prealign {role}"),
                message: "the mesh has zero area".to_string(),
            });
        }
        let c = centre(mesh, Centring::AreaWeighted);
        // ∫_f x xᵀ dA = (a_f / 12) (Σ_i p_i p_iᵀ + s sᵀ), s = Σ_i p_i, for the corners p_i
        // (relative to the centroid) of a flat triangle.
        let mut moments = Matrix3::zeros();
        for (f, a) in mesh.face_areas().into_iter().enumerate() {
            let p = mesh
                .corners(f)
                .map(|x| nalgebra::Vector3::from(vec3::sub(x, c)));
            let s = p[0] + p[1] + p[2];
            let outer =
                p.iter().map(|q| q * q.transpose()).sum::<Matrix3<f64>>() + s * s.transpose();
            moments += outer * (a / 12.0);
        }
        let eigen = SymmetricEigen::new(moments);
        let mut order = [0, 1, 2];
        order.sort_by(|&i, &j| eigen.eigenvalues[j].total_cmp(&eigen.eigenvalues[i]));
        let axes = Matrix3::from_columns(&order.map(|i| eigen.eigenvectors.column(i).into_owned()));
        let extents = order.map(|i| (eigen.eigenvalues[i].max(0.0) / area).sqrt());
        Ok(Frame {
            centre: c,
            axes,
            extents,
            radius: (moments.trace().max(0.0) / area).sqrt(),
        })
    }

    /// Whether principal axes `i` and `j` have RMS extents within `tolerance` (relative).
    fn close(&self, i: usize, j: usize, tolerance: f64) -> bool {
        let (a, b) = (self.extents[i], self.extents[j]);
        (a - b).abs() <= tolerance * a.max(b)
    }
}

/// The start rotations: the identity, then every proper `V_T P V_Sᵀ` (see the module
/// documentation).
fn starts(source: &Frame, target: &Frame, tolerance: f64) -> Vec<[[f64; 3]; 3]> {
    const PERMUTATIONS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [1, 0, 2],
        [0, 2, 1],
        [2, 1, 0],
        [1, 2, 0],
        [2, 0, 1],
    ];
    let mut out = vec![RigidMotion::identity().rotation];
    for perm in PERMUTATIONS {
        let allowed = (0..3).all(|k| {
            let j = perm[k];
            j == k || source.close(k, j, tolerance) || target.close(k, j, tolerance)
        });
        if !allowed {
            continue;
        }
        for signs in 0..8u8 {
            // P sends source axis k to ± target axis perm[k].
            let mut p = Matrix3::zeros();
            for (k, &j) in perm.iter().enumerate() {
                p[(j, k)] = if signs >> k & 1 == 1 { -1.0 } else { 1.0 };
            }
            let r = target.axes * p * source.axes.transpose();
            if r.determinant() > 0.0 {
                out.push(std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])));
            }
        }
    }
    out
}

/// The search meshes at one scale: the decimated source's connectivity, its vertices, and the
/// prepared decimated target.
struct Search {
    vertices: Vec<Vec3>,
    faces: FaceIndex,
    target: VarifoldTarget,
    /// `c_T`, the point the rotations turn about.
    centre: Vec3,
    /// `ρ_T`, the unit of the translation parameters (so that they weigh like the rotation's).
    radius: f64,
    similarity: bool,
}

impl Search {
    fn new(
        source: &Mesh,
        target: &Mesh,
        max_faces: usize,
        params: VarifoldParams,
        target_frame: &Frame,
        similarity: bool,
    ) -> Result<Self, Error> {
        let reduce = |mesh: &Mesh| {
            if mesh.n_faces() > max_faces {
                decimate(mesh, max_faces)
            } else {
                mesh.clone()
            }
        };
        let (source, target) = (reduce(source), reduce(target));
        Ok(Search {
            faces: FaceIndex::new(&source.faces, source.n_vertices())?,
            vertices: source.vertices,
            target: VarifoldTarget::new(&target, params)?,
            centre: target_frame.centre,
            radius: target_frame.radius,
            similarity,
        })
    }

    /// L-BFGS from the pose `(start, scale)` for at most `iterations` iterations: the final
    /// `D / ⟨T,T⟩` and pose.
    fn minimise(
        &self,
        start: &RigidMotion,
        scale: f64,
        iterations: usize,
    ) -> (f64, RigidMotion, f64) {
        // The start's source, relative to c_T: X₀ = s₀ R₀ x + t₀ − c_T, by columns.
        let mut columns: [Vec<f64>; 3] = Default::default();
        for &x in &self.vertices {
            let y = vec3::sub(pose_apply(start, scale, x), self.centre);
            for (column, value) in columns.iter_mut().zip(y) {
                column.push(value);
            }
        }
        let fit = Fit {
            columns,
            search: self,
            inverse_norm: 1.0 / self.target.self_term(),
        };
        let mut objective = TapeObjective::new(fit);
        let options = MinimizerOptions {
            stop: StopCriteria {
                gtol: 1e-9,
                ftol: 1e-13,
                max_iterations: iterations,
                max_evaluations: 4 * iterations + 10,
            },
            ..MinimizerOptions::default()
        };
        let solver = Lbfgs::new(options).expect("the options are in range");
        let x0 = vec![0.0; objective.dim()];
        let report = solver.minimize(&mut objective, &x0, &mut NoObserver);
        let p = &report.x;
        let turn = exp_rotation([p[0], p[1], p[2]]);
        let s = if self.similarity { p[6].exp() } else { 1.0 };
        // y = s R_ω (s₀ R₀ x + t₀ − c_T) + c_T + ρ u.
        let rotation = mat_mul(&turn, &start.rotation);
        let shifted = vec3::sub(start.translation, self.centre);
        let translation = vec3::add(
            vec3::add(turn.map(|row| s * vec3::dot(row, shifted)), self.centre),
            vec3::scale([p[3], p[4], p[5]], self.radius),
        );
        (
            report.value,
            RigidMotion {
                rotation,
                translation,
            },
            s * scale,
        )
    }
}

/// `D(y(p), T) / ⟨T,T⟩` over the pose parameters `p = (ω, u[, ln s])`, with
/// `y(p) = s exp([ω]×) X₀ + c_T + ρ u` for the start's vertices `X₀` (relative to `c_T`).
struct Fit<'a> {
    columns: [Vec<f64>; 3],
    search: &'a Search,
    inverse_norm: f64,
}

impl Function for Fit<'_> {
    fn dim(&self) -> usize {
        if self.search.similarity { 7 } else { 6 }
    }

    fn eval<'t, T: Scalar>(&self, x: Var<'t, T>) -> Var<'t, T> {
        let tape = x.tape();
        let n = self.columns[0].len();
        let turn = exp_rotation([0, 1, 2].map(|i| x.rows(i, 1)));
        let scale = self.search.similarity.then(|| x.rows(6, 1).exp());
        // Row j of Rᵀ (column j of R, 1 × 3), times the column X₀[:, j] (n × 1): n × 3.
        let mut y = None;
        for (j, column) in self.columns.iter().enumerate() {
            let mut r_col = concat_cols(&[turn[0][j], turn[1][j], turn[2][j]]);
            if let Some(s) = scale {
                r_col = r_col * s;
            }
            let term = tape.constant_f64(n, 1, column) * r_col;
            y = Some(y.map_or(term, |acc| acc + term));
        }
        let shift = (0..3)
            .map(|i| x.rows(3 + i, 1) * self.search.radius + self.search.centre[i])
            .collect::<Vec<_>>();
        let y = y.expect("three columns") + concat_cols(&shift);
        varifold_distance_from_positions(y, &self.search.faces, &self.search.target)
            * self.inverse_norm
    }
}

/// Degree of the Taylor polynomials in `θ²` of [`exp_rotation`]'s coefficients.
const SERIES_DEGREE: i32 = 15;

/// `exp([ω]×) = I + a [ω]× + b [ω]×²` (Rodrigues), with `a = sin θ / θ` and
/// `b = (1 − cos θ) / θ²` (`θ = |ω|`, radians) as their Taylor polynomials in `θ²` up to degree
/// 15: smooth at `θ = 0`, where the closed forms are 0/0 on the tape, and within 1e-10 of them
/// for `θ ≤ 2π`. `[ω]×² = ω ωᵀ − θ² I`. Generic so that it runs on tape nodes and on `f64`.
fn exp_rotation<S>(w: [S; 3]) -> [[S; 3]; 3]
where
    S: Copy
        + std::ops::Add<Output = S>
        + std::ops::Mul<Output = S>
        + std::ops::Mul<f64, Output = S>
        + std::ops::Add<f64, Output = S>,
{
    let theta2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    // Horner in u = θ², coefficients (−1)^k / (2k + 1)! and (−1)^k / (2k + 2)!.
    let series = |offset: i32| {
        let coefficient = |k: i32| {
            let factorial: f64 = (1..=2 * k + offset).map(f64::from).product();
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            sign / factorial
        };
        let mut p = theta2 * coefficient(SERIES_DEGREE) + coefficient(SERIES_DEGREE - 1);
        for k in (0..SERIES_DEGREE - 1).rev() {
            p = p * theta2 + coefficient(k);
        }
        p
    };
    let (a, b) = (series(1), series(2));
    // cos θ = 1 − b θ².
    let cos = b * theta2 * -1.0 + 1.0;
    let cross = |i: usize, j: usize| match (i, j) {
        (0, 1) => Some(w[2] * -1.0),
        (0, 2) => Some(w[1]),
        (1, 0) => Some(w[2]),
        (1, 2) => Some(w[0] * -1.0),
        (2, 0) => Some(w[1] * -1.0),
        (2, 1) => Some(w[0]),
        _ => None,
    };
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let outer = b * w[i] * w[j];
            let diagonal = if i == j { outer + cos } else { outer };
            cross(i, j).map_or(diagonal, |k| diagonal + a * k)
        })
    })
}

/// `A B` of row-major 3 × 3 matrices.
fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}
