//! The fast renderer: drives the stages (vertex -> clip/setup/bin -> raster -> shade ->
//! framebuffer) on its own thread pool and keeps every buffer between frames, so a
//! second frame of the same scene allocates nothing.

// Shared by the stages: SIMD lanes, the data passed between stages, the shadow rays and
// the SIMD lighting kernel (used by vertex, setup and shade).
mod data;
mod kernel;
mod shadow;
mod simd;

// The stages, in frame order.
mod binner;
mod clip;
mod cull;
mod framebuffer;
mod plan;
mod raster;
mod setup;
mod shade;
mod vertex;

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::lighting::Lighting;
use crate::output::{Frame, Image, NO_TRIANGLE, Rgba8Image};
use crate::progress::{Progress, ProgressFn};
use crate::region::Region;
use crate::scene::{Cull, Encoding, Scene, Shading};
use crate::{Error, Result, memory};
use binner::BinParams;
use data::{
    CHUNK_TRIANGLES, Clusters, Geometry, Interp, NONE, Needed, SampleOffsets, SetupChunk, TILE,
    TILE_SHIFT, TileRect, VertexBuffers, Visibility, decode, encode,
};
use framebuffer::{TileScratch, fill};
use kernel::{LightKernel, MaterialF32, with_kernel};
use plan::Plan;
use setup::SetupParams;
use shade::ShadeParams;
use shadow::Shadows;
use vertex::VertexParams;

pub use data::CullStats;
pub use framebuffer::{Pixel, Target};

/// The door for the project's own tests and benches ([`crate::internals`]).
pub mod internals {
    pub use super::kernel::features;
    pub use super::plan::{Plan, Variant, ablation_variants};
}

pub use plan::Culling;

/// A scene in the fast path's layout, built once and reused for every frame.
pub struct Prepared<'a> {
    pub(crate) scene: &'a Scene,
    pub(crate) geometry: Geometry,
    pub(crate) lighting: Lighting,
    pub(crate) materials: Vec<MaterialF32>,
    /// The shadow-ray BVH, when the scene asks for shadows.
    pub(crate) shadows: Option<Shadows>,
    /// The triangles' clusters with their bounds, for culling.
    pub(crate) clusters: Clusters,
    /// What the frames run (kernel, interpolation steps, culling); see [`plan`].
    pub(crate) plan: Plan,
}

impl<'a> Prepared<'a> {
    /// The scene this was prepared from.
    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// What the plan decided for this scene, one line per decision (`render --explain`).
    pub fn explain(&self) -> String {
        self.plan.explain()
    }

    /// The culls the frames run; both on by default. Turning one off changes no byte of
    /// the image, only the time (for measurement).
    pub fn set_culling(&mut self, culling: Culling) {
        self.plan.culling = culling;
    }

    /// The plan, for the project's tests and benches ([`crate::internals`]).
    #[doc(hidden)]
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The plan, to change, for ablation ([`crate::internals::ablation_variants`]).
    #[doc(hidden)]
    pub fn plan_mut(&mut self) -> &mut Plan {
        &mut self.plan
    }

    pub fn new(scene: &'a Scene) -> Result<Prepared<'a>> {
        scene.validate()?;
        let tris = scene.triangle_count();
        if tris.div_ceil(CHUNK_TRIANGLES) >= 0xffff {
            return Err(Error::Size {
                key: String::from("triangles"),
                message: format!(
                    "{tris} triangles; the fast renderer takes at most {} per scene, draw fewer",
                    (0xffff - 1) * CHUNK_TRIANGLES
                ),
            });
        }
        let lighting = Lighting::new(scene);
        let ambient = scene.ambient + kernel::folded_ambient(&lighting);
        let materials: Vec<MaterialF32> = scene
            .materials
            .iter()
            .map(|m| MaterialF32::new(m, ambient))
            .collect();
        let geometry = Geometry::new(scene);
        let clusters = Clusters::new(&geometry, scene.render.cull);
        let mut plan = Plan::new(scene, &lighting, &materials);
        plan.describe_culling(
            clusters.list.len(),
            scene.triangle_count(),
            scene.render.cull,
        );
        Ok(Prepared {
            scene,
            clusters,
            plan,
            geometry,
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
    /// Per cluster: may draw this frame (1) or culled (0).
    visible: Vec<u8>,
    /// Per tile, the candidates for its occluder (encoded setup ids):
    /// `occ_list[occ_first[tile] .. occ_first[tile + 1]]`.
    occ_first: Vec<u32>,
    occ_list: Vec<u32>,
    /// Per tile, its last triangle that uses the coarse depth test (0: none).
    coarse_last: Vec<u32>,
    pub times: StageTimes,
    /// What cluster culling dropped in the last frame (zero with it off).
    pub cull_stats: CullStats,
    /// Called as rows of tiles finish ([`crate::progress`]); `None`: no reports.
    progress: Option<Box<ProgressFn>>,
}

impl Renderer {
    /// A renderer on `threads` worker threads (0: one per core).
    pub fn new(threads: usize) -> Result<Renderer> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("machband-{i}"))
            .build()
            .map_err(|e| Error::Threads {
                threads,
                message: e.to_string(),
            })?;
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
            visible: Vec::new(),
            occ_first: Vec::new(),
            occ_list: Vec::new(),
            coarse_last: Vec::new(),
            times: StageTimes::default(),
            cull_stats: CullStats::default(),
            progress: None,
        })
    }

    /// Reports the progress of every later frame to `f` (once the geometry is binned, then
    /// per finished row of tiles, from the workers), which may cancel the frame; `None`
    /// stops the reports. See [`crate::progress`].
    pub fn set_progress(&mut self, f: Option<Box<ProgressFn>>) {
        self.progress = f;
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Per cluster of the last frame's scene (its clusters): 1 where it was
    /// drawn, 0 where culling dropped it (stale with cluster culling off).
    pub fn visible(&self) -> &[u8] {
        &self.visible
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
        let mut pixels = memory::zeroed::<[f32; 4]>(w * h, "the frame")?;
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
        let mut pixels = memory::zeroed::<[f32; 4]>(w * h, "the frame")?;
        self.render_prepared(&prepared, Target::Linear(&mut pixels), None)?;
        Ok(Image {
            width: w as u32,
            height: h as u32,
            pixels,
        })
    }

    /// Renders a scene straight into encoded RGBA8 (the scene's encoding), what a PNG
    /// needs: a quarter of the memory of [`Renderer::render_image`] and no conversion
    /// afterwards; the bytes are those of the linear image encoded by the format's rule
    /// (`tests/targets.rs`).
    pub fn render_rgba8(&mut self, scene: &Scene) -> Result<Rgba8Image> {
        let prepared = Prepared::new(scene)?;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        memory::check(memory::bytes_of::<[u8; 4]>(w * h), "the frame")?;
        let mut pixels = memory::zeroed::<[u8; 4]>(w * h, "the frame")?;
        let enc = scene.output.encoding;
        self.render_prepared(&prepared, Target::Rgba8(&mut pixels, enc), None)?;
        Ok(Rgba8Image {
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
        target: Target,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let o = &p.scene.output;
        self.render_region(p, Region::full(o.width, o.height), target, coverage)
    }

    /// Renders the pixels of `region` of a prepared scene's frame into `target`
    /// (`region.width() * region.height()` pixels, row-major) and, if asked, their
    /// coverage (`samples` per pixel): the same bytes as those pixels of the whole frame
    /// ([`Renderer::render_prepared`]), whatever the region's edges, so regions rendered
    /// apart put together give the frame. The geometry stages run for the whole frame;
    /// only the tiles that meet the region are drawn. Allocates nothing after warm-up.
    pub fn render_region(
        &mut self,
        p: &Prepared,
        region: Region,
        mut target: Target,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let frame_start = Instant::now();
        let scene = p.scene;
        let (w, h) = (scene.output.width, scene.output.height);
        region.check(w, h)?;
        let samples = scene.output.samples as usize;
        let npx = region.pixels();
        let len = match &target {
            Target::Linear(px) => px.len(),
            Target::Rgba8(px, _) => px.len(),
        };
        if len != npx || coverage.as_ref().is_some_and(|c| c.len() != npx * samples) {
            return Err(Error::Buffer(format!(
                "target buffers do not match the region {region} ({}x{}) x {samples} samples",
                region.width(),
                region.height()
            )));
        }
        // The rows of tiles that meet the region.
        let first_row = region.y0 as usize / TILE;
        let region_rows = (region.y1 as usize - 1) / TILE + 1 - first_row;
        let interp = interp_of(scene.render.shading);
        self.kernel.update(&p.lighting);
        let Renderer {
            pool,
            kernel,
            vb,
            chunks,
            rows,
            visible,
            occ_first,
            occ_list,
            coarse_last,
            times,
            cull_stats,
            threads,
            progress,
        } = self;
        let kernel = &*kernel;
        let progress = progress.as_deref();
        // One job into the pool per frame (rayon's injector allocates a block per 63).
        pool.install(|| -> Result<()> {
            let (tiles_x, tiles_y) = front(
                kernel,
                FrontBuffers {
                    vb,
                    chunks,
                    visible,
                    times,
                    stats: cull_stats,
                },
                p,
                interp,
            );
            let report = |done: usize| -> Result<()> {
                match progress.map(|f| {
                    f(Progress {
                        done,
                        total: region_rows,
                        unit: "tile rows",
                        elapsed: frame_start.elapsed(),
                    })
                }) {
                    Some(std::ops::ControlFlow::Break(())) => Err(Error::Cancelled {
                        done,
                        total: region_rows,
                        unit: "tile rows",
                    }),
                    _ => Ok(()),
                }
            };
            report(0)?;
            let t2 = Instant::now();
            coarse_last.clear();
            if p.plan.culling.coarse_depth {
                occluder_candidates(chunks, tiles_x * tiles_y, occ_first, occ_list);
                coarse_last.resize(tiles_x * tiles_y, 0);
                for (c, chunk) in chunks.iter().enumerate() {
                    for &(tile, i) in &chunk.coarse {
                        let last = &mut coarse_last[tile as usize];
                        *last = (*last).max(encode(c, i));
                    }
                }
            } else {
                occ_first.clear();
            }
            // Raster, shade, resolve: one job per row of tiles.
            rows.resize_with(region_rows, TileScratch::default);
            let sparams = ShadeParams {
                chunks,
                interp,
                kernel,
                materials: &p.materials,
                shadows: p.shadows.as_ref(),
                clamp: scene.render.clamp,
                linear: p.plan.linear,
                offsets: SampleOffsets::new(samples as u32),
            };
            let bg = scene.output.background;
            let background = [bg.x as f32, bg.y as f32, bg.z as f32];
            let offsets = sparams.offsets.subpixel();
            let resolve_ns = AtomicU64::new(0);
            let ctx = TileJob {
                width: w as usize,
                height: h as usize,
                region,
                tiles_x,
                samples,
                offsets,
                shade: &sparams,
                features: p.plan.features,
                resolve_ns: &resolve_ns,
                coarse: p.plan.culling.coarse_depth,
                occ_first,
                occ_list,
                coarse_last,
            };
            // With a progress callback: rows after a cancel are skipped, and each finished
            // row reports (without one, a load of a flag per row).
            let (cancelled, rows_done) = (AtomicBool::new(false), AtomicUsize::new(0));
            let go_on = || !cancelled.load(Ordering::Relaxed);
            let row_done = || {
                if progress.is_some() {
                    let d = rows_done.fetch_add(1, Ordering::Relaxed) + 1;
                    if report(d).is_err() {
                        cancelled.store(true, Ordering::Relaxed);
                    }
                }
            };
            match &mut target {
                Target::Linear(px) => {
                    let bg = <[f32; 4]>::from_linear(background, Encoding::Direct);
                    rows_parallel(px, rows, coverage, region, samples, |ty, s, out, cov| {
                        if go_on() {
                            ctx.run(ty, s, out, cov, bg, Encoding::Direct, background);
                            row_done();
                        }
                    })
                }
                Target::Rgba8(px, enc) => {
                    let enc = *enc;
                    let bg = <[u8; 4]>::from_linear(background, enc);
                    rows_parallel(px, rows, coverage, region, samples, |ty, s, out, cov| {
                        if go_on() {
                            ctx.run(ty, s, out, cov, bg, enc, background);
                            row_done();
                        }
                    })
                }
            }
            times.raster_shade = t2.elapsed();
            times.resolve = Duration::from_nanos(resolve_ns.into_inner() / *threads as u64);
            if cancelled.into_inner() {
                return Err(Error::Cancelled {
                    done: rows_done.into_inner(),
                    total: region_rows,
                    unit: "tile rows",
                });
            }
            Ok(())
        })
    }

    /// Debug output: how many triangles cover each sample (pixel-major, `samples` per
    /// pixel), after culling and before any depth test. A watertight mesh covers each
    /// sample of its interior exactly once.
    pub fn coverage_counts(&mut self, scene: &Scene) -> Result<Vec<u32>> {
        let p = Prepared::new(scene)?;
        self.coverage_counts_prepared(&p)
    }

    /// [`Renderer::coverage_counts`] of a prepared scene (with its culling).
    pub fn coverage_counts_prepared(&mut self, p: &Prepared) -> Result<Vec<u32>> {
        let scene = p.scene;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        let samples = scene.output.samples as usize;
        memory::check(
            memory::bytes_of::<u32>(w * h * samples),
            "the coverage counts",
        )?;
        let mut out = memory::zeroed::<u32>(w * h * samples, "the coverage counts")?;
        self.kernel.update(&p.lighting);
        let Renderer {
            pool,
            kernel,
            vb,
            chunks,
            visible,
            times,
            cull_stats,
            ..
        } = self;
        let (tiles_x, tiles_y) = pool.install(|| {
            front(
                kernel,
                FrontBuffers {
                    vb,
                    chunks,
                    visible,
                    times,
                    stats: cull_stats,
                },
                p,
                interp_of(scene.render.shading),
            )
        });
        let offsets = SampleOffsets::new(samples as u32);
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
                            encode(c, i),
                            offsets.subpixel(),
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

/// The renderer's buffers that [`front`] fills.
struct FrontBuffers<'a> {
    vb: &'a mut VertexBuffers,
    chunks: &'a mut Vec<SetupChunk>,
    visible: &'a mut Vec<u8>,
    times: &'a mut StageTimes,
    stats: &'a mut CullStats,
}

/// The stages before the tiles (cluster culling, vertex, then clip, setup and binning), on
/// the calling pool thread; returns the tile grid. The culling time counts as vertex time.
fn front(kernel: &LightKernel, b: FrontBuffers, p: &Prepared, interp: Interp) -> (usize, usize) {
    let FrontBuffers {
        vb,
        chunks,
        visible,
        times,
        stats,
    } = b;
    let scene = p.scene;
    let (w, h) = (scene.output.width, scene.output.height);
    let samples = scene.output.samples as usize;
    let cam = &scene.camera;
    let ortho = cam.is_orthographic();
    let tiles_x = (w as usize).div_ceil(TILE);
    let tiles_y = (h as usize).div_ceil(TILE);
    {
        // Cluster culling, then the vertex stage.
        let t0 = Instant::now();
        let needed = if p.plan.culling.clusters {
            let view = cull::View::new(cam, w, h, scene.render.cull);
            *stats = cull::classify(&p.clusters, &view, visible);
            Some(Needed {
                clusters: &p.clusters,
                visible,
            })
        } else {
            *stats = CullStats::default();
            None
        };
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
        vertex::run(&p.geometry, &vparams, needed, vb);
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
            },
            tile_shift: TILE_SHIFT,
            tiles_x: tiles_x as i32,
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
        binner::run(&p.geometry, vb, &bparams, needed, chunks);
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

/// Runs `f(tile_row, scratch, rows_of_pixels, rows_of_coverage)` for every row of tiles
/// that meets `region` in parallel, each on its own disjoint slices of the region's image
/// (no locks, no unsafe): the first row's slice holds the region's rows down to the next
/// tile row, each later one `TILE` rows (the last fewer).
fn rows_parallel<T: Send>(
    px: &mut [T],
    scratch: &mut [TileScratch],
    coverage: Option<&mut [u32]>,
    region: Region,
    samples: usize,
    f: impl Fn(usize, &mut TileScratch, &mut [T], Option<&mut [u32]>) + Sync,
) {
    let (rw, y0) = (region.width() as usize, region.y0 as usize);
    let first_row = y0 / TILE;
    let first_rows = (TILE - y0 % TILE).min(region.height() as usize);
    let (head, tail) = px.split_at_mut(first_rows * rw);
    let rows = rayon::iter::once(head).chain(tail.par_chunks_mut(TILE * rw));
    match coverage {
        Some(cov) => {
            let (chead, ctail) = cov.split_at_mut(first_rows * rw * samples);
            let cov_rows =
                rayon::iter::once(chead).chain(ctail.par_chunks_mut(TILE * rw * samples));
            rows.zip(scratch.par_iter_mut())
                .zip(cov_rows)
                .enumerate()
                .for_each(|(k, ((p, s), c))| f(first_row + k, s, p, Some(c)))
        }
        None => rows
            .zip(scratch.par_iter_mut())
            .enumerate()
            .for_each(|(k, (p, s))| f(first_row + k, s, p, None)),
    }
}

/// The part of a tile inside the region being drawn (in the tile's pixel coordinates,
/// half-open) and where those pixels lie in the tile row's slice of the region's image.
#[derive(Clone, Copy, Debug)]
struct Clip {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    /// Index in the row's slice of pixel (x0, y0).
    start: usize,
    /// The region's width: one image row.
    stride: usize,
}

impl Clip {
    /// The part of `tile` inside `region`, or `None` where they do not meet.
    fn new(tile: &TileRect, region: Region) -> Option<Clip> {
        let (tx, ty) = (tile.x as usize, tile.y as usize);
        let x0 = (region.x0 as usize).max(tx) - tx;
        let y0 = (region.y0 as usize).max(ty) - ty;
        let x1 = (region.x1 as usize)
            .min(tx + tile.w as usize)
            .saturating_sub(tx);
        let y1 = (region.y1 as usize)
            .min(ty + tile.h as usize)
            .saturating_sub(ty);
        (x0 < x1 && y0 < y1).then(|| Clip {
            x0,
            y0,
            x1,
            y1,
            start: tx + x0 - region.x0 as usize,
            stride: region.width() as usize,
        })
    }

    /// The index of tile pixel (x, y) (inside the clip) in the row's slice.
    #[inline(always)]
    fn at(&self, x: usize, y: usize) -> usize {
        (y - self.y0) * self.stride + x - self.x0 + self.start
    }

    /// The clip as a rectangle at (0, 0), for [`fill`] from [`Clip::at`]`(x0, y0)`.
    fn extent(&self) -> TileRect {
        TileRect {
            x: 0,
            y: 0,
            w: (self.x1 - self.x0) as i32,
            h: (self.y1 - self.y0) as i32,
        }
    }
}

/// What every row-of-tiles job shares.
struct TileJob<'a> {
    width: usize,
    height: usize,
    /// The part of the frame drawn; the row jobs' slices are of its image.
    region: Region,
    tiles_x: usize,
    samples: usize,
    offsets: &'a [(i32, i32)],
    shade: &'a ShadeParams<'a>,
    /// The plan's lighting kernel.
    features: u32,
    resolve_ns: &'a AtomicU64,
    /// The coarse depth test ([`Culling::coarse_depth`]) and the tiles' occluder
    /// candidates (empty without it).
    coarse: bool,
    occ_first: &'a [u32],
    occ_list: &'a [u32],
    coarse_last: &'a [u32],
}

impl TileJob<'_> {
    /// Rasterizes tile `ti`'s triangles, in submission order, into `vis` (cleared).
    #[inline(never)]
    fn raster(&self, tile: &TileRect, ti: usize, vis: &mut Visibility) {
        vis.clear(self.samples);
        vis.coarse = self.coarse;
        vis.raise_before = self.coarse_last.get(ti).copied().unwrap_or(0);
        let (occluder, occ_z) = self.occluder(tile, ti);
        for (c, chunk) in self.shade.chunks.iter().enumerate() {
            for &i in &chunk.bins[ti] {
                let id = encode(c, i);
                let t = &chunk.tris[i as usize];
                // Behind the occluder at every sample: never the nearest anywhere.
                if occluder != NONE
                    && id != occluder
                    && raster::depth_bounds(tile, t, self.offsets).1 < occ_z
                {
                    continue;
                }
                raster::draw(tile, t, &chunk.big, id, self.offsets, vis);
            }
        }
    }

    /// The tile's occluder: of the triangles that cover every sample of the tile, the one
    /// whose least depth key there is the largest, with that key (`NONE` and -inf when
    /// none). A triangle whose keys in the tile are all below it can win no sample: the
    /// visibility buffer ends up holding, per sample, the largest key and the first
    /// triangle with it, which such a triangle never is, wherever it is submitted.
    fn occluder(&self, tile: &TileRect, ti: usize) -> (u32, f64) {
        let mut best = (NONE, f64::NEG_INFINITY);
        if ti + 1 >= self.occ_first.len() {
            return best;
        }
        let (a, b) = (self.occ_first[ti] as usize, self.occ_first[ti + 1] as usize);
        // An occluder hides others: none to hide in a tile of one triangle.
        if a == b
            || self
                .shade
                .chunks
                .iter()
                .map(|c| c.bins[ti].len())
                .sum::<usize>()
                < 2
        {
            return best;
        }
        for &id in &self.occ_list[a..b] {
            let (c, i) = decode(id);
            let chunk = &self.shade.chunks[c];
            let t = &chunk.tris[i];
            if raster::covers_tile(tile, t, &chunk.big, self.offsets) {
                let lo = raster::depth_bounds(tile, t, self.offsets).0;
                if lo > best.1 {
                    best = (id, lo);
                }
            }
        }
        best
    }

    /// Rasterizes, shades and resolves the tiles of row `ty` that meet the region, into
    /// `out`, the row's slice of the region's image (and `cov`, of its coverage).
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
        let samples = self.samples;
        let first_tx = self.region.x0 as usize / TILE;
        let end_tx = (self.region.x1 as usize).div_ceil(TILE).min(self.tiles_x);
        for tx in first_tx..end_tx {
            let tile = TileRect {
                x: (tx * TILE) as i32,
                y: (ty * TILE) as i32,
                w: (self.width - tx * TILE).min(TILE) as i32,
                h: (self.height - ty * TILE).min(TILE) as i32,
            };
            let Some(clip) = Clip::new(&tile, self.region) else {
                continue;
            };
            let ti = ty * self.tiles_x + tx;
            if self.shade.chunks.iter().all(|c| c.bins[ti].is_empty()) {
                let r0 = Instant::now();
                let start = clip.at(clip.x0, clip.y0);
                fill(&clip.extent(), background, &mut out[start..], clip.stride);
                spent += r0.elapsed();
                if let Some(cov) = cov.as_deref_mut() {
                    for y in clip.y0..clip.y1 {
                        let row = clip.at(clip.x0, y) * samples;
                        cov[row..row + (clip.x1 - clip.x0) * samples].fill(NO_TRIANGLE);
                    }
                }
                continue;
            }
            self.raster(&tile, ti, &mut scratch.vis);
            let tw = tile.w as usize;
            // A group of 8 lanes from tile pixel (gx, y); lanes outside the clip are
            // dropped (through a copy, only at the region's edges).
            let emit = |y: usize, gx: usize, covered, c| {
                if !(clip.y0..clip.y1).contains(&y) {
                    return;
                }
                let (a, b) = (gx.max(clip.x0), (gx + 8).min(tw).min(clip.x1));
                if a >= b {
                    return;
                }
                let dst = &mut out[clip.at(a, y)..][..b - a];
                if a == gx {
                    T::store_lanes(dst, c, covered, background, enc);
                } else {
                    let mut lanes = [background; 8];
                    T::store_lanes(&mut lanes[..b - gx], c, covered, background, enc);
                    dst.copy_from_slice(&lanes[a - gx..b - gx]);
                }
            };
            let (vis, sp) = (&scratch.vis, self.shade);
            if samples == 1 {
                match sp.interp {
                    Interp::Flat => shade::shade_groups::<0, { shade::FLAT }>(&tile, vis, sp, emit),
                    Interp::Gouraud => {
                        shade::shade_groups::<0, { shade::GOURAUD }>(&tile, vis, sp, emit)
                    }
                    Interp::Phong => with_kernel!(self.features, F => {
                        shade::shade_groups::<F, { shade::PHONG }>(&tile, vis, sp, emit)
                    }),
                }
            } else {
                let (n, bg) = (samples, linear_background);
                match sp.interp {
                    Interp::Flat => {
                        shade::shade_samples::<0, { shade::FLAT }>(&tile, vis, n, bg, sp, emit)
                    }
                    Interp::Gouraud => {
                        shade::shade_samples::<0, { shade::GOURAUD }>(&tile, vis, n, bg, sp, emit)
                    }
                    Interp::Phong => with_kernel!(self.features, F => {
                        shade::shade_samples::<F, { shade::PHONG }>(&tile, vis, n, bg, sp, emit)
                    }),
                }
            }
            if let Some(cov) = cov.as_deref_mut() {
                write_coverage(&clip, scratch, samples, self.shade.chunks, cov);
            }
        }
        self.resolve_ns
            .fetch_add(spent.as_nanos() as u64, Ordering::Relaxed);
    }
}

/// Gathers the chunks' occluder candidates by tile (a counting sort into reused buffers):
/// tile `t`'s are `list[first[t] .. first[t + 1]]`.
fn occluder_candidates(
    chunks: &[SetupChunk],
    tiles: usize,
    first: &mut Vec<u32>,
    list: &mut Vec<u32>,
) {
    first.clear();
    first.resize(tiles + 1, 0);
    for chunk in chunks {
        for &(tile, _) in &chunk.large {
            first[tile as usize + 1] += 1;
        }
    }
    for k in 0..tiles {
        first[k + 1] += first[k];
    }
    let total = first[tiles];
    list.clear();
    list.resize(total as usize, 0);
    // Backwards, with first[t + 1] (the end of tile t's range) as the cursor: it ends at
    // the start of the range, so shifting `first` down by one puts every start in place.
    for (c, chunk) in chunks.iter().enumerate().rev() {
        for &(tile, i) in chunk.large.iter().rev() {
            let slot = &mut first[tile as usize + 1];
            *slot -= 1;
            list[*slot as usize] = encode(c, i);
        }
    }
    first.copy_within(1.., 0);
    first[tiles] = total;
}

/// Writes the per-sample source triangle ids (pixel-major) of a tile's clip into its
/// coverage rows.
fn write_coverage(
    clip: &Clip,
    scratch: &TileScratch,
    samples: usize,
    chunks: &[SetupChunk],
    cov: &mut [u32],
) {
    for y in clip.y0..clip.y1 {
        for x in clip.x0..clip.x1 {
            for s in 0..samples {
                let id = scratch.vis.ids[(s * TILE + y) * TILE + x];
                let src = if id == NONE {
                    NO_TRIANGLE
                } else {
                    let (c, i) = decode(id);
                    chunks[c].tris[i].id
                };
                cov[clip.at(x, y) * samples + s] = src;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Every triangle of a cluster that culling drops is one the binner drops anyway (no
    /// setup at all), checked on the real pipeline with culling off; returns the culling
    /// counts.
    fn culled_are_dropped(r: &mut Renderer, scene: &Scene) -> CullStats {
        let mut p = Prepared::new(scene).expect("prepare");
        p.plan.culling.clusters = false;
        let mut px = vec![[0u8; 4]; scene.output.width as usize * scene.output.height as usize];
        r.render_prepared(&p, Target::Rgba8(&mut px, Encoding::Direct), None)
            .expect("frame");
        let mut kept = vec![false; scene.triangle_count()];
        for chunk in &r.chunks {
            for t in &chunk.tris {
                kept[t.id as usize] = true;
            }
        }
        let view = cull::View::new(
            &scene.camera,
            scene.output.width,
            scene.output.height,
            scene.render.cull,
        );
        let mut vis = Vec::new();
        let stats = cull::classify(&p.clusters, &view, &mut vis);
        for (k, v) in p.clusters.list.iter().zip(&vis) {
            if *v != 0 {
                continue;
            }
            let why = if view.outside(k.center, k.half) {
                "outside the frustum"
            } else {
                "facing away"
            };
            for t in k.first_triangle..k.end_triangle {
                if why == "facing away" {
                    // Stronger than needed, and what the margin promises: no snapped
                    // triangle of the cluster has the kept orientation, whether or not it
                    // covers a sample.
                    let v = p.geometry.triangles[t as usize].map(|i| &r.vb.verts[i as usize]);
                    let area = i128::from(v[1].ix - v[0].ix) * i128::from(v[2].iy - v[0].iy)
                        - i128::from(v[1].iy - v[0].iy) * i128::from(v[2].ix - v[0].ix);
                    let kept_side = match scene.render.cull {
                        Cull::Back => area < 0,
                        _ => area > 0,
                    };
                    assert!(
                        !kept_side,
                        "triangle {t} of a cluster culled as facing away snaps to the kept side (area {area}): camera {:?}, cull {:?}",
                        scene.camera, scene.render.cull
                    );
                }
                assert!(
                    !kept[t as usize],
                    "triangle {t} of a cluster culled as {why} ({k:?}) is set up: camera {:?}, cull {:?}, {}x{}",
                    scene.camera, scene.render.cull, scene.output.width, scene.output.height
                );
            }
        }
        stats
    }

    /// Random cameras (a fixed sequence) around dense meshes with sub-pixel triangles at
    /// their silhouettes, at small and large windows, every cull setting, both projections.
    #[test]
    fn culled_clusters_hold_only_triangles_the_binner_drops() {
        let text = r#"
format = 1
[output]
width = 96
height = 64
[render]
shading = "phong"
[[mesh]]
sphere = { radius = 1.0, segments = 256, rings = 128 }
[[mesh]]
torus = { major = 0.9, minor = 0.3, segments = 96, sides = 48 }
translate = [2.2, 0.3, -0.5]
scale = [-1.0, 1.0, 1.0]
[[mesh]]
teapot = { subdivisions = 6 }
translate = [-2.3, -0.6, 0.2]
scale = 0.5
"#;
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let base = Scene::from_str(text, &dir.join("t.toml"), dir).expect("scene");
        let mut r = Renderer::new(2).expect("pool");
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut total = CullStats::default();
        for i in 0..120 {
            let mut s = base.clone();
            let dist = [1.5, 3.0, 8.0, 30.0, 200.0][i % 5];
            let dir = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize_or(DVec3::Z);
            s.camera.eye = dir * dist;
            s.camera.target = DVec3::new(rnd() * 4.0 - 2.0, rnd() - 0.5, rnd() - 0.5);
            s.camera.near = [0.01, 0.5, 1.0][i % 3];
            s.camera.far = dist + 10.0;
            s.render.cull = [Cull::Back, Cull::Front, Cull::None][i % 3];
            if i % 7 == 3 {
                s.camera.projection = crate::scene::Projection::Orthographic { height: 4.0 };
                s.camera.near = -dist;
            }
            if i % 4 == 1 {
                s.output.width = 1000;
                s.output.height = 700;
            }
            let st = culled_are_dropped(&mut r, &s);
            total.clusters += st.clusters;
            total.outside += st.outside;
            total.facing += st.facing;
        }
        assert!(
            total.outside > 0 && total.facing > total.clusters / 20,
            "the cameras should cull by frustum and by facing: {total:?}"
        );
    }
}
