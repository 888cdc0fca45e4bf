//! The 8-lane types of a SIMD level (`super::lanes`) and the few vector helpers the fast
//! stages share (3-vectors as structures of arrays, masks, a pow for lighting), written
//! once over those lanes and compiled per level.

pub use super::lanes::{FMA, at_level, cast, f32x8, f64x4, i32x8, i64x4};

/// Bounds by a value with no NaN lane (a constant, a light's exponent): the lanes of
/// `wide`'s `max`/`min`, without the NaN test of the bound those make per call. On x86
/// `max`/`min` give the bound where `self` is NaN, as the instruction alone does (the
/// bound is its second operand); elsewhere these are `max`/`min` themselves.
pub trait Bound: Sized {
    /// `self.max(k)`, `k` not NaN.
    fn at_least(self, k: Self) -> Self;
    /// `self.min(k)`, `k` not NaN.
    fn at_most(self, k: Self) -> Self;
}

impl Bound for f32x8 {
    #[inline(always)]
    fn at_least(self, k: f32x8) -> f32x8 {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            self.fast_max(k)
        }
        #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
        {
            self.max(k)
        }
    }
    #[inline(always)]
    fn at_most(self, k: f32x8) -> f32x8 {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            self.fast_min(k)
        }
        #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
        {
            self.min(k)
        }
    }
}

/// A 3-vector per lane: x[], y[], z[] (structure of arrays).
#[derive(Clone, Copy, Debug, Default)]
pub struct V3 {
    pub x: f32x8,
    pub y: f32x8,
    pub z: f32x8,
}

impl V3 {
    #[inline(always)]
    pub fn splat(v: [f32; 3]) -> V3 {
        V3 {
            x: f32x8::splat(v[0]),
            y: f32x8::splat(v[1]),
            z: f32x8::splat(v[2]),
        }
    }
    #[inline(always)]
    pub fn dot(self, o: V3) -> f32x8 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn scale(self, k: f32x8) -> V3 {
        V3 {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
    /// Per lane `mask ? a : b`.
    #[inline(always)]
    pub fn select(mask: f32x8, a: V3, b: V3) -> V3 {
        V3 {
            x: mask.select(a.x, b.x),
            y: mask.select(a.y, b.y),
            z: mask.select(a.z, b.z),
        }
    }
    /// [`Bound::at_least`] per component.
    #[inline(always)]
    pub fn at_least(self, k: f32x8) -> V3 {
        V3 {
            x: self.x.at_least(k),
            y: self.y.at_least(k),
            z: self.z.at_least(k),
        }
    }
    /// [`Bound::at_most`] per component.
    #[inline(always)]
    pub fn at_most(self, k: f32x8) -> V3 {
        V3 {
            x: self.x.at_most(k),
            y: self.y.at_most(k),
            z: self.z.at_most(k),
        }
    }
    /// Length per lane.
    #[inline(always)]
    pub fn length(self) -> f32x8 {
        self.dot(self).sqrt()
    }
    /// The unit vector and the mask of lanes where the length is not 0 (other lanes are
    /// garbage), through [`rsqrt`]. A vector whose squared length is subnormal (length
    /// below 1.1e-19) counts as zero.
    #[inline(always)]
    pub fn normalize(self) -> (V3, f32x8) {
        let d = self.dot(self);
        (
            self.scale(rsqrt(d)),
            d.simd_ge(f32x8::splat(f32::MIN_POSITIVE)),
        )
    }
}

/// 1/sqrt(x) per lane, a correctly rounded square root then a correctly rounded divide:
/// the same bits on every CPU and at every SIMD level. (The hardware estimate
/// `recip_sqrt`, even refined by a Newton step, is not: its 12-bit table differs between
/// Intel and AMD, and ARM has none, so the bytes of a lit frame would depend on the CPU.)
#[inline(always)]
pub fn rsqrt(x: f32x8) -> f32x8 {
    f32x8::ONE / x.sqrt()
}

macro_rules! v3_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl std::ops::$tr for V3 {
            type Output = V3;
            #[inline(always)]
            fn $f(self, o: V3) -> V3 {
                V3 { x: self.x $op o.x, y: self.y $op o.y, z: self.z $op o.z }
            }
        }
    };
}
v3_op!(Add, add, +);
v3_op!(Sub, sub, -);
v3_op!(Mul, mul, *);

impl std::ops::Neg for V3 {
    type Output = V3;
    #[inline(always)]
    fn neg(self) -> V3 {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// The lane mask (all bits set) of the lanes whose bits are set in `bits` (bit l: lane l).
#[inline(always)]
pub fn bit_lanes(bits: u32) -> i32x8 {
    (i32x8::splat(bits as i32) & i32x8::from_array([1, 2, 4, 8, 16, 32, 64, 128]))
        .simd_ne(i32x8::ZERO)
}

/// An i32 lane mask as an f32 lane mask (same bits).
#[inline(always)]
pub fn imask(m: i32x8) -> f32x8 {
    cast(m)
}

/// The polynomial with coefficients `c` (highest power first) at `x`, by Horner's rule
/// with a separate multiply and add per step, never fused: `wide`'s `mul_add` fuses only
/// where FMA is a compile-time feature, and one rounding or two would give a build for
/// x86-64-v3 other bytes than a baseline one.
#[inline(always)]
fn horner(x: f32x8, c: &[f32]) -> f32x8 {
    c[1..]
        .iter()
        .fold(f32x8::splat(c[0]), |acc, &k| acc * x + f32x8::splat(k))
}

/// `x^n` for x >= 0 and n >= 0 per lane, with 0^0 = 1 and 0^n = 0 for n > 0, as
/// exp2(n log2 x): log2 through atanh on a mantissa reduced to [sqrt(1/2), sqrt(2))
/// (relative error about 1e-8, so x near 1 stays exact enough for n up to 10^4) and exp2 by
/// a degree-6 least-squares polynomial (relative error about 5e-9 before f32 rounding). About 30 operations, no branches;
/// wide's general `powf_simd` is about three times as many.
#[inline(always)]
#[allow(clippy::approx_constant)] // fitted coefficients, one of them close to ln 2
pub fn pow(x: f32x8, n: f32x8) -> f32x8 {
    let bits: i32x8 = cast(x);
    // x = 2^e * m, m in [sqrt(1/2), sqrt(2)).
    let mut e = (bits >> 23_i32) - i32x8::splat(127);
    let mut mbits = (bits & i32x8::splat(0x007f_ffff)) | i32x8::splat(0x3f80_0000);
    let m0: f32x8 = cast(mbits);
    let big: i32x8 = cast(m0.simd_gt(f32x8::splat(std::f32::consts::SQRT_2)));
    e -= big; // big lanes are -1: e + 1
    mbits -= big & i32x8::splat(0x0080_0000); // halve m
    let m: f32x8 = cast(mbits);
    let s = (m - f32x8::ONE) / (m + f32x8::ONE);
    let s2 = s * s;
    let poly = horner(s2, &[1.0 / 7.0, 1.0 / 5.0, 1.0 / 3.0, 1.0]);
    let log2x = f32x8::from_i32x8(e) + s * poly * f32x8::splat(2.0 * std::f32::consts::LOG2_E);
    // exp2(y), y <= about 0 here (x <= 1 in lighting; larger x still works up to 2^127).
    let y = (n * log2x).at_least(f32x8::splat(-127.0));
    let yi = y.floor();
    let f = y - yi;
    let p = horner(
        f,
        &[
            2.154_067e-4,
            1.248_284e-3,
            9.674_55e-3,
            5.548_532e-2,
            2.402_294e-1,
            6.931_47e-1,
            1.0,
        ],
    );
    let scale: f32x8 = cast((yi.round_int() + i32x8::splat(127)) << 23_i32);
    let r = p * scale;
    let r = y.simd_le(f32x8::splat(-127.0)).select(f32x8::ZERO, r);
    // x = 0 (and denormals): 0^0 = 1, 0^n = 0.
    let zero_x = x.simd_le(f32x8::splat(f32::MIN_POSITIVE));
    let zero_n = n.simd_eq(f32x8::ZERO);
    let r = zero_x.select(zero_n.select(f32x8::ONE, f32x8::ZERO), r);
    zero_n.select(f32x8::ONE, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pow_matches_f64_powf_over_the_lighting_range() {
        let mut worst_rel = 0f64;
        let mut worst_abs = 0f64;
        let ns = [0.0f32, 1e-3, 0.5, 1.0, 2.5, 25.0, 128.0, 1000.0, 10000.0];
        for &n in &ns {
            for i in 0..=4096 {
                let t = i as f32 / 4096.0;
                // Dense near 1, where large exponents are most sensitive.
                let xs = [t, 1.0 - t * t * 1e-3, t * t];
                let got = pow(
                    f32x8::from_array([xs[0], xs[1], xs[2], 0.0, 1.0, t, t, t]),
                    f32x8::splat(n),
                )
                .to_array();
                for (l, &x) in [xs[0], xs[1], xs[2], 0.0, 1.0].iter().enumerate() {
                    let want = f64::from(x).powf(f64::from(n));
                    let err = (f64::from(got[l]) - want).abs();
                    worst_abs = worst_abs.max(err);
                    if want > 1e-30 {
                        worst_rel = worst_rel.max(err / want);
                    }
                    assert!(
                        err <= 2e-6 * want.max(1e-3),
                        "{x}^{n}: {} vs {want}",
                        got[l]
                    );
                }
            }
        }
        assert_eq!(
            pow(f32x8::splat(0.0), f32x8::splat(0.0)).to_array(),
            [1.0; 8]
        );
        assert_eq!(
            pow(f32x8::splat(0.0), f32x8::splat(3.0)).to_array(),
            [0.0; 8]
        );
        eprintln!("pow: worst relative error {worst_rel:e}, absolute {worst_abs:e}");
    }
}
