//! Rendering the same scene again allocates nothing: a counting global allocator watches
//! frames after the warm-up frame, at 1 and 2 threads, in every shading mode and with
//! multisampling.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use machband::Scene;
use machband::framebuffer::Target;
use machband::render::{Prepared, Renderer};
use machband::scene::Shading;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn frames_allocate(scene: &Scene, threads: usize) -> usize {
    let prepared = Prepared::new(scene).expect("prepare");
    let mut renderer = Renderer::new(threads).expect("pool");
    let n = (scene.output.width * scene.output.height) as usize;
    let mut px = vec![[0u8; 4]; n];
    let enc = scene.output.encoding;
    for _ in 0..2 {
        renderer
            .render_prepared(&prepared, Target::Rgba8(&mut px, enc), None)
            .expect("warm-up");
    }
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..5 {
        renderer
            .render_prepared(&prepared, Target::Rgba8(&mut px, enc), None)
            .expect("frame");
    }
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCATIONS.load(Ordering::SeqCst)
}

#[test]
fn frames_after_warm_up_allocate_nothing() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let mut failures = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for samples in [1, 4] {
            for threads in [1, 2] {
                let mut s = base.clone();
                s.render.shading = shading;
                s.output.samples = samples;
                let n = frames_allocate(&s, threads);
                if n != 0 {
                    failures.push(format!("{shading:?}, {samples} samples, {threads} threads: {n} allocations in 5 frames"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "frames allocated:\n{}",
        failures.join("\n")
    );
}
