//! The one place that names `wide`: 8-lane types and the few vector helpers the fast
//! stages share (3-vectors as structures of arrays, masks, a pow for lighting).

pub use wide::{f32x8, f64x4, i32x8};

/// Lanes per batch everywhere in the fast path.
pub const LANES: usize = 8;

/// A 3-vector per lane: x[], y[], z[] (structure of arrays).
#[derive(Clone, Copy, Debug)]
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
    pub fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    pub fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    pub fn scale(self, k: f32x8) -> V3 {
        V3 {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
    #[inline(always)]
    pub fn mul(self, o: V3) -> V3 {
        V3 {
            x: self.x * o.x,
            y: self.y * o.y,
            z: self.z * o.z,
        }
    }
    #[inline(always)]
    pub fn neg(self) -> V3 {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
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
    #[inline(always)]
    pub fn max(self, k: f32x8) -> V3 {
        V3 {
            x: self.x.max(k),
            y: self.y.max(k),
            z: self.z.max(k),
        }
    }
    #[inline(always)]
    pub fn min(self, k: f32x8) -> V3 {
        V3 {
            x: self.x.min(k),
            y: self.y.min(k),
            z: self.z.min(k),
        }
    }
    /// Length per lane.
    #[inline(always)]
    pub fn length(self) -> f32x8 {
        self.dot(self).sqrt()
    }
}

/// Lanes where `m` is set, as a bit mask (lane i is bit i).
#[inline(always)]
pub fn bits(m: f32x8) -> u32 {
    m.to_bitmask()
}

/// An i32 lane mask as an f32 lane mask (same bits).
#[inline(always)]
pub fn imask(m: i32x8) -> f32x8 {
    wide::bytemuck::cast(m)
}

/// `x^n` for x >= 0, n >= 0 per lane, with 0^0 = 1 and 0^n = 0 for n > 0; relative error
/// about 1e-6 (wide's powf), enough for 8-bit and for HDR output.
#[inline(always)]
pub fn pow(x: f32x8, n: f32x8) -> f32x8 {
    x.powf_simd(n)
}
