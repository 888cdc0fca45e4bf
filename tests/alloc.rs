//! Rendering the same scene again allocates nothing: a counting global allocator watches
//! 20 frames after warm-up frames, at 1 and 2 threads, in every shading mode and with
//! multisampling, with a progress callback set, into a caller's strided BGRA8 and f32
//! buffers (whole frames and regions), and on a rayon pool the caller owns.
//!
//! The allocations that are not ours: rayon's queues. A frame hands one job to its pool;
//! the global injector allocates a new block (about 1.5 KiB) every 63 jobs, and a
//! worker's deque grows and shrinks its buffer (about 2 KiB) as work is split. So 20
//! frames may show at most 4 allocations of at most 4 KiB each; anything else (a buffer
//! regrown, a Vec per frame, anything the size of the scene or the image) fails.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use machband::Scene;
use machband::Target;
use machband::scene::Shading;
use machband::{ByteOrder, PixelLayout, Prepared, Region, Renderer};

/// Where the frames of [`frames_allocate`] go.
#[derive(Clone, Copy, Debug)]
enum Dest {
    /// `render_prepared` into an RGBA8 target, on the renderer's own threads.
    Rgba8,
    /// `render_bytes`, BGRA with 16 bytes of padding per row.
    StridedBgra,
    /// `render_floats`, packed.
    Floats,
    /// `render_prepared` on a pool the test owns.
    CallersPool,
    /// `render_region` of this region, on the renderer's own threads.
    Region(Region),
    /// `render_bytes_region` of this region, BGRA with 16 bytes of padding per row.
    BytesRegion(Region),
}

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

/// Held by each test for its whole body: the allocator counts every thread's
/// allocations, so a test setting up its scene while another counts would be counted.
static SERIAL: Mutex<()> = Mutex::new(());

/// Takes [`SERIAL`] (a test that failed while holding it leaves it poisoned, not wrong).
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Rows of tiles reported by the progress callback of [`frames_allocate`].
static ROWS_REPORTED: AtomicUsize = AtomicUsize::new(0);

/// (allocations, largest allocation in bytes) over 20 frames after 3 warm-up frames; with
/// `progress`, a progress callback (that allocates nothing itself) is set.
fn frames_allocate(scene: &Scene, threads: usize, progress: bool, into: Dest) -> (usize, usize) {
    let prepared = Prepared::new(scene).expect("prepare");
    let mut renderer = match into {
        Dest::CallersPool => Renderer::on_pool(std::sync::Arc::new(
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool"),
        )),
        _ => Renderer::new(threads).expect("pool"),
    };
    if progress {
        renderer.set_progress(Some(Box::new(|p: machband::Progress| {
            ROWS_REPORTED.fetch_add(usize::from(p.done > 0), Ordering::Relaxed);
            std::ops::ControlFlow::Continue(())
        })));
    }
    let (w, h) = (scene.output.width, scene.output.height);
    let n = (w * h) as usize;
    let mut px = vec![[0u8; 4]; n];
    let mut region_px = match into {
        Dest::Region(region) => vec![[0u8; 4]; region.pixels()],
        _ => Vec::new(),
    };
    let region_layout = match into {
        Dest::BytesRegion(region) => PixelLayout {
            width: region.width(),
            height: region.height(),
            stride: region.width() as usize * 4 + 16,
        },
        _ => PixelLayout::packed(0, 0, 4),
    };
    let mut region_bytes = vec![0u8; region_layout.stride * region_layout.height as usize];
    let stride = w as usize * 4 + 16;
    let mut bytes = vec![0u8; stride * h as usize];
    let mut floats = vec![0f32; n * 4];
    let enc = scene.output.encoding;
    let mut frame = |r: &mut Renderer| match into {
        Dest::Rgba8 | Dest::CallersPool => {
            r.render_prepared(&prepared, Target::Rgba8(&mut px, enc), None)
        }
        Dest::StridedBgra => {
            let layout = PixelLayout {
                width: w,
                height: h,
                stride,
            };
            r.render_bytes(&prepared, &mut bytes, layout, ByteOrder::Bgra, enc)
        }
        Dest::Floats => r.render_floats(&prepared, &mut floats, PixelLayout::packed(w, h, 16)),
        Dest::Region(region) => {
            r.render_region(&prepared, region, Target::Rgba8(&mut region_px, enc), None)
        }
        Dest::BytesRegion(region) => r.render_bytes_region(
            &prepared,
            region,
            &mut region_bytes,
            region_layout,
            ByteOrder::Bgra,
            enc,
        ),
    };
    for _ in 0..3 {
        frame(&mut renderer).expect("warm-up");
    }
    ALLOCATIONS.store(0, Ordering::SeqCst);
    LARGEST.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..20 {
        frame(&mut renderer).expect("frame");
    }
    COUNTING.store(false, Ordering::SeqCst);
    (
        ALLOCATIONS.load(Ordering::SeqCst),
        LARGEST.load(Ordering::SeqCst),
    )
}

#[test]
fn frames_after_warm_up_allocate_nothing() {
    let _serial = serial();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let mut failures = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for samples in [1, 4] {
            for (threads, progress, into) in [
                (1, false, Dest::Rgba8),
                (2, false, Dest::Rgba8),
                (2, true, Dest::Rgba8),
                (2, false, Dest::StridedBgra),
                (2, false, Dest::Floats),
                (2, false, Dest::CallersPool),
            ] {
                let mut s = base.clone();
                s.render.shading = shading;
                s.output.samples = samples;
                let (n, largest) = frames_allocate(&s, threads, progress, into);
                if n > 4 || largest > 4096 {
                    failures.push(format!(
                        "{shading:?}, {samples} samples, {threads} threads, progress {progress}, {into:?}: {n} allocations in 20 frames, largest {largest} bytes (allowed: 4 of at most 4096 bytes, rayon's queues)"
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
    let _serial = serial();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let (w, h) = (base.output.width, base.output.height);
    let region = Region::new(w / 5, h / 3, w - 7, h - 1, w, h).expect("region");
    for samples in [1, 4] {
        for into in [Dest::Region(region), Dest::BytesRegion(region)] {
            let mut s = base.clone();
            s.output.samples = samples;
            let (n, largest) = frames_allocate(&s, 2, false, into);
            assert!(
                n <= 4 && largest <= 4096,
                "{into:?}, {samples} samples: {n} allocations in 20 frames, largest {largest} bytes (allowed: 4 of at most 4096 bytes, rayon's queues)"
            );
        }
    }
}
