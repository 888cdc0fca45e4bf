//! Images out: the linear-light [`Image`] both renderers produce, and its encodings
//! (PNG RGBA8 "direct" or "srgb", EXR linear f32), written atomically.

/// A linear-light RGBA image, row 0 at the top, f32 per channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// `width * height` pixels, row-major.
    pub pixels: Vec<[f32; 4]>,
}
