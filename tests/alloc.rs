//! Rendering the same scene again allocates nothing: a counting global allocator watches
//! 20 frames after warm-up frames, at 1 and 2 threads, in every shading mode and with
//! multisampling, with a progress callback set, into an owned image, a caller's strided
//! BGRA8 and f32 buffers (whole frames and regions, with coverage), on a rayon pool the
//! caller owns, and with the camera, lights and a material changed on the prepared scene
//! before every frame.
//!
//! The allocations that are not ours: rayon's queues. A frame hands one job to its pool;
//! the global injector allocates a new block (about 1.5 KiB) every 63 jobs, and a
//! worker's deque grows and shrinks its buffer (about 2 KiB) as work is split. So 20
//! frames may show at most 4 allocations of at most 4 KiB each; anything else (a buffer
//! regrown, a Vec per frame, anything the size of the scene or the image) fails.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

use machband::Scene;
use machband::scene::Shading;
use machband::{Dest, PixelLayout, Prepared, Region, Renderer, Rgba8Image};

/// Where the frames of [`frames_allocate`] go.
#[derive(Clone, Copy, Debug)]
enum Where {
    /// `Dest::image`, an owned RGBA8 image (sized by the first frame), on the renderer's
    /// own threads.
    Image,
    /// `Dest::bgra8`, 16 bytes of padding per row.
    StridedBgra,
    /// `Dest::linear`, packed.
    Floats,
    /// `Dest::rgba8`, packed, on a pool the test owns.
    CallersPool,
    /// `Dest::rgba8` of this region with its coverage, on the renderer's own threads.
    Region(Region),
    /// `Dest::bgra8` of this region, 16 bytes of padding per row.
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

/// Held by each test while it counts: the counters are the process's, and the test
/// harness runs tests on several threads at once.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// Rows of tiles reported by the progress callback of [`frames_allocate`].
static ROWS_REPORTED: AtomicUsize = AtomicUsize::new(0);

/// (allocations, largest allocation in bytes) over 20 frames after 3 warm-up frames; with
/// `progress`, a progress callback (that allocates nothing itself) is set.
fn frames_allocate(scene: &Scene, threads: usize, progress: bool, into: Where) -> (usize, usize) {
    let prepared = Prepared::new(scene.clone()).expect("prepare");
    let mut renderer = match into {
        Where::CallersPool => Renderer::on_pool(std::sync::Arc::new(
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
    let mut image = Rgba8Image::default();
    let (mut region_px, mut region_ids) = match into {
        Where::Region(region) => (
            vec![[0u8; 4]; region.pixels()],
            vec![0u32; region.pixels() * scene.output.samples as usize],
        ),
        _ => (Vec::new(), Vec::new()),
    };
    let region_layout = match into {
        Where::BytesRegion(region) => PixelLayout {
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
        Where::Image => r.render(&prepared, Dest::image(&mut image)),
        Where::CallersPool => {
            let layout = PixelLayout::packed(w, h, 4);
            r.render(&prepared, Dest::rgba8(px.as_flattened_mut(), layout, enc))
        }
        Where::StridedBgra => {
            let layout = PixelLayout {
                width: w,
                height: h,
                stride,
            };
            r.render(&prepared, Dest::bgra8(&mut bytes, layout, enc))
        }
        Where::Floats => {
            let layout = PixelLayout::packed(w, h, 16);
            r.render(&prepared, Dest::linear(&mut floats, layout))
        }
        Where::Region(region) => {
            let layout = PixelLayout::packed(region.width(), region.height(), 4);
            let dest = Dest::rgba8(region_px.as_flattened_mut(), layout, enc);
            r.render(&prepared, dest.region(region).coverage(&mut region_ids))
        }
        Where::BytesRegion(region) => {
            let dest = Dest::bgra8(&mut region_bytes, region_layout, enc);
            r.render(&prepared, dest.region(region))
        }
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
    let _counting = one_at_a_time();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let mut failures = Vec::new();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for samples in [1, 4] {
            for (threads, progress, into) in [
                (1, false, Where::Image),
                (2, false, Where::Image),
                (2, true, Where::Image),
                (2, false, Where::StridedBgra),
                (2, false, Where::Floats),
                (2, false, Where::CallersPool),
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
    // Shadows of a jittered distributed light: its points placed per pixel, in place.
    // (In this test, not its own: the allocation counter is global and tests run in
    // parallel.)
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/soft-shadows.toml");
    let mut soft = Scene::load(&path).expect("scene");
    (soft.output.width, soft.output.height) = (128, 128);
    for samples in [1, 4] {
        soft.output.samples = samples;
        let (n, largest) = frames_allocate(&soft, 2, false, Where::Image);
        if n > 4 || largest > 4096 {
            failures.push(format!(
                "soft-shadows (jitter), {samples} samples: {n} allocations in 20 frames, largest {largest} bytes"
            ));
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
    let _counting = one_at_a_time();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let base = Scene::load(&path).expect("scene");
    let (w, h) = (base.output.width, base.output.height);
    let region = Region::new(w / 5, h / 3, w - 7, h - 1, w, h).expect("region");
    for samples in [1, 4] {
        for into in [Where::Region(region), Where::BytesRegion(region)] {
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

/// The frames of a prepared scene whose camera, lights and a material change before every
/// frame (through the setters, or through `update` from one of two scenes of the same
/// shape, alternated) allocate nothing beyond rayon's queues either: 16 frames after 3
/// warm-up frames, in each shading mode, with shadows (the scene casts them).
#[test]
fn changing_camera_lights_and_materials_between_frames_allocates_nothing() {
    let _counting = one_at_a_time();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/shadows.toml");
    let base = Scene::load(&path).expect("scene");
    let mut other = base.clone();
    other.camera.eye += glam::DVec3::new(0.7, 0.2, -0.4);
    other.lights[0].position =
        machband::scene::LightPosition::Point(glam::DVec3::new(-2.0, 4.0, 1.0));
    other.lights[2].diffuse *= 0.5;
    other.materials[1].diffuse = glam::DVec3::new(0.2, 0.4, 0.9);
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let scenes = [&base, &other].map(|s| {
            let mut s = s.clone();
            s.render.shading = shading;
            s
        });
        let mut prepared = Prepared::new(scenes[0].clone()).expect("prepare");
        let mut renderer = Renderer::new(2).expect("pool");
        let mut image = Rgba8Image::default();
        // The materials the setter takes, made before counting (a material owns its name):
        // one per frame, popped from the end, so frame k takes scene k % 2's.
        let mut materials: Vec<_> = (0..19)
            .rev()
            .map(|k| scenes[k % 2].materials[1].clone())
            .collect();
        let mut frame = |k: usize, by_update: bool| {
            let s = &scenes[k % 2];
            if by_update {
                prepared.update(s).expect("update");
            } else {
                prepared.set_camera(s.camera).expect("camera");
                prepared.set_lights(&s.lights).expect("lights");
                let m = materials.pop().expect("a material");
                prepared.set_material(1, m).expect("material");
            }
            renderer
                .render(&prepared, Dest::image(&mut image))
                .expect("frame");
        };
        for by_update in [false, true] {
            for k in 0..3 {
                frame(k, by_update);
            }
            ALLOCATIONS.store(0, Ordering::SeqCst);
            LARGEST.store(0, Ordering::SeqCst);
            COUNTING.store(true, Ordering::SeqCst);
            for k in 3..19 {
                frame(k, by_update);
            }
            COUNTING.store(false, Ordering::SeqCst);
            let (n, largest) = (
                ALLOCATIONS.load(Ordering::SeqCst),
                LARGEST.load(Ordering::SeqCst),
            );
            assert!(
                n <= 4 && largest <= 4096,
                "{shading:?}, by update {by_update}: {n} allocations in 16 changed frames, largest {largest} bytes (allowed: 4 of at most 4096 bytes, rayon's queues)"
            );
        }
    }
}
