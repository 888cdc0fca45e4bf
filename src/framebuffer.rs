//! Framebuffer: the final image the tiles resolve into (linear f32 RGBA, or RGBA8 encoded
//! as the scene asks), split by rows of tiles so that each thread writes its own disjoint
//! region without locks, and the per-tile scratch (visibility, requests, colour) reused
//! from frame to frame.

use crate::raster::{TILE, TileRect, Visibility};
use crate::scene::Encoding;
use crate::shade::Request;
use crate::simd::{V3, cast, f32x8, i32x8};

/// Where a frame's pixels go.
pub enum Target<'a> {
    /// Linear RGBA f32, alpha 1 (EXR, tests).
    Linear(&'a mut [[f32; 4]]),
    /// RGBA8 with the scene's encoding (PNG, benchmarks).
    Rgba8(&'a mut [[u8; 4]], Encoding),
}

/// One tile row's scratch, reused across frames.
#[derive(Clone, Debug, Default)]
pub struct TileScratch {
    pub vis: Visibility,
    pub requests: Vec<Request>,
    /// One colour per request.
    pub shaded: Vec<[f32; 3]>,
}

/// The 8-bit encoding of the format: byte = round(clamp(c, 0, 1) * 255), after the sRGB
/// curve for "srgb" (NaN gives 0).
#[inline]
pub fn encode8(c: f32, encoding: Encoding) -> u8 {
    let c = match encoding {
        Encoding::Direct => c,
        Encoding::Srgb => srgb(c),
    };
    // Clamped and non-negative, so truncation after + 0.5 rounds half away from zero; a
    // NaN casts to 0.
    (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// The sRGB transfer curve.
#[inline]
pub fn srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.min(1.0).powf(1.0 / 2.4) - 0.055
    }
}

/// A pixel of a target image, made from linear colour.
pub trait Pixel: Copy + Send + Sync {
    fn from_linear(c: [f32; 3], enc: Encoding) -> Self;
    /// Eight pixels from eight lanes.
    fn from_lanes(c: V3, enc: Encoding) -> [Self; 8];
    /// Stores up to 8 lanes into `dst`: the colour where `covered`, else `background`.
    #[inline]
    fn store_lanes(dst: &mut [Self], c: V3, covered: f32x8, background: Self, enc: Encoding) {
        let bits = covered.to_bitmask();
        if bits == 0 {
            dst.fill(background);
            return;
        }
        let px = Self::from_lanes(c, enc);
        for (l, o) in dst.iter_mut().enumerate() {
            *o = if bits & (1 << l) != 0 {
                px[l]
            } else {
                background
            };
        }
    }
}

impl Pixel for [f32; 4] {
    #[inline]
    fn from_linear(c: [f32; 3], _: Encoding) -> Self {
        [c[0], c[1], c[2], 1.0]
    }
    #[inline]
    fn from_lanes(c: V3, _: Encoding) -> [Self; 8] {
        let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
        std::array::from_fn(|l| [r[l], g[l], b[l], 1.0])
    }
}

impl Pixel for [u8; 4] {
    #[inline]
    fn store_lanes(dst: &mut [Self], c: V3, covered: f32x8, background: Self, enc: Encoding) {
        let bits = covered.to_bitmask();
        if bits == 0 {
            dst.fill(background);
            return;
        }
        if enc == Encoding::Srgb {
            let px = Self::from_lanes(c, enc);
            for (l, o) in dst.iter_mut().enumerate() {
                *o = if bits & (1 << l) != 0 {
                    px[l]
                } else {
                    background
                };
            }
            return;
        }
        let q = |v: f32x8| {
            (v.max(f32x8::ZERO).min(f32x8::ONE) * f32x8::splat(255.0) + f32x8::splat(0.5))
                .trunc_int()
        };
        let packed: i32x8 =
            q(c.x) | (q(c.y) << 8_i32) | (q(c.z) << 16_i32) | i32x8::splat(-16_777_216);
        let bg = i32x8::splat(i32::from_le_bytes(background));
        let covered: i32x8 = cast(covered);
        let lanes: [[u8; 4]; 8] = cast(covered.select(packed, bg));
        let n = dst.len();
        dst.copy_from_slice(&lanes[..n]);
    }

    #[inline]
    fn from_linear(c: [f32; 3], enc: Encoding) -> Self {
        [
            encode8(c[0], enc),
            encode8(c[1], enc),
            encode8(c[2], enc),
            255,
        ]
    }
    #[inline]
    fn from_lanes(c: V3, enc: Encoding) -> [Self; 8] {
        if enc == Encoding::Srgb {
            let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
            return std::array::from_fn(|l| Self::from_linear([r[l], g[l], b[l]], enc));
        }
        // round(clamp(c, 0, 1) * 255) per lane; NaN lanes clamp to 0 (max/min pick the
        // number), as the scalar rule does.
        let q = |v: f32x8| {
            (v.max(f32x8::ZERO).min(f32x8::ONE) * f32x8::splat(255.0) + f32x8::splat(0.5))
                .trunc_int()
        };
        let packed: i32x8 =
            q(c.x) | (q(c.y) << 8_i32) | (q(c.z) << 16_i32) | i32x8::splat(-16_777_216);
        packed.to_array().map(|v| v.to_le_bytes())
    }
}

/// Walks a tile's pixels in order with its requests (sorted by pixel) and their colours,
/// handing `store(x, y, colour)` the resolved linear colour: the weighted sum of the
/// pixel's requests plus the uncovered fraction of the background.
#[inline]
pub fn resolve(
    tile: &TileRect,
    reqs: &[Request],
    shaded: &[[f32; 3]],
    background: [f32; 3],
    mut store: impl FnMut(usize, usize, [f32; 3]),
) {
    let mut r = 0;
    for y in 0..tile.h as usize {
        for x in 0..tile.w as usize {
            let p = (y * TILE + x) as u16;
            let mut c = [0f32; 3];
            let mut covered = 0f32;
            while r < reqs.len() && reqs[r].pixel == p {
                let (w, s) = (reqs[r].weight, shaded[r]);
                if w == 1.0 {
                    c = s;
                } else {
                    c = [c[0] + w * s[0], c[1] + w * s[1], c[2] + w * s[2]];
                }
                covered += w;
                r += 1;
            }
            if covered < 1.0 {
                let k = 1.0 - covered;
                c = [
                    c[0] + k * background[0],
                    c[1] + k * background[1],
                    c[2] + k * background[2],
                ];
            }
            store(x, y, c);
        }
    }
}

/// Fills a tile that no triangle touches with the background.
pub fn fill<T: Copy>(tile: &TileRect, value: T, rows: &mut [T], width: usize) {
    for y in 0..tile.h as usize {
        rows[y * width + tile.x as usize..][..tile.w as usize].fill(value);
    }
}
