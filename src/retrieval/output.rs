//! The files of a retrieval run: `distances.npy` (`n × n`, `f8`, C order), `labels.csv`
//! (`index,path,label`), `confusion.png`, `mds.png` (see [`crate::retrieval::pictures`]) and
//! `report.json`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::Error;
use crate::retrieval::DistanceMatrix;
use crate::retrieval::mds::classical_mds;
use crate::retrieval::pictures::{confusion_png, mds_png};
use crate::retrieval::scores::{Scores, classes};

/// Writes the distance matrix as a C-order `f8` `.npy` file of shape `n × n`.
pub fn write_distances_npy(path: &Path, distances: &DistanceMatrix) -> Result<(), Error> {
    let n = distances.n();
    crate::npy::write_f8(path, &[n, n], distances.values())
}

/// Writes every output file into `dir` (created): `paths` and `labels` one per item, `report`
/// as pretty JSON.
pub fn write_outputs(
    dir: &Path,
    paths: &[PathBuf],
    labels: &[String],
    distances: &DistanceMatrix,
    scores: &Scores,
    report: &impl Serialize,
) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_distances_npy(&dir.join("distances.npy"), distances)?;

    let quote = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    let mut csv = String::from("index,path,label\n");
    for (k, (path, label)) in paths.iter().zip(labels).enumerate() {
        csv.push_str(&format!(
            "{k},{},{}\n",
            quote(&path.display().to_string()),
            quote(label)
        ));
    }
    let labels_path = dir.join("labels.csv");
    std::fs::write(&labels_path, csv).map_err(|e| Error::io(&labels_path, e))?;

    confusion_png(scores, &dir.join("confusion.png"))?;
    let class = classes(labels).1;
    mds_png(
        &classical_mds(distances, 2),
        &class,
        scores,
        &dir.join("mds.png"),
    )?;

    let json_path = dir.join("report.json");
    let json = serde_json::to_string_pretty(report).map_err(|source| Error::Json {
        context: json_path.display().to_string(),
        source,
    })?;
    std::fs::write(&json_path, json).map_err(|e| Error::io(&json_path, e))
}
