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
use crate::simd::{cast, f32x8, f64x4, i32x8, i64x4, imask};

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
}

pub const NONE: u32 = u32::MAX;

/// Where rasterized fragments go: 8 consecutive samples of a tile row at buffer index
/// `i` (multiple of 8), the lanes inside the triangle, their depth keys and the id.
pub trait Fragments {
    fn fragments(&mut self, i: usize, inside: f32x8, z: f32x8, id: i32x8);
    /// A triangle will draw into tile rows y0..=y1.
    #[inline(always)]
    fn touch_rows(&mut self, _y0: usize, _y1: usize) {}
}

impl Fragments for Visibility {
    #[inline(always)]
    fn touch_rows(&mut self, y0: usize, y1: usize) {
        self.rows.0 = self.rows.0.min(y0 as u32);
        self.rows.1 = self.rows.1.max(y1 as u32 + 1);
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

/// A triangle's depth key plane at one sample offset, evaluated in f64 and rounded to f32
/// once per sample: coplanar triangles (whose f64 planes agree to rounding) get equal keys,
/// which an f32 evaluation (a few roundings, each from its own reference point) would not
/// give.
struct Keys {
    zdx: f64,
    zdy: f64,
    /// The key at lane 0 of the first group of the first row.
    z0: f64,
    /// zdx * lane, lanes 0..3 and 4..7.
    lanes: [f64x4; 2],
}

impl Keys {
    /// For groups starting at pixel column `x_start`, rows from `y_start`, sample offset
    /// (ox, oy) from the pixel centre in 1/256 pixel.
    #[inline(always)]
    fn new(t: &TriSetup, x_start: i32, y_start: i32, ox: i32, oy: i32) -> Keys {
        let [zdx, zdy, corner] = t.depth;
        let fx = f64::from(x_start - t.x0) + f64::from(128 + ox) / 256.0;
        let fy = f64::from(y_start - t.y0) + f64::from(128 + oy) / 256.0;
        let dx = f64x4::splat(zdx);
        Keys {
            zdx,
            zdy,
            z0: corner + zdx * fx + zdy * fy,
            lanes: [
                f64x4::new([0.0, 1.0, 2.0, 3.0]) * dx,
                f64x4::new([4.0, 5.0, 6.0, 7.0]) * dx,
            ],
        }
    }

    /// The key at lane 0 of row `y_start + dy`.
    #[inline(always)]
    fn row(&self, dy: i32) -> f64 {
        self.z0 + self.zdy * f64::from(dy)
    }

    /// The keys of the group `dx` pixels right of the first, on the row of key `zrow`.
    #[inline(always)]
    fn at(&self, zrow: f64, dx: i32) -> f32x8 {
        let z = f64x4::splat(zrow + self.zdx * f64::from(dx));
        let (a, b) = (
            (z + self.lanes[0]).to_array(),
            (z + self.lanes[1]).to_array(),
        );
        f32x8::new([
            a[0] as f32,
            a[1] as f32,
            a[2] as f32,
            a[3] as f32,
            b[0] as f32,
            b[1] as f32,
            b[2] as f32,
            b[3] as f32,
        ])
    }
}

/// Draws triangle `t` (encoded id `id`) into the tile's visibility buffer. `offsets` are
/// the sample offsets from the pixel centre in 1/256 pixel.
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
        return;
    }
    // Groups of 8 pixels aligned to 8 within the tile row (tile rows are TILE wide in
    // memory, so a group never straddles a row); lanes outside [rx0, rx1] are masked.
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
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
            let kk = ceil_div_256(t.base[k] - i64::from(ox) * a - i64::from(oy) * b);
            let e = i64::from(rx0) * a + i64::from(ry0) * b - kk;
            let dx = i64::from(rx1 - rx0) * a;
            let dy = i64::from(ry1 - ry0) * b;
            if e + dx.max(0) + dy.max(0) < 0 {
                skip = true;
                break;
            }
            if e + dx.min(0) + dy.min(0) < 0 {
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
        let keys = Keys::new(t, x_start, ry0, ox, oy);
        let lo = i32x8::splat(lx0 - 1);
        let hi = i32x8::splat(lx1 + 1);
        let sx = [
            i32x8::splat(step_x[0]),
            i32x8::splat(step_x[1]),
            i32x8::splat(step_x[2]),
        ];
        let mut row = ev;
        for y in ry0..=ry1 {
            let zrow = keys.row(y - ry0);
            let base = plane + ((y - tile.y) as usize) * TILE;
            let mut e = row;
            let mut gx = gx0;
            while gx <= lx1 {
                let lane_x = i32x8::splat(gx) + iota;
                let inside = (e[0] | e[1] | e[2]).simd_ge(i32x8::ZERO)
                    & lane_x.simd_gt(lo)
                    & hi.simd_gt(lane_x);
                if inside.any() {
                    let z = keys.at(zrow, gx - gx0);
                    vis.fragments(base + gx as usize, imask(inside), z, idv);
                }
                e = [e[0] + sx[0], e[1] + sx[1], e[2] + sx[2]];
                gx += 8;
            }
            row = [
                row[0] + i32x8::splat(step_y[0]),
                row[1] + i32x8::splat(step_y[1]),
                row[2] + i32x8::splat(step_y[2]),
            ];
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
            let kk = ceil_div_256_wide(e.base[k] - i128::from(ox) * a - i128::from(oy) * b);
            let v = i128::from(rx0) * a + i128::from(ry0) * b - kk;
            let dx = i128::from(rx1 - rx0) * a;
            let dy = i128::from(ry1 - ry0) * b;
            if v + dx.max(0) + dy.max(0) < 0 {
                skip = true;
                break;
            }
            if v + dx.min(0) + dy.min(0) < 0 {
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
        let keys = Keys::new(t, x_start, ry0, ox, oy);
        let mut row = start;
        for y in ry0..=ry1 {
            let zrow = keys.row(y - ry0);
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
                    let z = keys.at(zrow, gx - gx0);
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
