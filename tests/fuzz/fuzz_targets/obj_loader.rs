//! Fuzz target: arbitrary bytes as an OBJ file, loaded through a scene that names it (in
//! each normal rule); takes any input, gives a crash only when loading panics or aborts
//! instead of returning an error.
#![no_main]

use std::path::PathBuf;

use libfuzzer_sys::fuzz_target;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("machband-fuzz-obj-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    d
}

fuzz_target!(|data: &[u8]| {
    let d = dir();
    if std::fs::write(d.join("m.obj"), data).is_err() {
        return;
    }
    for rule in ["auto", "average", "face"] {
        let text = format!(
            "format = 1\n[output]\nwidth = 8\nheight = 8\n[[mesh]]\nobj = \"m.obj\"\nnormals = \"{rule}\"\n"
        );
        let _ = machband::Scene::from_str(&text, &d.join("fuzz.toml"), &d);
    }
});
