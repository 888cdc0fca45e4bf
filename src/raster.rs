//! Raster: one tile's visibility. Each binned triangle (in submission order) is tested
//! against the tile's samples with its exact edge functions, 8 pixels per `i32x8`
//! instruction, stepping incrementally along rows; the depth key plane decides visibility
//! (strictly nearer wins, so the first submitted stays on ties). The result is a depth
//! and triangle-id buffer per sample: shading happens afterwards, on visible samples only.
//!
//! Per tile and edge, the edge is classified on the triangle's box within the tile: an
//! edge with every sample inside is replaced by the constant "inside" edge, a triangle with
//! an edge that excludes the whole box is skipped. A crossing edge's values within a
//! 64-pixel tile are then bounded by 64 (|ga| + |gb|) < 2^31, which is what makes i32
//! lanes exact (see [`crate::setup::SMALL_EXTENT`]).

use crate::setup::{BigEdges, TriSetup};
use crate::simd::{cast, f32x8, i32x8, i64x4, imask};

/// Tile edge in pixels (a power of two). 64: a tile's depth and id buffers (32 KiB at one
/// sample) stay in L1/L2 while each triangle of its bin is drawn, and bins stay short.
pub const TILE_SHIFT: u32 = 6;
pub const TILE: usize = 1 << TILE_SHIFT;

/// A tile's place in the window.
#[derive(Clone, Copy, Debug)]
pub struct TileRect {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

/// Per-sample visibility of one tile, sample-major: index `(s * TILE + y) * TILE + x`.
#[derive(Clone, Debug, Default)]
pub struct Visibility {
    pub depth: Vec<f32>,
    /// Encoded setup index ([`encode`]) or [`NONE`].
    pub ids: Vec<u32>,
    /// Tile rows [lo, hi) drawn into since the last clear.
    rows: (u32, u32),
    /// The coarse depth bound: with `coarse`, per sample plane and 8x8 block of the tile
    /// (index `s * 64 + (y / 8) * 8 + x / 8`), a key no stored key of the block is below
    /// (the farthest drawn; -inf while a sample of the block is empty). A triangle whose
    /// keys over a block are all at or below it cannot win a sample there.
    pub coarse: bool,
    floor: Vec<f32>,
    /// Per sample plane, the blocks drawn into since their floor was computed.
    stale: Vec<u64>,
}

/// Blocks (8x8 pixels) per tile side.
const BLOCKS: usize = TILE / 8;

pub const NONE: u32 = u32::MAX;

/// Where rasterized fragments go: 8 consecutive samples of a tile row at buffer index
/// `i` (multiple of 8), the lanes inside the triangle, their depth keys and the id.
pub trait Fragments {
    fn fragments(&mut self, i: usize, inside: f32x8, z: f32x8, id: i32x8);
    /// A triangle will draw into tile rows y0..=y1.
    #[inline(always)]
    fn touch_rows(&mut self, _y0: usize, _y1: usize) {}
    /// Whether the sink keeps a coarse depth bound (a depth test sink; not a counter).
    #[inline(always)]
    fn coarse(&self) -> bool {
        false
    }
    /// The coarse bound of 8x8 block `block` of sample plane `s` (see [`Visibility`]).
    #[inline(always)]
    fn block_floor(&mut self, _s: usize, _block: usize) -> f32 {
        f32::NEG_INFINITY
    }
    /// Fragments may have been stored into the blocks of `mask` of sample plane `s`.
    #[inline(always)]
    fn touch_blocks(&mut self, _s: usize, _mask: u64) {}
}

impl Fragments for Visibility {
    #[inline(always)]
    fn touch_rows(&mut self, y0: usize, y1: usize) {
        self.rows.0 = self.rows.0.min(y0 as u32);
        self.rows.1 = self.rows.1.max(y1 as u32 + 1);
    }

    #[inline(always)]
    fn coarse(&self) -> bool {
        self.coarse
    }

    /// Recomputed from the depth buffer when the block was drawn into since.
    #[inline]
    fn block_floor(&mut self, s: usize, block: usize) -> f32 {
        if self.stale[s] >> block & 1 != 0 {
            self.stale[s] &= !(1u64 << block);
            let (by, bx) = (block / BLOCKS, block % BLOCKS);
            let base = s * TILE * TILE + by * 8 * TILE + bx * 8;
            let mut m = f32x8::splat(f32::INFINITY);
            for r in 0..8 {
                let row: [f32; 8] = self.depth[base + r * TILE..][..8]
                    .try_into()
                    .expect("8 lanes");
                m = m.min(f32x8::new(row));
            }
            let m = m.to_array().into_iter().fold(f32::INFINITY, f32::min);
            self.floor[s * BLOCKS * BLOCKS + block] = m;
        }
        self.floor[s * BLOCKS * BLOCKS + block]
    }

    #[inline(always)]
    fn touch_blocks(&mut self, s: usize, mask: u64) {
        self.stale[s] |= mask;
    }

    /// The depth test: a lane wins where it is inside and strictly nearer.
    #[inline(always)]
    fn fragments(&mut self, i: usize, inside: f32x8, z: f32x8, id: i32x8) {
        let dslot: &mut [f32; 8] = (&mut self.depth[i..i + 8]).try_into().expect("8 lanes");
        let old = f32x8::new(*dslot);
        let win = inside & z.simd_gt(old);
        if win.any() {
            *dslot = win.select(z, old).to_array();
            let islot: &mut [u32; 8] = (&mut self.ids[i..i + 8]).try_into().expect("8 lanes");
            let oid: i32x8 = cast(*islot);
            *islot = cast(cast::<f32x8, i32x8>(win).select(id, oid));
        }
    }
}

/// A debug sink: how many triangles cover each sample (after culling, before any depth
/// test), same layout as [`Visibility`]. A watertight mesh covers each sample once.
#[derive(Clone, Debug, Default)]
pub struct CoverageCount {
    pub counts: Vec<u32>,
}

impl Fragments for CoverageCount {
    #[inline]
    fn fragments(&mut self, i: usize, inside: f32x8, _z: f32x8, _id: i32x8) {
        let bits = inside.to_bitmask();
        for (l, c) in self.counts[i..i + 8].iter_mut().enumerate() {
            *c += (bits >> l) & 1;
        }
    }
}

/// Encodes (chunk, index within chunk) into one id.
#[inline]
pub fn encode(chunk: usize, index: u32) -> u32 {
    ((chunk as u32) << 16) | index
}

#[inline]
pub fn decode(id: u32) -> (usize, usize) {
    ((id >> 16) as usize, (id & 0xffff) as usize)
}

impl Visibility {
    /// Makes every sample empty again. Only the rows the last tile drew into are reset
    /// (the buffer stays clean outside them), so a tile that a few small triangles touch
    /// costs little.
    pub fn clear(&mut self, samples: usize) {
        let n = TILE * TILE * samples;
        if self.depth.len() != n {
            self.depth.clear();
            self.depth.resize(n, f32::NEG_INFINITY);
            self.ids.clear();
            self.ids.resize(n, NONE);
        } else if self.rows.0 < self.rows.1 {
            let (lo, hi) = (self.rows.0 as usize * TILE, self.rows.1 as usize * TILE);
            for s in 0..samples {
                let plane = s * TILE * TILE;
                self.depth[plane + lo..plane + hi].fill(f32::NEG_INFINITY);
                self.ids[plane + lo..plane + hi].fill(NONE);
            }
        }
        self.rows = (TILE as u32, 0);
        // Every sample is empty again: every floor is -inf, and exact.
        self.floor.clear();
        self.floor
            .resize(BLOCKS * BLOCKS * samples, f32::NEG_INFINITY);
        self.stale.clear();
        self.stale.resize(samples, 0);
    }

    /// The tile rows that may hold fragments: [lo, hi).
    pub fn dirty_rows(&self) -> (usize, usize) {
        (self.rows.0 as usize, self.rows.1 as usize)
    }
}

fn ceil_div_256(v: i64) -> i64 {
    v.div_euclid(256) + i64::from(v.rem_euclid(256) != 0)
}

fn ceil_div_256_wide(v: i128) -> i128 {
    v.div_euclid(256) + i128::from(v.rem_euclid(256) != 0)
}

const IOTA: [i32; 8] = [0, 1, 2, 3, 4, 5, 6, 7];
const IOTA_F: [f32; 8] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// The depth keys `draw` computes for one triangle, sample plane and tile, in f32 and in
/// this operation order (the one place it is written): per row `dy` below the first row
/// `zrow = z0 + zdy (fy0 + dy)`, per group `dgx` pixels right of the first group and lane
/// `l`, `(zrow + zdx (fx0 + dgx)) + zdx l`. [`DepthEval::bounds`] bounds these values, so a
/// change here must change it too.
#[derive(Clone, Copy, Debug)]
pub struct DepthEval {
    fx0: f32,
    fy0: f32,
    zdx: f32,
    zdy: f32,
    z0: f32,
    zlane: f32x8,
}

impl DepthEval {
    /// For the first group starting at pixel column `x_start`, the first row `ry0`, the
    /// sample offset (ox, oy) in 1/256 pixel.
    #[inline(always)]
    pub fn new(t: &TriSetup, x_start: i32, ry0: i32, ox: i32, oy: i32) -> DepthEval {
        let (zdx, zdy, z0) = (t.depth[0], t.depth[1], t.depth[2]);
        DepthEval {
            fx0: (x_start as f32 + 0.5 + ox as f32 / 256.0) - t.rx,
            fy0: (ry0 as f32 + 0.5 + oy as f32 / 256.0) - t.ry,
            zdx,
            zdy,
            z0,
            zlane: f32x8::splat(zdx) * f32x8::new(IOTA_F),
        }
    }

    #[inline(always)]
    fn row(&self, dy: i32) -> f32 {
        self.z0 + self.zdy * (self.fy0 + dy as f32)
    }

    #[inline(always)]
    fn lanes(&self, zrow: f32, dgx: i32) -> f32x8 {
        f32x8::splat(zrow + self.zdx * (self.fx0 + dgx as f32)) + self.zlane
    }

    /// Bounds (lo, hi) on every key [`DepthEval::lanes`] gives for rows `dy` in
    /// [dy0, dy1] and groups `dgx` in [g0, g1] (all 8 lanes). The exact plane's extremes
    /// over that box, widened by 2^-20 of the largest magnitude an intermediate can take:
    /// the eight f32 roundings of the evaluation each err by at most 2^-24 of it.
    /// Non-finite planes give NaN or infinite bounds, which never skip anything.
    #[inline]
    pub fn bounds(&self, dy0: i32, dy1: i32, g0: i32, g1: i32) -> (f64, f64) {
        let (zdx, zdy, z0) = (f64::from(self.zdx), f64::from(self.zdy), f64::from(self.z0));
        let (fx, fy) = (f64::from(self.fx0), f64::from(self.fy0));
        let (ya, yb) = (zdy * (fy + f64::from(dy0)), zdy * (fy + f64::from(dy1)));
        let (xa, xb) = (zdx * (fx + f64::from(g0)), zdx * (fx + f64::from(g1) + 7.0));
        let mag = z0.abs() + ya.abs().max(yb.abs()) + xa.abs().max(xb.abs()) + 8.0 * zdx.abs();
        let err = mag * (1.0 / 1_048_576.0);
        (
            z0 + ya.min(yb) + xa.min(xb) - err,
            z0 + ya.max(yb) + xa.max(xb) + err,
        )
    }
}

/// The range of the exact edge value `px a + py b - K` over the pixel box (K from the
/// edge's `base` and the sample offset): (value at (rx0, ry0), least, greatest).
#[inline(always)]
fn edge_range(a: i64, b: i64, base: i64, (ox, oy): (i32, i32), r: [i32; 4]) -> (i64, i64, i64) {
    let [rx0, rx1, ry0, ry1] = r;
    let kk = ceil_div_256(base - i64::from(ox) * a - i64::from(oy) * b);
    let e = i64::from(rx0) * a + i64::from(ry0) * b - kk;
    let dx = i64::from(rx1 - rx0) * a;
    let dy = i64::from(ry1 - ry0) * b;
    (e, e + dx.min(0) + dy.min(0), e + dx.max(0) + dy.max(0))
}

fn edge_range_wide(
    a: i128,
    b: i128,
    base: i128,
    (ox, oy): (i32, i32),
    r: [i32; 4],
) -> (i128, i128, i128) {
    let [rx0, rx1, ry0, ry1] = r;
    let kk = ceil_div_256_wide(base - i128::from(ox) * a - i128::from(oy) * b);
    let v = i128::from(rx0) * a + i128::from(ry0) * b - kk;
    let dx = i128::from(rx1 - rx0) * a;
    let dy = i128::from(ry1 - ry0) * b;
    (v, v + dx.min(0) + dy.min(0), v + dx.max(0) + dy.max(0))
}

/// Whether triangle `t` covers every sample of the tile (its box holds the tile and each
/// edge has every sample of it inside), by the same exact edge arithmetic as `draw`.
pub fn covers_tile(
    tile: &TileRect,
    t: &TriSetup,
    big: &[BigEdges],
    offsets: &[(i32, i32)],
) -> bool {
    let r = [tile.x, tile.x + tile.w - 1, tile.y, tile.y + tile.h - 1];
    if t.x0 > r[0] || t.x1 < r[1] || t.y0 > r[2] || t.y1 < r[3] {
        return false;
    }
    offsets.iter().all(|&o| {
        (0..3).all(|k| {
            if t.big == u32::MAX {
                edge_range(i64::from(t.ga[k]), i64::from(t.gb[k]), t.base[k], o, r).1 >= 0
            } else {
                let e = &big[t.big as usize];
                edge_range_wide(i128::from(e.ga[k]), i128::from(e.gb[k]), e.base[k], o, r).1 >= 0
            }
        })
    })
}

/// Bounds (lo, hi) on every depth key `draw` computes for `t` in the tile, over all
/// sample planes.
pub fn depth_bounds(tile: &TileRect, t: &TriSetup, offsets: &[(i32, i32)]) -> (f64, f64) {
    let rx0 = t.x0.max(tile.x);
    let rx1 = t.x1.min(tile.x + tile.w - 1);
    let ry0 = t.y0.max(tile.y);
    let ry1 = t.y1.min(tile.y + tile.h - 1);
    if rx0 > rx1 || ry0 > ry1 {
        return (f64::INFINITY, f64::NEG_INFINITY);
    }
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
    let mut out = (f64::INFINITY, f64::NEG_INFINITY);
    for &(ox, oy) in offsets {
        let ev = DepthEval::new(t, tile.x + gx0, ry0, ox, oy);
        let (lo, hi) = ev.bounds(0, ry1 - ry0, 0, (lx1 & !7) - gx0);
        // NaN stays NaN (min/max would drop it): such a bound must decide nothing.
        if lo.is_nan() || hi.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        out = (out.0.min(lo), out.1.max(hi));
    }
    out
}

/// A triangle drawn with the coarse depth test at least this many pixels of its box in
/// a tile: below, the tests would cost more than the groups they can skip.
const COARSE_MIN_PIXELS: i32 = 256;

/// The blocks (bit `by * 8 + bx`) that the pixel box [lx0, lx1] x [ly0, ly1] of a tile
/// meets.
#[inline(always)]
fn block_mask(lx0: i32, lx1: i32, ly0: i32, ly1: i32) -> u64 {
    let (bx0, bx1, by0, by1) = (lx0 >> 3, lx1 >> 3, ly0 >> 3, ly1 >> 3);
    let cols = ((1u64 << (bx1 + 1)) - 1) & !((1u64 << bx0) - 1);
    let rows = (0x0101_0101_0101_0101u64 << (8 * by0)) & (u64::MAX >> (8 * (7 - by1)));
    cols * rows
}

/// Draws triangle `t` (encoded id `id`) into the tile's visibility buffer. `offsets` are
/// the sample offsets from the pixel centre in 1/256 pixel. With a sink that keeps the
/// coarse depth bound, a large triangle tests each 8x8 block of each band of 8 rows first
/// and skips the blocks where none of its keys is above the block's floor (no sample
/// there could pass the depth test, which is strict).
pub fn draw(
    tile: &TileRect,
    t: &TriSetup,
    big: &[BigEdges],
    id: u32,
    offsets: &[(i32, i32)],
    vis: &mut impl Fragments,
) {
    let rx0 = t.x0.max(tile.x);
    let rx1 = t.x1.min(tile.x + tile.w - 1);
    let ry0 = t.y0.max(tile.y);
    let ry1 = t.y1.min(tile.y + tile.h - 1);
    if rx0 > rx1 || ry0 > ry1 {
        return;
    }
    vis.touch_rows((ry0 - tile.y) as usize, (ry1 - tile.y) as usize);
    let coarse = vis.coarse();
    let blocks = block_mask(rx0 - tile.x, rx1 - tile.x, ry0 - tile.y, ry1 - tile.y);
    if t.big != u32::MAX {
        draw_big(
            tile,
            t,
            &big[t.big as usize],
            id,
            offsets,
            (rx0, rx1, ry0, ry1),
            vis,
        );
        if coarse {
            for s in 0..offsets.len() {
                vis.touch_blocks(s, blocks);
            }
        }
        return;
    }
    // Groups of 8 pixels aligned to 8 within the tile row (tile rows are TILE wide in
    // memory, so a group never straddles a row); lanes outside [rx0, rx1] are masked.
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
    let hiz = coarse && (rx1 - rx0 + 1) * (ry1 - ry0 + 1) >= COARSE_MIN_PIXELS;
    let iota = i32x8::new(IOTA);
    let idv = i32x8::splat(id as i32);
    for (s, &(ox, oy)) in offsets.iter().enumerate() {
        // Edge values at (group start, ry0) per lane; trivially-inside edges become the
        // constant 0 (always inside).
        let mut ev = [i32x8::ZERO; 3];
        let mut step_x = [0i32; 3];
        let mut step_y = [0i32; 3];
        let mut skip = false;
        let x_start = tile.x + gx0;
        for k in 0..3 {
            let (a, b) = (i64::from(t.ga[k]), i64::from(t.gb[k]));
            let (e, least, most) = edge_range(a, b, t.base[k], (ox, oy), [rx0, rx1, ry0, ry1]);
            if most < 0 {
                skip = true;
                break;
            }
            if least < 0 {
                // Crossing: every value within the tile fits i32 (see the module doc).
                let e_start = e - i64::from(rx0 - x_start) * a;
                ev[k] = i32x8::splat(e_start as i32) + iota * i32x8::splat(t.ga[k]);
                step_x[k] = 8 * t.ga[k];
                step_y[k] = t.gb[k];
            }
        }
        if skip {
            continue;
        }
        let plane = s * TILE * TILE;
        let zev = DepthEval::new(t, x_start, ry0, ox, oy);
        let lo = i32x8::splat(lx0 - 1);
        let hi = i32x8::splat(lx1 + 1);
        let sx = [
            i32x8::splat(step_x[0]),
            i32x8::splat(step_x[1]),
            i32x8::splat(step_x[2]),
        ];
        let sy = [
            i32x8::splat(step_y[0]),
            i32x8::splat(step_y[1]),
            i32x8::splat(step_y[2]),
        ];
        let mut row = ev;
        let mut y = ry0;
        while y <= ry1 {
            // A band: the rows of one row of blocks.
            let band_end = (((y - tile.y) | 7) + tile.y).min(ry1);
            let mut hidden = 0u32;
            if hiz {
                let by = ((y - tile.y) >> 3) as usize;
                let mut gx = gx0;
                while gx <= lx1 {
                    let (_, zmax) = zev.bounds(y - ry0, band_end - ry0, gx - gx0, gx - gx0);
                    let floor = vis.block_floor(s, by * BLOCKS + (gx >> 3) as usize);
                    if zmax <= f64::from(floor) {
                        hidden |= 1 << (gx >> 3);
                    }
                    gx += 8;
                }
                let all = ((1u32 << ((lx1 >> 3) + 1)) - 1) & !((1u32 << (gx0 >> 3)) - 1);
                if hidden == all {
                    let n = i32x8::splat(band_end - y + 1);
                    row = [row[0] + sy[0] * n, row[1] + sy[1] * n, row[2] + sy[2] * n];
                    y = band_end + 1;
                    continue;
                }
            }
            for y in y..=band_end {
                let zrow = zev.row(y - ry0);
                let base = plane + ((y - tile.y) as usize) * TILE;
                let mut e = row;
                let mut gx = gx0;
                while gx <= lx1 {
                    if hidden >> (gx >> 3) & 1 == 0 {
                        let lane_x = i32x8::splat(gx) + iota;
                        let inside = (e[0] | e[1] | e[2]).simd_ge(i32x8::ZERO)
                            & lane_x.simd_gt(lo)
                            & hi.simd_gt(lane_x);
                        if inside.any() {
                            let z = zev.lanes(zrow, gx - gx0);
                            vis.fragments(base + gx as usize, imask(inside), z, idv);
                        }
                    }
                    e = [e[0] + sx[0], e[1] + sx[1], e[2] + sx[2]];
                    gx += 8;
                }
                row = [row[0] + sy[0], row[1] + sy[1], row[2] + sy[2]];
            }
            y = band_end + 1;
        }
        if coarse {
            vis.touch_blocks(s, blocks);
        }
    }
}

/// The path for triangles larger than [`crate::setup::SMALL_EXTENT`] (rare, but a clipped
/// wall seen from inside can cover the whole window): each edge is classified on the
/// triangle's box within the tile in i128; an edge that crosses the box then has values
/// below 64 (|ga| + |gb|) < 2^62 there, so the 8-pixel groups run on two i64x4 halves,
/// exactly, as the small path runs on one i32x8.
fn draw_big(
    tile: &TileRect,
    t: &TriSetup,
    e: &BigEdges,
    id: u32,
    offsets: &[(i32, i32)],
    (rx0, rx1, ry0, ry1): (i32, i32, i32, i32),
    vis: &mut impl Fragments,
) {
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
    let x_start = tile.x + gx0;
    let lane_bits = i32x8::new([1, 2, 4, 8, 16, 32, 64, 128]);
    let idv = i32x8::splat(id as i32);
    for (s, &(ox, oy)) in offsets.iter().enumerate() {
        let mut start = [(i64x4::ZERO, i64x4::ZERO); 3];
        let mut step_x = [0i64; 3];
        let mut step_y = [0i64; 3];
        let mut skip = false;
        for k in 0..3 {
            let (a, b) = (i128::from(e.ga[k]), i128::from(e.gb[k]));
            let (v, least, most) = edge_range_wide(a, b, e.base[k], (ox, oy), [rx0, rx1, ry0, ry1]);
            if most < 0 {
                skip = true;
                break;
            }
            if least < 0 {
                let v0 = (v - i128::from(rx0 - x_start) * a) as i64;
                let (a, b) = (e.ga[k], e.gb[k]);
                start[k] = (
                    i64x4::new([v0, v0 + a, v0 + 2 * a, v0 + 3 * a]),
                    i64x4::new([v0 + 4 * a, v0 + 5 * a, v0 + 6 * a, v0 + 7 * a]),
                );
                step_x[k] = 8 * a;
                step_y[k] = b;
            }
        }
        if skip {
            continue;
        }
        let plane = s * TILE * TILE;
        let zev = DepthEval::new(t, x_start, ry0, ox, oy);
        let mut row = start;
        for y in ry0..=ry1 {
            let zrow = zev.row(y - ry0);
            let base = plane + ((y - tile.y) as usize) * TILE;
            let mut ev = row;
            let mut gx = gx0;
            while gx <= lx1 {
                let lo = ev[0].0 | ev[1].0 | ev[2].0;
                let hi = ev[0].1 | ev[1].1 | ev[2].1;
                // Sign bits of the OR: set where some edge is negative.
                let outside = lo.to_bitmask() | (hi.to_bitmask() << 4);
                let mut bits = !outside & 0xff;
                let first = (lx0 - gx).max(0);
                let last = (lx1 - gx).min(7);
                bits &= (0xffu32 << first) & (0xffu32 >> (7 - last));
                if bits != 0 {
                    let inside: f32x8 =
                        cast((i32x8::splat(bits as i32) & lane_bits).simd_ne(i32x8::ZERO));
                    let z = zev.lanes(zrow, gx - gx0);
                    vis.fragments(base + gx as usize, inside, z, idv);
                }
                for k in 0..3 {
                    let sx = i64x4::splat(step_x[k]);
                    ev[k] = (ev[k].0 + sx, ev[k].1 + sx);
                }
                gx += 8;
            }
            for k in 0..3 {
                let sy = i64x4::splat(step_y[k]);
                row[k] = (row[k].0 + sy, row[k].1 + sy);
            }
        }
    }
}
