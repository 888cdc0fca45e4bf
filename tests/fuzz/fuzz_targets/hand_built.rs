//! Fuzz target: a scene built in code through the public API, decoded from the bytes
//! (`hand_built_scene.rs`, shared with `tests/fuzz_regressions.rs`), rendered by both
//! renderers; takes any input, gives a crash when either panics, disagrees with
//! `Scene::validate` on whether the scene is valid, or outputs NaN (or infinity with
//! clamping on).
#![no_main]

use std::sync::{Mutex, OnceLock};

use libfuzzer_sys::fuzz_target;
use machband::Renderer;

#[path = "../hand_built_scene.rs"]
mod hand_built_scene;

fuzz_target!(|data: &[u8]| {
    // One renderer (and thread pool) for the whole run, as in `render_small`.
    static RENDERER: OnceLock<Mutex<Renderer>> = OnceLock::new();
    let mut renderer = RENDERER
        .get_or_init(|| Mutex::new(Renderer::new(1).expect("pool")))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Err(e) = hand_built_scene::render_and_check(&mut renderer, data) {
        panic!("{e}");
    }
});
