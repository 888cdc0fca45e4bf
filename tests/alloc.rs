//! Rendering the same scene again allocates nothing: a counting global allocator watches
//! 20 frames after warm-up frames, at 1 and 2 threads, in every shading mode and with
//! multisampling, and with a progress callback set.
//!
//! The allocations that are not ours: rayon's queues. A frame hands one job to its pool;
//! the global injector allocates a new block (about 1.5 KiB) every 63 jobs, and a
//! worker's deque grows and shrinks its buffer (about 2 KiB) as work is split. So 20
//! frames may show at most 4 allocations of at most 4 KiB each; anything else (a buffer
//! regrown, a Vec per frame, anything the size of the scene or the image) fails.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use machband::Scene;
use machband::Target;
use machband::scene::Shading;
use machband::{Prepared, Region, Renderer};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static LARGEST: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            LARGEST.fetch_max(new_size, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Rows of tiles reported by the progress callback of [`frames_allocate`].
static ROWS_REPORTED: AtomicUsize = AtomicUsize::new(0);

/// (allocations, largest allocation in bytes) over 20 frames after 3 warm-up frames; with
/// `progress`, a progress callback (that allocates nothing itself) is set.
fn frames_allocate(scene: &Scene, threads: usize, progress: bool) -> (usize, usize) {
    let o = &scene.output;
    frames_allocate_region(scene, Region::full(o.width, o.height), threads, progress)
}

/// [`frames_allocate`] of `region` of the frame.
fn frames_allocate_region(
    scene: &Scene,
    region: Region,
    threads: usize,
    progress: bool,
) -> (usize, usize) {
    let prepared = Prepared::new(scene).expect("prepare");
    let mut renderer = Renderer::new(threads).expect("pool");
    if progress {
        renderer.set_progress(Some(Box::new(|p: machband::Progress| {
            ROWS_REPORTED.fetch_add(usize::from(p.done > 0), Ordering::Relaxed);
            std::ops::ControlFlow::Continue(())
        })));
    }
    let mut px = vec![[0u8; 4]; region.pixels()];
    let enc = scene.output.encoding;
    for _ in 0..3 {
        renderer
            .render_region(&prepared, region, Target::Rgba8(&mut px, enc), None)
            .expect("warm-up");
    }
    ALLOCATIONS.store(0, Ordering::SeqCst);
    LARGEST.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..20 {
        renderer
            .render_region(&prepared, region, Target::Rgba8(&mut px, enc), None)
            .expect("frame");
    }
    COUNTING.store(false, Ordering::SeqCst);
    (
        ALLOCATIONS.load(Ordering::SeqCst),
        LARGEST.load(Ordering::SeqCst),
    )
}

#[test]
fn frames_after_warm_up_allocate_nothing() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let mut failures = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for samples in [1, 4] {
            for (threads, progress) in [(1, false), (2, false), (2, true)] {
                let mut s = base.clone();
                s.render.shading = shading;
                s.output.samples = samples;
                let (n, largest) = frames_allocate(&s, threads, progress);
                if n > 4 || largest > 4096 {
                    failures.push(format!(
                        "{shading:?}, {samples} samples, {threads} threads, progress {progress}: {n} allocations in 20 frames, largest {largest} bytes (allowed: 4 of at most 4096 bytes, rayon's queues)"
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "frames allocated:\n{}",
        failures.join("\n")
    );
    assert!(
        ROWS_REPORTED.load(Ordering::Relaxed) > 0,
        "the progress callback was never called"
    );
}

#[test]
fn region_frames_after_warm_up_allocate_nothing() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let (w, h) = (base.output.width, base.output.height);
    let region = Region::new(w / 5, h / 3, w - 7, h - 1, w, h).expect("region");
    for samples in [1, 4] {
        let mut s = base.clone();
        s.output.samples = samples;
        let (n, largest) = frames_allocate_region(&s, region, 2, false);
        assert!(
            n <= 4 && largest <= 4096,
            "region {region}, {samples} samples: {n} allocations in 20 frames, largest {largest} bytes (allowed: 4 of at most 4096 bytes, rayon's queues)"
        );
    }
}
