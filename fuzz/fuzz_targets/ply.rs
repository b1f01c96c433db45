//! PLY: `elastica::mesh::io::ply::from_bytes` on any bytes (ASCII and binary bodies).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = elastica::mesh::io::ply::from_bytes(data, Path::new("fuzz.ply")) {
        assert!(!e.to_string().is_empty());
    }
});
