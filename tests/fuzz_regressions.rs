//! Every input a fuzz target found something with (`tests/fuzz/regressions/<target>/`),
//! replayed in the ordinary test run through the target's own decoding, so a committed
//! crash input fails CI if its bug comes back (each also has a named regression test in
//! `tests/stability.rs`). A target that found nothing has its seeds committed, so that
//! every target's replay runs.

use std::path::{Path, PathBuf};

use machband::Renderer;

#[path = "fuzz/hand_built_scene.rs"]
mod hand_built_scene;
#[path = "fuzz/mesh_files.rs"]
mod mesh_files;
#[path = "fuzz/small_scene.rs"]
mod small_scene;

fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz/regressions")
        .join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    v.sort();
    v
}

#[test]
fn render_small_crash_inputs_render_finite_at_1_and_2_threads() {
    let files = inputs("render_small");
    assert!(!files.is_empty(), "no committed render_small inputs");
    let dir = std::env::temp_dir().join(format!("machband-fuzz-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let mut failures = Vec::new();
    for threads in [1, 2] {
        let mut renderer = Renderer::new(threads).expect("renderer");
        for f in &files {
            let data = std::fs::read(f).expect("crash input");
            if let Err(e) = small_scene::render_and_check(&mut renderer, &data, &dir) {
                failures.push(format!("{} ({threads} threads): {e}", f.display()));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "{} of {} replays failed:\n{}",
        failures.len(),
        2 * files.len(),
        failures.join("\n")
    );
}

#[test]
fn hand_built_inputs_are_an_error_or_an_image_without_nan_at_1_and_2_threads() {
    let files = inputs("hand_built");
    assert!(!files.is_empty(), "no committed hand_built inputs");
    let mut failures = Vec::new();
    for threads in [1, 2] {
        let mut renderer = Renderer::new(threads).expect("renderer");
        for f in &files {
            let data = std::fs::read(f).expect("input");
            if let Err(e) = hand_built_scene::render_and_check(&mut renderer, &data) {
                failures.push(format!("{} ({threads} threads): {e}", f.display()));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Replays `target`'s inputs through `load` in a scratch folder of their own.
fn replay_loader(target: &str, load: fn(&[u8], &Path) -> Result<(), String>) {
    let files = inputs(target);
    assert!(!files.is_empty(), "no committed {target} inputs");
    let dir = std::env::temp_dir().join(format!("machband-fuzz-{target}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let failures: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let data = std::fs::read(f).expect("input");
            load(&data, &dir)
                .err()
                .map(|e| format!("{}: {e}", f.display()))
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn gltf_loader_inputs_load_or_give_an_error_naming_the_file() {
    replay_loader("gltf_loader", mesh_files::load_gltf);
}

#[test]
fn mtl_loader_inputs_load_or_give_an_error_naming_the_file() {
    replay_loader("mtl_loader", mesh_files::load_obj_mtl);
}
