//! The cost of a camera orbit on a prepared scene against the plain frame: the stress
//! scene (`assets/scenes/bench/stress.toml`, or the scene file `MACHBAND_ORBIT_SCENE`)
//! rendered as `machband bench` renders it (`frame`: one prepared scene, the same camera
//! every frame) and with the camera moved before every frame (`orbit`:
//! [`Prepared::set_camera`], then the frame; the eye goes round the target about y, 5
//! degrees a frame). The target: an orbit frame within 1.1x of the plain frame.
//!
//! `cargo bench --bench orbit` (under a minute on 2 cores). Threads: `MACHBAND_THREADS`
//! (default 0 = all cores).
//!
//! For instruction counts (`valgrind --tool=callgrind`), `MACHBAND_ORBIT_COUNT=WHAT:N`
//! renders one warm-up frame and N frames of `frame`, `orbit`, or `same` (the scene's own
//! camera given to `set_camera` before each frame: what the orbit path does besides the
//! frame, without the change of view) and exits, without criterion:
//!
//! ```text
//! MACHBAND_THREADS=1 MACHBAND_ORBIT_COUNT=orbit:4 valgrind --tool=callgrind \
//!     target/release/deps/orbit-HASH
//! ```

use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group};
use glam::DVec3;
use machband::scene::Camera;
use machband::{Dest, Prepared, Renderer, Rgba8Image, Scene};

/// The scene, its prepared form's renderer and an RGBA8 image (sized by the first frame).
struct Setup {
    scene: Scene,
    renderer: Renderer,
    image: Rgba8Image,
}

fn setup() -> Setup {
    let threads = std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    let path = std::env::var_os("MACHBAND_ORBIT_SCENE").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench/stress.toml"),
        PathBuf::from,
    );
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Setup {
        scene,
        renderer: Renderer::new(threads).expect("thread pool"),
        image: Rgba8Image::default(),
    }
}

/// The camera of orbit frame `k`: `base`'s eye turned about the target's y axis by 5
/// degrees a frame (a full turn every 72 frames), at its height and distance.
fn orbit_camera(base: &Camera, k: u64) -> Camera {
    let d = base.eye - base.target;
    let radius = (d.x * d.x + d.z * d.z).sqrt();
    let angle = (k % 72) as f64 * 5f64.to_radians() + d.x.atan2(d.z);
    let mut cam = *base;
    cam.eye = base.target + DVec3::new(radius * angle.sin(), d.y, radius * angle.cos());
    cam
}

/// One frame of `what` (`frame`, `orbit` or `same`), the `k`-th.
fn one_frame(s: &mut Setup, prepared: &mut Prepared, what: &str, k: u64) {
    match what {
        "frame" => {}
        "orbit" => prepared
            .set_camera(orbit_camera(&s.scene.camera, k))
            .expect("camera"),
        "same" => prepared.set_camera(s.scene.camera).expect("camera"),
        other => panic!("MACHBAND_ORBIT_COUNT: {other:?} is not frame, orbit or same"),
    }
    s.renderer
        .render(prepared, Dest::image(&mut s.image))
        .expect("frame");
}

fn bench(c: &mut Criterion) {
    let mut s = setup();
    let mut prepared = Prepared::new(s.scene.clone()).expect("prepare");
    let mut g = c.benchmark_group("orbit");
    g.sample_size(20);
    for what in ["frame", "orbit"] {
        let mut k = 0;
        g.bench_function(format!("{what}/stress"), |b| {
            b.iter(|| {
                k += 1;
                one_frame(&mut s, &mut prepared, what, k);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);

fn main() {
    if let Ok(spec) = std::env::var("MACHBAND_ORBIT_COUNT") {
        let (what, n) = spec
            .split_once(':')
            .and_then(|(w, n)| Some((w.to_string(), n.parse::<u64>().ok()?)))
            .expect("MACHBAND_ORBIT_COUNT=WHAT:N");
        let mut s = setup();
        let mut prepared = Prepared::new(s.scene.clone()).expect("prepare");
        for k in 0..=n {
            one_frame(&mut s, &mut prepared, &what, k);
        }
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
