//! What the driver hands a frame's tile jobs: the shading inputs ([`ShadeParams`]) and
//! what every row-of-tiles job shares ([`TileJob`]). Lane-free, so the tile stages of every
//! SIMD level take the same values.

use std::sync::atomic::AtomicU64;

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
}
