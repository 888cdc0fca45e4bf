//! Framebuffer: the final image the tiles resolve into (linear f32 RGBA, or RGBA8 encoded
//! as the scene asks), split by rows of tiles so that each thread writes its own disjoint
//! region without locks, and the per-tile scratch (visibility, requests, colour) reused
//! from frame to frame.

use crate::raster::{TILE, TileRect, Visibility};
use crate::scene::Encoding;
use crate::shade::Request;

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
    /// Accumulated colour (rgb) and covered fraction (a) per tile pixel.
    pub color: Vec<[f32; 4]>,
}

impl TileScratch {
    pub fn clear_color(&mut self) {
        self.color.clear();
        self.color.resize(TILE * TILE, [0.0; 4]);
    }
}

/// The 8-bit encoding of the format: byte = round(clamp(c, 0, 1) * 255), after the sRGB
/// curve for "srgb".
#[inline]
pub fn encode8(c: f32, encoding: Encoding) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    let c = match encoding {
        Encoding::Direct => c,
        Encoding::Srgb => {
            if c <= 0.003_130_8 {
                12.92 * c
            } else {
                1.055 * c.powf(1.0 / 2.4) - 0.055
            }
        }
    };
    (c * 255.0).round() as u8
}

/// Writes a shaded tile into its rows: colour + (1 - covered) * background.
pub fn resolve_linear(
    tile: &TileRect,
    color: &[[f32; 4]],
    background: [f32; 3],
    rows: &mut [[f32; 4]],
    width: usize,
) {
    for y in 0..tile.h as usize {
        let row = &mut rows[y * width + tile.x as usize..][..tile.w as usize];
        for (x, px) in row.iter_mut().enumerate() {
            let c = color[y * TILE + x];
            let k = 1.0 - c[3];
            *px = [
                c[0] + k * background[0],
                c[1] + k * background[1],
                c[2] + k * background[2],
                1.0,
            ];
        }
    }
}

/// As [`resolve_linear`], encoding to RGBA8.
pub fn resolve_rgba8(
    tile: &TileRect,
    color: &[[f32; 4]],
    background: [f32; 3],
    encoding: Encoding,
    rows: &mut [[u8; 4]],
    width: usize,
) {
    for y in 0..tile.h as usize {
        let row = &mut rows[y * width + tile.x as usize..][..tile.w as usize];
        for (x, px) in row.iter_mut().enumerate() {
            let c = color[y * TILE + x];
            let k = 1.0 - c[3];
            *px = [
                encode8(c[0] + k * background[0], encoding),
                encode8(c[1] + k * background[1], encoding),
                encode8(c[2] + k * background[2], encoding),
                255,
            ];
        }
    }
}
