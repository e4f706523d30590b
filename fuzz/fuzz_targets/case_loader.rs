//! Any bytes as a case file: parsing, every check, and (for a small valid case) the
//! `isph check` summary, which builds the particles, must neither panic nor hang.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(loaded) = isph_cli::case::parse(text, Path::new("fuzz.toml"), "fuzz") {
        let e = isph_cli::check::estimate(&loaded.case);
        if e.fluid + e.boundary < 2e4 {
            let _ = isph_cli::check::summary(&loaded);
        }
    }
});
