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
use crate::simd::{f32x8, i32x8, imask};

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
}

pub const NONE: u32 = u32::MAX;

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
    pub fn clear(&mut self, samples: usize) {
        let n = TILE * TILE * samples;
        self.depth.clear();
        self.depth.resize(n, f32::NEG_INFINITY);
        self.ids.clear();
        self.ids.resize(n, NONE);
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

/// Draws triangle `t` (encoded id `id`) into the tile's visibility buffer. `offsets` are
/// the sample offsets from the pixel centre in 1/256 pixel.
pub fn draw(
    tile: &TileRect,
    t: &TriSetup,
    big: &[BigEdges],
    id: u32,
    offsets: &[(i32, i32)],
    vis: &mut Visibility,
) {
    let rx0 = t.x0.max(tile.x);
    let rx1 = t.x1.min(tile.x + tile.w - 1);
    let ry0 = t.y0.max(tile.y);
    let ry1 = t.y1.min(tile.y + tile.h - 1);
    if rx0 > rx1 || ry0 > ry1 {
        return;
    }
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
    for (s, &(ox, oy)) in offsets.iter().enumerate() {
        // Edge values at (rx0, ry0) and steps; trivially-inside edges become constants.
        let mut e0 = [0i32; 3];
        let mut ga = [0i32; 3];
        let mut gb = [0i32; 3];
        let mut skip = false;
        for k in 0..3 {
            let (a, b) = (i64::from(t.ga[k]), i64::from(t.gb[k]));
            let kk = ceil_div_256(t.base[k] - i64::from(ox) * a - i64::from(oy) * b);
            let e = i64::from(rx0) * a + i64::from(ry0) * b - kk;
            let dx = i64::from(rx1 - rx0) * a;
            let dy = i64::from(ry1 - ry0) * b;
            let lo = e + dx.min(0) + dy.min(0);
            let hi = e + dx.max(0) + dy.max(0);
            if hi < 0 {
                skip = true;
                break;
            }
            if lo < 0 {
                e0[k] = e as i32;
                ga[k] = t.ga[k];
                gb[k] = t.gb[k];
            }
        }
        if skip {
            continue;
        }
        let plane = s * TILE * TILE;
        let fx0 = (rx0 as f32 + 0.5 + ox as f32 / 256.0) - t.rx;
        let fy0 = (ry0 as f32 + 0.5 + oy as f32 / 256.0) - t.ry;
        let (zdx, zdy, z0) = (t.depth[0], t.depth[1], t.depth[2]);
        let iota = i32x8::new(IOTA);
        let iota_f = f32x8::new(IOTA_F);
        let width = rx1 - rx0 + 1;
        let idv = f32x8::splat(f32::from_bits(id));
        for y in ry0..=ry1 {
            let dy = y - ry0;
            let row = [e0[0] + dy * gb[0], e0[1] + dy * gb[1], e0[2] + dy * gb[2]];
            let zrow = z0 + zdy * (fy0 + dy as f32);
            let base = plane + ((y - tile.y) as usize) * TILE + (rx0 - tile.x) as usize;
            let mut x = 0;
            while x < width {
                let lanes = (width - x).min(8);
                let ex = |k: usize| i32x8::splat(row[k] + x * ga[k]) + iota * i32x8::splat(ga[k]);
                let inside = (ex(0) | ex(1) | ex(2)).simd_ge(i32x8::ZERO);
                let mut m = imask(inside);
                if lanes < 8 {
                    m &= imask(i32x8::splat(lanes).simd_gt(iota));
                }
                if m.any() {
                    let i = base + x as usize;
                    let z =
                        f32x8::splat(zrow + zdx * (fx0 + x as f32)) + f32x8::splat(zdx) * iota_f;
                    let mut old = [f32::NEG_INFINITY; 8];
                    old[..lanes as usize].copy_from_slice(&vis.depth[i..i + lanes as usize]);
                    let old = f32x8::new(old);
                    let win = m & z.simd_gt(old);
                    if win.any() {
                        let nz = win.select(z, old).to_array();
                        vis.depth[i..i + lanes as usize].copy_from_slice(&nz[..lanes as usize]);
                        let mut oid = [0f32; 8];
                        for (l, o) in oid.iter_mut().enumerate().take(lanes as usize) {
                            *o = f32::from_bits(vis.ids[i + l]);
                        }
                        let nid = win.select(idv, f32x8::new(oid)).to_array();
                        for l in 0..lanes as usize {
                            vis.ids[i + l] = nid[l].to_bits();
                        }
                    }
                }
                x += 8;
            }
        }
    }
}

/// The exact 128-bit path for triangles larger than [`crate::setup::SMALL_EXTENT`]: one
/// sample at a time.
fn draw_big(
    tile: &TileRect,
    t: &TriSetup,
    e: &BigEdges,
    id: u32,
    offsets: &[(i32, i32)],
    (rx0, rx1, ry0, ry1): (i32, i32, i32, i32),
    vis: &mut Visibility,
) {
    for (s, &(ox, oy)) in offsets.iter().enumerate() {
        let kk: [i128; 3] = std::array::from_fn(|k| {
            ceil_div_256_wide(
                e.base[k]
                    - i128::from(ox) * i128::from(e.ga[k])
                    - i128::from(oy) * i128::from(e.gb[k]),
            )
        });
        let plane = s * TILE * TILE;
        for y in ry0..=ry1 {
            let fy = (y as f32 + 0.5 + oy as f32 / 256.0) - t.ry;
            for x in rx0..=rx1 {
                let inside = (0..3).all(|k| {
                    i128::from(x) * i128::from(e.ga[k]) + i128::from(y) * i128::from(e.gb[k])
                        >= kk[k]
                });
                if !inside {
                    continue;
                }
                let fx = (x as f32 + 0.5 + ox as f32 / 256.0) - t.rx;
                let z = t.depth[2] + t.depth[1] * fy + t.depth[0] * fx;
                let i = plane + ((y - tile.y) as usize) * TILE + (x - tile.x) as usize;
                if z > vis.depth[i] {
                    vis.depth[i] = z;
                    vis.ids[i] = id;
                }
            }
        }
    }
}
