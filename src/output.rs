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

/// A rendered frame: the image and, for tests and debugging, which triangle owns each sample.
#[derive(Clone, Debug)]
pub struct Frame {
    pub image: Image,
    /// Samples per pixel (1, 4, 8 or 16).
    pub samples: u32,
    /// Per sample, pixel-major (`(y * width + x) * samples + s`): the global submission index
    /// of the triangle that owns it (meshes in order, each mesh's triangles in order), or
    /// [`NO_TRIANGLE`].
    pub coverage: Vec<u32>,
}

/// Coverage value of a sample that no triangle covers.
pub const NO_TRIANGLE: u32 = u32::MAX;
