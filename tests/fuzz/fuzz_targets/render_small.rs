//! Fuzz target: a small scene (16x16 or less, a few triangles) decoded from the bytes
//! (`small_scene.rs`, shared with `tests/fuzz_regressions.rs`), rendered by the fast
//! renderer; takes any input, gives a crash when rendering panics or an output value is
//! NaN (or infinite with clamping on).
#![no_main]

use std::sync::{Mutex, OnceLock};

use libfuzzer_sys::fuzz_target;
use machband::Renderer;

#[path = "../small_scene.rs"]
mod small_scene;

fuzz_target!(|data: &[u8]| {
    let d = std::env::temp_dir().join(format!("machband-fuzz-render-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    // One renderer (and thread pool) for the whole run: a pool per input is slow, and
    // rayon ends a dropped pool's threads asynchronously, which LeakSanitizer reports as
    // leaked thread handles.
    static RENDERER: OnceLock<Mutex<Renderer>> = OnceLock::new();
    let mut renderer = RENDERER
        .get_or_init(|| Mutex::new(Renderer::new(1).expect("pool")))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Err(e) = small_scene::render_and_check(&mut renderer, data, &d) {
        panic!("{e}");
    }
});
