//! Bit-for-bit test of the AVX2 lanes ([`super`]) against `wide`: every public method,
//! constant and operator of `f32x8`, `i32x8`, `f64x4` and `i64x4` is run on the same lanes
//! through both, and every lane of every result must have the same bits (floats by
//! `to_bits`: a NaN must be a NaN with the same payload). The inputs are special values
//! (±0, ±inf, quiet and signalling NaNs with payloads, subnormals, the extremes, rounding
//! ties, the edges of the conversions and of `round`'s 2^23 bound), each against each in
//! the lanes of two operands and the first 16 of them in every triple, and a fixed
//! pseudo-random set (xorshift: the same inputs every run). What passing proves: for these
//! inputs these types answer as `wide` does, so the `avx2` copy of the stages computes what
//! the base level computes (the frame test `same_bytes_at_every_simd_level` checks the
//! result, this the parts).
//!
//! This build's `wide` is its SSE2 form, whose answers its documentation gives as those of
//! its AVX2 form, which these types copy. Four kinds of methods are the exception (seen in
//! this test against `wide` itself), and are checked against what the AVX2 instruction is
//! specified to give instead:
//! - `floor`, `ceil`, `trunc`, `round_ties_even`: SSE2 `wide` uses `std`'s scalar
//!   operation or integer conversions, which pass a signalling NaN unquieted, and its
//!   `round_ties_even` gives +0 for -0 and for -0.5..0; these are checked against `std`'s
//!   scalar operation, a NaN lane quieted (payload kept) as `vroundps`/`vroundpd` do.
//! - `mul_add`, `mul_sub`, `mul_neg_add`: SSE2 `wide` rounds twice; these fuse (`vfmadd`),
//!   as `wide` does with FMA, so they are checked against `std`'s fused `mul_add`; a NaN
//!   lane only as a NaN (fused, 0 * inf + NaN passes the NaN operand, not the default NaN,
//!   and which NaN operand wins depends on the `vfmadd132/213/231` form the compiler picks).
//! - The arithmetic operators (`+ - * /`, with a scalar, assigning): a NaN lane only as a
//!   NaN. IEEE arithmetic does not say which NaN operand's payload a result carries, and
//!   LLVM may commute `+` and `*` (so `vaddps` gets its operands either way round): with 16
//!   codegen units `NaN(+) + NaN(-)` gave the other sign than with 1. The renderer never
//!   depends on a NaN's payload (the encodings clamp NaN to 0).
//! - `select` and `blend` take masks (lanes all ones or all zeros): SSE2 `wide` selects per
//!   bit, `vblendv` by each lane's top bit, so they are checked on masks only.
//!
//! The tests return early, with a note, on a CPU without AVX2 and FMA (the lanes would
//! stop the process there).

// `blend` is `wide`'s deprecated name of `select`, checked as the rest.
#![allow(deprecated)]

use std::collections::BTreeMap;
use std::fmt::Write;

use super::{at_level, cast, f32x8, f64x4, i32x8, i64x4};

/// Random groups per lane type, after the specials.
const RANDOM: usize = 2000;

/// Whether this CPU runs the lanes; prints that `test` is skipped where it does not.
fn avx2_here(test: &str) -> bool {
    let here = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
    if !here {
        println!("{test}: skipped, this CPU lacks AVX2 or FMA");
    }
    here
}

/// A small xorshift generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<T: Copy>(&mut self, from: &[T]) -> T {
        from[self.below(from.len())]
    }
}

/// One lane of a result or an input: its bits, and whether it is a NaN.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Lane {
    bits: u64,
    nan: bool,
}

/// A value as lanes, whichever side computed it.
trait Lanes {
    fn lanes(&self, out: &mut Vec<Lane>);
}

macro_rules! int_lanes {
    ($($s:ty => $u:ty),*) => {$(
        impl Lanes for $s {
            fn lanes(&self, out: &mut Vec<Lane>) {
                out.push(Lane { bits: *self as $u as u64, nan: false });
            }
        }
    )*};
}

int_lanes!(i32 => u32, i64 => u64, u32 => u32, u8 => u8, bool => u8);

impl Lanes for f32 {
    fn lanes(&self, out: &mut Vec<Lane>) {
        out.push(Lane {
            bits: self.to_bits().into(),
            nan: self.is_nan(),
        });
    }
}

impl Lanes for f64 {
    fn lanes(&self, out: &mut Vec<Lane>) {
        out.push(Lane {
            bits: self.to_bits(),
            nan: self.is_nan(),
        });
    }
}

impl<T: Lanes, const N: usize> Lanes for [T; N] {
    fn lanes(&self, out: &mut Vec<Lane>) {
        self.iter().for_each(|x| x.lanes(out));
    }
}

impl<A: Lanes, B: Lanes> Lanes for (A, B) {
    fn lanes(&self, out: &mut Vec<Lane>) {
        self.0.lanes(out);
        self.1.lanes(out);
    }
}

impl Lanes for String {
    fn lanes(&self, out: &mut Vec<Lane>) {
        self.as_bytes().lanes(out);
    }
}

impl Lanes for [u8] {
    fn lanes(&self, out: &mut Vec<Lane>) {
        self.iter().for_each(|x| x.lanes(out));
    }
}

macro_rules! vector_lanes {
    ($($t:ty),*) => {$(
        impl Lanes for $t {
            fn lanes(&self, out: &mut Vec<Lane>) {
                self.to_array().lanes(out);
            }
        }
    )*};
}

vector_lanes!(f32x8, i32x8, f64x4, i64x4);
vector_lanes!(wide::f32x8, wide::i32x8, wide::f64x4, wide::i64x4);

fn lanes_of(x: &impl Lanes) -> Vec<Lane> {
    let mut out = Vec::new();
    x.lanes(&mut out);
    out
}

/// How NaN lanes compare: by their bits, or (where the module doc says why) as NaNs.
#[derive(Clone, Copy, PartialEq)]
enum Nan {
    Bits,
    Any,
}

/// The methods that disagreed: per name, how many groups and the first difference.
#[derive(Default)]
struct Check(BTreeMap<&'static str, (usize, String)>);

impl Check {
    /// Notes where the lanes `avx2` differ from `want` (`wide`'s or a reference's).
    fn agree(&mut self, op: &'static str, input: &[Lane], avx2: &[Lane], want: &[Lane], nan: Nan) {
        let same = |(a, w): (&Lane, &Lane)| a == w || (nan == Nan::Any && a.nan && w.nan);
        let why = match avx2.iter().zip(want).position(|p| !same(p)) {
            _ if avx2.len() != want.len() => format!("{} lanes, want {}", avx2.len(), want.len()),
            Some(l) => format!(
                "lane {l}: avx2 {:#x}, want {:#x}",
                avx2[l].bits, want[l].bits
            ),
            None => return,
        };
        let e = self.0.entry(op).or_insert((0, String::new()));
        if e.0 == 0 {
            e.1 = format!("{why}; inputs {}", hex(input));
        }
        e.0 += 1;
    }

    /// Panics listing every method that disagreed.
    fn done(self, test: &str) {
        let mut msg = String::new();
        for (op, (n, first)) in &self.0 {
            let _ = writeln!(msg, "{op}: {n} groups differ, first at {first}");
        }
        assert!(msg.is_empty(), "{test}: the AVX2 lanes differ:\n{msg}");
    }
}

fn hex(lanes: &[Lane]) -> String {
    let h: Vec<String> = lanes.iter().map(|l| format!("{:x}", l.bits)).collect();
    format!("[{}]", h.join(" "))
}

/// Per `$op`: `$e`, an expression of three vectors of `$t` (bound to the patterns) made
/// from each of `$groups`, by this module's lanes at the AVX2 level against `wide`'s.
macro_rules! check {
    ($c:ident, $groups:expr, $t:ident, $nan:ident;
     $($op:literal => |$x:pat_param, $y:pat_param, $z:pat_param| $e:expr,)*) => {$(
        for &g in $groups.iter() {
            let avx2 = at_level(
                #[inline(always)]
                || {
                    let [$x, $y, $z] = g.map($t::from_array);
                    $e
                },
            );
            let theirs = {
                #[allow(unused_imports)]
                use wide::{f32x8, f64x4, i32x8, i64x4};
                let [$x, $y, $z] = g.map($t::from_array);
                $e
            };
            let (a, w) = (lanes_of(&avx2), lanes_of(&theirs));
            $c.agree($op, &lanes_of(&g), &a, &w, Nan::$nan);
        }
    )*};
}

/// Per `$op`: `$e` as in `check!`, against `$r`, a scalar expression of the inputs' lanes
/// (bound to the patterns), lane by lane.
macro_rules! check_scalar {
    ($c:ident, $groups:expr, $t:ident, $n:literal, $nan:ident;
     $($op:literal => |$x:pat_param, $y:pat_param, $z:pat_param| $e:expr,
      |$a:pat_param, $b:pat_param, $d:pat_param| $r:expr,)*) => {$(
        for &g in $groups.iter() {
            let avx2 = at_level(
                #[inline(always)]
                || {
                    let [$x, $y, $z] = g.map($t::from_array);
                    $e.to_array()
                },
            );
            let want: [_; $n] = core::array::from_fn(|l| {
                let ($a, $b, $d) = (g[0][l], g[1][l], g[2][l]);
                $r
            });
            let (a, w) = (lanes_of(&avx2), lanes_of(&want));
            $c.agree($op, &lanes_of(&g), &a, &w, Nan::$nan);
        }
    )*};
}

/// What the lane types' inputs are drawn from.
trait Sample: Copy + Default + Lanes {
    fn specials() -> Vec<Self>;
    fn random(r: &mut Rng, specials: &[Self]) -> Self;
}

/// Groups of three operands: every special against every special in the lanes of the
/// first two (the third a rotation of them), every triple of the first 16 specials, then
/// random values for `RANDOM` groups.
fn groups<T: Sample, const N: usize>() -> Vec<[[T; N]; 3]> {
    let sp = T::specials();
    let n = sp.len();
    let mut cols: [Vec<T>; 3] = Default::default();
    for i in 0..n * n {
        let abc = [sp[i / n], sp[i % n], sp[(i / n + 2 * i + 1) % n]];
        cols.iter_mut().zip(abc).for_each(|(c, x)| c.push(x));
    }
    for i in 0..16 * 16 * 16 {
        let abc = [sp[i / 256], sp[i / 16 % 16], sp[i % 16]];
        cols.iter_mut().zip(abc).for_each(|(c, x)| c.push(x));
    }
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..RANDOM * N {
        cols.iter_mut().for_each(|c| c.push(T::random(&mut r, &sp)));
    }
    (0..cols[0].len() / N)
        .map(|g| {
            cols.each_ref()
                .map(|c| core::array::from_fn(|l| c[g * N + l]))
        })
        .collect()
}

impl Sample for f32 {
    #[rustfmt::skip] // a table
    fn specials() -> Vec<f32> {
        let b = f32::from_bits;
        let mut v = vec![0.0, -0.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -f32::NAN];
        // Quiet NaNs with payloads, signalling NaNs, subnormals.
        v.extend([0x7fc0_0001, 0xffc1_2345, 0x7f80_0001, 0xff80_0abc, 0x7fff_ffff].map(b));
        v.extend([1, 0x8000_0001, 0x007f_ffff, 0x807f_ffff, 0x0040_0000].map(b));
        v.extend([f32::MIN_POSITIVE, -f32::MIN_POSITIVE, f32::MAX, f32::MIN, f32::EPSILON]);
        // Rounding ties and their neighbours, `round`'s bound (2^23), exact integers' end.
        v.extend([1.0, -1.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 3.5, -3.5, -0.3, -0.7]);
        v.extend([0.5_f32.next_down(), -0.5_f32.next_down(), 0.5_f32.next_up()]);
        v.extend([1.0_f32.next_down(), 1.0_f32.next_up()]);
        v.extend([8_388_607.5, -8_388_607.5, 8_388_608.0, 8_388_609.0, -8_388_609.0]);
        v.extend([4_194_304.5, 4_194_303.5, 16_777_216.0, 16_777_218.0]);
        // The ends of the `i32` conversions.
        let e = 2_147_483_648.0_f32;
        v.extend([e, e.next_down(), e.next_up(), -e, (-e).next_down(), (-e).next_up()]);
        v.extend([4_294_967_296.0, 1e10, -1e10, 1e-40, 1.0 / 255.0, 0.5 / 255.0]);
        v.extend([127.5, 254.5, 255.5, 255.0, -127.0, -126.9, 0.1, -0.1, 100.0, 1e-3]);
        v.extend([1e-7, 7.0, -7.0, 0.999_999_94, 3.4e38, -3.4e38]);
        v
    }

    fn random(r: &mut Rng, sp: &[f32]) -> f32 {
        match r.below(8) {
            0 | 1 => f32::from_bits(r.next() as u32),
            2 => r.pick(sp),
            3 => (r.below(2001) as f32 - 1000.0) / (1u32 << r.below(12)) as f32,
            4 => r.below(1 << 24) as f32 / 16_777_216.0,
            5 => {
                let m = 1.0 + (r.next() >> 40) as f32 / (1u64 << 24) as f32;
                let s = if r.next() & 1 == 0 { 1.0 } else { -1.0 };
                s * m * 2f32.powi(r.below(80) as i32 - 40)
            }
            6 => (r.below(1 << 26) as i64 - (1 << 25)) as f32 + 0.5,
            _ => {
                // A few ulps from a special.
                let x = r.pick(sp).to_bits() as i32;
                f32::from_bits(x.wrapping_add(r.below(9) as i32 - 4) as u32)
            }
        }
    }
}

impl Sample for f64 {
    #[rustfmt::skip] // a table
    fn specials() -> Vec<f64> {
        let b = f64::from_bits;
        let mut v = vec![0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN];
        v.extend([0x7ff8_0000_0000_0001, 0xfff8_1234_5678_9abc].map(b));
        v.extend([0x7ff0_0000_0000_0001, 0xfff0_0000_0000_0abc].map(b));
        v.extend([1, 0x8000_0000_0000_0001, 0x000f_ffff_ffff_ffff].map(b));
        v.extend([f64::MIN_POSITIVE, -f64::MIN_POSITIVE, f64::MAX, f64::MIN, f64::EPSILON]);
        v.extend([1.0, -1.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, -0.3]);
        v.extend([0.5_f64.next_down(), -0.5_f64.next_down(), 0.5_f64.next_up()]);
        // 2^52 and its neighbourhood (where the fraction bits end), 2^53.
        let t = 4_503_599_627_370_496.0_f64;
        v.extend([t, t - 0.5, 0.5 - t, t + 1.0, 1.5 * t, 1.5 * t + 3.0, 2.0 * t]);
        v.extend([33_554_432.0, 33_554_432.0_f64.next_up(), -33_554_432.0]);
        v.extend([9.223_372_036_854_776e18, -9.223_372_036_854_776e18, 1e300, -1e300]);
        v.extend([1e-310, 127.0, -128.0, 255.5, 0.1, -0.1, 1e-20, 16_777_216.5]);
        v
    }

    fn random(r: &mut Rng, sp: &[f64]) -> f64 {
        match r.below(8) {
            0 | 1 => f64::from_bits(r.next()),
            2 => r.pick(sp),
            3 => (r.below(2001) as f64 - 1000.0) / (1u64 << r.below(40)) as f64,
            4 => r.below(1 << 52) as f64 / 4_503_599_627_370_496.0,
            5 => {
                let m = 1.0 + (r.next() >> 11) as f64 / (1u64 << 53) as f64;
                let s = if r.next() & 1 == 0 { 1.0 } else { -1.0 };
                s * m * 2f64.powi(r.below(200) as i32 - 100)
            }
            6 => (r.below(1 << 40) as i64 - (1 << 39)) as f64 + 0.5,
            _ => {
                let x = r.pick(sp).to_bits() as i64;
                f64::from_bits(x.wrapping_add(r.below(9) as i64 - 4) as u64)
            }
        }
    }
}

impl Sample for i32 {
    #[rustfmt::skip] // a table
    fn specials() -> Vec<i32> {
        let mut v = vec![0, 1, -1, 2, -2, 7, 8, 23, 31, 32, 33, 63, 64, -31, -32, -33];
        v.extend([255, -255, 256, i32::MAX, i32::MIN, i32::MAX - 1, i32::MIN + 1, 1 << 30]);
        // Float bit patterns: inf, sign-and-exponent, 2^-126, 1.0, 2^23.
        v.extend([0x7f80_0000, 0xff00_0000_u32 as i32, 0x0080_0000, 0x007f_ffff]);
        v.extend([0x3f80_0000, 0x4b00_0000, -16_777_216, 16_777_216, 16_777_217]);
        v.extend([0x5555_5555, 0xaaaa_aaaa_u32 as i32, 0x80, 0x8000, 0x0080_0080]);
        v
    }

    fn random(r: &mut Rng, sp: &[i32]) -> i32 {
        match r.below(4) {
            0 | 1 => r.next() as i32,
            2 => r.pick(sp),
            _ => r.below(200) as i32 - 100,
        }
    }
}

impl Sample for i64 {
    #[rustfmt::skip] // a table
    fn specials() -> Vec<i64> {
        let mut v = vec![0, 1, -1, 2, -2, i64::MAX, i64::MIN, i64::MAX - 1, i64::MIN + 1];
        v.extend([1 << 62, -(1 << 62), 1 << 32, (1 << 32) - 1, -(1 << 32), 1 << 52]);
        v.extend([0x7fff_ffff, -0x8000_0000, 0x5555_5555_5555_5555, 63, 64]);
        v.push(0xaaaa_aaaa_aaaa_aaaa_u64 as i64);
        v
    }

    fn random(r: &mut Rng, sp: &[i64]) -> i64 {
        match r.below(4) {
            0 | 1 => r.next() as i64,
            2 => r.pick(sp),
            _ => r.below(200) as i64 - 100,
        }
    }
}

/// `f(x)`, or `x` quieted (the quiet bit set, payload and sign kept) where it is a NaN, as
/// `vroundps` answers.
fn quiet32(x: f32, f: fn(f32) -> f32) -> f32 {
    if x.is_nan() {
        f32::from_bits(x.to_bits() | 0x0040_0000)
    } else {
        f(x)
    }
}

/// `quiet32` for `f64` (`vroundpd`).
fn quiet64(x: f64, f: fn(f64) -> f64) -> f64 {
    if x.is_nan() {
        f64::from_bits(x.to_bits() | 0x0008_0000_0000_0000)
    } else {
        f(x)
    }
}

/// The constants, constructors, conversions and lane-wise methods of `f32x8` of one
/// operand.
fn f32_unary(c: &mut Check, g: &[[[f32; 8]; 3]]) {
    check! { c, g, f32x8, Bits;
        "f32x8 constants" => |_, _, _| {
            [f32x8::ZERO, f32x8::ONE, f32x8::HALF, f32x8::MAX, f32x8::MIN, f32x8::default()]
        },
        "f32x8 limit constants" => |_, _, _| {
            let [p, e] = [f32x8::MIN_POSITIVE, f32x8::EPSILON];
            [p, e, f32x8::INFINITY, f32x8::NEG_INFINITY, f32x8::NAN]
        },
        "f32x8::from_array/to_array" => |x, _, _| x,
        "f32x8::from([f32; 8])" => |_, y, _| f32x8::from(y.to_array()),
        "[f32; 8]::from" => |x, _, _| <[f32; 8]>::from(x),
        "f32x8::as_array" => |x, _, _| *x.as_array(),
        "f32x8::as_mut_array" => |mut x, y, _| {
            x.as_mut_array()[3] = y.as_array()[5];
            x
        },
        "f32x8::splat" => |_, y, _| f32x8::splat(y.as_array()[2]),
        "f32x8::from(f32)" => |_, _, z| f32x8::from(z.as_array()[7]),
        "f32x8::neg" => |x, _, _| -x,
        "f32x8::not" => |x, _, _| !x,
        "f32x8::is_nan" => |x, _, _| x.is_nan(),
        "f32x8::is_finite" => |x, _, _| x.is_finite(),
        "f32x8::is_inf" => |x, _, _| x.is_inf(),
        "f32x8::abs" => |x, _, _| x.abs(),
        "f32x8::sqrt" => |x, _, _| x.sqrt(),
        "f32x8::round" => |x, _, _| x.round(),
        "f32x8::round_int" => |x, _, _| x.round_int(),
        "f32x8::fast_round_int" => |x, _, _| x.fast_round_int(),
        "f32x8::trunc_int" => |x, _, _| x.trunc_int(),
        "f32x8::fast_trunc_int" => |x, _, _| x.fast_trunc_int(),
        "f32x8::to_bitmask" => |x, _, _| x.to_bitmask(),
        "f32x8::any/all/none" => |x, _, _| [x.any(), x.all(), x.none()],
        "f32x8::any/all/none (mask)" => |x, y, _| {
            let m = x.simd_lt(y);
            [m.any(), m.all(), m.none()]
        },
        "cast f32x8 -> i32x8" => |x, _, _| cast::<f32x8, i32x8>(x),
        "cast f32x8 <-> [u32; 8]" => |x, _, _| cast::<[u32; 8], f32x8>(cast::<_, [u32; 8]>(x)),
        "f32x8::fmt (Debug)" => |x, _, _| format!("{x:?} {x:.3?}"),
    }
}

/// `floor`, `ceil`, `trunc`, `round_ties_even` of `f32x8`, against `std` (the module doc
/// says why).
fn f32_rounding(c: &mut Check, g: &[[[f32; 8]; 3]]) {
    check_scalar! { c, g, f32x8, 8, Bits;
        "f32x8::floor" => |x, _, _| x.floor(), |a, _, _| quiet32(a, f32::floor),
        "f32x8::ceil" => |x, _, _| x.ceil(), |a, _, _| quiet32(a, f32::ceil),
        "f32x8::trunc" => |x, _, _| x.trunc(), |a, _, _| quiet32(a, f32::trunc),
        "f32x8::round_ties_even" => |x, _, _| x.round_ties_even(),
            |a, _, _| quiet32(a, f32::round_ties_even),
    }
}

/// The operators and methods of `f32x8` of two and three operands.
fn f32_binary(c: &mut Check, g: &[[[f32; 8]; 3]]) {
    // Arithmetic: a NaN lane only as a NaN (see the module doc).
    check! { c, g, f32x8, Any;
        "f32x8::add" => |x, y, _| x + y,
        "f32x8::sub" => |x, y, _| x - y,
        "f32x8::mul" => |x, y, _| x * y,
        "f32x8::div" => |x, y, _| x / y,
        "f32x8 op f32" => |x, y, _| {
            let s = y.as_array()[0];
            [x + s, s + x, x - s, s - x, x * s, s * x, x / s, s / x]
        },
        "f32x8 op-assign" => |mut x, y, z| {
            let s = z.as_array()[2];
            x += y; x -= z; x *= y; x /= z; x += s; x -= s; x *= s; x /= s;
            x &= y; x |= z; x ^= y; x &= s; x |= s; x ^= s;
            x
        },
    }
    check! { c, g, f32x8, Bits;
        "f32x8::bitand" => |x, y, _| x & y,
        "f32x8::bitor" => |x, y, _| x | y,
        "f32x8::bitxor" => |x, y, _| x ^ y,
        "f32x8 bit op f32" => |x, y, _| {
            let s = y.as_array()[1];
            [x & s, s & x, x | s, s | x, x ^ s, s ^ x]
        },
        "f32x8::simd_eq" => |x, y, _| x.simd_eq(y),
        "f32x8::simd_ne" => |x, y, _| x.simd_ne(y),
        "f32x8::simd_lt" => |x, y, _| x.simd_lt(y),
        "f32x8::simd_le" => |x, y, _| x.simd_le(y),
        "f32x8::simd_gt" => |x, y, _| x.simd_gt(y),
        "f32x8::simd_ge" => |x, y, _| x.simd_ge(y),
        "f32x8::max" => |x, y, _| x.max(y),
        "f32x8::min" => |x, y, _| x.min(y),
        "f32x8::fast_max" => |x, y, _| x.fast_max(y),
        "f32x8::fast_min" => |x, y, _| x.fast_min(y),
        "f32x8::eq" => |x, y, _| {
            let w = x;
            [x == y, x == w, x != y]
        },
        "f32x8::bitselect" => |x, y, z| x.bitselect(y, z),
        "f32x8::bitselect (mask)" => |x, y, z| x.simd_lt(y).bitselect(y, z),
        "f32x8::select (mask)" => |x, y, z| x.simd_lt(y).select(y, z),
        "f32x8::blend (mask)" => |x, y, z| x.is_nan().blend(y, z),
    }
    // Fused, against `std` (the module doc says why).
    check_scalar! { c, g, f32x8, 8, Any;
        "f32x8::mul_add" => |x, y, z| x.mul_add(y, z), |a, b, d| a.mul_add(b, d),
        "f32x8::mul_sub" => |x, y, z| x.mul_sub(y, z), |a, b, d| a.mul_add(b, -d),
        "f32x8::mul_neg_add" => |x, y, z| x.mul_neg_add(y, z), |a, b, d| (-a).mul_add(b, d),
    }
}

#[test]
fn f32x8_as_wide() {
    if !avx2_here("f32x8_as_wide") {
        return;
    }
    let (mut c, g) = (Check::default(), groups::<f32, 8>());
    f32_unary(&mut c, &g);
    f32_rounding(&mut c, &g);
    f32_binary(&mut c, &g);
    c.done("f32x8_as_wide");
}

/// The constants, constructors and lane-wise methods of `i32x8` of one operand, and the
/// conversions to `f32x8`.
fn i32_unary(c: &mut Check, g: &[[[i32; 8]; 3]]) {
    check! { c, g, i32x8, Bits;
        "i32x8 constants" => |_, _, _| {
            [i32x8::ZERO, i32x8::ONE, i32x8::MAX, i32x8::MIN, i32x8::default()]
        },
        "i32x8::from_array/to_array" => |x, _, _| x,
        "i32x8::from([i32; 8])" => |_, y, _| i32x8::from(y.to_array()),
        "[i32; 8]::from" => |x, _, _| <[i32; 8]>::from(x),
        "i32x8::as_array" => |x, _, _| *x.as_array(),
        "i32x8::as_mut_array" => |mut x, y, _| {
            x.as_mut_array()[6] = y.as_array()[1];
            x
        },
        "i32x8::splat" => |_, y, _| i32x8::splat(y.as_array()[2]),
        "i32x8::from(i32)" => |_, _, z| i32x8::from(z.as_array()[7]),
        "i32x8::neg" => |x, _, _| -x,
        "i32x8::not" => |x, _, _| !x,
        "i32x8::abs" => |x, _, _| x.abs(),
        "i32x8::to_bitmask" => |x, _, _| x.to_bitmask(),
        "i32x8::any/all/none" => |x, _, _| [x.any(), x.all(), x.none()],
        "i32x8::any/all/none (mask)" => |x, y, _| {
            let m = x.simd_lt(y);
            [m.any(), m.all(), m.none()]
        },
        "i32x8::round_float" => |x, _, _| x.round_float(),
        "f32x8::from_i32x8" => |x, _, _| f32x8::from_i32x8(x),
        "cast i32x8 -> f32x8" => |x, _, _| cast::<i32x8, f32x8>(x),
        "i32x8::fmt (Debug)" => |x, _, _| format!("{x:?} {x:#x?}"),
    }
}

/// The operators and methods of `i32x8` of two and three operands.
fn i32_binary(c: &mut Check, g: &[[[i32; 8]; 3]]) {
    check! { c, g, i32x8, Bits;
        "i32x8::add" => |x, y, _| x + y,
        "i32x8::sub" => |x, y, _| x - y,
        "i32x8::mul" => |x, y, _| x * y,
        "i32x8::bitand" => |x, y, _| x & y,
        "i32x8::bitor" => |x, y, _| x | y,
        "i32x8::bitxor" => |x, y, _| x ^ y,
        "i32x8 op i32" => |x, y, _| {
            let s = y.as_array()[0];
            [x + s, s + x, x - s, s - x, x * s, s * x, x & s, s & x, x | s, s | x, x ^ s, s ^ x]
        },
        "i32x8 op-assign" => |mut x, y, z| {
            let s = z.as_array()[2];
            x += y; x -= z; x *= y; x &= z; x |= y; x ^= z;
            x += s; x -= s; x *= s; x &= s; x |= s; x ^= s;
            x
        },
        "i32x8::simd_eq" => |x, y, _| x.simd_eq(y),
        "i32x8::simd_ne" => |x, y, _| x.simd_ne(y),
        "i32x8::simd_lt" => |x, y, _| x.simd_lt(y),
        "i32x8::simd_le" => |x, y, _| x.simd_le(y),
        "i32x8::simd_gt" => |x, y, _| x.simd_gt(y),
        "i32x8::simd_ge" => |x, y, _| x.simd_ge(y),
        "i32x8::max" => |x, y, _| x.max(y),
        "i32x8::min" => |x, y, _| x.min(y),
        "i32x8 << i32x8" => |x, y, _| x << y,
        "i32x8 >> i32x8" => |x, y, _| x >> y,
        "i32x8::eq" => |x, y, _| {
            let w = x;
            [x == y, x == w, x != y]
        },
        "i32x8::bitselect" => |x, y, z| x.bitselect(y, z),
        "i32x8::select (mask)" => |x, y, z| x.simd_lt(y).select(y, z),
        "i32x8::blend (mask)" => |x, y, z| x.simd_eq(z).blend(y, z),
    }
}

/// `<<` and `>>` of `i32x8` by a scalar of every integer type, by -3 to 70 and a few far
/// counts (`wide` takes the count as `u32` modulo 32).
fn i32_shifts(c: &mut Check, g: &[[[i32; 8]; 3]]) {
    let far = [
        i32::MIN as i64,
        i32::MAX as i64,
        u32::MAX as i64,
        1 << 33,
        255,
        256,
        257,
    ];
    for s in (-3..=70).chain(far) {
        check! { c, g, i32x8, Bits;
            "i32x8 << and >> i32/u32" => |x, _, _| {
                [x << s as i32, x >> s as i32, x << s as u32, x >> s as u32]
            },
            "i32x8 << and >> i64/u64" => |x, _, _| [x << s, x >> s, x << s as u64, x >> s as u64],
            "i32x8 << i8/u8/i16/u16/isize/usize" => |x, _, _| {
                let [a, b, c] = [x << s as i8, x << s as u8, x << s as i16];
                [a, b, c, x << s as u16, x << s as isize, x << s as usize]
            },
            "i32x8 >> i8/u8/i16/u16/isize/usize" => |x, _, _| {
                let [a, b, c] = [x >> s as i8, x >> s as u8, x >> s as i16];
                [a, b, c, x >> s as u16, x >> s as isize, x >> s as usize]
            },
            "i32x8 <<= and >>=" => |mut x, _, _| {
                x <<= s as i32; x >>= s as u32; x <<= s as usize; x >>= s as u8;
                x
            },
        }
    }
}

#[test]
fn i32x8_as_wide() {
    if !avx2_here("i32x8_as_wide") {
        return;
    }
    let (mut c, g) = (Check::default(), groups::<i32, 8>());
    i32_unary(&mut c, &g);
    i32_binary(&mut c, &g);
    i32_shifts(&mut c, &g[..g.len().min(400)]);
    c.done("i32x8_as_wide");
}

/// The constants, constructors and lane-wise methods of `f64x4` of one operand.
fn f64_unary(c: &mut Check, g: &[[[f64; 4]; 3]]) {
    check! { c, g, f64x4, Bits;
        "f64x4 constants" => |_, _, _| [f64x4::ZERO, f64x4::ONE, f64x4::HALF, f64x4::default()],
        "f64x4::from_array/to_array" => |x, _, _| x,
        "f64x4::from([f64; 4])" => |_, y, _| f64x4::from(y.to_array()),
        "[f64; 4]::from" => |x, _, _| <[f64; 4]>::from(x),
        "f64x4::as_array" => |x, _, _| *x.as_array(),
        "f64x4::as_mut_array" => |mut x, y, _| {
            x.as_mut_array()[1] = y.as_array()[2];
            x
        },
        "f64x4::splat" => |_, y, _| f64x4::splat(y.as_array()[2]),
        "f64x4::from(f64)" => |_, _, z| f64x4::from(z.as_array()[3]),
        "f64x4::neg" => |x, _, _| -x,
        "f64x4::not" => |x, _, _| !x,
        "f64x4::is_nan" => |x, _, _| x.is_nan(),
        "f64x4::is_finite" => |x, _, _| x.is_finite(),
        "f64x4::abs" => |x, _, _| x.abs(),
        "f64x4::sqrt" => |x, _, _| x.sqrt(),
        "f64x4::to_bitmask" => |x, _, _| x.to_bitmask(),
        "f64x4::any/all/none" => |x, _, _| [x.any(), x.all(), x.none()],
        "f64x4::any/all/none (mask)" => |x, y, _| {
            let m = x.simd_lt(y);
            [m.any(), m.all(), m.none()]
        },
        "cast f64x4 -> i64x4" => |x, _, _| cast::<f64x4, i64x4>(x),
        "cast f64x4 -> [i64; 4]" => |x, _, _| cast::<f64x4, [i64; 4]>(x),
        "f64x4::fmt (Debug)" => |x, _, _| format!("{x:?} {x:.5?}"),
    }
    // Against `std`, as for `f32x8`.
    check_scalar! { c, g, f64x4, 4, Bits;
        "f64x4::floor" => |x, _, _| x.floor(), |a, _, _| quiet64(a, f64::floor),
        "f64x4::ceil" => |x, _, _| x.ceil(), |a, _, _| quiet64(a, f64::ceil),
        "f64x4::trunc" => |x, _, _| x.trunc(), |a, _, _| quiet64(a, f64::trunc),
        "f64x4::round_ties_even" => |x, _, _| x.round_ties_even(),
            |a, _, _| quiet64(a, f64::round_ties_even),
    }
}

/// The operators and methods of `f64x4` of two and three operands.
fn f64_binary(c: &mut Check, g: &[[[f64; 4]; 3]]) {
    // Arithmetic: a NaN lane only as a NaN (see the module doc).
    check! { c, g, f64x4, Any;
        "f64x4::add" => |x, y, _| x + y,
        "f64x4::sub" => |x, y, _| x - y,
        "f64x4::mul" => |x, y, _| x * y,
        "f64x4::div" => |x, y, _| x / y,
        "f64x4 op f64" => |x, y, _| {
            let s = y.as_array()[0];
            [x + s, s + x, x - s, s - x, x * s, s * x, x / s, s / x]
        },
        "f64x4 op-assign" => |mut x, y, z| {
            let s = z.as_array()[2];
            x += y; x -= z; x *= y; x /= z; x += s; x -= s; x *= s; x /= s;
            x &= y; x |= z; x ^= y; x &= s; x |= s; x ^= s;
            x
        },
    }
    check! { c, g, f64x4, Bits;
        "f64x4::bitand" => |x, y, _| x & y,
        "f64x4::bitor" => |x, y, _| x | y,
        "f64x4::bitxor" => |x, y, _| x ^ y,
        "f64x4 bit op f64" => |x, y, _| {
            let s = y.as_array()[1];
            [x & s, s & x, x | s, s | x, x ^ s, s ^ x]
        },
        "f64x4::simd_eq" => |x, y, _| x.simd_eq(y),
        "f64x4::simd_ne" => |x, y, _| x.simd_ne(y),
        "f64x4::simd_lt" => |x, y, _| x.simd_lt(y),
        "f64x4::simd_le" => |x, y, _| x.simd_le(y),
        "f64x4::simd_gt" => |x, y, _| x.simd_gt(y),
        "f64x4::simd_ge" => |x, y, _| x.simd_ge(y),
        "f64x4::max" => |x, y, _| x.max(y),
        "f64x4::min" => |x, y, _| x.min(y),
        "f64x4::fast_max" => |x, y, _| x.fast_max(y),
        "f64x4::fast_min" => |x, y, _| x.fast_min(y),
        "f64x4::eq" => |x, y, _| {
            let w = x;
            [x == y, x == w, x != y]
        },
        "f64x4::bitselect" => |x, y, z| x.bitselect(y, z),
        "f64x4::bitselect (mask)" => |x, y, z| x.simd_lt(y).bitselect(y, z),
        "f64x4::select (mask)" => |x, y, z| x.simd_lt(y).select(y, z),
    }
    check_scalar! { c, g, f64x4, 4, Any;
        "f64x4::mul_add" => |x, y, z| x.mul_add(y, z), |a, b, d| a.mul_add(b, d),
    }
}

#[test]
fn f64x4_as_wide() {
    if !avx2_here("f64x4_as_wide") {
        return;
    }
    let (mut c, g) = (Check::default(), groups::<f64, 4>());
    f64_unary(&mut c, &g);
    f64_binary(&mut c, &g);
    c.done("f64x4_as_wide");
}

/// The constants, constructors, methods and operators of `i64x4`.
fn i64_ops(c: &mut Check, g: &[[[i64; 4]; 3]]) {
    check! { c, g, i64x4, Bits;
        "i64x4 constants" => |_, _, _| {
            [i64x4::ZERO, i64x4::ONE, i64x4::MAX, i64x4::MIN, i64x4::default()]
        },
        "i64x4::from_array/to_array" => |x, _, _| x,
        "i64x4::from([i64; 4])" => |_, y, _| i64x4::from(y.to_array()),
        "[i64; 4]::from" => |x, _, _| <[i64; 4]>::from(x),
        "i64x4::as_array" => |x, _, _| *x.as_array(),
        "i64x4::splat/from(i64)" => |_, y, z| {
            [i64x4::splat(y.as_array()[2]), i64x4::from(z.as_array()[3])]
        },
        "i64x4::neg" => |x, _, _| -x,
        "i64x4::not" => |x, _, _| !x,
        "i64x4::to_bitmask" => |x, _, _| x.to_bitmask(),
        "i64x4::any/all/none" => |x, _, _| [x.any(), x.all(), x.none()],
        "cast i64x4 -> f64x4" => |x, _, _| cast::<i64x4, f64x4>(x),
        "i64x4::fmt (Debug)" => |x, _, _| format!("{x:?}"),
        "i64x4::add" => |x, y, _| x + y,
        "i64x4::sub" => |x, y, _| x - y,
        "i64x4::bitand/bitor/bitxor" => |x, y, _| [x & y, x | y, x ^ y],
        "i64x4 op i64" => |x, y, _| {
            let s = y.as_array()[0];
            [x + s, s + x, x - s, s - x, x & s, s & x, x | s, s | x, x ^ s, s ^ x]
        },
        "i64x4 op-assign" => |mut x, y, z| {
            let s = z.as_array()[2];
            x += y; x -= z; x &= y; x |= z; x ^= y;
            x += s; x -= s; x &= s; x |= s; x ^= s;
            x
        },
        "i64x4::simd_eq" => |x, y, _| x.simd_eq(y),
        "i64x4::simd_ne" => |x, y, _| x.simd_ne(y),
        "i64x4::simd_lt" => |x, y, _| x.simd_lt(y),
        "i64x4::simd_le" => |x, y, _| x.simd_le(y),
        "i64x4::simd_gt" => |x, y, _| x.simd_gt(y),
        "i64x4::simd_ge" => |x, y, _| x.simd_ge(y),
        "i64x4::eq" => |x, y, _| {
            let w = x;
            [x == y, x == w, x != y]
        },
        "i64x4::select (mask)" => |x, y, z| x.simd_lt(y).select(y, z),
    }
}

#[test]
fn i64x4_as_wide() {
    if !avx2_here("i64x4_as_wide") {
        return;
    }
    let (mut c, g) = (Check::default(), groups::<i64, 4>());
    i64_ops(&mut c, &g);
    c.done("i64x4_as_wide");
}
