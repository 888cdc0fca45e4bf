//! Criterion benches of culling: whole frames of the scenes where it matters, with
//! `Culling` on and off side by side (`offscreen`: cluster culling; `overdraw-front` and
//! `overdraw-back`: the coarse depth test), and the stress scene it must not slow down.
//!
//! `cargo bench --bench culling`; threads: `MACHBAND_THREADS` (default 2, the targets'
//! setting). For ratios from one interleaved run use `machband bench --ablate SCENE...`.

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use machband::Scene;
use machband::scene::Shading;
use machband::{Culling, Dest, Prepared, Renderer, Rgba8Image};

const CASES: &[(&str, Shading)] = &[
    ("offscreen", Shading::Gouraud),
    ("overdraw-front", Shading::Phong),
    ("overdraw-back", Shading::Phong),
    ("stress", Shading::Gouraud),
];

fn threads() -> usize {
    std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(2)
}

fn culling(c: &mut Criterion) {
    let mut renderer = Renderer::new(threads()).expect("thread pool");
    let mut g = c.benchmark_group("culling");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    for &(name, mode) in CASES {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/scenes/bench")
            .join(format!("{name}.toml"));
        let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        scene.render.shading = mode;
        let mut prepared = Prepared::new(scene.clone()).expect("prepare");
        let mut image = Rgba8Image::default();
        for (label, setting) in [
            ("on", Culling::default()),
            (
                "off",
                Culling {
                    clusters: false,
                    coarse_depth: false,
                },
            ),
        ] {
            prepared.set_culling(setting);
            g.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| {
                    renderer
                        .render(&prepared, Dest::image(&mut image))
                        .expect("frame")
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, culling);
criterion_main!(benches);
