//! The cost of a camera orbit on a prepared scene against the plain frame: the stress
//! scene (`assets/scenes/bench/stress.toml`) rendered as `machband bench` renders it
//! (`frame`: one prepared scene, the same camera every frame) and with the camera moved
//! before every frame (`orbit`: [`Prepared::set_camera`], then the frame). The target: an
//! orbit frame within 1.1x of the plain frame.
//!
//! `cargo bench --bench orbit` (under a minute on 2 cores). Threads: `MACHBAND_THREADS`
//! (default 0 = all cores).

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use machband::{Prepared, Renderer, Scene, Target};

fn bench(c: &mut Criterion) {
    let threads = std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench/stress.toml");
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut renderer = Renderer::new(threads).expect("thread pool");
    let mut prepared = Prepared::new(&scene).expect("prepare");
    let mut px = vec![[0u8; 4]; (scene.output.width * scene.output.height) as usize];
    let enc = scene.output.encoding;
    let mut g = c.benchmark_group("orbit");
    g.sample_size(20);
    g.bench_function("frame/stress", |b| {
        b.iter(|| {
            renderer
                .render_prepared(&prepared, Target::Rgba8(&mut px, enc), None)
                .expect("frame")
        })
    });
    let base = scene.camera;
    let d = base.eye - base.target;
    let radius = (d.x * d.x + d.z * d.z).sqrt();
    let mut angle = 0.0f64;
    g.bench_function("orbit/stress", |b| {
        b.iter(|| {
            angle += 0.05;
            let mut cam = base;
            cam.eye = base.target + DVec3::new(radius * angle.sin(), d.y, radius * angle.cos());
            prepared.set_camera(cam).expect("camera");
            renderer
                .render_prepared(&prepared, Target::Rgba8(&mut px, enc), None)
                .expect("frame")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
