//! Binning: a chunk's setups, in order, appended to the lists of the tiles their pixel
//! boxes touch. Chunks are binned apart (in parallel); a tile later walks chunk 0's list,
//! then chunk 1's, ..., so the merged order is the submission order whatever the thread
//! count (the chunking depends only on the scene).
//!
//! Takes a chunk's setups (their pixel boxes only) and the frame's tile grid; gives the
//! chunk's per-tile lists, and for the coarse depth test the tiles where a setup's box
//! is large enough for it and the tiles the box holds whole (occluder candidates).
//! Integer work on the boxes, no lanes: compiled once, for every SIMD level.

use super::data::{SetupChunk, TILE_SHIFT, TriSetup, uses_coarse};
use super::frame::FrameContext;

/// Bins every setup of `chunk` into its tile lists (sized to the frame's tiles, emptied
/// first) and notes its large boxes.
pub fn bin(ctx: &FrameContext, chunk: &mut SetupChunk) {
    chunk.bins.resize_with(ctx.tiles(), Vec::new);
    for b in &mut chunk.bins {
        b.clear();
    }
    chunk.large.clear();
    chunk.coarse.clear();
    let SetupChunk {
        tris,
        bins,
        large,
        coarse,
        ..
    } = chunk;
    let tiles_x = ctx.tiles_x as i32;
    let s = TILE_SHIFT;
    for (i, t) in tris.iter().enumerate() {
        // Most triangles of a dense mesh lie in one tile: one list, no loops.
        let (tx0, ty0) = (t.x0 >> s, t.y0 >> s);
        if tx0 == t.x1 >> s && ty0 == t.y1 >> s {
            bins[(ty0 * tiles_x + tx0) as usize].push(i as u32);
        } else {
            for ty in ty0..=(t.y1 >> s) {
                for tx in tx0..=(t.x1 >> s) {
                    bins[(ty * tiles_x + tx) as usize].push(i as u32);
                }
            }
        }
        if uses_coarse(t.x1 - t.x0 + 1, t.y1 - t.y0 + 1) {
            note_large(ctx, i, t, coarse, large);
        }
    }
}

/// A large box's tiles (setup `i`'s, `t`): into `coarse` those where the box's part uses
/// the coarse depth test, into `large` those it holds whole, each as (tile, `i`).
#[inline(never)]
fn note_large(
    ctx: &FrameContext,
    i: usize,
    t: &TriSetup,
    coarse: &mut Vec<(u32, u32)>,
    large: &mut Vec<(u32, u32)>,
) {
    let shift = TILE_SHIFT;
    let tile = 1i32 << shift;
    let tiles_x = ctx.tiles_x as i32;
    let (w, h) = (ctx.width as i32, ctx.height as i32);
    // The tiles where the box's part uses the coarse depth test.
    for ty in (t.y0 >> shift)..=(t.y1 >> shift) {
        let bh = t.y1.min((ty << shift) + tile - 1) - t.y0.max(ty << shift) + 1;
        for tx in (t.x0 >> shift)..=(t.x1 >> shift) {
            let bw = t.x1.min((tx << shift) + tile - 1) - t.x0.max(tx << shift) + 1;
            if uses_coarse(bw, bh) {
                coarse.push(((ty * tiles_x + tx) as u32, i as u32));
            }
        }
    }
    if (t.x1 - t.x0 + 1 < tile && t.x1 < w - 1) || (t.y1 - t.y0 + 1 < tile && t.y1 < h - 1) {
        return;
    }
    // Tiles [a, b] along an axis whose span [a 64, min(a 64 + 63, size - 1)] lies in
    // [lo, hi].
    let span = |lo: i32, hi: i32, size: i32| {
        let a = (lo + tile - 1) >> shift;
        let b = if hi >= size - 1 {
            (size - 1) >> shift
        } else {
            ((hi + 1) >> shift) - 1
        };
        (a, b)
    };
    let (tx0, tx1) = span(t.x0, t.x1, w);
    let (ty0, ty1) = span(t.y0, t.y1, h);
    for ty in ty0..=ty1 {
        for tx in tx0..=tx1 {
            large.push(((ty * tiles_x + tx) as u32, i as u32));
        }
    }
}
