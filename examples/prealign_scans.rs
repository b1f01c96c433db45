//! Pre-alignment of the shared Anny scans: for every `scans/scan_NN.ply` of
//! `../shared/data/anny` (seen from the repository root), aligns its source grid mesh
//! (`meta.json`'s `source_grid_file`) to the scan with [`prealign`] and compares the found
//! motion with the recorded one (`x_scan = R x_source + t`, identity when none is recorded):
//! the rotation error (degrees), the translation error and the largest vertex displacement
//! between the two motions (millimetres), the distances before and after, and the wall time.
//!
//! `cargo run --release --example prealign_scans [similarity]`

use std::path::Path;

use elastica::mesh::align::RigidMotion;
use elastica::mesh::read_mesh;
use elastica::mesh::vec3;
use elastica::problem::prealign::{PrealignOptions, prealign};
use serde_json::Value;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/anny");
    let Ok(text) = std::fs::read_to_string(root.join("meta.json")) else {
        eprintln!("no Anny data at {}", root.display());
        return;
    };
    let similarity = std::env::args().nth(1).as_deref() == Some("similarity");
    let meta: Value = serde_json::from_str(&text).expect("meta.json is JSON");
    let files = meta["files"].as_object().expect("meta.json has files");
    let options = PrealignOptions {
        similarity,
        ..PrealignOptions::default()
    };
    println!(
        "scan     source        moved  starts  rot_err_deg  t_err_mm  max_disp_mm  scale     D_before    D_after  seconds"
    );
    for (name, entry) in files.iter().filter(|(k, _)| k.starts_with("scans/")) {
        let source_name = entry["source_grid_file"]
            .as_str()
            .expect("source_grid_file");
        let source = read_mesh(root.join(source_name)).expect("source reads");
        let scan = read_mesh(root.join(name)).expect("scan reads");
        let truth = recorded_motion(&entry["rigid_motion"]);
        let found = prealign(&source, &scan, &options).expect("prealign succeeds");
        let relative = mul_transpose(&found.motion.rotation, &truth.rotation);
        let trace = relative[0][0] + relative[1][1] + relative[2][2];
        let angle = ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
        let t_err = vec3::distance(found.motion.translation, truth.translation);
        let max_disp = source
            .vertices
            .iter()
            .map(|&x| vec3::distance(found.apply(x), truth.apply(x)))
            .fold(0.0, f64::max);
        println!(
            "{:<8} {:<13} {:<6} {:>6}  {:>11.4}  {:>8.3}  {:>11.3}  {:.4}  {:>10.4e} {:>10.4e}  {:>6.2}",
            name.trim_start_matches("scans/").trim_end_matches(".ply"),
            source_name.trim_start_matches("grid/"),
            if entry["rigid_motion"].is_null() {
                "no"
            } else {
                "yes"
            },
            found.starts,
            angle,
            1e3 * t_err,
            1e3 * max_disp,
            found.scale,
            found.distance_before,
            found.distance_after,
            found.seconds
        );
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

/// `A Bᵀ` of row-major 3 × 3 matrices.
fn mul_transpose(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[j][k]).sum()))
}
