//! Criterion bench of the fixed cost of a frame: a background-dominated 1080p frame
//! (`sphere`, flat, RGBA8) against the floor of writing its bytes, measured here on this
//! machine with a streaming-store loop (non-temporal 16-byte stores, what a frame too big
//! for the caches costs at one core's store bandwidth) and with a plain `fill`.
//!
//! `cargo bench --bench floor`; criterion prints each time, and the frame's target is
//! within 2x of `floor/stream`. Threads of the frame: `MACHBAND_THREADS` (default 2, the
//! targets' setting; the floor is one core).

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use machband::scene::Shading;
use machband::{Dest, PixelLayout, Prepared, Renderer, Scene};

fn threads() -> usize {
    std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(2)
}

/// Writes `value` over `px` with non-temporal stores where the CPU has them (every x86-64
/// has SSE2), else a plain fill.
fn stream_fill(px: &mut [[u8; 4]], value: [u8; 4]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128i, _mm_set1_epi32, _mm_sfence, _mm_stream_si128};
        let (head, body, tail) = {
            // SAFETY: [u8; 4] x 4 and __m128i have the same size; align_to_mut only hands
            // out the aligned middle as __m128i, the rest stays bytes.
            unsafe { px.align_to_mut::<__m128i>() }
        };
        head.fill(value);
        tail.fill(value);
        // SAFETY: SSE2 is part of x86-64; each store goes to an aligned __m128i of `body`,
        // and the fence orders the streaming stores before the function returns.
        unsafe {
            let v = _mm_set1_epi32(i32::from_ne_bytes(value));
            for slot in body.iter_mut() {
                _mm_stream_si128(slot, v);
            }
            _mm_sfence();
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    px.fill(value);
}

fn floor(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench/sphere.toml");
    let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    scene.render.shading = Shading::Flat;
    let n = (scene.output.width * scene.output.height) as usize;
    let mut px = vec![[0u8; 4]; n];
    let mut g = c.benchmark_group("floor");
    g.sample_size(30)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    g.bench_function("stream", |b| {
        b.iter(|| stream_fill(&mut px, [13, 13, 20, 255]))
    });
    g.bench_function("fill", |b| b.iter(|| px.fill([13, 13, 20, 255])));
    let (enc, layout) = (
        scene.output.encoding,
        PixelLayout::packed(scene.output.width, scene.output.height, 4),
    );
    let prepared = Prepared::new(scene).expect("prepare");
    for t in [1, threads()] {
        let mut renderer = Renderer::new(t).expect("thread pool");
        g.bench_function(format!("sphere-flat-{t}t"), |b| {
            b.iter(|| {
                renderer
                    .render(&prepared, Dest::rgba8(px.as_flattened_mut(), layout, enc))
                    .expect("frame")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, floor);
criterion_main!(benches);
