//! Framebuffer: the final image the tiles resolve into (linear f32 RGBA, or RGBA8 encoded
//! as the scene asks), split by rows of tiles so that each thread writes its own disjoint
//! region without locks, and the per-tile scratch (the visibility buffer) reused
//! from frame to frame.

use super::data::TileRect;
use super::simd::{Bound, FMA, V3, at_level, bit_lanes, cast, f32x8, i32x8};
use crate::encoding::{SRGB_BUCKET, SRGB_T, encode8};
use crate::scene::Encoding;

/// A pixel of a target image, made from linear colour.
pub trait Pixel: Copy + Send + Sync {
    /// The pixel of a linear colour.
    fn from_linear(c: [f32; 3], enc: Encoding) -> Self;
    /// Eight pixels from eight lanes.
    fn from_lanes(c: V3, enc: Encoding) -> [Self; 8];
    /// `lanes` with `px` on the lanes whose bits are set in `mask`.
    #[inline(always)]
    fn put_lanes(lanes: &mut [Self; 8], px: Self, mask: u32) {
        for (l, o) in lanes.iter_mut().enumerate() {
            if mask & (1 << l) != 0 {
                *o = px;
            }
        }
    }
    /// Stores up to 8 lanes into `dst`: the colour where `covered`, else `background`.
    #[inline(always)]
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
    #[inline(always)]
    fn from_lanes(c: V3, _: Encoding) -> [Self; 8] {
        let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
        std::array::from_fn(|l| [r[l], g[l], b[l], 1.0])
    }
}

impl Pixel for [u8; 4] {
    #[inline(always)]
    fn put_lanes(lanes: &mut [Self; 8], px: Self, mask: u32) {
        let px = i32x8::splat(i32::from_le_bytes(px));
        *lanes = cast(bit_lanes(mask).select(px, cast(*lanes)));
    }
    #[inline(always)]
    fn store_lanes(dst: &mut [Self], c: V3, covered: f32x8, background: Self, enc: Encoding) {
        let bits = covered.to_bitmask();
        let lanes: [[u8; 4]; 8] = if bits == 0 {
            [background; 8]
        } else {
            let packed = pack(c, enc);
            let bg = i32x8::splat(i32::from_le_bytes(background));
            let covered: i32x8 = cast(covered);
            cast(covered.select(packed, bg))
        };
        // A whole group is one fixed-size store (a slice copy of unknown length is a
        // call to memcpy).
        match <&mut [[u8; 4]; 8]>::try_from(&mut *dst) {
            Ok(whole) => *whole = lanes,
            Err(_) => {
                let n = dst.len();
                dst.copy_from_slice(&lanes[..n]);
            }
        }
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
    #[inline(always)]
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
    at_level(
        #[inline(always)]
        || {
            srgb8x8(c.x)
                | (srgb8x8(c.y) << 8_i32)
                | (srgb8x8(c.z) << 16_i32)
                | i32x8::splat(-16_777_216)
        },
    )
}

/// round(clamp(c, 0, 1) * 255) per lane, of the exact product (as [`encode8`]); NaN lanes
/// clamp to 0 (max/min pick the number), as the scalar rule does. Exact in every build:
/// with FMA instructions by `direct8x8_fma`, without them (where `mul_add` rounds twice)
/// by `direct8x8_plain`.
#[inline(always)]
fn direct8x8(v: f32x8) -> i32x8 {
    if FMA {
        direct8x8_fma(v)
    } else {
        direct8x8_plain(v)
    }
}

/// [`direct8x8`] with fused multiply-adds. y: c * 255 + 0.5 rounded once; r: the sign of
/// its rounding error (exact in one fused rounding). Where y rounded up, it steps down one
/// ulp: that changes the truncation only where y rounded up onto an integer from below it
/// (the 128 values of [0, 1] a plain f32 c * 255 + 0.5 gets one level too high), giving
/// floor(c * 255 + 0.5). Only correct where `mul_add` is fused.
#[inline(always)]
fn direct8x8_fma(v: f32x8) -> i32x8 {
    let c = v.at_least(f32x8::ZERO).at_most(f32x8::ONE);
    let y = c.mul_add(f32x8::splat(255.0), f32x8::splat(0.5));
    let r = c.mul_add(f32x8::splat(255.0), f32x8::splat(0.5) - y);
    let down: i32x8 = cast(r.simd_lt(f32x8::ZERO));
    // In [0.5, 255.5]: no NaN, no overflow for `trunc_int` to handle.
    cast::<i32x8, f32x8>(cast::<f32x8, i32x8>(y) + down).fast_trunc_int()
}

/// [`direct8x8`] in plain f32 lanes (no fused multiply-add, no f64): the estimate
/// trunc(c * 255 + 0.5), rounded twice and so at most one level off, corrected by exact
/// tests of the levels `est` and `est + 1`. Level k is reached where 255 c + 0.5 >= k,
/// tested as (256 c - k) + 0.5 >= c: 256 c is exact (a power of two), 256 c - k is exact
/// next to a level (Sterbenz: k/2 <= 256 c <= 2k), and + 0.5 stays on the grid of 256 c
/// within [0, 1]; away from a level the test's rounding cannot change its answer.
#[inline(always)]
fn direct8x8_plain(v: f32x8) -> i32x8 {
    let c = v.at_least(f32x8::ZERO).at_most(f32x8::ONE);
    let est = (c * f32x8::splat(255.0) + f32x8::splat(0.5)).fast_trunc_int();
    let level = f32x8::from_i32x8(est);
    let c256 = c * f32x8::splat(256.0);
    let reaches = |k: f32x8| -> i32x8 { cast(((c256 - k) + f32x8::splat(0.5)).simd_ge(c)) };
    // The masks are -1 where true: est - 1 where est is not reached, est + 1 where the
    // next level is.
    est - i32x8::ONE - reaches(level) - reaches(level + f32x8::ONE)
}

/// [`crate::encoding::srgb8`] on 8 lanes: the bucket index in SIMD, two table reads per lane, no branch.
#[inline(always)]
fn srgb8x8(c: f32x8) -> i32x8 {
    let first = f32x8::splat(SRGB_T[1]);
    // In [T1, 1) for the index (NaN picks the number); the ends are selected below.
    let cc = c
        .at_least(first)
        .at_most(f32x8::splat(1.0 - f32::EPSILON / 2.0));
    let bits: i32x8 = cast(cc);
    let idx = ((bits >> 15_i32) - i32x8::splat(114 << 8)).to_array();
    let k: [i32; 8] = std::array::from_fn(|l| {
        i32::from(SRGB_BUCKET[(idx[l] as usize).min(SRGB_BUCKET.len() - 1)])
    });
    let t = f32x8::from_array(std::array::from_fn(|l| SRGB_T[k[l] as usize + 1]));
    let up: i32x8 = cast(cc.simd_ge(t));
    // The compare mask is -1 where true.
    let byte = i32x8::from_array(k) - up;
    let below: i32x8 = cast(c.simd_ge(first));
    let top: i32x8 = cast(c.simd_ge(f32x8::ONE));
    top.select(i32x8::splat(255), below.select(byte, i32x8::ZERO))
}

/// Fills the rectangle `tile` of `rows` (rows `width` apart) with `value`: the background
/// of tiles no triangle touches.
pub fn fill<T: Copy>(tile: &TileRect, value: T, rows: &mut [T], width: usize) {
    for y in 0..tile.h as usize {
        rows[y * width + tile.x as usize..][..tile.w as usize].fill(value);
    }
}

/// Swaps the red and blue bytes of the first `width` pixels of each of `rows` rows,
/// `stride` pixels apart (RGBA8 to BGRA8 in place, the bytes between rows untouched).
pub fn swap_red_blue(pixels: &mut [[u8; 4]], rows: usize, width: usize, stride: usize) {
    for y in 0..rows {
        for p in &mut pixels[y * stride..][..width] {
            p.swap(0, 2);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encoding::srgb8;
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
        // and the plain one); a plain f32 round(c * 255 + 0.5) misses 128 of them, and so
        // does the FMA variant where mul_add is not fused.
        let one = 1f32.to_bits();
        let mut bad = Vec::new();
        let mut b = 0u32;
        while b <= one {
            let v: [f32; 8] = std::array::from_fn(|l| f32::from_bits((b + l as u32).min(one)));
            let lanes = direct8x8(f32x8::from_array(v)).to_array();
            let plain_lanes = direct8x8_plain(f32x8::from_array(v)).to_array();
            for l in 0..8 {
                let c = v[l];
                let exact = (f64::from(c) * 255.0).round() as u8;
                let scalar = encode8(c, Encoding::Direct);
                if scalar != exact
                    || lanes[l] != i32::from(exact)
                    || plain_lanes[l] != i32::from(exact)
                {
                    bad.push((c, exact, scalar, lanes[l]));
                }
            }
            b += 8;
        }
        for c in [-1.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 2.0] {
            let lanes = direct8x8(f32x8::splat(c)).to_array();
            let plain = direct8x8_plain(f32x8::splat(c)).to_array();
            let want = direct_rule(c);
            if encode8(c, Encoding::Direct) != want
                || lanes[0] != i32::from(want)
                || plain[0] != i32::from(want)
            {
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
            let got = srgb8x8(f32x8::from_array(v)).to_array();
            for l in 0..8 {
                assert_eq!(got[l], i32::from(srgb8(v[l])), "lane value {:e}", v[l]);
            }
        }
        assert!(checked > 10_000_000, "{checked}");
    }
}
