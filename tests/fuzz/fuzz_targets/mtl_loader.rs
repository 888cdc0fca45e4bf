//! Fuzz target: bytes as an OBJ file and its MTL library (`mesh_files.rs`, shared with
//! `tests/fuzz_regressions.rs`), loaded through a scene file's `[[mesh]] obj` with the
//! OBJ's materials and with a scene material, under each normal rule; takes any input,
//! gives a crash when loading panics or aborts, or returns an error that does not name
//! the OBJ or MTL file.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../mesh_files.rs"]
#[allow(dead_code)] // each target uses one of its two loaders
mod mesh_files;

fuzz_target!(|data: &[u8]| {
    let d = std::env::temp_dir().join(format!("machband-fuzz-mtl-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    if let Err(e) = mesh_files::load_obj_mtl(data, &d) {
        panic!("{e}");
    }
});
