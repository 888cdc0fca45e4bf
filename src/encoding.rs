//! The format's 8-bit encoding, exact for every f32: round(clamp(c, 0, 1) * 255), after
//! the sRGB curve for "srgb". Shared by both renderers' 8-bit output (the fast renderer's
//! framebuffer encodes 8 lanes at once with these tables, `Image::to_rgba8` one value at a
//! time); the exhaustive tests are in the fast renderer's framebuffer, beside its lanes.

use crate::scene::Encoding;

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
/// format's rule evaluated in f64 ([`crate::output::srgb_encode`], then round(c * 255)); a test
/// recomputes every entry by bisection. `SRGB_T[256]` is a sentinel.
pub(crate) const SRGB_T: [f32; 257] = {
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
pub(crate) const SRGB_BUCKET: [u8; 13 * 256] = {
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
