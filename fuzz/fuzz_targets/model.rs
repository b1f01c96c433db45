//! Model folder: `Model::read` on a folder made from the input, split into `model.json`,
//! `template.ply`, `basis.npy` and `codes.npy` in that order, each but the last preceded by
//! its length (u32 little-endian, clamped to what is left); the last takes the rest. A file
//! whose length prefix is cut off is not written (a missing file). The integration test
//! `tests/it/fuzz_regressions.rs` splits its `model` inputs with the same function
//! (`fuzz/model_input.rs`).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use elastica::model::Model;
use elastica::model::io::{BASIS_NPY, CODES_NPY, MODEL_JSON, TEMPLATE_PLY};
use libfuzzer_sys::fuzz_target;

include!("../model_input.rs");

fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // In memory where there is a tmpfs: four file writes per input.
        let shm = std::path::Path::new("/dev/shm");
        let mut builder = tempfile::Builder::new();
        builder.prefix("elastica-fuzz-model");
        let dir = if shm.is_dir() {
            builder.tempdir_in(shm)
        } else {
            builder.tempdir()
        };
        dir.expect("a temporary folder").keep()
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    for (name, part) in [MODEL_JSON, TEMPLATE_PLY, BASIS_NPY, CODES_NPY]
        .into_iter()
        .zip(split_model_input(data))
    {
        let path = dir.join(name);
        match part {
            Some(bytes) => std::fs::write(&path, bytes).expect("writing a part"),
            None => {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    if let Err(e) = Model::read(dir) {
        assert!(!e.to_string().is_empty());
    }
});
