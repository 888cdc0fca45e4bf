//! The fast renderer: drives the stages (vertex -> clip/setup/bin -> raster -> shade ->
//! framebuffer) on its own thread pool and keeps every buffer between frames, so a
//! second frame of the same scene allocates nothing.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::binner::{self, BinParams, CHUNK_TRIANGLES, SetupChunk};
use crate::framebuffer::{Pixel, Target, TileScratch, fill, resolve};
use crate::lighting::Lighting;
use crate::output::{Frame, Image, NO_TRIANGLE};
use crate::plan::Plan;
use crate::raster::{self, TILE, TILE_SHIFT, TileRect, decode};
use crate::scene::{Cull, Encoding, Scene, Shading};
use crate::setup::{Interp, SetupParams};
use crate::shade::{self, LightKernel, MaterialF32, ShadeParams};
use crate::shadow::Shadows;
use crate::vertex::{self, Geometry, VertexBuffers, VertexParams};
use crate::{Error, Result, memory};

/// The sample offsets in 1/256 pixel (the unit of snapped positions), first `samples`
/// entries used; a fixed array, so a frame allocates nothing.
fn subpixel_offsets(samples: usize) -> [(i32, i32); 16] {
    let mut offsets = [(0i32, 0i32); 16];
    for (o, &(x, y)) in offsets.iter_mut().zip(sample_offsets(samples as u32)) {
        *o = (x * 16, y * 16);
    }
    offsets
}

/// Sample offsets from the pixel centre in 1/16 pixel (the standard patterns; 1 sample:
/// the centre).
pub fn sample_offsets(samples: u32) -> &'static [(i32, i32)] {
    crate::scene::sample_offsets(samples).unwrap_or(&[(0, 0)])
}

/// A scene in the fast path's layout, built once and reused for every frame.
pub struct Prepared<'a> {
    pub scene: &'a Scene,
    pub geometry: Geometry,
    pub lighting: Lighting,
    pub materials: Vec<MaterialF32>,
    /// The shadow-ray BVH, when the scene asks for shadows.
    pub shadows: Option<Shadows>,
    /// What the frames run (kernel, interpolation steps); see [`crate::plan`].
    pub plan: Plan,
}

impl<'a> Prepared<'a> {
    pub fn new(scene: &'a Scene) -> Result<Prepared<'a>> {
        let o = &scene.output;
        for (key, v) in [("output.width", o.width), ("output.height", o.height)] {
            if !(1..=crate::scene::MAX_SIDE).contains(&v) {
                return Err(Error::Invalid(format!(
                    "{key} = {v}, expected 1 ..= {}",
                    crate::scene::MAX_SIDE
                )));
            }
        }
        if crate::scene::sample_offsets(o.samples).is_none() {
            return Err(Error::Invalid(format!(
                "output.samples = {}, expected 1, 4, 8 or 16",
                o.samples
            )));
        }
        let tris = scene.triangle_count();
        if tris.div_ceil(CHUNK_TRIANGLES) >= 0xffff {
            return Err(Error::Invalid(format!(
                "{tris} triangles: the fast renderer takes at most {} per scene",
                (0xffff - 1) * CHUNK_TRIANGLES
            )));
        }
        let lighting = Lighting::new(scene);
        let ambient = scene.ambient + shade::folded_ambient(&lighting);
        let materials: Vec<MaterialF32> = scene
            .materials
            .iter()
            .map(|m| MaterialF32::new(m, ambient))
            .collect();
        Ok(Prepared {
            scene,
            geometry: Geometry::new(scene),
            plan: Plan::new(scene, &lighting, &materials),
            lighting,
            materials,
            shadows: (scene.render.shadows && !scene.lights.is_empty())
                .then(|| Shadows::new(scene)),
        })
    }
}

/// Wall time of each stage of the last frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    pub vertex: Duration,
    pub setup_bin: Duration,
    pub raster_shade: Duration,
    /// Part of `raster_shade` spent resolving into the image apart from shading: empty
    /// tiles filled with the background and, with multisampling, the per-pixel resolve
    /// (summed over threads, divided by the thread count). At one sample a shaded group is
    /// encoded and stored by the shading loop itself, which is not counted here.
    pub resolve: Duration,
}

/// The fast renderer with its thread pool and reusable buffers.
pub struct Renderer {
    pool: rayon::ThreadPool,
    threads: usize,
    kernel: LightKernel,
    vb: VertexBuffers,
    chunks: Vec<SetupChunk>,
    rows: Vec<TileScratch>,
    pub times: StageTimes,
}

impl Renderer {
    /// A renderer on `threads` worker threads (0: one per core).
    pub fn new(threads: usize) -> Result<Renderer> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("machband-{i}"))
            .build()
            .map_err(|e| Error::Invalid(format!("cannot start {threads} render threads: {e}")))?;
        // Start every worker now (threads start lazily), so that no frame pays for it
        // and frames after the first allocate nothing.
        pool.broadcast(|_| ());
        Ok(Renderer {
            threads: pool.current_num_threads(),
            pool,
            kernel: LightKernel::default(),
            vb: VertexBuffers::default(),
            chunks: Vec::new(),
            rows: Vec::new(),
            times: StageTimes::default(),
        })
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Renders a scene to a linear image with its coverage (convenience: prepares the scene
    /// each call; use [`Renderer::render_prepared`] for repeated frames).
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let prepared = Prepared::new(scene)?;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        let samples = scene.output.samples as usize;
        memory::check(
            memory::bytes_of::<[f32; 4]>(w * h) + memory::bytes_of::<u32>(w * h * samples),
            "the frame and its coverage",
        )?;
        let mut pixels = memory::alloc(w * h, [0f32; 4], "the frame")?;
        let mut coverage = memory::alloc(w * h * samples, NO_TRIANGLE, "the coverage")?;
        self.render_prepared(&prepared, Target::Linear(&mut pixels), Some(&mut coverage))?;
        Ok(Frame {
            image: Image {
                width: w as u32,
                height: h as u32,
                pixels,
            },
            samples: samples as u32,
            coverage,
        })
    }

    /// Renders a scene to a linear image, without the per-sample coverage (what an
    /// offline render wants: at 16384 x 16384 x 16 samples the coverage alone would be
    /// 16 GiB).
    pub fn render_image(&mut self, scene: &Scene) -> Result<Image> {
        let prepared = Prepared::new(scene)?;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        memory::check(memory::bytes_of::<[f32; 4]>(w * h), "the frame")?;
        let mut pixels = memory::alloc(w * h, [0f32; 4], "the frame")?;
        self.render_prepared(&prepared, Target::Linear(&mut pixels), None)?;
        Ok(Image {
            width: w as u32,
            height: h as u32,
            pixels,
        })
    }

    /// Renders one frame of a prepared scene into `target` (width * height pixels) and,
    /// if asked, the per-sample coverage (width * height * samples source triangle ids).
    pub fn render_prepared(
        &mut self,
        p: &Prepared,
        mut target: Target,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let scene = p.scene;
        let (w, h) = (scene.output.width, scene.output.height);
        let samples = scene.output.samples as usize;
        let npx = w as usize * h as usize;
        let len = match &target {
            Target::Linear(px) => px.len(),
            Target::Rgba8(px, _) => px.len(),
        };
        if len != npx || coverage.as_ref().is_some_and(|c| c.len() != npx * samples) {
            return Err(Error::Invalid(format!(
                "target buffers do not match the scene's {w}x{h} x {samples} samples"
            )));
        }
        let interp = interp_of(scene.render.shading);
        self.kernel.update(&p.lighting);
        let Renderer {
            pool,
            kernel,
            vb,
            chunks,
            rows,
            times,
            threads,
            ..
        } = self;
        let kernel = &*kernel;
        // One job into the pool per frame (rayon's injector allocates a block per 63).
        pool.install(|| {
            let (tiles_x, tiles_y) = front(kernel, vb, chunks, times, p, interp);
            let t2 = Instant::now();
            // Raster, shade, resolve: one job per row of tiles.
            rows.resize_with(tiles_y, TileScratch::default);
            let sparams = ShadeParams {
                chunks,
                interp,
                kernel,
                materials: &p.materials,
                shadows: p.shadows.as_ref(),
                clamp: scene.render.clamp,
                linear: p.plan.linear,
                samples,
                offsets: std::array::from_fn(|k| {
                    let o = sample_offsets(samples as u32)
                        .get(k)
                        .copied()
                        .unwrap_or((0, 0));
                    (o.0 as f32 / 16.0, o.1 as f32 / 16.0)
                }),
            };
            let bg = scene.output.background;
            let background = [bg.x as f32, bg.y as f32, bg.z as f32];
            let offsets = subpixel_offsets(samples);
            let offsets = &offsets[..samples];
            let row_px = TILE * w as usize;
            let resolve_ns = AtomicU64::new(0);
            let ctx = TileJob {
                width: w as usize,
                height: h as usize,
                tiles_x,
                samples,
                offsets,
                shade: &sparams,
                features: p.plan.features,
                resolve_ns: &resolve_ns,
            };
            match &mut target {
                Target::Linear(px) => {
                    let bg = <[f32; 4]>::from_linear(background, Encoding::Direct);
                    rows_parallel(px, rows, coverage, row_px, samples, |ty, s, out, cov| {
                        ctx.run(ty, s, out, cov, bg, Encoding::Direct, background)
                    })
                }
                Target::Rgba8(px, enc) => {
                    let enc = *enc;
                    let bg = <[u8; 4]>::from_linear(background, enc);
                    rows_parallel(px, rows, coverage, row_px, samples, |ty, s, out, cov| {
                        ctx.run(ty, s, out, cov, bg, enc, background)
                    })
                }
            }
            times.raster_shade = t2.elapsed();
            times.resolve = Duration::from_nanos(resolve_ns.into_inner() / *threads as u64);
        });
        Ok(())
    }

    /// Debug output: how many triangles cover each sample (pixel-major, `samples` per
    /// pixel), after culling and before any depth test. A watertight mesh covers each
    /// sample of its interior exactly once.
    pub fn coverage_counts(&mut self, scene: &Scene) -> Result<Vec<u32>> {
        let p = Prepared::new(scene)?;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        let samples = scene.output.samples as usize;
        memory::check(
            memory::bytes_of::<u32>(w * h * samples),
            "the coverage counts",
        )?;
        let mut out = memory::alloc(w * h * samples, 0u32, "the coverage counts")?;
        self.kernel.update(&p.lighting);
        let Renderer {
            pool,
            kernel,
            vb,
            chunks,
            times,
            ..
        } = self;
        let (tiles_x, tiles_y) = pool.install(|| {
            front(
                kernel,
                vb,
                chunks,
                times,
                &p,
                interp_of(scene.render.shading),
            )
        });
        let offsets = subpixel_offsets(samples);
        let mut sink = raster::CoverageCount::default();
        for ty in 0..tiles_y {
            for tx in 0..tiles_x {
                let tile = TileRect {
                    x: (tx * TILE) as i32,
                    y: (ty * TILE) as i32,
                    w: (w - tx * TILE).min(TILE) as i32,
                    h: (h - ty * TILE).min(TILE) as i32,
                };
                sink.counts.clear();
                sink.counts.resize(TILE * TILE * samples, 0);
                for (c, chunk) in chunks.iter().enumerate() {
                    for &i in &chunk.bins[ty * tiles_x + tx] {
                        let t = &chunk.tris[i as usize];
                        raster::draw(
                            &tile,
                            t,
                            &chunk.big,
                            raster::encode(c, i),
                            &offsets[..samples],
                            &mut sink,
                        );
                    }
                }
                for y in 0..tile.h as usize {
                    for x in 0..tile.w as usize {
                        for s in 0..samples {
                            out[((tile.y as usize + y) * w + tile.x as usize + x) * samples + s] =
                                sink.counts[(s * TILE + y) * TILE + x];
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The stages before the tiles (vertex, then clip, setup and binning), on the calling
/// pool thread; returns the tile grid.
fn front(
    kernel: &LightKernel,
    vb: &mut VertexBuffers,
    chunks: &mut Vec<SetupChunk>,
    times: &mut StageTimes,
    p: &Prepared,
    interp: Interp,
) -> (usize, usize) {
    let scene = p.scene;
    let (w, h) = (scene.output.width, scene.output.height);
    let samples = scene.output.samples as usize;
    let cam = &scene.camera;
    let ortho = cam.is_orthographic();
    let tiles_x = (w as usize).div_ceil(TILE);
    let tiles_y = (h as usize).div_ceil(TILE);
    {
        // Vertex stage.
        let t0 = Instant::now();
        let vparams = VertexParams {
            view_projection: cam.view_projection(w, h),
            view: cam.view(),
            width: w,
            height: h,
            orthographic: ortho,
            light: (interp == Interp::Gouraud).then_some(kernel),
            two_sided: scene.render.two_sided,
            clamp: scene.render.clamp,
            materials: &p.materials,
            shadows: p.shadows.as_ref(),
            features: p.plan.features,
        };
        vertex::run(&p.geometry, &vparams, vb);
        let t1 = Instant::now();
        // Clip, set up, bin.
        let bparams = BinParams {
            setup: SetupParams {
                width: w as i32,
                height: h as i32,
                cull_back: scene.render.cull == Cull::Back,
                cull_front: scene.render.cull == Cull::Front,
                two_sided: scene.render.two_sided,
                interp,
                msaa: samples > 1,
                tile_shift: TILE_SHIFT,
                tiles_x: tiles_x as i32,
            },
            tiles: tiles_x * tiles_y,
            perspective_correct: scene.render.perspective_correct,
            orthographic: ortho,
            width: w,
            height: h,
            flat: (interp == Interp::Flat).then_some((kernel, scene.render.clamp)),
            materials: &p.materials,
            shadows: p.shadows.as_ref(),
            features: p.plan.features,
        };
        binner::run(&p.geometry, vb, &bparams, chunks);
        let t2 = Instant::now();
        times.vertex = t1 - t0;
        times.setup_bin = t2 - t1;
    }
    (tiles_x, tiles_y)
}

fn interp_of(s: Shading) -> Interp {
    match s {
        Shading::Flat => Interp::Flat,
        Shading::Gouraud => Interp::Gouraud,
        Shading::Phong => Interp::Phong,
    }
}

/// Runs `f(tile_row, scratch, rows_of_pixels, rows_of_coverage)` for every row of tiles in
/// parallel, each on its own disjoint slices of the image (no locks, no unsafe).
fn rows_parallel<T: Send>(
    px: &mut [T],
    scratch: &mut [TileScratch],
    coverage: Option<&mut [u32]>,
    row_px: usize,
    samples: usize,
    f: impl Fn(usize, &mut TileScratch, &mut [T], Option<&mut [u32]>) + Sync,
) {
    match coverage {
        Some(cov) => px
            .par_chunks_mut(row_px)
            .zip(scratch.par_iter_mut())
            .zip(cov.par_chunks_mut(row_px * samples))
            .enumerate()
            .for_each(|(ty, ((p, s), c))| f(ty, s, p, Some(c))),
        None => px
            .par_chunks_mut(row_px)
            .zip(scratch.par_iter_mut())
            .enumerate()
            .for_each(|(ty, (p, s))| f(ty, s, p, None)),
    }
}

/// What every row-of-tiles job shares.
struct TileJob<'a> {
    width: usize,
    height: usize,
    tiles_x: usize,
    samples: usize,
    offsets: &'a [(i32, i32)],
    shade: &'a ShadeParams<'a>,
    /// The plan's lighting kernel.
    features: u32,
    resolve_ns: &'a AtomicU64,
}

impl TileJob<'_> {
    /// Rasterizes, shades and resolves the tiles of row `ty`.
    #[allow(clippy::too_many_arguments)]
    fn run<T: Pixel>(
        &self,
        ty: usize,
        scratch: &mut TileScratch,
        out: &mut [T],
        mut cov: Option<&mut [u32]>,
        background: T,
        enc: Encoding,
        linear_background: [f32; 3],
    ) {
        let mut spent = Duration::ZERO;
        for tx in 0..self.tiles_x {
            let tile = TileRect {
                x: (tx * TILE) as i32,
                y: (ty * TILE) as i32,
                w: (self.width - tx * TILE).min(TILE) as i32,
                h: (self.height - ty * TILE).min(TILE) as i32,
            };
            let ti = ty * self.tiles_x + tx;
            if self.shade.chunks.iter().all(|c| c.bins[ti].is_empty()) {
                let r0 = Instant::now();
                fill(&tile, background, out, self.width);
                spent += r0.elapsed();
                if let Some(cov) = cov.as_deref_mut() {
                    for y in 0..tile.h as usize {
                        let row = (y * self.width + tile.x as usize) * self.samples;
                        cov[row..row + tile.w as usize * self.samples].fill(NO_TRIANGLE);
                    }
                }
                continue;
            }
            scratch.vis.clear(self.samples);
            for (c, chunk) in self.shade.chunks.iter().enumerate() {
                for &i in &chunk.bins[ti] {
                    raster::draw(
                        &tile,
                        &chunk.tris[i as usize],
                        &chunk.big,
                        raster::encode(c, i),
                        self.offsets,
                        &mut scratch.vis,
                    );
                }
            }
            let width = self.width;
            if self.samples == 1 {
                let x0 = tile.x as usize;
                let tw = tile.w as usize;
                let emit = |y: usize, gx: usize, covered, c| {
                    let row = &mut out[y * width + x0 + gx..][..(tw - gx).min(8)];
                    T::store_lanes(row, c, covered, background, enc);
                };
                let (vis, sp) = (&scratch.vis, self.shade);
                match sp.interp {
                    Interp::Flat => shade::shade_groups::<0, { shade::FLAT }>(&tile, vis, sp, emit),
                    Interp::Gouraud => {
                        shade::shade_groups::<0, { shade::GOURAUD }>(&tile, vis, sp, emit)
                    }
                    Interp::Phong => crate::with_kernel!(self.features, F => {
                        shade::shade_groups::<F, { shade::PHONG }>(&tile, vis, sp, emit)
                    }),
                }
            } else {
                shade::requests(&tile, &scratch.vis, self.samples, &mut scratch.requests);
                let shaded = &mut scratch.shaded;
                shaded.clear();
                let emit = |batch: &[shade::Request], c: crate::simd::V3| {
                    let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
                    for l in 0..batch.len() {
                        shaded.push([r[l], g[l], b[l]]);
                    }
                };
                let (reqs, sp) = (&scratch.requests, self.shade);
                match sp.interp {
                    Interp::Flat => {
                        shade::shade_requests::<0, { shade::FLAT }>(&tile, reqs, sp, emit)
                    }
                    Interp::Gouraud => {
                        shade::shade_requests::<0, { shade::GOURAUD }>(&tile, reqs, sp, emit)
                    }
                    Interp::Phong => crate::with_kernel!(self.features, F => {
                        shade::shade_requests::<F, { shade::PHONG }>(&tile, reqs, sp, emit)
                    }),
                }
                let r0 = Instant::now();
                let x0 = tile.x as usize;
                resolve(
                    &tile,
                    &scratch.requests,
                    &scratch.shaded,
                    linear_background,
                    |x, y, c| {
                        out[y * width + x0 + x] = T::from_linear(c, enc);
                    },
                );
                spent += r0.elapsed();
            }
            if let Some(cov) = cov.as_deref_mut() {
                write_coverage(
                    &tile,
                    scratch,
                    self.samples,
                    self.shade.chunks,
                    cov,
                    self.width,
                );
            }
        }
        self.resolve_ns
            .fetch_add(spent.as_nanos() as u64, Ordering::Relaxed);
    }
}

/// Writes a tile's per-sample source triangle ids (pixel-major) into its coverage rows.
fn write_coverage(
    tile: &TileRect,
    scratch: &TileScratch,
    samples: usize,
    chunks: &[SetupChunk],
    cov: &mut [u32],
    width: usize,
) {
    for y in 0..tile.h as usize {
        for x in 0..tile.w as usize {
            for s in 0..samples {
                let id = scratch.vis.ids[(s * TILE + y) * TILE + x];
                let src = if id == raster::NONE {
                    NO_TRIANGLE
                } else {
                    let (c, i) = decode(id);
                    chunks[c].tris[i].id
                };
                cov[(y * width + tile.x as usize + x) * samples + s] = src;
            }
        }
    }
}
