//! Retrieval manifest CSV: `Manifest::parse`, then `labels` of every column and of a missing
//! one, on any UTF-8 text (other bytes are what `Manifest::read` rejects before parsing).
#![no_main]

use std::path::Path;

use elastica::retrieval::manifest::Manifest;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Manifest::parse(text, Path::new("data/fuzz.csv")) {
        Ok(manifest) => {
            for column in manifest
                .columns
                .iter()
                .chain([&"no such column".to_string()])
            {
                match manifest.labels(column) {
                    Ok(labels) => assert_eq!(labels.len(), manifest.rows.len()),
                    Err(e) => assert!(!e.to_string().is_empty()),
                }
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
