//! Where a frame goes: [`Dest`], what a caller hands [`Renderer::render`](crate::Renderer::render)
//! (the pixels, the part of the frame, the coverage), and its check against a prepared
//! scene's frame, which gives the driver its [`Target`].
//!
//! Takes a caller's buffer or owned image; gives the pixel rows the driver writes (their
//! kind, encoding, byte order and stride), the region and the coverage rows, or an
//! [`Error::Buffer`] naming what does not fit.

use super::data::AovRows;
use crate::memory::{self, Zeroable};
use crate::output::{Image, Rgba8Image};
use crate::region::Region;
use crate::scene::{Encoding, Scene};
use crate::{Error, Result};

/// Where [`Renderer::render`](crate::Renderer::render) puts a frame of a prepared scene:
/// the pixels (a caller's 8-bit RGBA or BGRA bytes with a stride and an encoding, a
/// caller's linear f32 buffer, or an owned image the render sizes), the part of the frame
/// drawn ([`Dest::region`], the whole frame by default) and, if asked, the source triangle
/// of every sample ([`Dest::coverage`]) and per-pixel AOVs ([`Dest::depth`],
/// [`Dest::normals`], [`Dest::mesh_ids`], [`Dest::triangle_ids`]).
///
/// ```
/// # fn main() -> machband::Result<()> {
/// use machband::{Dest, PixelLayout, Prepared, Region, Renderer, Rgba8Image, Scene};
/// let mut scene = Scene::default_scene()?;
/// (scene.output.width, scene.output.height) = (64, 48);
/// let prepared = Prepared::new(scene)?;
/// let mut renderer = Renderer::new(1)?;
/// // An owned image, sized to the frame (allocated again only when the size changes).
/// let mut image = Rgba8Image::default();
/// renderer.render(&prepared, Dest::image(&mut image))?;
/// // The top-left quarter into a caller's BGRA buffer, with its coverage.
/// let layout = PixelLayout::packed(32, 24, 4);
/// let mut bytes = vec![0u8; layout.stride * 24];
/// let mut ids = vec![0u32; 32 * 24 * prepared.scene().output.samples as usize];
/// let enc = prepared.scene().output.encoding;
/// let quarter = Region::new(0, 0, 32, 24, 64, 48)?;
/// renderer.render(&prepared, Dest::bgra8(&mut bytes, layout, enc).region(quarter).coverage(&mut ids))?;
/// # Ok(())
/// # }
/// ```
pub struct Dest<'a> {
    kind: Kind<'a>,
    region: Option<Region>,
    coverage: Option<&'a mut [u32]>,
    aovs: AovRows<'a>,
}

/// The pixels a [`Dest`] names.
enum Kind<'a> {
    Bytes {
        bytes: &'a mut [u8],
        layout: PixelLayout,
        encoding: Encoding,
        order: ByteOrder,
    },
    Floats {
        floats: &'a mut [f32],
        layout: PixelLayout,
    },
    Image(&'a mut Rgba8Image),
    LinearImage(&'a mut Image),
    Counts(&'a mut [u32]),
}

impl<'a> Dest<'a> {
    fn of(kind: Kind<'a>) -> Dest<'a> {
        Dest {
            kind,
            region: None,
            coverage: None,
            aovs: AovRows::default(),
        }
    }

    /// A caller's 8-bit pixels, bytes red, green, blue, alpha (PNG, most image
    /// libraries): `layout` rows, encoded by `encoding` (the scene's `output.encoding`, or
    /// another). Only the pixels are written, not the bytes between rows. A buffer too
    /// small for the layout, a stride below a row or not a multiple of 4, or a layout of
    /// another size than the region's is an [`Error::Buffer`].
    pub fn rgba8(bytes: &'a mut [u8], layout: PixelLayout, encoding: Encoding) -> Dest<'a> {
        Dest::of(Kind::Bytes {
            bytes,
            layout,
            encoding,
            order: ByteOrder::Rgba,
        })
    }

    /// As [`Dest::rgba8`], bytes blue, green, red, alpha: what `softbuffer`, `minifb` and
    /// most window surfaces take as a little-endian `0xAARRGGBB` u32.
    pub fn bgra8(bytes: &'a mut [u8], layout: PixelLayout, encoding: Encoding) -> Dest<'a> {
        Dest::of(Kind::Bytes {
            bytes,
            layout,
            encoding,
            order: ByteOrder::Bgra,
        })
    }

    /// A caller's linear RGBA f32 pixels (alpha 1), 16 bytes a pixel, `layout.stride`
    /// bytes (a multiple of 16) from row to row; errors as [`Dest::rgba8`].
    pub fn linear(floats: &'a mut [f32], layout: PixelLayout) -> Dest<'a> {
        Dest::of(Kind::Floats { floats, layout })
    }

    /// An owned RGBA8 image in the scene's encoding (what a PNG needs), made the region's
    /// size: its pixels are allocated again only when that size changes (checked against
    /// the memory available first). The bytes are those of the linear image encoded by
    /// the format's rule.
    pub fn image(image: &'a mut Rgba8Image) -> Dest<'a> {
        Dest::of(Kind::Image(image))
    }

    /// An owned linear image, sized as [`Dest::image`] sizes its image.
    pub fn linear_image(image: &'a mut Image) -> Dest<'a> {
        Dest::of(Kind::LinearImage(image))
    }

    /// Debug output in place of pixels: into `counts` (the region's pixels times the
    /// scene's samples, pixel-major), how many triangles cover each sample, after
    /// culling and before any depth test. A watertight mesh covers each sample of its
    /// interior exactly once. Takes no [`Dest::coverage`].
    pub fn coverage_counts(counts: &'a mut [u32]) -> Dest<'a> {
        Dest::of(Kind::Counts(counts))
    }

    /// Draws only `region` of the frame (by default the whole frame): the same bytes as
    /// those pixels of the whole frame, whatever the region's edges, so regions rendered
    /// apart put together give the frame. The geometry stages run for the whole frame;
    /// only the tiles that meet the region are drawn. The pixels and the coverage are the
    /// region's (its width and height, row-major).
    pub fn region(self, region: Region) -> Dest<'a> {
        Dest {
            region: Some(region),
            ..self
        }
    }

    /// Also writes into `ids` the source triangle of every sample (the region's pixels
    /// times the scene's samples, pixel-major: `(y * width + x) * samples + s`), as
    /// [`crate::Frame::coverage`]: the global submission index of the triangle that owns it,
    /// or [`crate::output::NO_TRIANGLE`]. Another length is an [`Error::Buffer`].
    pub fn coverage(self, ids: &'a mut [u32]) -> Dest<'a> {
        Dest {
            coverage: Some(ids),
            ..self
        }
    }

    /// Also writes into `depth` each pixel's eye-space depth (the region's pixels,
    /// row-major: `y * width + x`): the distance along the camera's view axis of the
    /// surface the pixel shows, positive in front (for a perspective camera, the clip w;
    /// what OpenGL's linearized depth gives), or `f32::INFINITY` where it shows the
    /// background.
    ///
    /// **Which surface** (every AOV, and the reference renderer's
    /// [`crate::reference::render_with_aovs`]): the source triangle that owns most of the
    /// pixel's samples, the uncovered samples counting as one more candidate (the
    /// background); ties go to the candidate of the lowest first sample. With one sample,
    /// the triangle at the pixel centre. Depth and normal are that triangle's at the pixel
    /// centre (extrapolated where the centre lies outside it, as the shading does), or at
    /// its first sample of the pixel where the centre's eye ray meets its plane behind the
    /// eye. AOVs change no colour byte and are the same bytes at every thread count and
    /// for regions. Another length is an [`Error::Buffer`], before anything is drawn.
    pub fn depth(mut self, depth: &'a mut [f32]) -> Dest<'a> {
        self.aovs.depth = Some(depth);
        self
    }

    /// Also writes into `normals` each pixel's world-space unit shading normal, three
    /// floats a pixel (`3 * (y * width + x)`): the vertex normals interpolated as the
    /// shading interpolates them (perspective-correct unless the scene turns it off),
    /// normalised (the face normal where they cancel); flat shading, the face normal; on a
    /// two-sided back face turned as the lighting turns it. Background: 0, 0, 0. Which
    /// surface, and the errors: as [`Dest::depth`].
    pub fn normals(mut self, normals: &'a mut [f32]) -> Dest<'a> {
        self.aovs.normals = Some(normals);
        self
    }

    /// Also writes into `ids` each pixel's mesh: its index in `scene.meshes` (a
    /// segmentation mask), `u32::MAX` for the background. Which surface, and the errors: as
    /// [`Dest::depth`].
    pub fn mesh_ids(mut self, ids: &'a mut [u32]) -> Dest<'a> {
        self.aovs.mesh_ids = Some(ids);
        self
    }

    /// Also writes into `ids` each pixel's triangle: its index within its mesh,
    /// `u32::MAX` for the background. Which surface, and the errors: as [`Dest::depth`].
    pub fn triangle_ids(mut self, ids: &'a mut [u32]) -> Dest<'a> {
        self.aovs.triangle_ids = Some(ids);
        self
    }

    /// The destination checked against `scene`'s frame (the region inside it and not
    /// empty, each buffer the size it needs), owned images sized to the region.
    pub(super) fn target(self, scene: &Scene) -> Result<Target<'a>> {
        let o = &scene.output;
        let region = self.region.unwrap_or(Region::full(o.width, o.height));
        region.check(o.width, o.height)?;
        let rw = region.width() as usize;
        // The coverage first: an owned image is sized only for a destination that fits.
        let coverage = match self.coverage {
            Some(ids) => Some(check_coverage(ids, region, o.samples, "coverage")?),
            None => None,
        };
        let aovs = check_aovs(self.aovs, region)?;
        let (pixels, stride) = match self.kind {
            Kind::Bytes {
                bytes,
                layout,
                encoding,
                order,
            } => {
                let stride = layout.stride_pixels(scene, region, 4, bytes.len())?;
                let (px, _) = bytes.as_chunks_mut::<4>();
                (Pixels::Rgba8(px, encoding, order), stride)
            }
            Kind::Floats { floats, layout } => {
                let len = std::mem::size_of_val(floats);
                let stride = layout.stride_pixels(scene, region, 16, len)?;
                (Pixels::Linear(floats.as_chunks_mut::<4>().0), stride)
            }
            Kind::Image(image) => {
                let px = fit(
                    &mut image.pixels,
                    (&mut image.width, &mut image.height),
                    region,
                )?;
                (Pixels::Rgba8(px, o.encoding, ByteOrder::Rgba), rw)
            }
            Kind::LinearImage(image) => {
                let px = fit(
                    &mut image.pixels,
                    (&mut image.width, &mut image.height),
                    region,
                )?;
                (Pixels::Linear(px), rw)
            }
            Kind::Counts(counts) => {
                if coverage.is_some() || aovs.any() {
                    return Err(Error::Buffer(String::from(
                        "coverage counts write no pixels and take no coverage ids or AOVs; \
                         render those with the pixels in a separate call",
                    )));
                }
                let ids = check_coverage(counts, region, o.samples, "coverage counts")?;
                return Ok(Target {
                    pixels: Pixels::Counts,
                    stride: rw,
                    region,
                    coverage: Some(ids),
                    aovs,
                });
            }
        };
        Ok(Target {
            pixels,
            stride,
            region,
            coverage,
            aovs,
        })
    }
}

/// The AOV buffers, each checked to hold its values for every pixel of `region`, else an
/// [`Error::Buffer`] naming it.
fn check_aovs(aovs: AovRows<'_>, region: Region) -> Result<AovRows<'_>> {
    let n = region.pixels();
    let check = |len: usize, per: usize, what: &str| {
        if len == n * per {
            return Ok(());
        }
        Err(Error::Buffer(format!(
            "a {what} buffer of {len} values for the region {region} ({}x{}); it needs \
             exactly {} ({per} a pixel)",
            region.width(),
            region.height(),
            n * per
        )))
    };
    let len = |b: &Option<&mut [f32]>| b.as_ref().map(|b| b.len());
    let ids = |b: &Option<&mut [u32]>| b.as_ref().map(|b| b.len());
    for (l, per, what) in [
        (len(&aovs.depth), 1, "depth"),
        (len(&aovs.normals), 3, "normals"),
        (ids(&aovs.mesh_ids), 1, "mesh ids"),
        (ids(&aovs.triangle_ids), 1, "triangle ids"),
    ] {
        if let Some(l) = l {
            check(l, per, what)?;
        }
    }
    Ok(aovs)
}

/// `ids` if it holds `samples` values per pixel of `region`, else an [`Error::Buffer`]
/// naming `what`.
fn check_coverage<'a>(
    ids: &'a mut [u32],
    region: Region,
    samples: u32,
    what: &str,
) -> Result<&'a mut [u32]> {
    let need = region.pixels() * samples as usize;
    if ids.len() != need {
        return Err(Error::Buffer(format!(
            "a {what} buffer of {} values for the region {region} ({}x{}) x {samples} \
             samples; it needs exactly {need}",
            ids.len(),
            region.width(),
            region.height()
        )));
    }
    Ok(ids)
}

/// An owned image's pixels made `region`'s size: kept when they are, else allocated anew
/// (the old ones freed first, after a check of the memory available).
fn fit<'a, T: Zeroable>(
    pixels: &'a mut Vec<T>,
    (width, height): (&mut u32, &mut u32),
    region: Region,
) -> Result<&'a mut [T]> {
    let n = region.pixels();
    let size = (region.width(), region.height());
    if (*width, *height) != size || pixels.len() != n {
        *pixels = Vec::new();
        (*width, *height) = (0, 0);
        memory::check(memory::bytes_of::<T>(n), "the frame")?;
        *pixels = memory::zeroed::<T>(n, "the frame")?;
        (*width, *height) = size;
    }
    Ok(pixels.as_mut_slice())
}

/// A [`Dest`] checked against a frame: what the driver writes.
pub(super) struct Target<'a> {
    pub(super) pixels: Pixels<'a>,
    /// Pixels from one row of the region to the next in `pixels`.
    pub(super) stride: usize,
    /// The part of the frame drawn.
    pub(super) region: Region,
    /// The region's ids (or counts) per sample, pixel-major.
    pub(super) coverage: Option<&'a mut [u32]>,
    /// The region's AOVs, each checked.
    pub(super) aovs: AovRows<'a>,
}

/// The pixels a frame's driver writes: rows of the region `stride` pixels apart.
pub(super) enum Pixels<'a> {
    /// Linear RGBA f32, alpha 1.
    Linear(&'a mut [[f32; 4]]),
    /// 8-bit, encoded, in this byte order.
    Rgba8(&'a mut [[u8; 4]], Encoding, ByteOrder),
    /// No pixels: the coverage counts into the coverage rows.
    Counts,
}

/// The order of the four bytes of a caller's 8-bit pixel ([`Dest::rgba8`], [`Dest::bgra8`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ByteOrder {
    /// Red, green, blue, alpha.
    Rgba,
    /// Blue, green, red, alpha.
    Bgra,
}

/// The shape of a caller's pixel buffer: `height` rows of `width` pixels, each row
/// starting `stride` bytes after the one before (at least a row's bytes; a multiple of the
/// pixel's size). The buffer holds at least `(height - 1) * stride` bytes plus one row;
/// bytes between rows are left as they are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelLayout {
    /// Pixels per row: the region's width (the scene's `output.width` for the whole
    /// frame).
    pub width: u32,
    /// Rows: the region's height (the scene's `output.height` for the whole frame).
    pub height: u32,
    /// Bytes from the start of one row to the start of the next.
    pub stride: usize,
}

impl PixelLayout {
    /// Rows of exactly `width` pixels of `pixel_bytes` each, no padding.
    pub fn packed(width: u32, height: u32, pixel_bytes: usize) -> PixelLayout {
        PixelLayout {
            width,
            height,
            stride: width as usize * pixel_bytes,
        }
    }

    /// The layout's stride in pixels of `pixel_bytes`, after checking it against the
    /// pixels drawn (`region` of the scene's frame) and a buffer of `len` bytes.
    fn stride_pixels(
        &self,
        scene: &Scene,
        region: Region,
        pixel_bytes: usize,
        len: usize,
    ) -> Result<usize> {
        let (w, h) = (region.width(), region.height());
        if (self.width, self.height) != (w, h) {
            let o = &scene.output;
            let (what, want) = if (w, h) == (o.width, o.height) {
                (
                    "the scene renders",
                    "the scene's output.width x output.height",
                )
            } else {
                ("the region is", "the region's width x height")
            };
            return Err(Error::Buffer(format!(
                "the buffer is {}x{} pixels but {what} {w}x{h}; make the layout {want}",
                self.width, self.height
            )));
        }
        let row = w as usize * pixel_bytes;
        if self.stride < row || !self.stride.is_multiple_of(pixel_bytes) {
            return Err(Error::Buffer(format!(
                "a row stride of {} bytes for rows of {w} pixels of {pixel_bytes} bytes; use \
                 a stride of at least {row} bytes and a multiple of {pixel_bytes}",
                self.stride
            )));
        }
        let need = (h as usize - 1) * self.stride + row;
        if len < need {
            return Err(Error::Buffer(format!(
                "a buffer of {len} bytes for {h} rows {} bytes apart; it needs at least \
                 {need} bytes",
                self.stride
            )));
        }
        Ok(self.stride / pixel_bytes)
    }
}
