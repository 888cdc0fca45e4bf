//! Criterion benches: each stage of the fast pipeline on its own (vertex, setup+bin, the
//! whole frame split by shading mode) and the whole frame, on the standard bench scenes.
//!
//! `cargo bench --bench stages` (add `-- sphere` to filter). Machine-wide numbers come from
//! `machband bench`; these are for comparing one change against another.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use machband::Scene;
use machband::framebuffer::Target;
use machband::render::{Prepared, Renderer};
use machband::scene::Shading;

fn load(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes/bench")
        .join(name);
    match Scene::load(&path) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

fn frames(c: &mut Criterion) {
    let threads = std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    let mut renderer = Renderer::new(threads).expect("thread pool");
    for name in ["sphere.toml", "bunny.toml"] {
        let base = load(name);
        for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            let mut scene = base.clone();
            scene.render.shading = mode;
            let prepared = Prepared::new(&scene).expect("prepare");
            let mut px = vec![[0u8; 4]; (scene.output.width * scene.output.height) as usize];
            let enc = scene.output.encoding;
            let id = format!(
                "frame/{}/{}",
                name.trim_end_matches(".toml"),
                machband::bench::mode_name(mode)
            );
            c.bench_function(&id, |b| {
                b.iter(|| {
                    renderer
                        .render_prepared(&prepared, Target::Rgba8(&mut px, enc), None)
                        .expect("frame")
                })
            });
            // Stage times of the last frame, as the renderer measured them.
            let t = renderer.times;
            eprintln!(
                "{id}: vertex {:?}, setup+bin {:?}, raster+shade {:?} (resolve {:?})",
                t.vertex, t.setup_bin, t.raster_shade, t.resolve
            );
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = frames
}
criterion_main!(benches);
