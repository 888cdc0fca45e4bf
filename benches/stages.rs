//! Criterion benches of the fast pipeline: takes the standard bench scenes
//! (`assets/scenes/bench/`: sphere, bunny, stress with 1M triangles) and gives one
//! criterion group per stage plus the whole frame, each bench named `<scene>/<variant>`:
//! - `vertex`: [`vertex::run`], Gouraud lighting per vertex on (`gouraud`) and off (`unlit`);
//! - `setup_bin`: [`binner::run`] (clip, set up, bin) over one vertex run's output, for the
//!   `gouraud` and `flat` interpolants (flat lights each triangle in this stage);
//! - `raster_shade`: every tile of a frame rasterized ([`raster::draw`] into a
//!   [`Visibility`] buffer) and shaded ([`shade::shade_groups`], or requests + resolve with
//!   MSAA) into an RGBA8 image, rows of tiles on the thread pool as the renderer does it;
//! - `frame`: [`Renderer::render_prepared`] into an RGBA8 target, `flat`/`gouraud`/`phong`.
//!
//! Run: `cargo bench --bench stages` (whole run about 2-3 minutes on 2 cores), or filter,
//! e.g. `cargo bench --bench stages -- 'frame/sphere'`. Threads: `MACHBAND_THREADS=N`
//! (default 0 = one per core) sizes both the stage pool and the renderer's pool. A scene
//! is loaded and prepared only when a bench that needs it runs. Machine-wide numbers come
//! from `machband bench`; these are for comparing one change against another.
//!
//! The stage drivers rebuild the per-frame parameters the way `src/render.rs` does; keep
//! them in step when that file changes.

use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, SamplingMode, criterion_group, criterion_main};
use machband::Scene;
use machband::binner::{self, BinParams, SetupChunk};
use machband::framebuffer::{Pixel, Target, TileScratch, fill, resolve};
use machband::raster::{self, TILE, TILE_SHIFT, TileRect, Visibility};
use machband::render::{Prepared, Renderer, sample_offsets};
use machband::scene::{Cull, Encoding, Shading};
use machband::setup::{Interp, SetupParams};
use machband::shade::{self, LightKernel, ShadeParams};
use machband::vertex::{self, VertexBuffers, VertexParams};
use rayon::prelude::*;

const SMALL: [&str; 2] = ["sphere", "bunny"];
const ALL: [&str; 3] = ["sphere", "bunny", "stress"];
const MODES: [Shading; 3] = [Shading::Flat, Shading::Gouraud, Shading::Phong];

fn threads() -> usize {
    std::env::var("MACHBAND_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0)
}

/// The pool the stage drivers run on (the renderer builds its own of the same size).
fn pool() -> rayon::ThreadPool {
    match rayon::ThreadPoolBuilder::new()
        .num_threads(threads())
        .build()
    {
        Ok(p) => p,
        Err(e) => panic!("cannot start the bench thread pool: {e}"),
    }
}

/// A bench scene with its shading mode set, loaded and prepared once per (name, mode) and
/// kept for the whole run (leaked: `Prepared` borrows its scene).
fn prepared(name: &str, mode: Shading) -> &'static Prepared<'static> {
    type Cache = Vec<(String, Shading, &'static Prepared<'static>)>;
    static CACHE: Mutex<Cache> = Mutex::new(Vec::new());
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(&(_, _, p)) = cache.iter().find(|(n, m, _)| n == name && *m == mode) {
        return p;
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes/bench")
        .join(format!("{name}.toml"));
    let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    scene.render.shading = mode;
    let scene: &'static Scene = Box::leak(Box::new(scene));
    let p: &'static Prepared<'static> = Box::leak(Box::new(
        Prepared::new(scene).unwrap_or_else(|e| panic!("{e}")),
    ));
    cache.push((name.to_string(), mode, p));
    p
}

fn interp_of(mode: Shading) -> Interp {
    match mode {
        Shading::Flat => Interp::Flat,
        Shading::Gouraud => Interp::Gouraud,
        Shading::Phong => Interp::Phong,
    }
}

fn vertex_params<'a>(p: &'a Prepared, kernel: &'a LightKernel, light: bool) -> VertexParams<'a> {
    let s = p.scene;
    let (w, h) = (s.output.width, s.output.height);
    VertexParams {
        view_projection: s.camera.view_projection(w, h),
        view: s.camera.view(),
        width: w,
        height: h,
        orthographic: s.camera.is_orthographic(),
        light: light.then_some(kernel),
        two_sided: s.render.two_sided,
        clamp: s.render.clamp,
        materials: &p.materials,
        shadows: p.shadows.as_ref(),
    }
}

fn tiles(p: &Prepared) -> (usize, usize) {
    let o = &p.scene.output;
    (
        (o.width as usize).div_ceil(TILE),
        (o.height as usize).div_ceil(TILE),
    )
}

fn bin_params<'a>(p: &'a Prepared, kernel: &'a LightKernel, interp: Interp) -> BinParams<'a> {
    let s = p.scene;
    let (w, h) = (s.output.width, s.output.height);
    let (tx, ty) = tiles(p);
    let ortho = s.camera.is_orthographic();
    BinParams {
        setup: SetupParams {
            width: w as i32,
            height: h as i32,
            cull_back: s.render.cull == Cull::Back,
            cull_front: s.render.cull == Cull::Front,
            two_sided: s.render.two_sided,
            interp,
            msaa: s.output.samples > 1,
            tile_shift: TILE_SHIFT,
            tiles_x: tx as i32,
        },
        tiles: tx * ty,
        perspective_correct: s.render.perspective_correct,
        orthographic: ortho,
        width: w,
        height: h,
        flat: (interp == Interp::Flat).then_some((kernel, s.render.clamp)),
        materials: &p.materials,
        shadows: p.shadows.as_ref(),
    }
}

/// One scene's frame state for driving the stages by hand.
struct Stages {
    p: &'static Prepared<'static>,
    interp: Interp,
    /// Light per vertex in the vertex stage (Gouraud; off for the `unlit` variant).
    light: bool,
    kernel: LightKernel,
    vb: VertexBuffers,
    chunks: Vec<SetupChunk>,
    rows: Vec<TileScratch>,
    pixels: Vec<[u8; 4]>,
}

impl Stages {
    /// `mode` picks the interpolants; the scene itself is shared by every mode (the stage
    /// drivers never read its shading key).
    fn new(name: &str, mode: Shading) -> Stages {
        let p = prepared(name, Shading::Gouraud);
        let mut kernel = LightKernel::default();
        kernel.update(&p.lighting);
        Stages {
            p,
            interp: interp_of(mode),
            light: mode == Shading::Gouraud,
            kernel,
            vb: VertexBuffers::default(),
            chunks: Vec::new(),
            rows: Vec::new(),
            pixels: vec![[0; 4]; (p.scene.output.width * p.scene.output.height) as usize],
        }
    }

    fn vertex(&mut self) {
        let vp = vertex_params(self.p, &self.kernel, self.light);
        vertex::run(&self.p.geometry, &vp, &mut self.vb);
    }

    fn bin(&mut self) {
        let bp = bin_params(self.p, &self.kernel, self.interp);
        binner::run(&self.p.geometry, &self.vb, &bp, &mut self.chunks);
    }

    /// Raster + shade of every tile over the current bins, one job per row of tiles.
    fn raster_shade(&mut self) {
        let Stages {
            p,
            interp,
            kernel,
            chunks,
            rows,
            pixels,
            ..
        } = self;
        let out = &p.scene.output;
        let (w, samples, enc) = (out.width as usize, out.samples as usize, out.encoding);
        let (tiles_x, tiles_y) = tiles(p);
        rows.resize_with(tiles_y, TileScratch::default);
        let sparams = ShadeParams {
            chunks,
            interp: *interp,
            kernel,
            materials: &p.materials,
            clamp: p.scene.render.clamp,
            shadows: p.shadows.as_ref(),
            samples,
            offsets: std::array::from_fn(|k| {
                let o = sample_offsets(samples as u32)
                    .get(k)
                    .copied()
                    .unwrap_or((0, 0));
                (o.0 as f32 / 16.0, o.1 as f32 / 16.0)
            }),
        };
        let mut offsets = [(0i32, 0i32); 16];
        for (o, &(x, y)) in offsets.iter_mut().zip(sample_offsets(samples as u32)) {
            *o = (x * 16, y * 16);
        }
        let offsets = &offsets[..samples];
        let bg = out.background;
        let linear_bg = [bg.x as f32, bg.y as f32, bg.z as f32];
        let bg8 = <[u8; 4]>::from_linear(linear_bg, enc);
        let height = out.height as usize;
        pixels
            .par_chunks_mut(TILE * w)
            .zip(rows.par_iter_mut())
            .enumerate()
            .for_each(|(ty, (px, scratch))| {
                for tx in 0..tiles_x {
                    let tile = TileRect {
                        x: (tx * TILE) as i32,
                        y: (ty * TILE) as i32,
                        w: (w - tx * TILE).min(TILE) as i32,
                        h: (height - ty * TILE).min(TILE) as i32,
                    };
                    let ti = ty * tiles_x + tx;
                    if sparams.chunks.iter().all(|c| c.bins[ti].is_empty()) {
                        fill(&tile, bg8, px, w);
                        continue;
                    }
                    raster_tile(&tile, ti, sparams.chunks, offsets, &mut scratch.vis);
                    shade_tile(&tile, scratch, &sparams, px, w, bg8, linear_bg, enc);
                }
            });
    }
}

fn raster_tile(
    tile: &TileRect,
    ti: usize,
    chunks: &[SetupChunk],
    offsets: &[(i32, i32)],
    vis: &mut Visibility,
) {
    vis.clear(offsets.len());
    for (c, chunk) in chunks.iter().enumerate() {
        for &i in &chunk.bins[ti] {
            let t = &chunk.tris[i as usize];
            raster::draw(tile, t, &chunk.big, raster::encode(c, i), offsets, vis);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn shade_tile(
    tile: &TileRect,
    scratch: &mut TileScratch,
    sp: &ShadeParams,
    out: &mut [[u8; 4]],
    width: usize,
    bg8: [u8; 4],
    linear_bg: [f32; 3],
    enc: Encoding,
) {
    let x0 = tile.x as usize;
    if sp.samples == 1 {
        fill(tile, bg8, out, width);
        let tw = tile.w as usize;
        shade::shade_groups(tile, &scratch.vis, sp, |y, gx, covered, c| {
            let px = <[u8; 4]>::from_lanes(c, enc);
            let bits = covered.to_bitmask();
            let row = &mut out[y * width + x0 + gx..][..(tw - gx).min(8)];
            for (l, o) in row.iter_mut().enumerate() {
                if bits & (1 << l) != 0 {
                    *o = px[l];
                }
            }
        });
    } else {
        shade::requests(tile, &scratch.vis, sp.samples, &mut scratch.requests);
        let shaded = &mut scratch.shaded;
        shaded.clear();
        shade::shade_requests(tile, &scratch.requests, sp, |batch, c| {
            let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
            for l in 0..batch.len() {
                shaded.push([r[l], g[l], b[l]]);
            }
        });
        resolve(
            tile,
            &scratch.requests,
            &scratch.shaded,
            linear_bg,
            |x, y, c| {
                out[y * width + x0 + x] = <[u8; 4]>::from_linear(c, enc);
            },
        );
    }
}

/// Timing budget per bench: stress (about 100 ms a frame on 2 cores) gets few samples.
fn budget(g: &mut BenchmarkGroup<WallTime>, name: &str) {
    if name == "stress" {
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3))
            .sampling_mode(SamplingMode::Flat);
    } else {
        g.sample_size(20)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_millis(1500))
            .sampling_mode(SamplingMode::Auto);
    }
}

fn vertex_group(c: &mut Criterion) {
    let pool = pool();
    let mut g = c.benchmark_group("vertex");
    for name in ALL {
        budget(&mut g, name);
        for (variant, light) in [("gouraud", true), ("unlit", false)] {
            let mut st: Option<Stages> = None;
            g.bench_function(format!("{name}/{variant}"), |b| {
                let s = st.get_or_insert_with(|| {
                    let mut s = Stages::new(name, Shading::Gouraud);
                    s.light = light;
                    s
                });
                b.iter(|| pool.install(|| s.vertex()));
                black_box(&s.vb);
            });
        }
    }
    g.finish();
}

fn setup_bin_group(c: &mut Criterion) {
    let pool = pool();
    let mut g = c.benchmark_group("setup_bin");
    for name in ALL {
        budget(&mut g, name);
        for mode in [Shading::Gouraud, Shading::Flat] {
            let mut st: Option<Stages> = None;
            g.bench_function(
                format!("{name}/{}", machband::bench::mode_name(mode)),
                |b| {
                    let s = st.get_or_insert_with(|| {
                        let mut s = Stages::new(name, mode);
                        pool.install(|| s.vertex());
                        s
                    });
                    b.iter(|| pool.install(|| s.bin()));
                    black_box(&s.chunks);
                },
            );
        }
    }
    g.finish();
}

fn raster_shade_group(c: &mut Criterion) {
    let pool = pool();
    let mut renderer = Renderer::new(threads()).unwrap_or_else(|e| panic!("{e}"));
    let mut g = c.benchmark_group("raster_shade");
    let cases = SMALL
        .iter()
        .flat_map(|&n| MODES.map(|m| (n, m)))
        .chain([("stress", Shading::Gouraud)]);
    for (name, mode) in cases {
        budget(&mut g, name);
        let mut st: Option<Stages> = None;
        g.bench_function(
            format!("{name}/{}", machband::bench::mode_name(mode)),
            |b| {
                let s = st.get_or_insert_with(|| {
                    let mut s = Stages::new(name, mode);
                    pool.install(|| {
                        s.vertex();
                        s.bin();
                        s.raster_shade();
                    });
                    check_against_renderer(&mut renderer, name, mode, &s.pixels);
                    s
                });
                b.iter(|| pool.install(|| s.raster_shade()));
                black_box(&s.pixels);
            },
        );
    }
    g.finish();
}

/// Warns when the hand-driven stages no longer give the renderer's image (then this bench
/// no longer measures what `render_prepared` does: bring the drivers in step with
/// `src/render.rs`).
fn check_against_renderer(r: &mut Renderer, name: &str, mode: Shading, pixels: &[[u8; 4]]) {
    let p = prepared(name, mode);
    let mut px = vec![[0u8; 4]; pixels.len()];
    let enc = p.scene.output.encoding;
    r.render_prepared(p, Target::Rgba8(&mut px, enc), None)
        .unwrap_or_else(|e| panic!("{e}"));
    let differ = px.iter().zip(pixels).filter(|(a, b)| a != b).count();
    if differ != 0 {
        eprintln!(
            "warning: raster_shade/{name}/{}: {differ} of {} pixels differ from \
             Renderer::render_prepared; the stage drivers are out of date",
            machband::bench::mode_name(mode),
            px.len()
        );
    }
}

fn frame_group(c: &mut Criterion) {
    let mut renderer = Renderer::new(threads()).unwrap_or_else(|e| panic!("{e}"));
    let mut g = c.benchmark_group("frame");
    let cases = SMALL
        .iter()
        .flat_map(|&n| MODES.map(|m| (n, m)))
        .chain([("stress", Shading::Gouraud)]);
    for (name, mode) in cases {
        budget(&mut g, name);
        let mut px: Vec<[u8; 4]> = Vec::new();
        let mut reported = false;
        let id = format!("{name}/{}", machband::bench::mode_name(mode));
        g.bench_function(&id, |b| {
            let p = prepared(name, mode);
            let (o, enc) = (&p.scene.output, p.scene.output.encoding);
            px.resize((o.width * o.height) as usize, [0; 4]);
            b.iter(|| {
                renderer
                    .render_prepared(p, Target::Rgba8(&mut px, enc), None)
                    .unwrap_or_else(|e| panic!("{e}"))
            });
            if !reported {
                // Stage times of one frame, as the renderer measured them.
                let t = renderer.times;
                eprintln!(
                    "frame/{id}: last frame vertex {:?}, setup+bin {:?}, raster+shade {:?} \
                     (resolve {:?})",
                    t.vertex, t.setup_bin, t.raster_shade, t.resolve
                );
                reported = true;
            }
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().nresamples(20_000);
    targets = vertex_group, setup_bin_group, raster_shade_group, frame_group
}
criterion_main!(benches);
