//! The 256-bit lanes of the AVX2/FMA level: `f32x8`, `i32x8`, `f64x4` and `i64x4` over
//! `core::arch::x86_64`'s `__m256`, `__m256i` and `__m256d`, with the names, methods and
//! operators of the subset of `wide` (1.7.1) that the fast stages use, and per operation
//! the same lanes and the same bits as `wide`'s own AVX2 paths (what it compiles for
//! `-C target-cpu=x86-64-v3`): the same compare predicates, the same NaN handling in
//! `max`/`min`, the same out-of-range answers of the conversions, a fused `mul_add`.
//!
//! Why not `wide` itself: `wide` picks its representation when it is compiled, so in a
//! build without AVX2 at compile time its `f32x8` is a pair of `__m128` whatever function
//! it is inlined into, and a `#[target_feature(enable = "avx2,fma")]` copy of a stage over
//! it gets VEX-encoded 128-bit pairs, not the width. These types are explicit 256-bit
//! instructions; every method is `#[inline(always)]` (and none carries
//! `#[target_feature]`), so inlined into the level's entry function each intrinsic becomes
//! one instruction on ymm registers.
//!
//! Safety: the intrinsics need AVX2 and FMA on the executing CPU. These types are private
//! to the `avx2` module and only ever executed inside its entry ([`at_level`], a
//! `#[target_feature(enable = "avx2,fma")]` function), which runs only after
//! `is_x86_feature_detected!("avx2")` and `is_x86_feature_detected!("fma")` held; every
//! intrinsic call goes through the one macro `avx!` that states this.

// A drop-in for `wide`'s subset: which methods one copy of the stages uses varies.
#![allow(dead_code)]

use core::arch::x86_64::*;
use core::fmt;
use core::ops::{
    Add, AddAssign, BitAnd, BitAndAssign, BitOr, BitOrAssign, BitXor, BitXorAssign, Div, DivAssign,
    Mul, MulAssign, Neg, Not, Shl, ShlAssign, Shr, ShrAssign, Sub, SubAssign,
};

pub use wide::bytemuck::cast;

/// Whether `mul_add` fuses at this level: it does (`vfmadd`).
pub const FMA: bool = true;

/// Runs `f` at this level: inside a `#[target_feature(enable = "avx2,fma")]` function,
/// which `f` (a closure marked `#[inline(always)]`, as the lane methods are) inlines into,
/// so that the intrinsics inside become single instructions. Only for the `avx2` copy of
/// the stages, which is chosen only where the CPU has AVX2 and FMA.
#[inline(always)]
pub fn at_level<R>(f: impl FnOnce() -> R) -> R {
    #[target_feature(enable = "avx2,fma")]
    fn entry<R>(f: impl FnOnce() -> R) -> R {
        f()
    }
    debug_assert!(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"));
    // SAFETY: `entry` needs AVX2 and FMA. This module's lanes and this function run only
    // in the `avx2` copy of the stages, which is chosen only after
    // `is_x86_feature_detected!("avx2")` and `("fma")` held.
    unsafe { entry(f) }
}

/// An AVX/AVX2/FMA intrinsic call.
macro_rules! avx {
    ($e:expr) => {
        // SAFETY: the intrinsic needs AVX, AVX2 or FMA and has no other precondition
        // (no pointers). The lane types are private to the `avx2` module and only ever
        // executed inside its `#[target_feature(enable = "avx2,fma")]` entry, which is
        // called only after `is_x86_feature_detected!("avx2")` and `("fma")` held.
        unsafe { $e }
    };
}

/// Eight `f32` lanes in one `__m256`.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct f32x8(__m256);

/// Eight `i32` lanes in one `__m256i`.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct i32x8(__m256i);

/// Four `f64` lanes in one `__m256d`.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct f64x4(__m256d);

/// Four `i64` lanes in one `__m256i`.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct i64x4(__m256i);

// The layout `wide`'s types have, which `cast` between them and arrays relies on.
const _: () = {
    assert!(size_of::<f32x8>() == 32 && align_of::<f32x8>() == 32);
    assert!(size_of::<i32x8>() == 32 && align_of::<i32x8>() == 32);
    assert!(size_of::<f64x4>() == 32 && align_of::<f64x4>() == 32);
    assert!(size_of::<i64x4>() == 32 && align_of::<i64x4>() == 32);
};

/// The array, lane constructors, `Pod`, `Default`, `From` and `Debug` of one type.
macro_rules! lanes_common {
    ($t:ident, $s:ty, $n:literal) => {
        // SAFETY: 32 bytes of plain data (a `repr(transparent)` vector register type):
        // every bit pattern, all zeros included, is a valid value, and there is no padding.
        unsafe impl wide::bytemuck::Zeroable for $t {}
        // SAFETY: as for `Zeroable`; the type is `Copy` and `'static`.
        unsafe impl wide::bytemuck::Pod for $t {}

        impl $t {
            /// The lanes of an array, lane `l` from element `l`.
            #[inline(always)]
            #[must_use]
            pub const fn from_array(a: [$s; $n]) -> $t {
                // SAFETY: both types are 32 bytes of plain data, every bit pattern valid.
                unsafe { core::mem::transmute::<[$s; $n], $t>(a) }
            }

            /// Every lane `v`.
            #[inline(always)]
            #[must_use]
            pub const fn splat(v: $s) -> $t {
                $t::from_array([v; $n])
            }

            /// The lanes as an array.
            #[inline(always)]
            #[must_use]
            pub const fn to_array(self) -> [$s; $n] {
                // SAFETY: both types are 32 bytes of plain data, every bit pattern valid.
                unsafe { core::mem::transmute::<$t, [$s; $n]>(self) }
            }

            /// The lanes as an array, by reference.
            #[inline(always)]
            #[must_use]
            pub const fn as_array(&self) -> &[$s; $n] {
                // SAFETY: same size, every bit pattern valid, and the source is the more
                // aligned (32 against the element's).
                unsafe { &*(self as *const $t as *const [$s; $n]) }
            }

            /// The lanes as a mutable array.
            #[inline(always)]
            #[must_use]
            pub const fn as_mut_array(&mut self) -> &mut [$s; $n] {
                // SAFETY: as for `as_array`; any bits written are a valid value.
                unsafe { &mut *(self as *mut $t as *mut [$s; $n]) }
            }
        }

        impl Default for $t {
            /// All lanes zero (all bits clear).
            #[inline(always)]
            fn default() -> $t {
                $t::splat(<$s>::default())
            }
        }

        impl From<[$s; $n]> for $t {
            #[inline(always)]
            fn from(a: [$s; $n]) -> $t {
                $t::from_array(a)
            }
        }

        impl From<$t> for [$s; $n] {
            #[inline(always)]
            fn from(v: $t) -> [$s; $n] {
                v.to_array()
            }
        }

        impl From<$s> for $t {
            #[inline(always)]
            fn from(v: $s) -> $t {
                $t::splat(v)
            }
        }

        impl fmt::Debug for $t {
            /// As `wide` formats it: `(l0, l1, ...)`, each lane with the caller's flags.
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "(")?;
                for (i, x) in self.to_array().iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    fmt::Debug::fmt(x, f)?;
                }
                write!(f, ")")
            }
        }
    };
}

lanes_common!(f32x8, f32, 8);
lanes_common!(i32x8, i32, 8);
lanes_common!(f64x4, f64, 4);
lanes_common!(i64x4, i64, 4);

/// The binary operators of one type, each from one intrinsic, with their assign forms and
/// the scalar operand on either side (splat, as `wide` has them).
macro_rules! binops {
    ($t:ident, $s:ty; $($tr:ident $f:ident $tra:ident $fa:ident $intr:ident,)*) => {$(
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, rhs: $t) -> $t {
                $t(avx!($intr(self.0, rhs.0)))
            }
        }
        impl $tr<$s> for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, rhs: $s) -> $t {
                $tr::$f(self, $t::splat(rhs))
            }
        }
        impl $tr<$t> for $s {
            type Output = $t;
            #[inline(always)]
            fn $f(self, rhs: $t) -> $t {
                $tr::$f($t::splat(self), rhs)
            }
        }
        impl $tra for $t {
            #[inline(always)]
            fn $fa(&mut self, rhs: $t) {
                *self = $tr::$f(*self, rhs);
            }
        }
        impl $tra<$s> for $t {
            #[inline(always)]
            fn $fa(&mut self, rhs: $s) {
                *self = $tr::$f(*self, $t::splat(rhs));
            }
        }
    )*};
}

binops! { f32x8, f32;
    Add add AddAssign add_assign _mm256_add_ps,
    Sub sub SubAssign sub_assign _mm256_sub_ps,
    Mul mul MulAssign mul_assign _mm256_mul_ps,
    Div div DivAssign div_assign _mm256_div_ps,
    BitAnd bitand BitAndAssign bitand_assign _mm256_and_ps,
    BitOr bitor BitOrAssign bitor_assign _mm256_or_ps,
    BitXor bitxor BitXorAssign bitxor_assign _mm256_xor_ps,
}

binops! { i32x8, i32;
    Add add AddAssign add_assign _mm256_add_epi32,
    Sub sub SubAssign sub_assign _mm256_sub_epi32,
    Mul mul MulAssign mul_assign _mm256_mullo_epi32,
    BitAnd bitand BitAndAssign bitand_assign _mm256_and_si256,
    BitOr bitor BitOrAssign bitor_assign _mm256_or_si256,
    BitXor bitxor BitXorAssign bitxor_assign _mm256_xor_si256,
}

binops! { f64x4, f64;
    Add add AddAssign add_assign _mm256_add_pd,
    Sub sub SubAssign sub_assign _mm256_sub_pd,
    Mul mul MulAssign mul_assign _mm256_mul_pd,
    Div div DivAssign div_assign _mm256_div_pd,
    BitAnd bitand BitAndAssign bitand_assign _mm256_and_pd,
    BitOr bitor BitOrAssign bitor_assign _mm256_or_pd,
    BitXor bitxor BitXorAssign bitxor_assign _mm256_xor_pd,
}

binops! { i64x4, i64;
    Add add AddAssign add_assign _mm256_add_epi64,
    Sub sub SubAssign sub_assign _mm256_sub_epi64,
    BitAnd bitand BitAndAssign bitand_assign _mm256_and_si256,
    BitOr bitor BitOrAssign bitor_assign _mm256_or_si256,
    BitXor bitxor BitXorAssign bitxor_assign _mm256_xor_si256,
}

impl Neg for i32x8 {
    type Output = i32x8;
    /// `0 - x`, wrapping (`i32::MIN` stays).
    #[inline(always)]
    fn neg(self) -> i32x8 {
        i32x8(avx!(_mm256_sub_epi32(_mm256_setzero_si256(), self.0)))
    }
}

impl Neg for i64x4 {
    type Output = i64x4;
    /// `0 - x`, wrapping (`i64::MIN` stays).
    #[inline(always)]
    fn neg(self) -> i64x4 {
        i64x4(avx!(_mm256_sub_epi64(_mm256_setzero_si256(), self.0)))
    }
}

impl Not for i32x8 {
    type Output = i32x8;
    #[inline(always)]
    fn not(self) -> i32x8 {
        self ^ i32x8::splat(-1)
    }
}

impl Not for i64x4 {
    type Output = i64x4;
    #[inline(always)]
    fn not(self) -> i64x4 {
        self ^ i64x4::splat(-1)
    }
}

/// A shift count for `_mm256_sll_epi32`/`_mm256_sra_epi32`: `n % 32`, as `wide` wraps it.
#[inline(always)]
fn count32(n: u32) -> __m128i {
    avx!(_mm_cvtsi32_si128((n & 31) as i32))
}

/// `<<` and `>>` (arithmetic) by a scalar of any integer type, as `wide` takes it (`as
/// u32`, then modulo 32), with the assign forms.
macro_rules! shifts {
    ($($s:ty),*) => {$(
        impl Shl<$s> for i32x8 {
            type Output = i32x8;
            #[inline(always)]
            fn shl(self, rhs: $s) -> i32x8 {
                i32x8(avx!(_mm256_sll_epi32(self.0, count32(rhs as u32))))
            }
        }
        impl Shr<$s> for i32x8 {
            type Output = i32x8;
            #[inline(always)]
            fn shr(self, rhs: $s) -> i32x8 {
                i32x8(avx!(_mm256_sra_epi32(self.0, count32(rhs as u32))))
            }
        }
        impl ShlAssign<$s> for i32x8 {
            #[inline(always)]
            fn shl_assign(&mut self, rhs: $s) {
                *self = *self << rhs;
            }
        }
        impl ShrAssign<$s> for i32x8 {
            #[inline(always)]
            fn shr_assign(&mut self, rhs: $s) {
                *self = *self >> rhs;
            }
        }
    )*};
}

shifts!(i8, i16, i32, i64, isize, u8, u16, u32, u64, usize);

impl Shl<i32x8> for i32x8 {
    type Output = i32x8;
    /// Lane `l` shifted by lane `l` of `rhs` modulo 32.
    #[inline(always)]
    fn shl(self, rhs: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_sllv_epi32(
            self.0,
            _mm256_and_si256(rhs.0, _mm256_set1_epi32(31))
        )))
    }
}

impl Shr<i32x8> for i32x8 {
    type Output = i32x8;
    /// Lane `l` shifted right (arithmetic) by lane `l` of `rhs` modulo 32.
    #[inline(always)]
    fn shr(self, rhs: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_srav_epi32(
            self.0,
            _mm256_and_si256(rhs.0, _mm256_set1_epi32(31))
        )))
    }
}

impl PartialEq for i32x8 {
    #[inline(always)]
    fn eq(&self, other: &i32x8) -> bool {
        self.to_array() == other.to_array()
    }
}

impl Eq for i32x8 {}

impl PartialEq for i64x4 {
    #[inline(always)]
    fn eq(&self, other: &i64x4) -> bool {
        self.to_array() == other.to_array()
    }
}

impl Eq for i64x4 {}

/// What `f32x8` and `f64x4` share, written once over the type, its element, its lane count
/// and its intrinsics (the `_ps` or `_pd` forms): `-`, `!` and `==`, the constants `ZERO`,
/// `ONE` and `HALF`, the compares, selects and masks, `max`/`min` with `wide`'s NaN rule,
/// `abs`, `sqrt`, the roundings to integral values and the fused `mul_add`. The
/// instructions named in the docs are the `ps` forms; the `f64x4` ones are the `pd` forms.
macro_rules! float_lanes {
    ($t:ident, $s:ty, $n:literal;
     cmp $cmp:ident, blendv $blendv:ident, andnot $andnot:ident, movemask $movemask:ident,
     max $max:ident, min $min:ident, sqrt $sqrt:ident, floor $floor:ident, ceil $ceil:ident,
     round $round:ident, fmadd $fmadd:ident, from_si256 $from_si256:ident) => {
        impl Neg for $t {
            type Output = $t;
            /// Flips the sign bit only (NaN payloads kept), as `wide`.
            #[inline(always)]
            fn neg(self) -> $t {
                self ^ $t::splat(-0.0)
            }
        }

        impl Not for $t {
            type Output = $t;
            #[inline(always)]
            fn not(self) -> $t {
                self ^ $t(avx!($from_si256(_mm256_set1_epi32(-1))))
            }
        }

        impl PartialEq for $t {
            /// All lanes equal as numbers (`wide`'s: NaN unequal, -0 equal to +0).
            #[inline(always)]
            fn eq(&self, other: &$t) -> bool {
                self.simd_eq(*other).all()
            }
        }

        impl $t {
            pub const ZERO: $t = $t::splat(0.0);
            pub const ONE: $t = $t::splat(1.0);
            pub const HALF: $t = $t::splat(0.5);

            /// Mask of `self == rhs` (ordered: false where either is NaN).
            #[inline(always)]
            #[must_use]
            pub fn simd_eq(self, rhs: $t) -> $t {
                $t(avx!($cmp::<_CMP_EQ_OQ>(self.0, rhs.0)))
            }

            /// Mask of `self != rhs` (unordered: true where either is NaN).
            #[inline(always)]
            #[must_use]
            pub fn simd_ne(self, rhs: $t) -> $t {
                $t(avx!($cmp::<_CMP_NEQ_UQ>(self.0, rhs.0)))
            }

            /// Mask of `self < rhs` (false where either is NaN).
            #[inline(always)]
            #[must_use]
            pub fn simd_lt(self, rhs: $t) -> $t {
                $t(avx!($cmp::<_CMP_LT_OQ>(self.0, rhs.0)))
            }

            /// Mask of `self <= rhs` (false where either is NaN).
            #[inline(always)]
            #[must_use]
            pub fn simd_le(self, rhs: $t) -> $t {
                $t(avx!($cmp::<_CMP_LE_OQ>(self.0, rhs.0)))
            }

            /// Mask of `self > rhs` (false where either is NaN).
            #[inline(always)]
            #[must_use]
            pub fn simd_gt(self, rhs: $t) -> $t {
                $t(avx!($cmp::<_CMP_GT_OQ>(self.0, rhs.0)))
            }

            /// Mask of `self >= rhs` (false where either is NaN).
            #[inline(always)]
            #[must_use]
            pub fn simd_ge(self, rhs: $t) -> $t {
                $t(avx!($cmp::<_CMP_GE_OQ>(self.0, rhs.0)))
            }

            /// Per lane `if_true` where the lane's sign bit is set, else `if_false`
            /// (`vblendvps`: for a mask, all-ones lanes).
            #[inline(always)]
            #[must_use]
            pub fn select(self, if_true: $t, if_false: $t) -> $t {
                $t(avx!($blendv(if_false.0, if_true.0, self.0)))
            }

            /// Per bit `if_one` where `self` has a 1, else `if_zero`.
            #[inline(always)]
            #[must_use]
            pub fn bitselect(self, if_one: $t, if_zero: $t) -> $t {
                (if_one & self) | $t(avx!($andnot(self.0, if_zero.0)))
            }

            /// The lanes' sign bits, lane `l` in bit `l`.
            #[inline(always)]
            #[must_use]
            pub fn to_bitmask(self) -> u32 {
                avx!($movemask(self.0)) as u32
            }

            /// Some lane's sign bit set.
            #[inline(always)]
            #[must_use]
            pub fn any(self) -> bool {
                self.to_bitmask() != 0
            }

            /// Every lane's sign bit set.
            #[inline(always)]
            #[must_use]
            pub fn all(self) -> bool {
                self.to_bitmask() == (1 << $n) - 1
            }

            /// No lane's sign bit set.
            #[inline(always)]
            #[must_use]
            pub fn none(self) -> bool {
                !self.any()
            }

            /// Mask of the NaN lanes.
            #[inline(always)]
            #[must_use]
            pub fn is_nan(self) -> $t {
                $t(avx!($cmp::<_CMP_UNORD_Q>(self.0, self.0)))
            }

            /// `vmaxps` with `wide`'s NaN rule: `self` where `rhs` is NaN, else
            /// `vmaxps(self, rhs)` (which gives `rhs` where `self` is NaN, and `rhs` for -0
            /// against +0).
            #[inline(always)]
            #[must_use]
            pub fn max(self, rhs: $t) -> $t {
                rhs.is_nan().select(self, self.fast_max(rhs))
            }

            /// `vmaxps(self, rhs)` alone: `rhs` where either is NaN.
            #[inline(always)]
            #[must_use]
            pub fn fast_max(self, rhs: $t) -> $t {
                $t(avx!($max(self.0, rhs.0)))
            }

            /// `vminps` with `wide`'s NaN rule: `self` where `rhs` is NaN, else
            /// `vminps(self, rhs)` (which gives `rhs` where `self` is NaN, and `rhs` for -0
            /// against +0).
            #[inline(always)]
            #[must_use]
            pub fn min(self, rhs: $t) -> $t {
                rhs.is_nan().select(self, self.fast_min(rhs))
            }

            /// `vminps(self, rhs)` alone: `rhs` where either is NaN.
            #[inline(always)]
            #[must_use]
            pub fn fast_min(self, rhs: $t) -> $t {
                $t(avx!($min(self.0, rhs.0)))
            }

            /// The sign bit cleared (and with every bit but the top one).
            #[inline(always)]
            #[must_use]
            pub fn abs(self) -> $t {
                self & $t::splat(<$s>::from_bits(!0 >> 1))
            }

            /// Correctly rounded square root (NaN below -0).
            #[inline(always)]
            #[must_use]
            pub fn sqrt(self) -> $t {
                $t(avx!($sqrt(self.0)))
            }

            /// Rounded toward -inf (`vroundps` 0x1; NaN quieted, -0 kept).
            #[inline(always)]
            #[must_use]
            pub fn floor(self) -> $t {
                $t(avx!($floor(self.0)))
            }

            /// Rounded toward +inf (`vroundps` 0x2).
            #[inline(always)]
            #[must_use]
            pub fn ceil(self) -> $t {
                $t(avx!($ceil(self.0)))
            }

            /// Rounded toward zero.
            #[inline(always)]
            #[must_use]
            pub fn trunc(self) -> $t {
                $t(avx!($round::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(
                    self.0
                )))
            }

            /// Rounded to nearest, ties to even.
            #[inline(always)]
            #[must_use]
            pub fn round_ties_even(self) -> $t {
                $t(avx!($round::<
                    { _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC },
                >(self.0)))
            }

            /// `self * a + b` rounded once (`vfmadd`; `wide` fuses it only with FMA at
            /// compile time, so this equals the x86-64-v3 build, not the baseline one).
            #[inline(always)]
            #[must_use]
            pub fn mul_add(self, a: $t, b: $t) -> $t {
                $t(avx!($fmadd(self.0, a.0, b.0)))
            }
        }
    };
}

float_lanes! { f32x8, f32, 8;
    cmp _mm256_cmp_ps, blendv _mm256_blendv_ps, andnot _mm256_andnot_ps,
    movemask _mm256_movemask_ps, max _mm256_max_ps, min _mm256_min_ps, sqrt _mm256_sqrt_ps,
    floor _mm256_floor_ps, ceil _mm256_ceil_ps, round _mm256_round_ps,
    fmadd _mm256_fmadd_ps, from_si256 _mm256_castsi256_ps
}

float_lanes! { f64x4, f64, 4;
    cmp _mm256_cmp_pd, blendv _mm256_blendv_pd, andnot _mm256_andnot_pd,
    movemask _mm256_movemask_pd, max _mm256_max_pd, min _mm256_min_pd, sqrt _mm256_sqrt_pd,
    floor _mm256_floor_pd, ceil _mm256_ceil_pd, round _mm256_round_pd,
    fmadd _mm256_fmadd_pd, from_si256 _mm256_castsi256_pd
}

// What only `f32x8` has: the limits, `blend`, `is_finite`/`is_inf` (by the bits), `round`, the
// conversions to and from `i32x8`, the other fused forms.
impl f32x8 {
    pub const MAX: f32x8 = f32x8::splat(f32::MAX);
    pub const MIN: f32x8 = f32x8::splat(f32::MIN);
    pub const MIN_POSITIVE: f32x8 = f32x8::splat(f32::MIN_POSITIVE);
    pub const EPSILON: f32x8 = f32x8::splat(f32::EPSILON);
    pub const INFINITY: f32x8 = f32x8::splat(f32::INFINITY);
    pub const NEG_INFINITY: f32x8 = f32x8::splat(f32::NEG_INFINITY);
    pub const NAN: f32x8 = f32x8::splat(f32::NAN);

    /// Deprecated name of [`f32x8::select`] in `wide`.
    #[inline(always)]
    #[must_use]
    pub fn blend(self, if_true: f32x8, if_false: f32x8) -> f32x8 {
        self.select(if_true, if_false)
    }

    /// Mask of the lanes that are neither infinite nor NaN (`wide`'s exponent test).
    #[inline(always)]
    #[must_use]
    pub fn is_finite(self) -> f32x8 {
        let exp = avx!(_mm256_set1_epi32(0xff00_0000_u32 as i32));
        let u = avx!(_mm256_slli_epi32::<1>(_mm256_castps_si256(self.0)));
        let not_finite = avx!(_mm256_cmpeq_epi32(_mm256_and_si256(u, exp), exp));
        !f32x8(avx!(_mm256_castsi256_ps(not_finite)))
    }

    /// Mask of the infinite lanes.
    #[inline(always)]
    #[must_use]
    pub fn is_inf(self) -> f32x8 {
        let exp = avx!(_mm256_set1_epi32(0xff00_0000_u32 as i32));
        let u = avx!(_mm256_slli_epi32::<1>(_mm256_castps_si256(self.0)));
        f32x8(avx!(_mm256_castsi256_ps(_mm256_cmpeq_epi32(u, exp))))
    }

    /// Rounded to nearest, ties away from zero (as `f32::round`), by `wide`'s AVX2 rule:
    /// trunc(|x| + 0.5) with the sign of x, 0.5's predecessor mended to 0; lanes whose
    /// magnitude's bits are not below 2^23's (large, infinite, NaN) pass unchanged.
    #[inline(always)]
    #[must_use]
    pub fn round(self) -> f32x8 {
        let self_abs = self.abs();
        let result_abs = (self_abs + f32x8::HALF).trunc();
        let result_abs = result_abs & self_abs.simd_ne(f32x8::splat(0.5_f32.next_down()));
        let limit = avx!(_mm256_castps_si256(f32x8::splat(8_388_608.0).0));
        let bits = avx!(_mm256_castps_si256(self_abs.0));
        let in_bounds = f32x8(avx!(_mm256_castsi256_ps(_mm256_cmpgt_epi32(limit, bits))));
        in_bounds.abs().bitselect(result_abs, self)
    }

    /// `vcvtps2dq` (the MXCSR mode: nearest, ties to even), with `wide`'s mends: NaN -> 0,
    /// >= 2^31 -> `i32::MAX`; below -2^31 the instruction's `i32::MIN` stays.
    #[inline(always)]
    #[must_use]
    pub fn round_int(self) -> i32x8 {
        let non_nan = self & self.simd_eq(self);
        let flip: i32x8 = cast(self.simd_ge(f32x8::splat(2_147_483_648.0)));
        flip ^ i32x8(avx!(_mm256_cvtps_epi32(non_nan.0)))
    }

    /// `vcvtps2dq` alone: nearest, ties to even; NaN and out of range -> `i32::MIN`.
    #[inline(always)]
    #[must_use]
    pub fn fast_round_int(self) -> i32x8 {
        i32x8(avx!(_mm256_cvtps_epi32(self.0)))
    }

    /// `vcvttps2dq` (toward zero), with `wide`'s mends: NaN -> 0, >= 2^31 -> `i32::MAX`;
    /// below -2^31 the instruction's `i32::MIN` stays.
    #[inline(always)]
    #[must_use]
    pub fn trunc_int(self) -> i32x8 {
        let non_nan = self & self.simd_eq(self);
        let flip: i32x8 = cast(self.simd_ge(f32x8::splat(2_147_483_648.0)));
        flip ^ i32x8(avx!(_mm256_cvttps_epi32(non_nan.0)))
    }

    /// `vcvttps2dq` alone: toward zero; NaN and out of range -> `i32::MIN`.
    #[inline(always)]
    #[must_use]
    pub fn fast_trunc_int(self) -> i32x8 {
        i32x8(avx!(_mm256_cvttps_epi32(self.0)))
    }

    /// `self * a - b` rounded once (`vfmsub`).
    #[inline(always)]
    #[must_use]
    pub fn mul_sub(self, a: f32x8, b: f32x8) -> f32x8 {
        f32x8(avx!(_mm256_fmsub_ps(self.0, a.0, b.0)))
    }

    /// `b - self * a` rounded once (`vfnmadd`).
    #[inline(always)]
    #[must_use]
    pub fn mul_neg_add(self, a: f32x8, b: f32x8) -> f32x8 {
        f32x8(avx!(_mm256_fnmadd_ps(self.0, a.0, b.0)))
    }

    /// Each `i32` lane converted (nearest, ties to even).
    #[inline(always)]
    #[must_use]
    pub fn from_i32x8(v: i32x8) -> f32x8 {
        f32x8(avx!(_mm256_cvtepi32_ps(v.0)))
    }
}

impl i32x8 {
    pub const ZERO: i32x8 = i32x8::splat(0);
    pub const ONE: i32x8 = i32x8::splat(1);
    pub const MAX: i32x8 = i32x8::splat(i32::MAX);
    pub const MIN: i32x8 = i32x8::splat(i32::MIN);

    /// Mask of `self == rhs`.
    #[inline(always)]
    #[must_use]
    pub fn simd_eq(self, rhs: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_cmpeq_epi32(self.0, rhs.0)))
    }

    /// Mask of `self != rhs`.
    #[inline(always)]
    #[must_use]
    pub fn simd_ne(self, rhs: i32x8) -> i32x8 {
        !self.simd_eq(rhs)
    }

    /// Mask of `self < rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_lt(self, rhs: i32x8) -> i32x8 {
        rhs.simd_gt(self)
    }

    /// Mask of `self <= rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_le(self, rhs: i32x8) -> i32x8 {
        !self.simd_gt(rhs)
    }

    /// Mask of `self > rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_gt(self, rhs: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_cmpgt_epi32(self.0, rhs.0)))
    }

    /// Mask of `self >= rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_ge(self, rhs: i32x8) -> i32x8 {
        !self.simd_lt(rhs)
    }

    /// Per byte `if_true` where the byte's top bit is set, else `if_false` (`vpblendvb`:
    /// for a mask, per lane).
    #[inline(always)]
    #[must_use]
    pub fn select(self, if_true: i32x8, if_false: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_blendv_epi8(if_false.0, if_true.0, self.0)))
    }

    /// Deprecated name of [`i32x8::select`] in `wide`.
    #[inline(always)]
    #[must_use]
    pub fn blend(self, if_true: i32x8, if_false: i32x8) -> i32x8 {
        self.select(if_true, if_false)
    }

    /// Per bit `if_one` where `self` has a 1, else `if_zero`.
    #[inline(always)]
    #[must_use]
    pub fn bitselect(self, if_one: i32x8, if_zero: i32x8) -> i32x8 {
        (if_one & self) | i32x8(avx!(_mm256_andnot_si256(self.0, if_zero.0)))
    }

    /// The lanes' sign bits, lane `l` in bit `l`.
    #[inline(always)]
    #[must_use]
    pub fn to_bitmask(self) -> u32 {
        avx!(_mm256_movemask_ps(_mm256_castsi256_ps(self.0))) as u32
    }

    /// Some lane's sign bit set.
    #[inline(always)]
    #[must_use]
    pub fn any(self) -> bool {
        self.to_bitmask() != 0
    }

    /// Every lane's sign bit set.
    #[inline(always)]
    #[must_use]
    pub fn all(self) -> bool {
        self.to_bitmask() == 0xff
    }

    /// No lane's sign bit set.
    #[inline(always)]
    #[must_use]
    pub fn none(self) -> bool {
        !self.any()
    }

    /// Signed maximum.
    #[inline(always)]
    #[must_use]
    pub fn max(self, rhs: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_max_epi32(self.0, rhs.0)))
    }

    /// Signed minimum.
    #[inline(always)]
    #[must_use]
    pub fn min(self, rhs: i32x8) -> i32x8 {
        i32x8(avx!(_mm256_min_epi32(self.0, rhs.0)))
    }

    /// Absolute value, wrapping (`i32::MIN` stays).
    #[inline(always)]
    #[must_use]
    pub fn abs(self) -> i32x8 {
        i32x8(avx!(_mm256_abs_epi32(self.0)))
    }

    /// Each lane converted to `f32` (nearest, ties to even).
    #[inline(always)]
    #[must_use]
    pub fn round_float(self) -> f32x8 {
        f32x8::from_i32x8(self)
    }
}

// `is_finite`, as `f32x8`'s over 64-bit lanes.
impl f64x4 {
    /// Mask of the lanes that are neither infinite nor NaN (`wide`'s exponent test).
    #[inline(always)]
    #[must_use]
    pub fn is_finite(self) -> f64x4 {
        let exp = avx!(_mm256_set1_epi64x(0xffe0_0000_0000_0000_u64 as i64));
        let u = avx!(_mm256_slli_epi64::<1>(_mm256_castpd_si256(self.0)));
        let not_finite = avx!(_mm256_cmpeq_epi64(_mm256_and_si256(u, exp), exp));
        !f64x4(avx!(_mm256_castsi256_pd(not_finite)))
    }
}

impl i64x4 {
    pub const ZERO: i64x4 = i64x4::splat(0);
    pub const ONE: i64x4 = i64x4::splat(1);
    pub const MAX: i64x4 = i64x4::splat(i64::MAX);
    pub const MIN: i64x4 = i64x4::splat(i64::MIN);

    /// Mask of `self == rhs`.
    #[inline(always)]
    #[must_use]
    pub fn simd_eq(self, rhs: i64x4) -> i64x4 {
        i64x4(avx!(_mm256_cmpeq_epi64(self.0, rhs.0)))
    }

    /// Mask of `self != rhs`.
    #[inline(always)]
    #[must_use]
    pub fn simd_ne(self, rhs: i64x4) -> i64x4 {
        !self.simd_eq(rhs)
    }

    /// Mask of `self > rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_gt(self, rhs: i64x4) -> i64x4 {
        i64x4(avx!(_mm256_cmpgt_epi64(self.0, rhs.0)))
    }

    /// Mask of `self < rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_lt(self, rhs: i64x4) -> i64x4 {
        rhs.simd_gt(self)
    }

    /// Mask of `self <= rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_le(self, rhs: i64x4) -> i64x4 {
        !self.simd_gt(rhs)
    }

    /// Mask of `self >= rhs` (signed).
    #[inline(always)]
    #[must_use]
    pub fn simd_ge(self, rhs: i64x4) -> i64x4 {
        !rhs.simd_gt(self)
    }

    /// Per byte `if_true` where the byte's top bit is set, else `if_false` (`vpblendvb`:
    /// for a mask, per lane).
    #[inline(always)]
    #[must_use]
    pub fn select(self, if_true: i64x4, if_false: i64x4) -> i64x4 {
        i64x4(avx!(_mm256_blendv_epi8(if_false.0, if_true.0, self.0)))
    }

    /// The lanes' sign bits, lane `l` in bit `l`.
    #[inline(always)]
    #[must_use]
    pub fn to_bitmask(self) -> u32 {
        avx!(_mm256_movemask_pd(_mm256_castsi256_pd(self.0))) as u32
    }

    /// Some lane's sign bit set.
    #[inline(always)]
    #[must_use]
    pub fn any(self) -> bool {
        self.to_bitmask() != 0
    }

    /// Every lane's sign bit set.
    #[inline(always)]
    #[must_use]
    pub fn all(self) -> bool {
        self.to_bitmask() == 0b1111
    }

    /// No lane's sign bit set.
    #[inline(always)]
    #[must_use]
    pub fn none(self) -> bool {
        !self.any()
    }
}

#[cfg(test)]
#[path = "lanes_tests.rs"]
mod tests;
