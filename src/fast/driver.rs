//! The frame driver: every per-frame buffer ([`FrameBuffers`], reused), and the run of the
//! stages for a region of a frame of a prepared scene into a checked destination
//! ([`Target`]): cull and vertex, then per chunk clip, setup, light flat and bin
//! ([`front`]), then one job per row of tiles (raster, shade, store), written once for
//! every pixel kind ([`RowJobs::run`]); the debug coverage counts take the same walk,
//! rasterized into counts, not shaded.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::iter::Either;
use rayon::prelude::*;

use crate::progress::{Progress, ProgressFn};
use crate::region::Region;
use crate::scene::Encoding;
use crate::{Error, Result};

use super::data::{
    AovRows, CullStats, Needed, SetupChunk, TILE, TileScratch, VertexBuffers, encode,
};
use super::dest::{ByteOrder, Pixels, Target};
use super::frame::{AovSource, FrameContext, TileJob};
use super::framebuffer::{Pixel, swap_red_blue};
use super::kernel::LightKernel;
use super::prepared::Prepared;
use super::{avx2, chunk, cull, tile, vertex};

/// Wall time of each stage of the last frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// Cluster culling and the vertex stage.
    pub vertex: Duration,
    /// Clipping, setup and binning.
    pub setup_bin: Duration,
    /// Rasterization, shading and the resolve into the image.
    pub raster_shade: Duration,
    /// Part of `raster_shade` spent filling empty tiles with the background (summed over
    /// threads, divided by the thread count). A shaded group is resolved, encoded and
    /// stored by the shading loop itself, which is not counted here.
    pub resolve: Duration,
}

/// The SIMD code a [`Renderer`](crate::Renderer)'s tile stages (raster, shade and store: nearly all of a
/// frame's time) run. Every level gives the same bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdLevel {
    /// As the build's target features make it: two SSE2 halves per 8 lanes in a default
    /// x86-64 build, AVX2 in one for `-C target-cpu=x86-64-v3` or above.
    Build,
    /// 256-bit AVX2 lanes with FMA, chosen at run time: in an x86-64 build without those
    /// features, on a CPU that has them.
    Avx2Fma,
}

impl SimdLevel {
    /// The fastest level this build runs on this CPU (what a [`Renderer`](crate::Renderer) starts with).
    pub fn best() -> SimdLevel {
        if SimdLevel::Avx2Fma.available() {
            SimdLevel::Avx2Fma
        } else {
            SimdLevel::Build
        }
    }

    /// Whether this build can run the level on this CPU.
    pub fn available(self) -> bool {
        match self {
            SimdLevel::Build => true,
            SimdLevel::Avx2Fma => avx2::available(),
        }
    }

    /// The level in words, for reports: its lanes and where they were chosen.
    pub fn describe(self) -> &'static str {
        match self {
            SimdLevel::Avx2Fma => "avx2+fma (chosen at run time)",
            SimdLevel::Build if cfg!(all(target_feature = "avx2", target_feature = "fma")) => {
                "avx2+fma (build)"
            }
            SimdLevel::Build if cfg!(target_arch = "x86_64") => "sse2 (build)",
            SimdLevel::Build => "the build's (wide)",
        }
    }
}

/// The per-frame buffers the stages fill, kept between frames: a repeated frame of a
/// prepared scene allocates nothing.
#[derive(Default)]
pub(super) struct FrameBuffers {
    pub(super) kernel: LightKernel,
    pub(super) vb: VertexBuffers,
    pub(super) chunks: Vec<SetupChunk>,
    pub(super) rows: Vec<TileScratch>,
    /// Per cluster: may draw this frame (1) or culled (0).
    pub(super) visible: Vec<u8>,
    /// Per tile, the candidates for its occluder (encoded setup ids):
    /// `occ_list[occ_first[tile] .. occ_first[tile + 1]]`.
    pub(super) occ_first: Vec<u32>,
    pub(super) occ_list: Vec<u32>,
    /// Per tile, its last triangle that uses the coarse depth test (0: none).
    pub(super) coarse_last: Vec<u32>,
}

/// What a frame reports besides its pixels.
pub(super) struct Clocks<'a> {
    pub(super) times: &'a mut StageTimes,
    pub(super) cull_stats: &'a mut CullStats,
    /// The threads the frame runs on (for the resolve time per thread).
    pub(super) threads: usize,
}

impl FrameBuffers {
    /// One frame of `p` into `target` (its region of the frame, pixels and coverage), on
    /// the current rayon pool, the tile stages at SIMD level `simd`.
    pub(super) fn frame(
        &mut self,
        p: &Prepared,
        target: Target,
        clocks: Clocks,
        progress: Option<&ProgressFn>,
        simd: SimdLevel,
    ) -> Result<()> {
        let frame_start = Instant::now();
        let (region, stride) = (target.region, target.stride);
        // The rows of tiles that meet the region.
        let first_row = region.y0 as usize / TILE;
        let region_rows = (region.y1 as usize - 1) / TILE + 1 - first_row;
        self.kernel.update(&p.lighting);
        let FrameBuffers {
            kernel,
            vb,
            chunks,
            rows,
            visible,
            occ_first,
            occ_list,
            coarse_last,
        } = self;
        let Clocks {
            times,
            cull_stats,
            threads,
        } = clocks;
        let ctx = frame_context(p, kernel);
        {
            front(
                &ctx,
                FrontBuffers {
                    vb,
                    chunks,
                    visible,
                    times,
                    stats: cull_stats,
                },
                p,
                simd,
            );
            let rows_progress = RowProgress::new(progress, region_rows, frame_start);
            rows_progress.report(0)?;
            let t2 = Instant::now();
            if p.plan.culling.coarse_depth {
                coarse_candidates(chunks, ctx.tiles(), occ_first, occ_list, coarse_last);
            } else {
                occ_first.clear();
                coarse_last.clear();
            }
            // Raster, shade, resolve: one job per row of tiles.
            rows.resize_with(region_rows, TileScratch::default);
            let resolve_ns = AtomicU64::new(0);
            let job = TileJob {
                ctx: &ctx,
                chunks,
                region,
                px_stride: stride,
                coarse: p.plan.culling.coarse_depth,
                occ_first,
                occ_list,
                coarse_last,
                resolve_ns: &resolve_ns,
                counts: matches!(target.pixels, Pixels::Counts),
                aov: target.aovs.any().then_some(AovSource {
                    geometry: &p.geometry,
                    verts: &vb.verts,
                }),
            };
            let extras = (target.coverage, target.aovs);
            RowJobs::new(&job, simd, &rows_progress).run_all(rows, target.pixels, extras);
            times.raster_shade = t2.elapsed();
            times.resolve = Duration::from_nanos(resolve_ns.into_inner() / threads as u64);
            rows_progress.finish()
        }
    }
}

/// Runs a row of tiles' job ([`tile::run`]'s arguments) at SIMD level `$simd`.
macro_rules! run_row {
    ($simd:expr, $($arg:expr),* $(,)?) => {
        if $simd == SimdLevel::Avx2Fma {
            avx2::tile::run($($arg),*)
        } else {
            tile::run($($arg),*)
        }
    };
}

/// The rows of tiles of a frame's region, to run: their shared job, the SIMD level and
/// the progress.
struct RowJobs<'a> {
    job: &'a TileJob<'a>,
    simd: SimdLevel,
    progress: &'a RowProgress<'a>,
}

impl<'a> RowJobs<'a> {
    fn new(job: &'a TileJob<'a>, simd: SimdLevel, progress: &'a RowProgress<'a>) -> Self {
        RowJobs {
            job,
            simd,
            progress,
        }
    }

    /// Every row of tiles into `pixels` (their kind picks the instance of [`Self::run`]),
    /// the coverage and the AOVs, one `scratch` each.
    fn run_all(&self, scratch: &mut [TileScratch], pixels: Pixels, coverage: Extras) {
        let job = self.job;
        let (region, stride) = (job.region, job.px_stride);
        // The region's extent in the pixels: up to its last pixel.
        let extent = (region.height() as usize - 1) * stride + region.width() as usize;
        let keep = |_: usize, _: &mut [[u8; 4]]| {};
        match pixels {
            Pixels::Linear(px) => self.run(
                scratch,
                Some(&mut px[..extent]),
                coverage,
                Encoding::Direct,
                |_, _| {},
            ),
            Pixels::Rgba8(px, enc, ByteOrder::Rgba) => {
                self.run(scratch, Some(&mut px[..extent]), coverage, enc, keep)
            }
            Pixels::Rgba8(px, enc, ByteOrder::Bgra) => {
                let swap = |ty: usize, out: &mut [[u8; 4]]| {
                    let top = (ty * TILE).max(region.y0 as usize);
                    let end = ((ty + 1) * TILE).min(region.y1 as usize);
                    swap_red_blue(out, end - top, region.width() as usize, stride);
                };
                self.run(scratch, Some(&mut px[..extent]), coverage, enc, swap)
            }
            // Counts write the coverage rows only (the pixel kind is any).
            Pixels::Counts => self.run(scratch, None, coverage, Encoding::Direct, keep),
        }
    }

    /// Every row of tiles, in parallel, into `px` (pixels of kind `T` in encoding `enc`;
    /// none for the coverage counts) and `coverage`; `after(tile_row, its_pixels)` runs
    /// on each row's pixels once they are stored. Rows after a cancel are skipped.
    /// (`T` is a pixel of both levels' tile stages: one trait where the build has AVX2,
    /// the AVX2 level's own copy besides where it is compiled a second time.)
    fn run<T: Pixel + avx2::Pixel>(
        &self,
        scratch: &mut [TileScratch],
        px: Option<&mut [T]>,
        coverage: Extras,
        enc: Encoding,
        after: impl Fn(usize, &mut [T]) + Sync,
    ) {
        let (job, simd) = (self.job, self.simd);
        let (region, stride, samples) = (job.region, job.px_stride, job.ctx.samples);
        rows_parallel(
            px,
            scratch,
            coverage,
            region,
            stride,
            samples,
            |ty, s, out, extras| {
                if self.progress.go_on() {
                    run_row!(simd, job, ty, s, out, extras, enc);
                    after(ty, out);
                    self.progress.row_done();
                }
            },
        )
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

/// The frame's context: `p`'s scene, camera, materials, shadows and plan, lit by `kernel`.
fn frame_context<'a>(p: &'a Prepared, kernel: &'a LightKernel) -> FrameContext<'a> {
    let plan = &p.plan;
    FrameContext::new(
        p.scene(),
        &p.camera,
        kernel,
        &p.materials,
        p.shadows.as_ref(),
        plan.features,
        plan.linear,
    )
}

/// The stages before the tiles, on the calling pool thread: cluster culling, the vertex
/// stage, then per chunk of triangles clip -> setup -> light flat -> bin ([`chunk::run`]).
/// The culling time counts as vertex time.
fn front(ctx: &FrameContext, b: FrontBuffers, p: &Prepared, simd: SimdLevel) {
    let FrontBuffers {
        vb,
        chunks,
        visible,
        times,
        stats,
    } = b;
    // Cluster culling, then the vertex stage.
    let t0 = Instant::now();
    let needed = if p.plan.culling.clusters {
        let view = cull::View::new(&p.camera, ctx.width, ctx.height, ctx.cull);
        *stats = cull::classify(&p.clusters, &view, visible);
        Some(Needed {
            clusters: &p.clusters,
            visible,
        })
    } else {
        *stats = CullStats::default();
        None
    };
    if simd == SimdLevel::Avx2Fma {
        avx2::vertex::run(&p.geometry, ctx, needed, vb);
    } else {
        vertex::run(&p.geometry, ctx, needed, vb);
    }
    let t1 = Instant::now();
    // Per chunk: clip -> setup -> light flat -> bin.
    if simd == SimdLevel::Avx2Fma {
        avx2::chunk::run(&p.geometry, vb, ctx, needed, chunks);
    } else {
        chunk::run(&p.geometry, vb, ctx, needed, chunks);
    }
    let t2 = Instant::now();
    times.vertex = t1 - t0;
    times.setup_bin = t2 - t1;
}

/// The coverage and AOV buffers of a region, or of a row of tiles' slices of them.
type Extras<'a> = (Option<&'a mut [u32]>, AovRows<'a>);

/// Runs `f(tile_row, scratch, rows_of_pixels, rows_of_coverage_and_aovs)` for every row
/// of tiles that meets `region` in parallel, each on its own disjoint slices of the
/// region's image (no locks, no unsafe): the first row's slice holds the region's rows
/// down to the next tile row, each later one `TILE` rows (the last fewer). Without pixels
/// (`px` `None`) each row's pixel slice is empty; without coverage (or an AOV) its slice is
/// `None`.
fn rows_parallel<T: Send>(
    px: Option<&mut [T]>,
    scratch: &mut [TileScratch],
    (coverage, aovs): Extras,
    region: Region,
    px_stride: usize,
    samples: usize,
    f: impl Fn(usize, &mut TileScratch, &mut [T], Extras) + Sync,
) {
    let (rw, y0) = (region.width() as usize, region.y0 as usize);
    let first_row = y0 / TILE;
    let first_rows = (TILE - y0 % TILE).min(region.height() as usize);
    let n = scratch.len();
    // The first row's and each later row's values of a buffer of `per` values a pixel.
    let first = |per: usize| first_rows * rw * per;
    let step = |per: usize| TILE * rw * per;
    let px_rows = tile_rows(px, first_rows * px_stride, TILE * px_stride, n);
    let cov_rows = tile_rows(coverage, first(samples), step(samples), n);
    let aov_rows = tile_rows(aovs.depth, first(1), step(1), n)
        .zip(tile_rows(aovs.normals, first(3), step(3), n))
        .zip(tile_rows(aovs.mesh_ids, first(1), step(1), n))
        .zip(tile_rows(aovs.triangle_ids, first(1), step(1), n))
        .map(|(((depth, normals), mesh_ids), triangle_ids)| AovRows {
            depth,
            normals,
            mesh_ids,
            triangle_ids,
        });
    px_rows
        .zip(scratch.par_iter_mut())
        .zip(cov_rows.zip(aov_rows))
        .enumerate()
        .for_each(|(k, ((p, s), c))| f(first_row + k, s, p.unwrap_or_default(), c));
}

/// A buffer's slices by row of tiles: its first `first` items, then `step` items each
/// (the last fewer); without a buffer, `n` times `None`.
fn tile_rows<T: Send>(
    buf: Option<&mut [T]>,
    first: usize,
    step: usize,
    n: usize,
) -> impl IndexedParallelIterator<Item = Option<&mut [T]>> {
    match buf {
        Some(b) => {
            let (head, tail) = b.split_at_mut(first.min(b.len()));
            let rows = rayon::iter::once(head).chain(tail.par_chunks_mut(step));
            Either::Left(rows.map(Some))
        }
        None => Either::Right((0..n).into_par_iter().map(|_| None)),
    }
}

/// A frame's progress by rows of tiles: reported to the callback, if any, whose `Break`
/// cancels the frame; once cancelled, rows not yet begun are skipped. Without a
/// callback, a load of a flag per row.
struct RowProgress<'a> {
    progress: Option<&'a ProgressFn>,
    total: usize,
    start: Instant,
    cancelled: AtomicBool,
    done: AtomicUsize,
}

impl<'a> RowProgress<'a> {
    fn new(progress: Option<&'a ProgressFn>, total: usize, start: Instant) -> Self {
        RowProgress {
            progress,
            total,
            start,
            cancelled: AtomicBool::new(false),
            done: AtomicUsize::new(0),
        }
    }

    /// Reports `done` of the rows to the callback, if any; its `Break` becomes
    /// [`Error::Cancelled`].
    fn report(&self, done: usize) -> Result<()> {
        let (total, unit) = (self.total, "tile rows");
        let elapsed = self.start.elapsed();
        match self.progress.map(|f| {
            f(Progress {
                done,
                total,
                unit,
                elapsed,
            })
        }) {
            Some(std::ops::ControlFlow::Break(())) => Err(Error::Cancelled { done, total, unit }),
            _ => Ok(()),
        }
    }

    /// Whether to run the next row (not after a cancel).
    fn go_on(&self) -> bool {
        !self.cancelled.load(Ordering::Relaxed)
    }

    /// A row finished: reported, and a `Break` cancels the rows after it.
    fn row_done(&self) {
        if self.progress.is_some() {
            let d = self.done.fetch_add(1, Ordering::Relaxed) + 1;
            if self.report(d).is_err() {
                self.cancelled.store(true, Ordering::Relaxed);
            }
        }
    }

    /// The frame's end: [`Error::Cancelled`] with the rows done if it was cancelled.
    fn finish(self) -> Result<()> {
        if self.cancelled.into_inner() {
            return Err(Error::Cancelled {
                done: self.done.into_inner(),
                total: self.total,
                unit: "tile rows",
            });
        }
        Ok(())
    }
}
/// The coarse depth test's per-tile inputs: the occluder candidates by tile (into
/// `first`, `list`) and each tile's last triangle that uses the coarse test.
fn coarse_candidates(
    chunks: &[SetupChunk],
    tiles: usize,
    first: &mut Vec<u32>,
    list: &mut Vec<u32>,
    coarse_last: &mut Vec<u32>,
) {
    occluder_candidates(chunks, tiles, first, list);
    coarse_last.clear();
    coarse_last.resize(tiles, 0);
    for (c, chunk) in chunks.iter().enumerate() {
        for &(tile, i) in &chunk.coarse {
            let last = &mut coarse_last[tile as usize];
            *last = (*last).max(encode(c, i));
        }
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
