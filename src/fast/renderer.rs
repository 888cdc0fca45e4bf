//! The renderer, the fast path's public face: its threads, SIMD level, progress callback
//! and the doors a caller renders through, onto the frame driver ([`super::driver`]).

use std::sync::Arc;

use crate::output::{Frame, Image, NO_TRIANGLE, Rgba8Image};
use crate::progress::ProgressFn;
use crate::region::Region;
use crate::scene::{Encoding, Scene};
use crate::{Error, Result, memory};

use super::data::{CullStats, PLANE, SampleOffsets, TILE, Target, TileRect, encode};
use super::driver::{
    ByteOrder, Clocks, Dest, FrameBuffers, FrontBuffers, SimdLevel, StageTimes, frame_context,
    front,
};
use super::prepared::Prepared;
use super::raster;

/// The fast renderer with its threads and reusable buffers.
pub struct Renderer {
    pool: Pool,
    threads: usize,
    /// The SIMD level of the tile stages.
    simd: SimdLevel,
    pub(super) buffers: FrameBuffers,
    /// Wall time of each stage of the last frame.
    pub times: StageTimes,
    /// What cluster culling dropped in the last frame (zero with it off).
    pub cull_stats: CullStats,
    /// Called as rows of tiles finish ([`crate::progress`]); `None`: no reports.
    progress: Option<Box<ProgressFn>>,
}

/// The threads a [`Renderer`] runs its frames on.
enum Pool {
    /// Its own pool, or one the caller shares with it.
    Pool(Arc<rayon::ThreadPool>),
    /// Whatever rayon pool the calling thread is in (rayon's global pool outside any).
    Current,
}

/// The shape of a caller's pixel buffer: `height` rows of `width` pixels, each row
/// starting `stride` bytes after the one before (at least a row's bytes; a multiple of the
/// pixel's size). The buffer holds at least `(height - 1) * stride` bytes plus one row;
/// bytes between rows are left as they are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelLayout {
    /// Pixels per row: the scene's `output.width`.
    pub width: u32,
    /// Rows: the scene's `output.height`.
    pub height: u32,
    /// Bytes from the start of one row to the start of the next.
    pub stride: usize,
}

impl PixelLayout {
    /// Rows of exactly `width` pixels of `pixel_bytes` each, no padding.
    pub fn packed(width: u32, height: u32, pixel_bytes: usize) -> PixelLayout {
        PixelLayout {
            width,
            height,
            stride: width as usize * pixel_bytes,
        }
    }

    /// The layout's stride in pixels of `pixel_bytes`, after checking it against the
    /// pixels drawn (`region` of the scene's frame) and a buffer of `len` bytes.
    fn stride_pixels(
        &self,
        scene: &Scene,
        region: Region,
        pixel_bytes: usize,
        len: usize,
    ) -> Result<usize> {
        let (w, h) = (region.width(), region.height());
        if (self.width, self.height) != (w, h) {
            let o = &scene.output;
            let (what, want) = if (w, h) == (o.width, o.height) {
                (
                    "the scene renders",
                    "the scene's output.width x output.height",
                )
            } else {
                ("the region is", "the region's width x height")
            };
            return Err(Error::Buffer(format!(
                "the buffer is {}x{} pixels but {what} {w}x{h}; make the layout {want}",
                self.width, self.height
            )));
        }
        let row = w as usize * pixel_bytes;
        if self.stride < row || !self.stride.is_multiple_of(pixel_bytes) {
            return Err(Error::Buffer(format!(
                "a row stride of {} bytes for rows of {w} pixels of {pixel_bytes} bytes; use \
                 a stride of at least {row} bytes and a multiple of {pixel_bytes}",
                self.stride
            )));
        }
        let need = (h as usize - 1) * self.stride + row;
        if len < need {
            return Err(Error::Buffer(format!(
                "a buffer of {len} bytes for {h} rows {} bytes apart; it needs at least \
                 {need} bytes",
                self.stride
            )));
        }
        Ok(self.stride / pixel_bytes)
    }
}

/// The pixel buffers [`Renderer::render_new`] allocates for a frame.
trait Owned: memory::Zeroable + Send {
    fn target(pixels: &mut [Self], encoding: Encoding) -> Target<'_>;
}

impl Owned for [f32; 4] {
    fn target(pixels: &mut [Self], _: Encoding) -> Target<'_> {
        Target::Linear(pixels)
    }
}

impl Owned for [u8; 4] {
    fn target(pixels: &mut [Self], encoding: Encoding) -> Target<'_> {
        Target::Rgba8(pixels, encoding)
    }
}

impl Renderer {
    /// A renderer that runs its frames on `pool`, a rayon pool the caller owns and may
    /// share with other work and other renderers (no threads of its own).
    pub fn on_pool(pool: Arc<rayon::ThreadPool>) -> Renderer {
        Renderer::with_pool(pool.current_num_threads(), Pool::Pool(pool))
    }

    /// A renderer that runs its frames on whatever rayon pool calls it (rayon's global
    /// pool when called from outside any): for an application that already runs rayon.
    pub fn on_current_pool() -> Renderer {
        Renderer::with_pool(rayon::current_num_threads(), Pool::Current)
    }

    fn with_pool(threads: usize, pool: Pool) -> Renderer {
        Renderer {
            threads,
            pool,
            simd: SimdLevel::best(),
            buffers: FrameBuffers::default(),
            times: StageTimes::default(),
            cull_stats: CullStats::default(),
            progress: None,
        }
    }

    /// Runs `f` on the renderer's threads.
    fn install<R: Send>(pool: &Pool, f: impl FnOnce() -> R + Send) -> R {
        match pool {
            Pool::Pool(p) => p.install(f),
            Pool::Current => f(),
        }
    }

    /// A renderer on `threads` worker threads of its own (0: one per core).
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
        Ok(Renderer::on_pool(Arc::new(pool)))
    }

    /// Reports the progress of every later frame to `f` (once the geometry is binned, then
    /// per finished row of tiles, from the workers), which may cancel the frame; `None`
    /// stops the reports. See [`crate::progress`].
    pub fn set_progress(&mut self, f: Option<Box<ProgressFn>>) {
        self.progress = f;
    }

    /// The worker threads frames run on.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The SIMD level the tile stages run at ([`SimdLevel::best`] unless set).
    pub fn simd_level(&self) -> SimdLevel {
        self.simd
    }

    /// Runs later frames' tile stages at `level` where this build runs it on this CPU
    /// ([`SimdLevel::available`]), else at [`SimdLevel::Build`]; returns the level now in
    /// effect. The bytes are the same at every level: this is for measuring them.
    pub fn set_simd_level(&mut self, level: SimdLevel) -> SimdLevel {
        self.simd = if level.available() {
            level
        } else {
            SimdLevel::Build
        };
        self.simd
    }

    /// Per cluster of the last frame's scene (its clusters): 1 where it was
    /// drawn, 0 where culling dropped it (stale with cluster culling off).
    pub fn visible(&self) -> &[u8] {
        &self.buffers.visible
    }

    /// Renders a scene to a linear image with its coverage (convenience: prepares the scene
    /// each call; use [`Renderer::render_prepared`] for repeated frames).
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let (pixels, coverage) = self.render_new::<[f32; 4]>(scene, true)?;
        Ok(Frame {
            image: Image {
                width: scene.output.width,
                height: scene.output.height,
                pixels,
            },
            samples: scene.output.samples,
            coverage,
        })
    }

    /// Renders a scene to a linear image, without the per-sample coverage (what an
    /// offline render wants: at 16384 x 16384 x 16 samples the coverage alone would be
    /// 16 GiB).
    pub fn render_image(&mut self, scene: &Scene) -> Result<Image> {
        let (pixels, _) = self.render_new::<[f32; 4]>(scene, false)?;
        Ok(Image {
            width: scene.output.width,
            height: scene.output.height,
            pixels,
        })
    }

    /// Renders a scene straight into encoded RGBA8 (the scene's encoding), what a PNG
    /// needs: a quarter of the memory of [`Renderer::render_image`] and no conversion
    /// afterwards; the bytes are those of the linear image encoded by the format's rule
    /// (`tests/targets.rs`).
    pub fn render_rgba8(&mut self, scene: &Scene) -> Result<Rgba8Image> {
        let (pixels, _) = self.render_new::<[u8; 4]>(scene, false)?;
        Ok(Rgba8Image {
            width: scene.output.width,
            height: scene.output.height,
            pixels,
        })
    }

    /// The one path behind [`Renderer::render`], [`Renderer::render_image`] and
    /// [`Renderer::render_rgba8`]: prepare, check the memory, allocate the pixels (and the
    /// coverage, if asked), render.
    fn render_new<T: Owned>(
        &mut self,
        scene: &Scene,
        coverage: bool,
    ) -> Result<(Vec<T>, Vec<u32>)> {
        let prepared = Prepared::new(scene)?;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        let samples = if coverage {
            scene.output.samples as usize
        } else {
            0
        };
        memory::check(
            memory::bytes_of::<T>(w * h) + memory::bytes_of::<u32>(w * h * samples),
            if coverage {
                "the frame and its coverage"
            } else {
                "the frame"
            },
        )?;
        let mut pixels = memory::zeroed::<T>(w * h, "the frame")?;
        let mut ids = memory::alloc(w * h * samples, NO_TRIANGLE, "the coverage")?;
        let target = T::target(&mut pixels, scene.output.encoding);
        self.render_prepared(&prepared, target, coverage.then_some(&mut ids[..]))?;
        Ok((pixels, ids))
    }

    /// Renders one frame of a prepared scene into a caller's buffer of 8-bit pixels:
    /// `layout` rows (its width and height the scene's), bytes in `order`, encoded by
    /// `encoding` (the scene's `output.encoding`, or another). Only the pixels are written,
    /// not the bytes between rows. A buffer too small for the layout, or a stride below a
    /// row or not a multiple of 4, is an [`Error::Buffer`].
    pub fn render_bytes(
        &mut self,
        p: &Prepared,
        bytes: &mut [u8],
        layout: PixelLayout,
        order: ByteOrder,
        encoding: Encoding,
    ) -> Result<()> {
        let full = Region::full(p.scene.output.width, p.scene.output.height);
        self.render_bytes_region(p, full, bytes, layout, order, encoding)
    }

    /// Renders the pixels of `region` of a prepared scene's frame into a caller's buffer
    /// of 8-bit pixels, as [`Renderer::render_bytes`] does the whole frame: `layout` rows
    /// (its width and height the region's), the same bytes as those pixels of the whole
    /// frame (as [`Renderer::render_region`]). A region outside the frame or empty, or a
    /// buffer that does not fit the layout, is an error.
    pub fn render_bytes_region(
        &mut self,
        p: &Prepared,
        region: Region,
        bytes: &mut [u8],
        layout: PixelLayout,
        order: ByteOrder,
        encoding: Encoding,
    ) -> Result<()> {
        region.check(p.scene.output.width, p.scene.output.height)?;
        let stride = layout.stride_pixels(p.scene, region, 4, bytes.len())?;
        let (pixels, _) = bytes.as_chunks_mut::<4>();
        let target = Target::Rgba8(pixels, encoding);
        self.render_dest(
            p,
            region,
            Dest {
                target,
                stride,
                order,
            },
            None,
        )
    }

    /// Renders one frame of a prepared scene into a caller's buffer of linear RGBA f32
    /// (alpha 1), 16 bytes a pixel, `layout.stride` bytes (a multiple of 16) from row to
    /// row; errors as [`Renderer::render_bytes`].
    pub fn render_floats(
        &mut self,
        p: &Prepared,
        floats: &mut [f32],
        layout: PixelLayout,
    ) -> Result<()> {
        let full = Region::full(p.scene.output.width, p.scene.output.height);
        let stride = layout.stride_pixels(p.scene, full, 16, std::mem::size_of_val(floats))?;
        let (pixels, _) = floats.as_chunks_mut::<4>();
        let target = Target::Linear(pixels);
        let order = ByteOrder::Rgba;
        self.render_dest(
            p,
            full,
            Dest {
                target,
                stride,
                order,
            },
            None,
        )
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
        target: Target,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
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
        let stride = region.width() as usize;
        let order = ByteOrder::Rgba;
        self.render_dest(
            p,
            region,
            Dest {
                target,
                stride,
                order,
            },
            coverage,
        )
    }

    /// Renders `region` of a frame into `dest` (checked against the region by the caller).
    fn render_dest(
        &mut self,
        p: &Prepared,
        region: Region,
        dest: Dest,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let Renderer {
            pool,
            threads,
            simd,
            buffers,
            times,
            cull_stats,
            progress,
        } = self;
        let clocks = Clocks {
            times,
            cull_stats,
            threads: *threads,
        };
        let simd = *simd;
        let progress = progress.as_deref();
        // One job into the pool per frame (rayon's injector allocates a block per 63).
        Renderer::install(pool, || {
            buffers.frame(p, region, dest, coverage, clocks, progress, simd)
        })
    }
}

impl Renderer {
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
        let Renderer {
            pool,
            buffers,
            times,
            cull_stats,
            simd,
            ..
        } = self;
        let simd = *simd;
        buffers.kernel.update(&p.lighting);
        let FrameBuffers {
            kernel,
            vb,
            chunks,
            visible,
            ..
        } = buffers;
        let ctx = frame_context(p, kernel);
        let (tiles_x, tiles_y) = (ctx.tiles_x, ctx.tiles_y);
        Renderer::install(pool, || {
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
                sink.counts.resize(PLANE * samples, 0);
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
                                sink.counts[s * PLANE + y * TILE + x];
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}
