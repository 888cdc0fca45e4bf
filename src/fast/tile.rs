//! The tile job: one row of tiles, each rasterized, shaded and stored in turn (raster ->
//! shade -> store, the stages of `super::raster`, `super::shade` and
//! `super::framebuffer`), empty tiles filled with the background.
//!
//! Takes the frame's [`TileJob`] (the frame's context, the setup chunks with their bins,
//! the region) and a row's slices of the target image and the coverage; gives the row's
//! pixels (or, for debugging, the coverage counts of its samples in place of pixels).
//! Compiled once per SIMD level, like the stages it drives.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use super::aov;
use super::data::{
    AovRows, NONE, PLANE, SetupChunk, TILE, TileRect, TileScratch, Visibility, decode, encode,
};
use super::frame::TileJob;
use super::framebuffer::{Pixel, fill};
use super::kernel::with_kernel;
use super::raster;
use super::shade::{self, Groups};
use super::simd::{V3, at_level, cast, f32x8, i32x8};
use crate::output::NO_TRIANGLE;
use crate::region::Region;
use crate::scene::{Encoding, Shading};

#[derive(Clone, Copy, Debug)]
struct Clip {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    /// Index in the row's slice of pixel (x0, y0).
    start: usize,
    /// The region's width: one image row of the coverage.
    stride: usize,
    /// Pixels from one image row to the next in the target (the region's width or more).
    px_stride: usize,
}

impl Clip {
    /// The part of `tile` inside `region`, or `None` where they do not meet.
    fn new(tile: &TileRect, region: Region, px_stride: usize) -> Option<Clip> {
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
            px_stride,
        })
    }

    /// The index of tile pixel (x, y) (inside the clip) in the row's coverage slice
    /// (times the samples).
    #[inline(always)]
    fn at(&self, x: usize, y: usize) -> usize {
        (y - self.y0) * self.stride + x - self.x0 + self.start
    }

    /// The clip's tile pixels: its columns and its rows.
    fn pixels(&self) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        (self.x0..self.x1, self.y0..self.y1)
    }

    /// The index of tile pixel (x, y) (inside the clip) in the row's pixel slice.
    #[inline(always)]
    fn px(&self, x: usize, y: usize) -> usize {
        (y - self.y0) * self.px_stride + x - self.x0 + self.start
    }
}

/// Empty tiles next to each other in a row of tiles, to be filled with the background
/// as one rectangle: `w` x `h` pixels from index `start` of the row's slice.
#[derive(Clone, Copy)]
struct BackgroundRun {
    start: usize,
    w: usize,
    h: usize,
}

impl BackgroundRun {
    /// The two runs as one where `next` continues this one to the right; else this one
    /// (which is then complete).
    fn joined(self, next: BackgroundRun) -> std::result::Result<BackgroundRun, BackgroundRun> {
        if self.start + self.w == next.start && self.h == next.h {
            Ok(BackgroundRun {
                w: self.w + next.w,
                ..self
            })
        } else {
            Err(self)
        }
    }

    /// Fills the run in `out` (rows `px_stride` apart); returns the time it took.
    fn fill<T: Copy>(self, out: &mut [T], background: T, px_stride: usize) -> Duration {
        let r0 = Instant::now();
        let rect = TileRect {
            x: 0,
            y: 0,
            w: self.w as i32,
            h: self.h as i32,
        };
        // At the level's width: the fill is a loop the compiler vectorizes.
        at_level(
            #[inline(always)]
            || fill(&rect, background, &mut out[self.start..], px_stride),
        );
        r0.elapsed()
    }
}

/// Where a tile's shaded groups go: the tile's pixels of the row's slice of the region's
/// image, each group of 8 lanes from tile pixel (gx, y), lanes outside the clip dropped.
struct GroupStore<'a, T> {
    clip: &'a Clip,
    out: &'a mut [T],
    /// The tile's width.
    tw: usize,
    /// The tile lies wholly inside the region and is whole groups wide: every group is
    /// stored whole, with no clip to test.
    whole: bool,
    background: T,
    enc: Encoding,
    /// Flat shading: the pixels of the tile's triangles made so far, by id modulo
    /// [`FLAT_PIXELS`] (id [`NONE`]: an empty slot).
    flat_pixels: [(u32, T); FLAT_PIXELS],
}

/// How many triangles' flat pixels a tile keeps at once.
const FLAT_PIXELS: usize = 16;

impl<'a, T: Pixel> GroupStore<'a, T> {
    fn new(
        clip: &'a Clip,
        tile: &TileRect,
        out: &'a mut [T],
        background: T,
        enc: Encoding,
    ) -> Self {
        let tw = tile.w as usize;
        let whole = (clip.x0, clip.y0, clip.x1, clip.y1) == (0, 0, tw, tile.h as usize)
            && tw.is_multiple_of(8);
        GroupStore {
            clip,
            out,
            tw,
            whole,
            background,
            enc,
            flat_pixels: [(NONE, background); FLAT_PIXELS],
        }
    }

    /// Triangle `id`'s pixel in its flat colour `colour(id)`, made once per tile (while
    /// its slot keeps it) as a lane of [`Pixel::from_lanes`] makes it.
    #[inline(always)]
    fn flat_pixel(&mut self, id: u32, colour: &impl Fn(u32) -> [f32; 3]) -> T {
        let slot = &mut self.flat_pixels[id as usize % FLAT_PIXELS];
        if slot.0 != id {
            *slot = (id, T::from_lanes(V3::splat(colour(id)), self.enc)[0]);
        }
        slot.1
    }

    /// Where the group from tile pixel (gx, y) goes in `out`.
    #[inline(always)]
    fn dst(&mut self, y: usize, gx: usize) -> Dst<'_, T> {
        let clip = self.clip;
        if self.whole {
            let at = y * clip.px_stride + gx + clip.start;
            return match self.out.get_mut(at..at + 8).map(<&mut [T; 8]>::try_from) {
                Some(Ok(d)) => Dst::Whole(d),
                _ => Dst::Outside,
            };
        }
        if !(clip.y0..clip.y1).contains(&y) {
            return Dst::Outside;
        }
        let (a, b) = (gx.max(clip.x0), (gx + 8).min(self.tw).min(clip.x1));
        if a < b {
            Dst::Part(&mut self.out[clip.px(a, y)..][..b - a], a - gx)
        } else {
            Dst::Outside
        }
    }
}

/// A group's pixels in a tile's store: all 8 (one fixed-size store, the tile wholly inside
/// the region), those inside the clip with the first lane they show, or none.
enum Dst<'a, T> {
    Whole(&'a mut [T; 8]),
    Part(&'a mut [T], usize),
    Outside,
}

impl<T: Pixel> Groups for GroupStore<'_, T> {
    /// Inlined into the shading loop: a call per group cost more than the store.
    #[inline(always)]
    fn group(&mut self, y: usize, gx: usize, covered: f32x8, c: V3) {
        let (bg, enc) = (self.background, self.enc);
        match self.dst(y, gx) {
            Dst::Whole(dst) => T::store_lanes(dst, c, covered, bg, enc),
            Dst::Part(dst, 0) => T::store_lanes(dst, c, covered, bg, enc),
            Dst::Part(dst, first) => {
                // The region starts inside the group: its lanes from `first`, by a copy.
                let end = first + dst.len();
                let mut lanes = [bg; 8];
                T::store_lanes(&mut lanes[..end], c, covered, bg, enc);
                dst.copy_from_slice(&lanes[first..end]);
            }
            Dst::Outside => {}
        }
    }

    #[inline(always)]
    fn flat(&mut self, y: usize, gx: usize, ids: [u32; 8], colour: impl Fn(u32) -> [f32; 3]) {
        let idv: i32x8 = cast(ids);
        let mut left = idv.simd_ne(i32x8::splat(NONE as i32)).to_bitmask();
        let mut lanes = [self.background; 8];
        while left != 0 {
            let id = ids[left.trailing_zeros() as usize];
            let on = idv.simd_eq(i32x8::splat(id as i32)).to_bitmask();
            left &= !on;
            T::put_lanes(&mut lanes, self.flat_pixel(id, &colour), on);
        }
        match self.dst(y, gx) {
            Dst::Whole(dst) => *dst = lanes,
            Dst::Part(dst, first) => dst.copy_from_slice(&lanes[first..first + dst.len()]),
            Dst::Outside => {}
        }
    }

    #[inline(always)]
    fn flat_run(
        &mut self,
        y: usize,
        gx: (usize, usize),
        id: u32,
        colour: impl Fn(u32) -> [f32; 3],
    ) {
        let px = self.flat_pixel(id, &colour);
        for gx in (gx.0..gx.1).step_by(8) {
            match self.dst(y, gx) {
                Dst::Whole(dst) => *dst = [px; 8],
                Dst::Part(dst, _) => dst.fill(px),
                Dst::Outside => {}
            }
        }
    }
}

/// Rasterizes tile `ti`'s `triangles` binned triangles, in submission order, into
/// `vis` (cleared).
#[inline(never)]
fn raster(job: &TileJob, tile: &TileRect, ti: usize, triangles: usize, vis: &mut Visibility) {
    at_level(
        #[inline(always)]
        || {
            let offsets = job.ctx.offsets.subpixel();
            vis.clear(job.ctx.samples);
            vis.coarse = job.coarse;
            vis.raise_before = job.coarse_last.get(ti).copied().unwrap_or(0);
            let (occluder, occ_z) = occluder(job, tile, ti, triangles);
            for (c, chunk) in job.chunks.iter().enumerate() {
                for &i in &chunk.bins[ti] {
                    let id = encode(c, i);
                    let t = &chunk.tris[i as usize];
                    // Behind the occluder at every sample: never the nearest anywhere.
                    if occluder != NONE
                        && id != occluder
                        && raster::depth_bounds(tile, t, offsets).1 < occ_z
                    {
                        continue;
                    }
                    raster::draw(tile, t, &chunk.big, id, offsets, vis);
                }
            }
        },
    )
}

/// The tile's occluder: of the triangles that cover every sample of the tile, the one
/// whose least depth key there is the largest, with that key (`NONE` and -inf when
/// none). A triangle whose keys in the tile are all below it can win no sample: the
/// visibility buffer ends up holding, per sample, the largest key and the first
/// triangle with it, which such a triangle never is, wherever it is submitted. The
/// tile has `triangles` binned triangles.
fn occluder(job: &TileJob, tile: &TileRect, ti: usize, triangles: usize) -> (u32, f64) {
    let mut best = (NONE, f64::NEG_INFINITY);
    if ti + 1 >= job.occ_first.len() {
        return best;
    }
    let (a, b) = (job.occ_first[ti] as usize, job.occ_first[ti + 1] as usize);
    // An occluder hides others: none to hide in a tile of one triangle.
    if a == b || triangles < 2 {
        return best;
    }
    let offsets = job.ctx.offsets.subpixel();
    for &id in &job.occ_list[a..b] {
        let (c, i) = decode(id);
        let chunk = &job.chunks[c];
        let t = &chunk.tris[i];
        if raster::covers_tile(tile, t, &chunk.big, offsets) {
            let lo = raster::depth_bounds(tile, t, offsets).0;
            if lo > best.1 {
                best = (id, lo);
            }
        }
    }
    best
}

/// Rasterizes, shades and resolves the tiles of row `ty` that meet the region, into
/// `out`, the row's slice of the region's image of pixels encoded by `enc` (and `cov`, of
/// its coverage; `aovs`, of its AOVs).
pub fn run<T: Pixel>(
    job: &TileJob,
    ty: usize,
    scratch: &mut TileScratch,
    out: &mut [T],
    (mut cov, mut aovs): (Option<&mut [u32]>, AovRows),
    enc: Encoding,
) {
    at_level(
        #[inline(always)]
        || {
            let ctx = job.ctx;
            let background = T::from_linear(ctx.background, enc);
            let mut spent = Duration::ZERO;
            // Empty tiles side by side are filled as one rectangle.
            let mut pending: Option<BackgroundRun> = None;
            let samples = ctx.samples;
            let (width, height) = (ctx.width as usize, ctx.height as usize);
            let first_tx = job.region.x0 as usize / TILE;
            let end_tx = (job.region.x1 as usize).div_ceil(TILE).min(ctx.tiles_x);
            for tx in first_tx..end_tx {
                let tile = TileRect {
                    x: (tx * TILE) as i32,
                    y: (ty * TILE) as i32,
                    w: (width - tx * TILE).min(TILE) as i32,
                    h: (height - ty * TILE).min(TILE) as i32,
                };
                let Some(clip) = Clip::new(&tile, job.region, job.px_stride) else {
                    continue;
                };
                let ti = ty * ctx.tiles_x + tx;
                if job.counts {
                    count(job, &tile, ti, &clip, scratch, cov.as_deref_mut());
                    continue;
                }
                let triangles = job.chunks.iter().map(|c| c.bins[ti].len()).sum();
                if triangles == 0 {
                    let run = BackgroundRun {
                        start: clip.px(clip.x0, clip.y0),
                        w: clip.x1 - clip.x0,
                        h: clip.y1 - clip.y0,
                    };
                    pending = match pending.map(|p| p.joined(run)) {
                        Some(Ok(joined)) => Some(joined),
                        Some(Err(done)) => {
                            spent += done.fill(out, background, clip.px_stride);
                            Some(run)
                        }
                        None => Some(run),
                    };
                    if let Some(cov) = cov.as_deref_mut() {
                        for y in clip.y0..clip.y1 {
                            let row = clip.at(clip.x0, y) * samples;
                            cov[row..row + (clip.x1 - clip.x0) * samples].fill(NO_TRIANGLE);
                        }
                    }
                    if job.aov.is_some() {
                        aov::background(clip.pixels(), |x, y| clip.at(x, y), &mut aovs);
                    }
                    continue;
                }
                raster(job, &tile, ti, triangles, &mut scratch.vis);
                let mut store = GroupStore::new(&clip, &tile, &mut *out, background, enc);
                shade_tile(job, &tile, &scratch.vis, triangles, &mut store);
                if let Some(cov) = cov.as_deref_mut() {
                    write_coverage(&clip, scratch, samples, job.chunks, cov);
                }
                if let Some(src) = &job.aov {
                    let at = |x, y| clip.at(x, y);
                    let origin = (tile.x as usize, tile.y as usize);
                    aov::write(job, src, origin, clip.pixels(), &scratch.vis, at, &mut aovs);
                }
            }
            if let Some(run) = pending {
                spent += run.fill(out, background, job.px_stride);
            }
            job.resolve_ns
                .fetch_add(spent.as_nanos() as u64, Ordering::Relaxed);
        },
    )
}

/// Shades tile `tile`'s `triangles` binned triangles from its visibility buffer `vis`
/// into `store`, with the frame's shading mode and kernel.
#[inline(always)]
fn shade_tile<T: Pixel>(
    job: &TileJob,
    tile: &TileRect,
    vis: &Visibility,
    triangles: usize,
    store: &mut GroupStore<T>,
) {
    let (ctx, chunks) = (job.ctx, job.chunks);
    if ctx.samples == 1 {
        match ctx.shading {
            Shading::Flat => shade::shade_groups::<0, { Shading::Flat as u8 }>(
                tile, vis, triangles, ctx, chunks, store,
            ),
            Shading::Gouraud => shade::shade_groups::<0, { Shading::Gouraud as u8 }>(
                tile, vis, triangles, ctx, chunks, store,
            ),
            Shading::Phong => with_kernel!(ctx.features, F => {
                shade::shade_groups::<F, { Shading::Phong as u8 }>(tile, vis, triangles, ctx, chunks, store)
            }),
        }
    } else {
        match ctx.shading {
            Shading::Flat => shade::shade_samples::<0, { Shading::Flat as u8 }>(
                tile, vis, triangles, ctx, chunks, store,
            ),
            Shading::Gouraud => shade::shade_samples::<0, { Shading::Gouraud as u8 }>(
                tile, vis, triangles, ctx, chunks, store,
            ),
            Shading::Phong => with_kernel!(ctx.features, F => {
                shade::shade_samples::<F, { Shading::Phong as u8 }>(tile, vis, triangles, ctx, chunks, store)
            }),
        }
    }
}

/// The debug coverage counts of a tile's clip into its coverage rows (pixel-major): how
/// many of its binned triangles cover each sample, every one rasterized into the
/// counting sink (no depth test, no occluder), nothing shaded, in the row's reused plane
/// buffer (`scratch.counts`); without coverage rows there is nothing to count into.
fn count(
    job: &TileJob,
    tile: &TileRect,
    ti: usize,
    clip: &Clip,
    scratch: &mut TileScratch,
    cov: Option<&mut [u32]>,
) {
    let Some(cov) = cov else { return };
    at_level(
        #[inline(always)]
        || {
            let samples = job.ctx.samples;
            let offsets = job.ctx.offsets.subpixel();
            let mut sink = raster::CoverageCount {
                counts: std::mem::take(&mut scratch.counts),
            };
            sink.counts.clear();
            sink.counts.resize(PLANE * samples, 0);
            for (c, chunk) in job.chunks.iter().enumerate() {
                for &i in &chunk.bins[ti] {
                    let t = &chunk.tris[i as usize];
                    raster::draw(tile, t, &chunk.big, encode(c, i), offsets, &mut sink);
                }
            }
            for y in clip.y0..clip.y1 {
                for x in clip.x0..clip.x1 {
                    for s in 0..samples {
                        cov[clip.at(x, y) * samples + s] = sink.counts[s * PLANE + y * TILE + x];
                    }
                }
            }
            scratch.counts = sink.counts;
        },
    )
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
                let id = scratch.vis.ids[s * PLANE + y * TILE + x];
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
