//! OBJ: `elastica::mesh::io::obj::from_bytes` on any bytes.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = elastica::mesh::io::obj::from_bytes(data, Path::new("fuzz.obj")) {
        assert!(!e.to_string().is_empty());
    }
});
