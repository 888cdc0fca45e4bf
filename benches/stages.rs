//! Criterion benches of the fast pipeline: one group per stage (`vertex`, `setup_bin`,
//! `raster_shade`) and the whole `frame`, on the standard bench scenes
//! (`assets/scenes/bench/`), in flat, Gouraud and Phong shading.
//!
//! Each stage is timed inside real frames: `iter_custom` renders frames with
//! `Renderer::render` and adds up the renderer's own wall time for that stage
//! (`Renderer::times`), so what is measured is exactly what `machband bench` reports, with
//! no copy of the pipeline here.
//!
//! The `ablate` group times whole Phong frames under each ablation variant (the scene's
//! plan against the general kernel, see `machband bench --ablate`).
//!
//! `cargo bench --bench stages` (about two minutes on 2 cores); filter with
//! `-- vertex/` or `-- frame/sphere`. Threads: `MACHBAND_THREADS` (default 0 = all cores).

use std::path::Path;
use std::time::Duration;

use criterion::{
    BenchmarkGroup, Criterion, criterion_group, criterion_main, measurement::WallTime,
};
use machband::Scene;
use machband::scene::Shading;
use machband::{Dest, Prepared, Renderer, Rgba8Image, StageTimes};

const CASES: &[(&str, &[Shading])] = &[
    ("sphere", &[Shading::Flat, Shading::Gouraud, Shading::Phong]),
    ("bunny", &[Shading::Flat, Shading::Gouraud, Shading::Phong]),
    ("stress", &[Shading::Gouraud]),
];

fn threads() -> usize {
    std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0)
}

fn scene(name: &str, mode: Shading) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes/bench")
        .join(format!("{name}.toml"));
    let mut s = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    s.render.shading = mode;
    s
}

/// Benches one stage (`pick` chooses it from the renderer's stage times; `None`: the whole
/// frame's wall time) for every case.
fn group(c: &mut Criterion, title: &str, pick: Option<fn(&StageTimes) -> Duration>) {
    let mut renderer = Renderer::new(threads()).expect("thread pool");
    let mut g: BenchmarkGroup<WallTime> = c.benchmark_group(title);
    for &(name, modes) in CASES {
        for &mode in modes {
            let scene = scene(name, mode);
            let prepared = Prepared::new(scene.clone()).expect("prepare");
            let mut image = Rgba8Image::default();
            if name == "stress" {
                g.sample_size(10).measurement_time(Duration::from_secs(4));
            } else {
                g.sample_size(20)
                    .measurement_time(Duration::from_millis(1500));
            }
            g.warm_up_time(Duration::from_millis(300));
            let id = format!("{name}/{}", mode.name());
            g.bench_function(id, |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let t = std::time::Instant::now();
                        renderer
                            .render(&prepared, Dest::image(&mut image))
                            .expect("frame");
                        total += match pick {
                            Some(pick) => pick(&renderer.times),
                            None => t.elapsed(),
                        };
                    }
                    total
                })
            });
        }
    }
    g.finish();
}

fn stages(c: &mut Criterion) {
    group(c, "vertex", Some(|t| t.vertex));
    group(c, "setup_bin", Some(|t| t.setup_bin));
    group(c, "raster_shade", Some(|t| t.raster_shade));
    group(c, "frame", None);
    ablation(c);
}

/// Whole Phong frames of each bench scene under each `machband bench --ablate` variant
/// (the scene's plan, the general kernel, ...), side by side: `ablate/SCENE/VARIANT`.
fn ablation(c: &mut Criterion) {
    let mut renderer = Renderer::new(threads()).expect("thread pool");
    let mut g: BenchmarkGroup<WallTime> = c.benchmark_group("ablate");
    for name in ["directional-diffuse", "sphere", "bunny"] {
        let scene = scene(name, Shading::Phong);
        let mut prepared = Prepared::new(scene.clone()).expect("prepare");
        let base = prepared.plan().clone();
        let mut image = Rgba8Image::default();
        g.sample_size(20)
            .measurement_time(Duration::from_millis(1500))
            .warm_up_time(Duration::from_millis(300));
        for v in machband::internals::ablation_variants() {
            *prepared.plan_mut() = base.clone();
            (v.apply)(prepared.plan_mut());
            g.bench_function(format!("{name}/{}", v.name.replace(' ', "-")), |b| {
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

criterion_group!(benches, stages);
criterion_main!(benches);
