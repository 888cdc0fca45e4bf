//! What the driver hands a frame's stages: the vertex stage's, setup's and the binner's
//! inputs ([`VertexParams`], [`SetupParams`], [`BinParams`]), the shading inputs
//! ([`ShadeParams`]) and what every row-of-tiles job shares ([`TileJob`]). Lane-free, so
//! the stages of every SIMD level take the same values.

use std::sync::atomic::AtomicU64;

use glam::DMat4;

use super::data::{SampleOffsets, SetupChunk};
use super::kernel::{LightKernel, MaterialF32};
use super::shadow::Shadows;
use crate::region::Region;
use crate::scene::Shading;

/// Frame-wide inputs of the tile shader.
pub struct ShadeParams<'a> {
    pub chunks: &'a [SetupChunk],
    pub interp: Shading,
    pub kernel: &'a LightKernel,
    pub materials: &'a [MaterialF32],
    pub clamp: bool,
    pub shadows: Option<&'a Shadows>,
    /// q = 1 everywhere (orthographic or `perspective_correct = false`): no divide.
    pub linear: bool,
    /// The frame's sample offsets.
    pub offsets: SampleOffsets,
}

/// What every row-of-tiles job shares.
pub struct TileJob<'a> {
    pub width: usize,
    /// Pixels from one image row to the next in the target.
    pub px_stride: usize,
    pub height: usize,
    /// The part of the frame drawn; the row jobs' slices are of its image.
    pub region: Region,
    pub tiles_x: usize,
    pub samples: usize,
    pub offsets: &'a [(i32, i32)],
    pub shade: &'a ShadeParams<'a>,
    /// The plan's lighting kernel.
    pub features: u32,
    pub resolve_ns: &'a AtomicU64,
    /// The coarse depth test ([`super::Culling::coarse_depth`]) and the tiles' occluder
    /// candidates (empty without it).
    pub coarse: bool,
    pub occ_first: &'a [u32],
    pub occ_list: &'a [u32],
    pub coarse_last: &'a [u32],
    /// Debug coverage counts in place of pixels: every tile's binned triangles are
    /// counted per sample into the coverage rows (no depth test), nothing is shaded.
    pub counts: bool,
}

/// What the vertex stage needs to know about the frame.
pub struct VertexParams<'a> {
    pub view_projection: DMat4,
    pub view: DMat4,
    pub width: u32,
    pub height: u32,
    pub orthographic: bool,
    /// Light per vertex (Gouraud).
    pub light: Option<&'a LightKernel>,
    pub two_sided: bool,
    pub clamp: bool,
    pub materials: &'a [MaterialF32],
    pub shadows: Option<&'a Shadows>,
    /// The lighting kernel's feature set ([`super::kernel::features`]).
    pub features: u32,
}

/// Frame-wide setup parameters.
#[derive(Clone, Copy, Debug)]
pub struct SetupParams {
    pub width: i32,
    pub height: i32,
    pub cull_back: bool,
    pub cull_front: bool,
    pub two_sided: bool,
    pub interp: Shading,
    /// Extra pixels of bounding box for multisample offsets.
    pub msaa: bool,
    /// Perspective-correct interpolation: q = 1/w, which is a vertex's depth key
    /// (never with an orthographic camera); otherwise q = 1.
    pub perspective_correct: bool,
}

/// Frame-wide inputs of the binning stage.
pub struct BinParams<'a> {
    pub setup: SetupParams,
    /// The tile grid: tiles of 2^tile_shift pixels, tiles_x a row, `tiles` in all.
    pub tile_shift: u32,
    pub tiles_x: i32,
    pub tiles: usize,
    pub orthographic: bool,
    pub width: u32,
    pub height: u32,
    /// Flat shading: lights the per-triangle colour after setup.
    pub flat: Option<(&'a LightKernel, bool)>,
    pub materials: &'a [MaterialF32],
    pub shadows: Option<&'a Shadows>,
    /// The lighting kernel's feature set ([`super::kernel::features`]).
    pub features: u32,
}
