//! TOML configuration: `Config::parse` then `validate` on any UTF-8 text (other bytes are what
//! `Config::from_file` rejects before parsing).
#![no_main]

use elastica::config::Config;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Config::parse(text) {
        Ok(config) => {
            if let Err(e) = config.validate() {
                assert!(!e.to_string().is_empty());
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
