//! Pre-alignment of the shared Anny scans: for every `scans/scan_NN.ply` of
//! `../shared/data/anny` (seen from the repository root), aligns its source grid mesh
//! (`meta.json`'s `source_grid_file`) to the scan with [`prealign_candidates`] and compares
//! every candidate found with the recorded motion (`x_scan = R x_source + t`, identity when none
//! is recorded): the rotation error (degrees), the translation error and the largest vertex
//! displacement between the two motions (millimetres), the distances before and after, and the
//! wall time of the search.
//!
//! `cargo run --release --example prealign_scans [similarity] [candidates=N] [tolerance=X] [coarse=X]
//! [SOURCE:NN ...]`
//!
//! The last row of each scan, `truth`, is the refinement alone started from the recorded motion:
//! the distance a perfect start would reach, to compare with the candidates'.
//!
//! `candidates=N` asks for up to N candidates (default 3); `tolerance=X` sets
//! [`PrealignOptions::axis_tolerance`], `coarse=X` [`PrealignOptions::coarse_sigma`]. `SOURCE:NN` pairs (e.g.
//! `s03_p01:03`) align `grid/SOURCE.ply` to `scans/scan_NN.ply` instead, a body in another pose
//! than the scan's: the grid poses of a subject share one frame, so the recorded rotation is
//! still the truth for the rotation (the translation differs with the pose).

use std::path::Path;

use elastica::mesh::align::RigidMotion;
use elastica::mesh::read_mesh;
use elastica::mesh::vec3;
use elastica::problem::prealign::{
    PrealignOptions, prealign_candidates, prealign_from, rotation_angle_between,
};
use serde_json::Value;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/anny");
    let Ok(text) = std::fs::read_to_string(root.join("meta.json")) else {
        eprintln!("no Anny data at {}", root.display());
        return;
    };
    let mut options = PrealignOptions::default();
    let mut pairs = Vec::new();
    for arg in std::env::args().skip(1) {
        if arg == "similarity" {
            options.similarity = true;
        } else if let Some(n) = arg.strip_prefix("candidates=") {
            options.candidates = n.parse().expect("candidates=N takes a count");
        } else if let Some(x) = arg.strip_prefix("coarse=") {
            options.coarse_sigma = x.parse().expect("coarse=X takes a number");
        } else if let Some(x) = arg.strip_prefix("tolerance=") {
            options.axis_tolerance = x.parse().expect("tolerance=X takes a number");
        } else {
            let (source, scan) = arg.split_once(':').expect("a pair is SOURCE:NN");
            pairs.push((
                format!("grid/{source}.ply"),
                format!("scans/scan_{scan}.ply"),
            ));
        }
    }
    let meta: Value = serde_json::from_str(&text).expect("meta.json is JSON");
    let files = meta["files"].as_object().expect("meta.json has files");
    if pairs.is_empty() {
        pairs = files
            .iter()
            .filter(|(k, _)| k.starts_with("scans/"))
            .map(|(k, entry)| {
                let source = entry["source_grid_file"]
                    .as_str()
                    .expect("source_grid_file");
                (source.to_string(), k.clone())
            })
            .collect();
    }
    println!(
        "scan     source        moved  starts  rank  rot_err_deg  t_err_mm  max_disp_mm  scale     D_before    D_after  seconds"
    );
    for (source_name, name) in &pairs {
        let entry = &files[name.as_str()];
        let source = read_mesh(root.join(source_name)).expect("source reads");
        let scan = read_mesh(root.join(name)).expect("scan reads");
        let truth = recorded_motion(&entry["rigid_motion"]);
        let mut found = prealign_candidates(&source, &scan, &options).expect("prealign succeeds");
        // The last row ("truth"): the refinement alone, started from the recorded motion.
        found.push(prealign_from(&source, &scan, &truth, &options).expect("refinement succeeds"));
        for (rank, pose) in found.iter().enumerate() {
            let rank = if rank + 1 == found.len() {
                "truth".to_string()
            } else {
                rank.to_string()
            };
            let angle = rotation_angle_between(&pose.motion.rotation, &truth.rotation);
            let t_err = vec3::distance(pose.motion.translation, truth.translation);
            let max_disp = source
                .vertices
                .iter()
                .map(|&x| vec3::distance(pose.apply(x), truth.apply(x)))
                .fold(0.0, f64::max);
            println!(
                "{:<8} {:<13} {:<6} {:>6}  {rank:>4}  {:>11.4}  {:>8.3}  {:>11.3}  {:.4}  {:>10.4e} {:>10.4e}  {:>6.2}",
                name.trim_start_matches("scans/").trim_end_matches(".ply"),
                source_name
                    .trim_start_matches("grid/")
                    .trim_end_matches(".ply"),
                if entry["rigid_motion"].is_null() {
                    "no"
                } else {
                    "yes"
                },
                pose.starts,
                angle.to_degrees(),
                1e3 * t_err,
                1e3 * max_disp,
                pose.scale,
                pose.distance_before,
                pose.distance_after,
                pose.seconds
            );
        }
    }
}

/// The recorded `x_scan = R x_source + t`, or the identity for `null`.
fn recorded_motion(value: &Value) -> RigidMotion {
    if value.is_null() {
        return RigidMotion::identity();
    }
    let number = |v: &Value| v.as_f64().expect("a number");
    let rows = value["R"].as_array().expect("R");
    let t = value["t"].as_array().expect("t");
    RigidMotion {
        rotation: std::array::from_fn(|i| {
            let row = rows[i].as_array().expect("a row of R");
            std::array::from_fn(|j| number(&row[j]))
        }),
        translation: std::array::from_fn(|i| number(&t[i])),
    }
}
