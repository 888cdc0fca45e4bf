//! Fuzz target: arbitrary bytes as scene text through `parse_scene`; takes any input,
//! gives nothing but a crash (panic, abort, hang) when the parser fails to return an error.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        // OBJ paths resolve into an empty folder: a missing file is an error, not a read.
        let _ = machband::internals::parse::parse_scene(
            text,
            Path::new("fuzz.toml"),
            Path::new("/nonexistent-machband-fuzz"),
        );
    }
});
