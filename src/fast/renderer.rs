//! The renderer, the fast path's public face: its threads, SIMD level and progress
//! callback, and the one render call ([`Renderer::render`] of a prepared scene into a
//! [`Dest`]) with two conveniences for a scene, onto the frame driver ([`super::driver`]).

use std::sync::Arc;

use crate::output::{Frame, Image, NO_TRIANGLE, Rgba8Image};
use crate::progress::ProgressFn;
use crate::scene::Scene;
use crate::{Error, Result, memory};

use super::data::CullStats;
use super::dest::Dest;
use super::driver::{Clocks, FrameBuffers, SimdLevel, StageTimes};
use super::prepared::Prepared;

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
    /// Called as rows of tiles finish ([`crate::ProgressFn`]); `None`: no reports.
    progress: Option<Box<ProgressFn>>,
}

/// The threads a [`Renderer`] runs its frames on.
enum Pool {
    /// Its own pool, or one the caller shares with it.
    Pool(Arc<rayon::ThreadPool>),
    /// Whatever rayon pool the calling thread is in (rayon's global pool outside any).
    Current,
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
        Ok(Renderer::on_pool(Renderer::start_pool(threads)?))
    }

    /// The pool [`Renderer::new`] makes: `threads` workers (0: one per core), named
    /// `machband-i`, every one started now (threads start lazily) so that no frame pays
    /// for it and frames after the first allocate nothing. For a caller that also needs
    /// the pool itself, e.g. to run a render as a job in it ([`Renderer::on_pool`]).
    pub fn start_pool(threads: usize) -> Result<Arc<rayon::ThreadPool>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("machband-{i}"))
            .build()
            .map_err(|e| Error::Threads {
                threads,
                message: e.to_string(),
            })?;
        pool.broadcast(|_| ());
        Ok(Arc::new(pool))
    }

    /// Reports the progress of every later frame to `f` (once the geometry is binned, then
    /// per finished row of tiles, from the workers), which may cancel the frame; `None`
    /// stops the reports. See [`Progress`](crate::Progress) and [`crate::ProgressFn`].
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

    /// Renders one frame of a prepared scene into `dest`: its pixels (a caller's 8-bit
    /// or linear buffer, or an owned image the render sizes), its region of the frame
    /// (the whole frame by default) and, if asked, the coverage ids (or, for debugging,
    /// the coverage counts in place of pixels); see [`Dest`]. A buffer that does not fit
    /// the region, or a region outside the frame or empty, is an error and nothing is
    /// written. Allocates nothing after the first frame (an owned image: unless its size
    /// changes). With a progress callback ([`Renderer::set_progress`]) the frame reports
    /// per row of tiles and may be cancelled ([`Error::Cancelled`]).
    pub fn render(&mut self, p: &Prepared, dest: Dest<'_>) -> Result<()> {
        let target = dest.target(p.scene())?;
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
        Renderer::install(pool, || buffers.frame(p, target, clocks, progress, simd))
    }

    /// Renders a scene straight into an encoded RGBA8 image (the scene's encoding), what
    /// a PNG needs (convenience: prepares a copy of the scene each call; for repeated
    /// frames prepare it once, [`Prepared::new`], and [`Renderer::render`] it into
    /// [`Dest::image`]).
    pub fn render_rgba8(&mut self, scene: &Scene) -> Result<Rgba8Image> {
        let p = Prepared::new(scene.clone())?;
        let mut image = Rgba8Image::default();
        self.render(&p, Dest::image(&mut image))?;
        Ok(image)
    }

    /// Renders a scene to a linear image with its coverage, the source triangle of every
    /// sample (convenience, as [`Renderer::render_rgba8`]; for a linear image without
    /// the coverage, which a large frame cannot afford, render into
    /// [`Dest::linear_image`]).
    pub fn render_frame(&mut self, scene: &Scene) -> Result<Frame> {
        let p = Prepared::new(scene.clone())?;
        let o = &scene.output;
        let n = o.width as usize * o.height as usize;
        let ids = n * o.samples as usize;
        memory::check(
            memory::bytes_of::<[f32; 4]>(n) + memory::bytes_of::<u32>(ids),
            "the frame and its coverage",
        )?;
        let mut coverage = memory::alloc(ids, NO_TRIANGLE, "the coverage")?;
        let mut image = Image::default();
        self.render(&p, Dest::linear_image(&mut image).coverage(&mut coverage))?;
        Ok(Frame {
            image,
            samples: o.samples,
            coverage,
        })
    }
}
