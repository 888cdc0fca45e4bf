//! What a frame's stages share: the [`FrameContext`] (the frame's size, samples and tile
//! grid, camera, switches and lighting), built once per frame by [`FrameContext::new`],
//! from which the vertex stage, setup, the binner and shading each read what they need;
//! and the [`TileJob`], what every row-of-tiles job shares besides it (the setups and
//! their bins, the region, the occluder lists). Lane-free, so the stages of every SIMD
//! level take the same values.

use std::sync::atomic::AtomicU64;

use glam::DMat4;

use super::data::{Geometry, SampleOffsets, SetupChunk, TILE, VertexOut};
use super::kernel::{LightKernel, MaterialF32};
use super::shadow::Shadows;
use crate::region::Region;
use crate::scene::{Camera, Cull, Scene, Shading};

/// One frame's inputs to its stages, the same for every chunk, tile and pixel.
#[derive(Clone, Copy)]
pub struct FrameContext<'a> {
    /// The frame's size in pixels.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel, and their offsets.
    pub samples: usize,
    pub offsets: SampleOffsets,
    /// The tile grid: [`TILE`]-pixel tiles, `tiles_x` a row, `tiles_y` rows.
    pub tiles_x: usize,
    pub tiles_y: usize,
    /// The linear colour of a pixel no triangle covers.
    pub background: [f32; 3],
    /// The camera: world to clip space for this frame's size, and world to eye space.
    pub view_projection: DMat4,
    pub view: DMat4,
    /// An orthographic camera: the depth key is the eye-space z, not 1/w.
    pub orthographic: bool,
    /// Where the lighting is evaluated (per triangle, vertex or pixel).
    pub shading: Shading,
    /// The `[render]` switches: back faces lit with their own material and -N, colours
    /// clamped to [0, 1], the faces dropped.
    pub two_sided: bool,
    pub clamp: bool,
    pub cull: Cull,
    /// q = 1 everywhere (orthographic, or `perspective_correct = false`: the plan's): setup
    /// makes no 1/w planes and shading does not divide.
    pub linear: bool,
    /// The lights and materials in f32, the lighting kernel's feature set
    /// ([`super::kernel::features`]) and the shadow rays.
    pub kernel: &'a LightKernel,
    pub materials: &'a [MaterialF32],
    pub features: u32,
    pub shadows: Option<&'a Shadows>,
}

impl<'a> FrameContext<'a> {
    /// The context of a frame of `scene` (its output and switches) seen by `camera`, lit
    /// by `kernel` with `materials` and `shadows`; `features` and `linear` are the plan's.
    pub fn new(
        scene: &Scene,
        camera: &Camera,
        kernel: &'a LightKernel,
        materials: &'a [MaterialF32],
        shadows: Option<&'a Shadows>,
        features: u32,
        linear: bool,
    ) -> FrameContext<'a> {
        let (o, r) = (&scene.output, &scene.render);
        let (w, h) = (o.width, o.height);
        FrameContext {
            width: w,
            height: h,
            samples: o.samples as usize,
            offsets: SampleOffsets::new(o.samples),
            tiles_x: (w as usize).div_ceil(TILE),
            tiles_y: (h as usize).div_ceil(TILE),
            background: [
                o.background.x as f32,
                o.background.y as f32,
                o.background.z as f32,
            ],
            view_projection: camera.view_projection(w, h),
            view: camera.view(),
            orthographic: camera.is_orthographic(),
            shading: r.shading,
            two_sided: r.two_sided,
            clamp: r.clamp,
            cull: r.cull,
            linear,
            kernel,
            materials,
            features,
            shadows,
        }
    }

    /// Several samples per pixel: a triangle's pixel box grows by the samples' reach.
    #[inline(always)]
    pub fn msaa(&self) -> bool {
        self.samples > 1
    }

    /// The tiles of the frame.
    #[inline(always)]
    pub fn tiles(&self) -> usize {
        self.tiles_x * self.tiles_y
    }
}

/// What every row-of-tiles job shares besides the [`FrameContext`].
pub struct TileJob<'a> {
    pub ctx: &'a FrameContext<'a>,
    /// The frame's setups and their bins.
    pub chunks: &'a [SetupChunk],
    /// The part of the frame drawn; the row jobs' slices are of its image.
    pub region: Region,
    /// Pixels from one image row to the next in the target.
    pub px_stride: usize,
    /// The coarse depth test ([`super::Culling::coarse_depth`]) and the tiles' occluder
    /// candidates (empty without it).
    pub coarse: bool,
    pub occ_first: &'a [u32],
    pub occ_list: &'a [u32],
    pub coarse_last: &'a [u32],
    /// The time spent filling empty tiles, summed over the row jobs.
    pub resolve_ns: &'a AtomicU64,
    /// Debug coverage counts in place of pixels: every tile's binned triangles are
    /// counted per sample into the coverage rows (no depth test), nothing is shaded.
    pub counts: bool,
    /// Where the frame writes AOVs: what they are computed from (`None`: no AOV asked).
    pub aov: Option<AovSource<'a>>,
}

/// What a tile's AOVs are computed from besides its visibility buffer and setups: the
/// scene's geometry (triangles, meshes, f32 positions and normals) and the frame's
/// transformed vertices (clip coordinates, depth keys).
#[derive(Clone, Copy)]
pub struct AovSource<'a> {
    pub geometry: &'a Geometry,
    pub verts: &'a [VertexOut],
}
