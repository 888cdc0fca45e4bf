//! Fuzz target: bytes as a glTF file, `.glb` and `.gltf` JSON with a `.bin` buffer
//! (`mesh_files.rs`, shared with `tests/fuzz_regressions.rs`), loaded through a scene
//! file's `[[mesh]] gltf` under each normal rule; takes any input, gives a crash when
//! loading panics or aborts, or returns an error that does not name the file.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../mesh_files.rs"]
#[allow(dead_code)] // each target uses one of its two loaders
mod mesh_files;

fuzz_target!(|data: &[u8]| {
    let d = std::env::temp_dir().join(format!("machband-fuzz-gltf-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    if let Err(e) = mesh_files::load_gltf(data, &d) {
        panic!("{e}");
    }
});
