//! `.npy`: `elastica::npy::from_bytes` (what `read_f8` reads) on any bytes.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match elastica::npy::from_bytes(data, Path::new("fuzz.npy")) {
        Ok((shape, values)) => {
            assert_eq!(shape.iter().product::<usize>(), values.len());
            assert!(values.iter().all(|v| v.is_finite()));
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
