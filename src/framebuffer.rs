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
    match encoding {
        // In f64, c * 255 is exact and so is + 0.5 (at most 40 significant bits), so the
        // truncation rounds the exact product half away from zero; a NaN casts to 0.
        // (In f32 the product rounds onto a half-level boundary from below for 128 values
        // of [0, 1], one level too high.)
        Encoding::Direct => (f64::from(c.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8,
        Encoding::Srgb => srgb8(c),
    }
}

/// `SRGB_T[k]` (k = 1..=255) is the smallest f32 whose sRGB byte is at least k by the
/// format's rule evaluated in f64 (`output::srgb_encode`, then round(c * 255)); a test
/// recomputes every entry by bisection. `SRGB_T[256]` is a sentinel.
const SRGB_T: [f32; 257] = {
    const BITS: [u32; 255] = [
        0x391f22b4, 0x39eeb40e, 0x3a46eb61, 0x3a8b3e5e, 0x3ab3070b, 0x3adacfb8, 0x3b014c33,
        0x3b153089, 0x3b2914df, 0x3b3cf936, 0x3b50f2d1, 0x3b65fb9b, 0x3b7c3403, 0x3b89d060,
        0x3b962333, 0x3ba314bd, 0x3bb0a731, 0x3bbedcb7, 0x3bcdb76d, 0x3bdd3967, 0x3bed64af,
        0x3bfe3b46, 0x3c07df91, 0x3c10f91b, 0x3c1a6b32, 0x3c2436c8, 0x3c2e5cc7, 0x3c38de1a,
        0x3c43bba4, 0x3c4ef648, 0x3c5a8ee4, 0x3c668654, 0x3c72dd71, 0x3c7f950f, 0x3c865702,
        0x3c8d148f, 0x3c940396, 0x3c9b247c, 0x3ca277a6, 0x3ca9fd78, 0x3cb1b653, 0x3cb9a298,
        0x3cc1c2a9, 0x3cca16e3, 0x3cd29fa4, 0x3cdb5d4b, 0x3ce45032, 0x3ced78b5, 0x3cf6d72e,
        0x3d0035fc, 0x3d051bb4, 0x3d0a1cec, 0x3d0f39d0, 0x3d14728a, 0x3d19c745, 0x3d1f382c,
        0x3d24c567, 0x3d2a6f22, 0x3d303584, 0x3d3618b7, 0x3d3c18e4, 0x3d423632, 0x3d4870ca,
        0x3d4ec8d2, 0x3d553e73, 0x3d5bd1d3, 0x3d628318, 0x3d69526a, 0x3d703fee, 0x3d774bca,
        0x3d7e7624, 0x3d82df90, 0x3d869372, 0x3d8a56cb, 0x3d8e29ab, 0x3d920c27, 0x3d95fe4f,
        0x3d9a0035, 0x3d9e11ec, 0x3da23384, 0x3da66510, 0x3daaa6a0, 0x3daef847, 0x3db35a15,
        0x3db7cc1b, 0x3dbc4e6b, 0x3dc0e114, 0x3dc58429, 0x3dca37b9, 0x3dcefbd6, 0x3dd3d08f,
        0x3dd8b5f5, 0x3dddac19, 0x3de2b30a, 0x3de7cad9, 0x3decf395, 0x3df22d50, 0x3df77817,
        0x3dfcd3fc, 0x3e012087, 0x3e03dfae, 0x3e06a77b, 0x3e0977f6, 0x3e0c5126, 0x3e0f3314,
        0x3e121dc5, 0x3e151143, 0x3e180d95, 0x3e1b12c2, 0x3e1e20d1, 0x3e2137cb, 0x3e2457b6,
        0x3e278099, 0x3e2ab27d, 0x3e2ded68, 0x3e313161, 0x3e347e70, 0x3e37d49c, 0x3e3b33ec,
        0x3e3e9c67, 0x3e420e15, 0x3e4588fb, 0x3e490d22, 0x3e4c9a90, 0x3e50314c, 0x3e53d15d,
        0x3e577aca, 0x3e5b2d9a, 0x3e5ee9d4, 0x3e62af7e, 0x3e667e9f, 0x3e6a573e, 0x3e6e3962,
        0x3e722511, 0x3e761a52, 0x3e7a192c, 0x3e7e21a5, 0x3e8119e2, 0x3e8327c7, 0x3e853a86,
        0x3e875222, 0x3e896e9d, 0x3e8b8ffc, 0x3e8db641, 0x3e8fe170, 0x3e92118b, 0x3e944696,
        0x3e968095, 0x3e98bf89, 0x3e9b0377, 0x3e9d4c62, 0x3e9f9a4c, 0x3ea1ed38, 0x3ea4452b,
        0x3ea6a226, 0x3ea9042e, 0x3eab6b44, 0x3eadd76d, 0x3eb048aa, 0x3eb2bf00, 0x3eb53a71,
        0x3eb7bb00, 0x3eba40b1, 0x3ebccb85, 0x3ebf5b81, 0x3ec1f0a7, 0x3ec48af9, 0x3ec72a7c,
        0x3ec9cf32, 0x3ecc791e, 0x3ecf2842, 0x3ed1dca2, 0x3ed49641, 0x3ed75521, 0x3eda1946,
        0x3edce2b2, 0x3edfb168, 0x3ee2856a, 0x3ee55ebd, 0x3ee83d63, 0x3eeb215d, 0x3eee0ab1,
        0x3ef0f95f, 0x3ef3ed6b, 0x3ef6e6d8, 0x3ef9e5a8, 0x3efce9de, 0x3efff37e, 0x3f018145,
        0x3f030b82, 0x3f049877, 0x3f062827, 0x3f07ba92, 0x3f094fb9, 0x3f0ae79f, 0x3f0c8244,
        0x3f0e1faa, 0x3f0fbfd2, 0x3f1162be, 0x3f13086e, 0x3f14b0e4, 0x3f165c22, 0x3f180a29,
        0x3f19bafa, 0x3f1b6e96, 0x3f1d24ff, 0x3f1ede36, 0x3f209a3c, 0x3f225913, 0x3f241abc,
        0x3f25df38, 0x3f27a689, 0x3f2970af, 0x3f2b3dad, 0x3f2d0d83, 0x3f2ee032, 0x3f30b5bd,
        0x3f328e24, 0x3f346968, 0x3f36478b, 0x3f38288f, 0x3f3a0c73, 0x3f3bf33a, 0x3f3ddce5,
        0x3f3fc975, 0x3f41b8eb, 0x3f43ab48, 0x3f45a08f, 0x3f4798bf, 0x3f4993db, 0x3f4b91e3,
        0x3f4d92d8, 0x3f4f96bd, 0x3f519d92, 0x3f53a758, 0x3f55b411, 0x3f57c3be, 0x3f59d65f,
        0x3f5bebf7, 0x3f5e0486, 0x3f60200e, 0x3f623e90, 0x3f64600c, 0x3f668485, 0x3f68abfb,
        0x3f6ad670, 0x3f6d03e5, 0x3f6f345a, 0x3f7167d2, 0x3f739e4d, 0x3f75d7cc, 0x3f781451,
        0x3f7a53dd, 0x3f7c9671, 0x3f7edc0e,
    ];
    let mut t = [f32::INFINITY; 257];
    t[0] = f32::NEG_INFINITY;
    let mut k = 0;
    while k < 255 {
        t[k + 1] = f32::from_bits(BITS[k]);
        k += 1;
    }
    t
};

/// Buckets of [2^-13, 1) by exponent and the top 8 mantissa bits: `SRGB_BUCKET[b]` is the
/// byte of the bucket's first value. No bucket holds more than one threshold (the
/// thresholds are at least 2^-8 of their value apart), so one compare finishes the job.
const SRGB_BUCKET: [u8; 13 * 256] = {
    let mut b = [0u8; 13 * 256];
    let mut i = 0;
    let mut k = 0usize;
    while i < 13 * 256 {
        let start = f32::from_bits(((114 << 8) + i as u32) << 15);
        while k < 255 && SRGB_T[k + 1] <= start {
            k += 1;
        }
        b[i] = k as u8;
        i += 1;
    }
    b
};

/// The sRGB byte of a linear value: exactly the format's rule in f64 applied to `c`,
/// by a table lookup and one compare (no pow).
#[inline]
pub fn srgb8(c: f32) -> u8 {
    // NaN and everything below the first threshold (2^-12.7) give 0.
    if c.partial_cmp(&SRGB_T[1]).is_none_or(|o| o.is_lt()) {
        return 0;
    }
    if c >= 1.0 {
        return 255;
    }
    let i = ((c.to_bits() >> 15) - (114 << 8)) as usize;
    let k = SRGB_BUCKET[i];
    k + u8::from(c >= SRGB_T[k as usize + 1])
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
        let packed = pack(c, enc);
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
        pack(c, enc).to_array().map(|v| v.to_le_bytes())
    }
}

/// Eight colours as packed RGBA8 (alpha 255), by [`encode8`]'s rule.
#[inline(always)]
fn pack(c: V3, enc: Encoding) -> i32x8 {
    match enc {
        Encoding::Direct => {
            direct8x8(c.x)
                | (direct8x8(c.y) << 8_i32)
                | (direct8x8(c.z) << 16_i32)
                | i32x8::splat(-16_777_216)
        }
        Encoding::Srgb => pack_srgb(c),
    }
}

/// The sRGB arm of [`pack`], out of line so that the direct path stays small enough to
/// inline into the shading loop.
#[inline(never)]
fn pack_srgb(c: V3) -> i32x8 {
    srgb8x8(c.x) | (srgb8x8(c.y) << 8_i32) | (srgb8x8(c.z) << 16_i32) | i32x8::splat(-16_777_216)
}

/// round(clamp(c, 0, 1) * 255) per lane, of the exact product (as [`encode8`]); NaN lanes
/// clamp to 0 (max/min pick the number), as the scalar rule does. Exact in every build:
/// with FMA instructions by [`direct8x8_fma`], without them (where `mul_add` rounds twice)
/// through f64 lanes.
#[inline(always)]
fn direct8x8(v: f32x8) -> i32x8 {
    #[cfg(target_feature = "fma")]
    {
        direct8x8_fma(v)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        direct8x8_f64(v)
    }
}

/// [`direct8x8`] with fused multiply-adds. y: c * 255 + 0.5 rounded once; r: the sign of
/// its rounding error (exact in one fused rounding). Where y rounded up, it steps down one
/// ulp: that changes the truncation only where y rounded up onto an integer from below it
/// (the 128 values of [0, 1] a plain f32 c * 255 + 0.5 gets one level too high), giving
/// floor(c * 255 + 0.5). Only correct where `mul_add` is fused.
#[cfg(target_feature = "fma")]
#[inline(always)]
fn direct8x8_fma(v: f32x8) -> i32x8 {
    let c = v.max(f32x8::ZERO).min(f32x8::ONE);
    let y = c.mul_add(f32x8::splat(255.0), f32x8::splat(0.5));
    let r = c.mul_add(f32x8::splat(255.0), f32x8::splat(0.5) - y);
    let down: i32x8 = cast(r.simd_lt(f32x8::ZERO));
    cast::<i32x8, f32x8>(cast::<f32x8, i32x8>(y) + down).trunc_int()
}

/// [`direct8x8`] lane by lane in f64, where c * 255 and + 0.5 are exact (the scalar rule).
#[cfg_attr(target_feature = "fma", allow(dead_code))]
#[inline(always)]
fn direct8x8_f64(v: f32x8) -> i32x8 {
    i32x8::new(
        v.to_array()
            .map(|c| i32::from(encode8(c, Encoding::Direct))),
    )
}

/// [`srgb8`] on 8 lanes: the bucket index in SIMD, two table reads per lane, no branch.
#[inline(always)]
fn srgb8x8(c: f32x8) -> i32x8 {
    let first = f32x8::splat(SRGB_T[1]);
    // In [T1, 1) for the index (NaN picks the number); the ends are selected below.
    let cc = c.max(first).min(f32x8::splat(1.0 - f32::EPSILON / 2.0));
    let bits: i32x8 = cast(cc);
    let idx = ((bits >> 15_i32) - i32x8::splat(114 << 8)).to_array();
    let k: [i32; 8] = std::array::from_fn(|l| {
        i32::from(SRGB_BUCKET[(idx[l] as usize).min(SRGB_BUCKET.len() - 1)])
    });
    let t = f32x8::new(std::array::from_fn(|l| SRGB_T[k[l] as usize + 1]));
    let up: i32x8 = cast(cc.simd_ge(t));
    // The compare mask is -1 where true.
    let byte = i32x8::new(k) - up;
    let below: i32x8 = cast(c.simd_ge(first));
    let top: i32x8 = cast(c.simd_ge(f32x8::ONE));
    top.select(i32x8::splat(255), below.select(byte, i32x8::ZERO))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::srgb_encode;

    /// The format's rule in f64: round(clamp(srgb(c), 0, 1) * 255), NaN and c <= 0 to 0.
    fn rule(c: f32) -> u8 {
        let c = f64::from(c);
        if c > 0.0 {
            (srgb_encode(c.min(1.0)).min(1.0) * 255.0).round() as u8
        } else {
            0
        }
    }

    /// The format's direct rule on the exact value: round(clamp(c, 0, 1) * 255), half away
    /// from zero, NaN 0.
    fn direct_rule(c: f32) -> u8 {
        if c.is_nan() {
            0
        } else {
            (f64::from(c).clamp(0.0, 1.0) * 255.0).round() as u8
        }
    }

    #[test]
    fn direct_encoding_is_the_exact_rule_for_every_f32_in_0_1() {
        // Every f32 from 0 to 1 (2^30 values), scalar and 8 lanes (the build's variant
        // and the f64 one); a plain f32 round(c * 255 + 0.5) misses 128 of them, and so
        // does the FMA variant where mul_add is not fused.
        let one = 1f32.to_bits();
        let mut bad = Vec::new();
        let mut b = 0u32;
        while b <= one {
            let v: [f32; 8] = std::array::from_fn(|l| f32::from_bits((b + l as u32).min(one)));
            let lanes = direct8x8(f32x8::new(v)).to_array();
            let f64_lanes = direct8x8_f64(f32x8::new(v)).to_array();
            for l in 0..8 {
                let c = v[l];
                let exact = (f64::from(c) * 255.0).round() as u8;
                let scalar = encode8(c, Encoding::Direct);
                if scalar != exact
                    || lanes[l] != i32::from(exact)
                    || f64_lanes[l] != i32::from(exact)
                {
                    bad.push((c, exact, scalar, lanes[l]));
                }
            }
            b += 8;
        }
        for c in [-1.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 2.0] {
            let lanes = direct8x8(f32x8::splat(c)).to_array();
            let want = direct_rule(c);
            if encode8(c, Encoding::Direct) != want || lanes[0] != i32::from(want) {
                bad.push((c, want, encode8(c, Encoding::Direct), lanes[0]));
            }
        }
        assert!(
            bad.is_empty(),
            "{} values differ (c, exact, scalar, lanes), first: {:?}",
            bad.len(),
            &bad[..bad.len().min(5)]
        );
    }

    #[test]
    fn srgb_thresholds_are_the_format_rule_recomputed_by_bisection() {
        for k in 1..=255u8 {
            // Smallest non-negative f32 (by bit pattern, monotone for c >= 0) with rule >= k.
            let (mut lo, mut hi) = (0u32, 1f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if rule(f32::from_bits(mid)) >= k {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            assert_eq!(
                SRGB_T[k as usize].to_bits(),
                lo,
                "threshold of byte {k}: table {:e}, bisection {:e}",
                SRGB_T[k as usize],
                f32::from_bits(lo)
            );
        }
    }

    #[test]
    fn srgb8_equals_the_rule_around_every_threshold_and_across_the_range() {
        let mut checked = 0u64;
        let mut check = |c: f32| {
            assert_eq!(srgb8(c), rule(c), "c = {c:e} (bits {:#x})", c.to_bits());
            checked += 1;
        };
        for t in &SRGB_T[1..=255] {
            let b = t.to_bits();
            for d in 0..64 {
                check(f32::from_bits(b - d));
                check(f32::from_bits(b + d));
            }
        }
        // Every 97th float of [0, 1.5], and the special values.
        let mut b = 0u32;
        while b <= 1.5f32.to_bits() {
            check(f32::from_bits(b));
            b += 97;
        }
        for c in [
            -1.0,
            -0.0,
            0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            1.0,
            2.0,
        ] {
            check(c);
        }
        // The 8-lane version on the same values.
        let mut b = 0u32;
        let mut lanes = Vec::new();
        while b <= 1.5f32.to_bits() {
            lanes.push(f32::from_bits(b));
            b += 9973;
        }
        for t in &SRGB_T[1..=255] {
            let t = t.to_bits();
            lanes.extend([t - 1, t, t + 1].map(f32::from_bits));
        }
        lanes.extend([
            -1.0,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            1.0,
            2.0,
            0.5,
        ]);
        for chunk in lanes.chunks(8) {
            let v: [f32; 8] = std::array::from_fn(|l| chunk[l % chunk.len()]);
            let got = srgb8x8(f32x8::new(v)).to_array();
            for l in 0..8 {
                assert_eq!(got[l], i32::from(srgb8(v[l])), "lane value {:e}", v[l]);
            }
        }
        assert!(checked > 10_000_000, "{checked}");
    }
}
