//! The lanes of the build's own SIMD level: `wide`'s 8-lane types, as wide as the build's
//! target features make them (two SSE2 halves in a baseline x86-64 build, one AVX2
//! register under `-C target-cpu=x86-64-v3`). `super::simd` builds on these; the
//! stages compiled again for a level the build lacks take their lanes from that level's
//! own file instead (`avx2/lanes.rs`).

pub use wide::bytemuck::cast;
pub use wide::{f32x8, f64x4, i32x8, i64x4};

/// Whether `mul_add` fuses at this level (then the exact 8-bit encoding takes its fused
/// form; both forms give the same bytes).
pub const FMA: bool = cfg!(target_feature = "fma");

/// Runs `f` at this level: here, as it is (the build's features are this level's).
#[inline(always)]
pub fn at_level<R>(f: impl FnOnce() -> R) -> R {
    f()
}
