//! The frame driver: every per-frame buffer ([`FrameBuffers`], reused), and the run of the
//! stages for a region of a frame of a prepared scene into a destination: cull and vertex,
//! clip, setup and bin ([`front`]), then one job per row of tiles (raster, shade, store).

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::progress::{Progress, ProgressFn};
use crate::region::Region;
use crate::scene::Encoding;
use crate::{Error, Result};

use super::data::{
    CullStats, Needed, SetupChunk, TILE, Target, TileScratch, VertexBuffers, encode,
};
use super::frame::{FrameContext, TileJob};
use super::framebuffer::swap_red_blue;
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

/// The order of the four bytes of a caller's 8-bit pixel ([`Renderer::render_bytes`](crate::Renderer::render_bytes)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ByteOrder {
    /// Red, green, blue, alpha (PNG, most image libraries).
    Rgba,
    /// Blue, green, red, alpha (what `softbuffer`, `minifb` and most window surfaces take
    /// as a little-endian `0xAARRGGBB` u32).
    Bgra,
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

/// Where a frame's pixels go: image rows `stride` pixels apart.
pub(super) struct Dest<'a> {
    pub(super) target: Target<'a>,
    pub(super) stride: usize,
    pub(super) order: ByteOrder,
}

/// What a frame reports besides its pixels.
pub(super) struct Clocks<'a> {
    pub(super) times: &'a mut StageTimes,
    pub(super) cull_stats: &'a mut CullStats,
    /// The threads the frame runs on (for the resolve time per thread).
    pub(super) threads: usize,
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

impl FrameBuffers {
    /// `region` of one frame of `p` into `dest` and `coverage`, on the current rayon pool,
    /// the tile stages at SIMD level `simd`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn frame(
        &mut self,
        p: &Prepared,
        region: Region,
        dest: Dest,
        coverage: Option<&mut [u32]>,
        clocks: Clocks,
        progress: Option<&ProgressFn>,
        simd: SimdLevel,
    ) -> Result<()> {
        let frame_start = Instant::now();
        let samples = p.scene.output.samples as usize;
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
        let Dest {
            mut target,
            stride,
            order,
        } = dest;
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
            let report = |done: usize| report_rows(progress, done, region_rows, frame_start);
            report(0)?;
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
            // The region's extent in the target: up to its last pixel.
            let extent = (region.height() as usize - 1) * stride + region.width() as usize;
            match &mut target {
                Target::Linear(px) => {
                    let px = &mut px[..extent];
                    rows_parallel(
                        px,
                        rows,
                        coverage,
                        region,
                        stride,
                        samples,
                        |ty, s, out, cov| {
                            if go_on() {
                                run_row!(simd, &job, ty, s, out, cov, Encoding::Direct);
                                row_done();
                            }
                        },
                    )
                }
                Target::Rgba8(px, enc) => {
                    let enc = *enc;
                    let px = &mut px[..extent];
                    rows_parallel(
                        px,
                        rows,
                        coverage,
                        region,
                        stride,
                        samples,
                        |ty, s, out, cov| {
                            if go_on() {
                                run_row!(simd, &job, ty, s, out, cov, enc);
                                if order == ByteOrder::Bgra {
                                    let top = (ty * TILE).max(region.y0 as usize);
                                    let end = ((ty + 1) * TILE).min(region.y1 as usize);
                                    let rw = region.width() as usize;
                                    swap_red_blue(out, end - top, rw, stride);
                                }
                                row_done();
                            }
                        },
                    )
                }
            }
            times.raster_shade = t2.elapsed();
            times.resolve = Duration::from_nanos(resolve_ns.into_inner() / threads as u64);
            if cancelled.into_inner() {
                return Err(Error::Cancelled {
                    done: rows_done.into_inner(),
                    total: region_rows,
                    unit: "tile rows",
                });
            }
            Ok(())
        }
    }
}

/// The renderer's buffers that [`front`] fills.
pub(super) struct FrontBuffers<'a> {
    pub(super) vb: &'a mut VertexBuffers,
    pub(super) chunks: &'a mut Vec<SetupChunk>,
    pub(super) visible: &'a mut Vec<u8>,
    pub(super) times: &'a mut StageTimes,
    pub(super) stats: &'a mut CullStats,
}

/// The frame's context: `p`'s scene, camera, materials, shadows and plan, lit by `kernel`.
pub(super) fn frame_context<'a>(p: &'a Prepared, kernel: &'a LightKernel) -> FrameContext<'a> {
    let plan = &p.plan;
    FrameContext::new(
        p.scene,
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
pub(super) fn front(ctx: &FrameContext, b: FrontBuffers, p: &Prepared, simd: SimdLevel) {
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

/// Runs `f(tile_row, scratch, rows_of_pixels, rows_of_coverage)` for every row of tiles
/// that meets `region` in parallel, each on its own disjoint slices of the region's image
/// (no locks, no unsafe): the first row's slice holds the region's rows down to the next
/// tile row, each later one `TILE` rows (the last fewer).
#[allow(clippy::too_many_arguments)]
fn rows_parallel<T: Send>(
    px: &mut [T],
    scratch: &mut [TileScratch],
    coverage: Option<&mut [u32]>,
    region: Region,
    px_stride: usize,
    samples: usize,
    f: impl Fn(usize, &mut TileScratch, &mut [T], Option<&mut [u32]>) + Sync,
) {
    let (rw, y0) = (region.width() as usize, region.y0 as usize);
    let first_row = y0 / TILE;
    let first_rows = (TILE - y0 % TILE).min(region.height() as usize);
    let split = (first_rows * px_stride).min(px.len());
    let (head, tail) = px.split_at_mut(split);
    let rows = rayon::iter::once(head).chain(tail.par_chunks_mut(TILE * px_stride));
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
/// Reports `done` of `total` rows of tiles to the progress callback, if any; its `Break`
/// becomes [`Error::Cancelled`].
fn report_rows(
    progress: Option<&ProgressFn>,
    done: usize,
    total: usize,
    start: Instant,
) -> Result<()> {
    let cancelled = Error::Cancelled {
        done,
        total,
        unit: "tile rows",
    };
    match progress.map(|f| {
        f(Progress {
            done,
            total,
            unit: "tile rows",
            elapsed: start.elapsed(),
        })
    }) {
        Some(std::ops::ControlFlow::Break(())) => Err(cancelled),
        _ => Ok(()),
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
