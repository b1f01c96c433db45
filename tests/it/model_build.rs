//! Building a model from generated shapes (`elastica::model::build`): the template, the
//! A-orthonormal pose and shape bases, the chosen dimensions, held-out shapes, labels, errors,
//! and (when the shared data is present) a small Anny build.

use std::path::{Path, PathBuf};

use elastica::Error;
use elastica::mesh::write_mesh;
use elastica::model::basis::{lumped_vertex_areas, orthonormality_defect};
use elastica::model::build::{BuildConfig, TrainingSet, build};

use crate::model_fixtures::{base, deformed, pose, subject, training_set, write_anny_like};

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn template_is_the_subject_mean_of_the_t_pose_and_the_basis_is_a_orthonormal() {
    let set = training_set(4, 3, 2, 14);
    let model = build(&set, &BuildConfig::default()).unwrap();
    let record = model.build.as_ref().unwrap();
    assert_eq!(record.template_pose.as_deref(), Some("p01"));
    assert_eq!(record.template_members, 4);
    let mean_shape = [0, 1, 2].map(|j| (0..4).map(|s| subject(s)[j]).sum::<f64>() / 4.0);
    let expected = deformed(&base(), pose(1), mean_shape);
    assert!(rms(&model.latent.mean, &expected) < 1e-14);
    assert_eq!(model.vertex_areas, lumped_vertex_areas(&model.template));
    let (worst, _, _) = orthonormality_defect(&model.latent.basis, &model.vertex_areas);
    assert!(worst < 1e-12, "|BᵀAB − I| = {worst}");
    // the data span three pose and three shape directions; 99.5 % needs at most that many
    assert!(model.n_pose >= 1 && model.n_pose <= 3, "{}", model.n_pose);
    assert!(
        model.n_shape >= 1 && model.n_shape <= 3,
        "{}",
        model.n_shape
    );
    assert!(record.pose.explained >= 0.995 && record.shape.explained >= 0.995);
    // 2 sequences × (14 − 10) increments + 4 subjects × 2 non-template poses
    assert_eq!(record.pose.samples, 2 * 4 + 4 * 2);
    assert_eq!(record.shape.samples, 12);
    assert_eq!(model.training.len(), 12 + 28);
    assert_eq!(model.training[0].code.len(), model.dim());
}

#[test]
fn held_out_subject_is_recovered_by_projection() {
    let set = training_set(5, 3, 2, 14);
    let config = BuildConfig {
        pose_dims: Some(3),
        shape_dims: Some(3),
        exclude_subjects: vec!["s03".into()],
        ..BuildConfig::default()
    };
    let model = build(&set, &config).unwrap();
    let record = model.build.as_ref().unwrap();
    assert!(record.pose.explained > 1.0 - 1e-9 && record.shape.explained > 1.0 - 1e-9);
    assert!(
        model
            .training
            .iter()
            .all(|t| t.subject.as_deref() != Some("s03"))
    );
    assert_eq!((model.n_pose, model.n_shape), (3, 3));
    // s03 in pose p02 (and in a new pose) was never seen; it lies in f̄ + span B
    for amplitudes in [pose(2), [0.1, -0.2, 0.05]] {
        let q = deformed(&base(), amplitudes, subject(3));
        let code = model.project(&q).unwrap();
        let least_squares = model.latent.project(&q).unwrap();
        for (a, b) in code.iter().zip(&least_squares) {
            assert!((a - b).abs() < 1e-9, "{code:?} vs {least_squares:?}");
        }
        let back = model.positions(&code);
        assert!(
            rms(&back, &q) < 1e-12,
            "reconstruction off by {}",
            rms(&back, &q)
        );
    }
}

#[test]
fn dimension_caps_and_overrides() {
    let set = training_set(4, 3, 2, 14);
    let capped = BuildConfig {
        max_pose_dims: 1,
        max_shape_dims: 1,
        ..BuildConfig::default()
    };
    let model = build(&set, &capped).unwrap();
    assert_eq!((model.n_pose, model.n_shape), (1, 1));
    let pose_only = BuildConfig {
        shape_dims: Some(0),
        pose_dims: Some(2),
        ..BuildConfig::default()
    };
    let model = build(&set, &pose_only).unwrap();
    assert_eq!((model.n_pose, model.n_shape), (2, 0));
    let bad = BuildConfig {
        variance: 1.5,
        ..BuildConfig::default()
    };
    assert!(matches!(build(&set, &bad), Err(Error::BadParameter { .. })));
    let unknown = BuildConfig {
        exclude_sequences: vec!["nope_s00".into()],
        ..BuildConfig::default()
    };
    let e = build(&set, &unknown).unwrap_err().to_string();
    assert!(e.contains("nope_s00"), "{e}");
    let no_pose = BuildConfig {
        template_pose: Some("p09".into()),
        ..BuildConfig::default()
    };
    assert!(
        build(&set, &no_pose)
            .unwrap_err()
            .to_string()
            .contains("p09")
    );
}

#[test]
fn loading_parses_anny_labels_and_excludes_sequences() {
    let dir = tempfile::tempdir().unwrap();
    let (grid, motions) = write_anny_like(dir.path(), 3, 3, 2, 12);
    let set = TrainingSet::load(&[grid], &motions).unwrap();
    assert_eq!(set.shapes.len(), 9);
    assert_eq!(set.shapes[4].subject.as_deref(), Some("s01"));
    assert_eq!(set.shapes[4].pose.as_deref(), Some("p01"));
    assert_eq!(set.sequences[1].name, "move1_s01");
    assert_eq!(set.sequences[1].subject.as_deref(), Some("s01"));
    assert_eq!(set.sequences[1].frames.len(), 12);
    let config = BuildConfig {
        exclude_sequences: vec!["move1_s01".into()],
        ..BuildConfig::default()
    };
    let model = build(&set, &config).unwrap();
    assert_eq!(model.training.len(), 9 + 12);
    let frame = &model.training[9 + 5];
    assert_eq!(frame.sequence.as_deref(), Some("move0_s00"));
    assert_eq!(frame.frame, Some(5));
    assert_eq!(frame.subject.as_deref(), Some("s00"));
    assert!(frame.file.ends_with("frame_005.ply"), "{}", frame.file);
}

#[test]
fn unlabelled_shapes_and_a_mismatched_topology() {
    let dir = tempfile::tempdir().unwrap();
    let b = base();
    let files: Vec<PathBuf> = (0..4)
        .map(|i| {
            let path = dir.path().join(format!("shape{i}.ply"));
            let q = deformed(&b, pose(i), subject(i));
            write_mesh(&path, &b.with_positions(&q)).unwrap();
            path
        })
        .collect();
    let set = TrainingSet::load(&files, &[]).unwrap();
    assert!(
        set.shapes
            .iter()
            .all(|s| s.subject.is_none() && s.pose.is_none())
    );
    let model = build(&set, &BuildConfig::default()).unwrap();
    let record = model.build.as_ref().unwrap();
    assert_eq!(
        (record.template_pose.clone(), record.template_members),
        (None, 4)
    );
    assert!(model.dim() >= 1);

    let odd = dir.path().join("odd.ply");
    write_mesh(&odd, &elastica::mesh::generators::icosphere(1, 1.0)).unwrap();
    let mut with_odd = files.clone();
    with_odd.push(odd.clone());
    match TrainingSet::load(&with_odd, &[]) {
        Err(Error::Model { path, message }) => {
            assert_eq!(path, odd);
            assert!(message.contains("vertices"), "{message}");
        }
        other => panic!("expected a model error, got {other:?}"),
    }
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = TrainingSet::load(&[], &[empty]).unwrap_err().to_string();
    assert!(e.contains("empty"), "{e}");
}

/// A few Anny subjects and poses and two sequences: the basis is A-orthonormal and the
/// training shapes are reproduced closely. Skipped without the shared data.
#[test]
fn small_anny_build() {
    let anny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/anny");
    if !anny.is_dir() {
        eprintln!("skipped: no Anny data at {}", anny.display());
        return;
    }
    let shapes: Vec<PathBuf> = (0..3)
        .flat_map(|s| (0..3).map(move |p| (s, p)))
        .map(|(s, p)| anny.join(format!("grid/s{s:02}_p{p:02}.ply")))
        .collect();
    let motions = vec![
        anny.join("motions/squat_s00"),
        anny.join("motions/walk_in_place_s03"),
    ];
    let set = TrainingSet::load(&shapes, &motions).unwrap();
    let model = build(&set, &BuildConfig::default()).unwrap();
    assert_eq!(model.n_vertices(), 1229);
    let (worst, _, _) = orthonormality_defect(&model.latent.basis, &model.vertex_areas);
    assert!(worst < 1e-10, "{worst}");
    let q = set.shapes[4].positions.clone();
    let back = model.positions(&model.project(&q).unwrap());
    assert!(
        rms(&back, &q) < 5e-3,
        "training shape off by {} m",
        rms(&back, &q)
    );
}
