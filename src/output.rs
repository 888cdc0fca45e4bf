//! Images out: the linear-light [`Image`] both renderers produce, and its encodings
//! (PNG RGBA8 "direct" or "srgb", EXR linear f32), written atomically.
//!
//! Takes an [`Image`] (and the scene's [`Encoding`]); gives RGBA8 bytes
//! ([`Image::to_rgba8`]) and files ([`write_image`]: `.png` or `.exr`, chosen by the
//! extension). Every file is written to a temporary file in the target's folder and renamed
//! over the target only once it is complete ([`write_atomically`]), so a failed write never
//! leaves a broken file behind nor replaces a good one. [`read_png`] and [`read_exr`] read
//! images back (for golden-image tests). A frame's [`Aovs`] (depth, normals, mesh and
//! triangle ids) go into an EXR's extra channels beside RGBA ([`write_exr_with_aovs`])
//! and come back with [`read_exr_aovs`].
//!
//! A tile of a frame (a [`Region`] rendered apart, for a farm) is written with its
//! [`TileInfo`]: where it belongs and which render it is part of, as PNG `tEXt` chunks or
//! EXR header text attributes (`machband.region`, `machband.frame`, `machband.scene`);
//! [`read_tile_info`] reads them back, [`read_tile`] the pixels too, exactly as written.

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use image::ImageFormat;

use crate::region::Region;
use crate::scene::Encoding;
use crate::{Error, Result};

/// Where a tile file belongs: its region of a `width x height` frame, and an identifier of
/// the render it is part of (the command line's: a hash of the scene file and the options),
/// so that tiles of different renders are not put together.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TileInfo {
    /// The tile's pixels in the frame.
    pub region: Region,
    /// The whole frame's width.
    pub width: u32,
    /// The whole frame's height.
    pub height: u32,
    /// An identifier of the render the tile belongs to.
    pub scene: String,
}

/// The keys of a tile's text metadata (PNG tEXt keywords, EXR attribute names).
const KEY_REGION: &str = "machband.region";
const KEY_FRAME: &str = "machband.frame";
const KEY_SCENE: &str = "machband.scene";

impl TileInfo {
    /// The (key, text) pairs stored in a file.
    fn entries(&self) -> [(&'static str, String); 3] {
        [
            (KEY_REGION, self.region.to_string()),
            (KEY_FRAME, format!("{}x{}", self.width, self.height)),
            (KEY_SCENE, self.scene.clone()),
        ]
    }

    /// From a file's text entries; an error naming the file where one is missing or bad.
    fn from_entries(path: &Path, get: impl Fn(&str) -> Option<String>) -> Result<TileInfo> {
        let bad =
            |key: &str, what: String| Error::Invalid(format!("{}: {key}: {what}", path.display()));
        let need = |key: &str| {
            get(key).ok_or_else(|| {
                bad(
                    key,
                    String::from("missing (not a tile of a machband render)"),
                )
            })
        };
        let region: Region = need(KEY_REGION)?
            .parse()
            .map_err(|e: Error| bad(KEY_REGION, e.to_string()))?;
        let frame = need(KEY_FRAME)?;
        let size = frame
            .split_once('x')
            .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)));
        let Some((width, height)) = size else {
            return Err(bad(KEY_FRAME, format!("'{frame}', expected WxH")));
        };
        region
            .check(width, height)
            .map_err(|e| bad(KEY_REGION, e.to_string()))?;
        Ok(TileInfo {
            region,
            width,
            height,
            scene: need(KEY_SCENE)?,
        })
    }
}

/// A tile's pixels as its file holds them.
#[derive(Clone, Debug, PartialEq)]
pub enum TilePixels {
    /// A PNG's RGBA8 bytes.
    Rgba8(Rgba8Image),
    /// An EXR's linear f32 RGBA.
    Linear(Image),
}

/// A linear-light RGBA image, row 0 at the top, f32 per channel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Image {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width * height` pixels, row-major.
    pub pixels: Vec<[f32; 4]>,
}

/// An encoded RGBA8 image (the scene's encoding applied), row 0 at the top: what the fast
/// renderer draws straight into for a PNG ([`crate::Renderer::render_rgba8`]), a
/// quarter of the linear image's memory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rgba8Image {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width * height` pixels, row-major.
    pub pixels: Vec<[u8; 4]>,
}

impl Rgba8Image {
    /// Writes the image as a PNG (atomically, as [`write_image`]); `path` must end in
    /// `.png`.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        self.write_png_tile(path, None)
    }

    /// [`Rgba8Image::write_png`], recording `tile` (where the image belongs) in the file.
    pub fn write_png_tile(&self, path: &Path, tile: Option<&TileInfo>) -> Result<()> {
        if file_kind(path)? != FileKind::Png {
            return Err(Error::Encode {
                file: path.to_path_buf(),
                message: String::from("an RGBA8 image is written as .png only"),
            });
        }
        if self.pixels.len() != self.width as usize * self.height as usize {
            return Err(Error::Encode {
                file: path.to_path_buf(),
                message: format!(
                    "{} pixels for a {}x{} image",
                    self.pixels.len(),
                    self.width,
                    self.height
                ),
            });
        }
        let bytes: &[u8] = self.pixels.as_flattened();
        write_atomically(path, |w| {
            png_bytes(w, path, bytes, self.width, self.height, tile)
        })
    }
}

/// Encodes RGBA8 `bytes` as a PNG into `w` (balanced compression, adaptive filters), with
/// `tile`'s entries as tEXt chunks before the image data.
fn png_bytes(
    w: &mut BufWriter<File>,
    path: &Path,
    bytes: &[u8],
    width: u32,
    height: u32,
    tile: Option<&TileInfo>,
) -> Result<()> {
    let encode_err = |e: png::EncodingError| Error::Encode {
        file: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut encoder = png::Encoder::new(w, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    encoder.set_filter(png::Filter::Adaptive);
    for (key, text) in tile.iter().flat_map(|t| t.entries()) {
        encoder
            .add_text_chunk(key.to_owned(), text)
            .map_err(encode_err)?;
    }
    let mut writer = encoder.write_header().map_err(encode_err)?;
    writer.write_image_data(bytes).map_err(encode_err)?;
    writer.finish().map_err(encode_err)
}

/// A rendered frame: the image and, for tests and debugging, which triangle owns each sample.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The linear image.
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

/// A frame's AOVs (arbitrary output values) beside its colour, per pixel, row-major
/// (`y * width + x`), by the rule of [`crate::Dest::depth`]: what the reference renderer
/// gives ([`crate::reference::render_with_aovs`]) and an EXR's layers hold
/// ([`write_exr_with_aovs`], [`read_exr_aovs`]). An empty vector is an AOV not present.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Aovs {
    /// The image's width in pixels.
    pub width: u32,
    /// The image's height in pixels.
    pub height: u32,
    /// Eye-space depth along the view axis, `f32::INFINITY` for the background.
    pub depth: Vec<f32>,
    /// World-space unit shading normal, three values a pixel; 0, 0, 0 for the background.
    pub normals: Vec<f32>,
    /// The mesh's index in `scene.meshes`, [`NO_TRIANGLE`] (`u32::MAX`) for the background.
    pub mesh_ids: Vec<u32>,
    /// The triangle's index within its mesh, [`NO_TRIANGLE`] for the background.
    pub triangle_ids: Vec<u32>,
}

impl Frame {
    /// The owner of sample `s` of pixel (x, y) (row 0 at the top), or [`NO_TRIANGLE`].
    pub fn coverage_at(&self, x: u32, y: u32, s: u32) -> u32 {
        let i = (y as usize * self.image.width as usize + x as usize) * self.samples as usize
            + s as usize;
        self.coverage[i]
    }
}

/// The sRGB transfer curve (IEC 61966-2-1), linear in [0, 1] to encoded in [0, 1].
pub fn srgb_encode(c: f64) -> f64 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

impl Image {
    /// An image of one colour.
    pub fn filled(width: u32, height: u32, colour: [f32; 4]) -> Image {
        Image {
            width,
            height,
            pixels: vec![colour; width as usize * height as usize],
        }
    }

    /// The pixel at (x, y), row 0 at the top.
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// RGBA8 bytes, row-major. RGB: `Direct` is round(clamp(c, 0, 1) * 255); `Srgb` applies
    /// the sRGB transfer curve to the clamped value first. Alpha is always direct.
    pub fn to_rgba8(&self, encoding: Encoding) -> Vec<u8> {
        let mut bytes = vec![0u8; self.pixels.len() * 4];
        self.fill_rgba8(encoding, &mut bytes);
        bytes
    }

    /// [`Image::to_rgba8`], or a clear error where the memory for it is not there (a
    /// 32768 x 32768 image is 4 GiB of bytes).
    pub fn try_to_rgba8(&self, encoding: Encoding) -> Result<Vec<u8>> {
        let n = self.pixels.len() * 4;
        crate::memory::check(crate::memory::bytes_of::<u8>(n), "the RGBA8 image")?;
        let mut bytes = crate::memory::zeroed::<u8>(n, "the RGBA8 image")?;
        self.fill_rgba8(encoding, &mut bytes);
        Ok(bytes)
    }

    fn fill_rgba8(&self, encoding: Encoding, bytes: &mut [u8]) {
        // The fast renderer's encoding, which is the format's rule exactly for every f32
        // (the exhaustive tests in `framebuffer`): a table for sRGB, the exact product for
        // direct.
        use crate::encoding::encode8;
        for (o, p) in bytes.chunks_exact_mut(4).zip(&self.pixels) {
            for (o, &c) in o.iter_mut().zip(&p[..3]) {
                *o = encode8(c, encoding);
            }
            o[3] = encode8(p[3], Encoding::Direct);
        }
    }

    /// The image of RGBA8 bytes read as direct values (byte / 255), the inverse of
    /// `to_rgba8(Encoding::Direct)`.
    pub fn from_rgba8(width: u32, height: u32, bytes: &[u8]) -> Result<Image> {
        let n = width as usize * height as usize;
        if bytes.len() != n * 4 {
            return Err(Error::Invalid(format!(
                "Image::from_rgba8: {width}x{height} needs {} bytes, got {}",
                n * 4,
                bytes.len()
            )));
        }
        let pixels = bytes
            .chunks_exact(4)
            .map(|p| [p[0], p[1], p[2], p[3]].map(|b| f32::from(b) / 255.0))
            .collect();
        Ok(Image {
            width,
            height,
            pixels,
        })
    }

    fn check_size(&self, path: &Path) -> Result<()> {
        if self.pixels.len() != self.width as usize * self.height as usize {
            return Err(Error::Encode {
                file: path.to_path_buf(),
                message: format!(
                    "{}x{} image has {} pixels",
                    self.width,
                    self.height,
                    self.pixels.len()
                ),
            });
        }
        Ok(())
    }
}

/// The image formats [`write_image`] knows, by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FileKind {
    Png,
    Exr,
}

fn file_kind(path: &Path) -> Result<FileKind> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(FileKind::Png),
        Some("exr") => Ok(FileKind::Exr),
        _ => Err(Error::Encode {
            file: path.to_path_buf(),
            message: String::from(
                "unsupported image file extension; supported: .png (RGBA8), .exr (linear f32 RGBA)",
            ),
        }),
    }
}

/// Writes `image` to `path`: `.png` as RGBA8 in `encoding`, `.exr` as linear f32 RGBA with
/// the values as they are (unclamped HDR kept; `encoding` does not apply). Atomic: see
/// [`write_atomically`].
pub fn write_image(image: &Image, path: &Path, encoding: Encoding) -> Result<()> {
    write_image_with_progress(image, path, encoding, &mut |_| {})
}

/// [`write_image`], reporting the fraction written to `progress` (EXR: as blocks are
/// compressed; PNG: 1 at the end).
pub fn write_image_with_progress(
    image: &Image,
    path: &Path,
    encoding: Encoding,
    progress: &mut dyn FnMut(f64),
) -> Result<()> {
    write_tile_with_progress(image, path, encoding, None, progress)
}

/// [`write_image_with_progress`], recording `tile` (where the image belongs) in the file.
pub fn write_tile_with_progress(
    image: &Image,
    path: &Path,
    encoding: Encoding,
    tile: Option<&TileInfo>,
    progress: &mut dyn FnMut(f64),
) -> Result<()> {
    let kind = file_kind(path)?;
    image.check_size(path)?;
    write_atomically(path, |w| match kind {
        FileKind::Png => {
            let bytes = image.try_to_rgba8(encoding).map_err(|e| Error::Encode {
                file: path.to_path_buf(),
                message: e.to_string(),
            })?;
            png_bytes(w, path, &bytes, image.width, image.height, tile)?;
            progress(1.0);
            Ok(())
        }
        FileKind::Exr => {
            let width = image.width as usize;
            exr_bytes(
                w,
                path,
                (image.width, image.height),
                tile,
                progress,
                |x, y| image.pixels[y * width + x],
            )
        }
    })
}

/// Encodes an EXR into `w` from `pixel(x, y)`, which the writer calls once per pixel in
/// increasing rows (block by block).
fn exr_bytes(
    w: &mut BufWriter<File>,
    path: &Path,
    (width, height): (u32, u32),
    tile: Option<&TileInfo>,
    progress: &mut dyn FnMut(f64),
    pixel: impl Fn(usize, usize) -> [f32; 4] + Sync,
) -> Result<()> {
    // PIZ (lossless wavelet + Huffman, the usual choice for rendered images): at
    // 15360 x 8640 a quarter of the uncompressed size, and faster to write than the image
    // crate's RLE; blocks of 32 rows compressed on every core; the pixels are read in
    // place, no copy of the image.
    use exr::prelude::{Image as ExrImage, SpecificChannels, Vec2, WritableImage};
    let channels = SpecificChannels::rgba(|p: Vec2<usize>| {
        let v = pixel(p.x(), p.y());
        (v[0], v[1], v[2], v[3])
    });
    let size = (width as usize, height as usize);
    let mut exr = ExrImage::from_encoded_channels(size, EXR_ENCODING, channels);
    exr.attributes.other = exr_attributes(tile);
    exr.write()
        .on_progress(progress)
        .to_buffered(w)
        .map_err(exr_error(path))
}

/// How every EXR is encoded: PIZ, scan lines, increasing.
const EXR_ENCODING: exr::prelude::Encoding = exr::prelude::Encoding {
    compression: exr::prelude::Compression::PIZ,
    blocks: exr::prelude::Blocks::ScanLines,
    line_order: exr::prelude::LineOrder::Increasing,
};

/// An EXR's header text attributes: the tile record, if any.
fn exr_attributes(
    tile: Option<&TileInfo>,
) -> std::collections::HashMap<exr::meta::attribute::Text, exr::meta::attribute::AttributeValue> {
    use exr::meta::attribute::{AttributeValue, Text};
    tile.iter()
        .flat_map(|t| t.entries())
        .map(|(key, text)| {
            (
                Text::from(key),
                AttributeValue::Text(Text::from(text.as_str())),
            )
        })
        .collect()
}

/// An EXR library error as the one error type, naming `path`.
fn exr_error(path: &Path) -> impl Fn(exr::error::Error) -> Error + '_ {
    move |e| Error::Encode {
        file: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The EXR channel names of the AOVs: depth, the normal's three, the mesh and triangle ids.
pub const AOV_CHANNELS: [&str; 6] = ["Z", "N.X", "N.Y", "N.Z", "mesh.id", "triangle.id"];

/// Writes `image` with the AOVs `aovs` holds (its non-empty vectors, each the image's
/// size) to the EXR `path` (atomically, as [`write_image`]), all in one part beside R, G,
/// B, A: `Z` (f32 depth), `N.X`, `N.Y`, `N.Z` (f32 normal), `mesh.id` and `triangle.id`
/// (u32), and `tile`'s record if any. [`read_exr_aovs`] reads them back.
pub fn write_exr_with_aovs(
    image: &Image,
    aovs: &Aovs,
    path: &Path,
    tile: Option<&TileInfo>,
    progress: &mut dyn FnMut(f64),
) -> Result<()> {
    use exr::prelude::{AnyChannel, AnyChannels, FlatSamples, Image as ExrImage, WritableImage};
    if file_kind(path)? != FileKind::Exr {
        return Err(Error::Encode {
            file: path.to_path_buf(),
            message: String::from("AOVs are written as layers of an .exr only"),
        });
    }
    image.check_size(path)?;
    let n = image.pixels.len();
    let sizes = [
        aovs.depth.len(),
        aovs.normals.len() / 3,
        aovs.mesh_ids.len(),
        aovs.triangle_ids.len(),
    ];
    if (aovs.width, aovs.height) != (image.width, image.height)
        || sizes.iter().any(|&l| l != 0 && l != n)
    {
        return Err(Error::Buffer(format!(
            "AOVs of {}x{} pixels for an image of {}x{}",
            aovs.width, aovs.height, image.width, image.height
        )));
    }
    let rgba = |c: usize| FlatSamples::F32(image.pixels.iter().map(|p| p[c]).collect());
    let mut channels: Vec<AnyChannel<FlatSamples>> = ["R", "G", "B", "A"]
        .iter()
        .enumerate()
        .map(|(c, name)| AnyChannel::new(*name, rgba(c)))
        .collect();
    let normal =
        |c: usize| FlatSamples::F32(aovs.normals.iter().skip(c).step_by(3).copied().collect());
    let layers = [
        (!aovs.depth.is_empty()).then(|| vec![(0, FlatSamples::F32(aovs.depth.clone()))]),
        (!aovs.normals.is_empty()).then(|| (0..3).map(|c| (1 + c, normal(c))).collect()),
        (!aovs.mesh_ids.is_empty()).then(|| vec![(4, FlatSamples::U32(aovs.mesh_ids.clone()))]),
        (!aovs.triangle_ids.is_empty())
            .then(|| vec![(5, FlatSamples::U32(aovs.triangle_ids.clone()))]),
    ];
    for (k, samples) in layers.into_iter().flatten().flatten() {
        channels.push(AnyChannel::new(AOV_CHANNELS[k], samples));
    }
    let size = (image.width as usize, image.height as usize);
    let mut exr =
        ExrImage::from_encoded_channels(size, EXR_ENCODING, AnyChannels::sort(channels.into()));
    exr.attributes.other = exr_attributes(tile);
    write_atomically(path, |w| {
        exr.write()
            .on_progress(progress)
            .to_buffered(w)
            .map_err(exr_error(path))
    })
}

/// The AOV layers of an EXR ([`write_exr_with_aovs`]'s channels; those it lacks are empty
/// vectors), exactly as written.
pub fn read_exr_aovs(path: &Path) -> Result<Aovs> {
    use exr::prelude::FlatSamples;
    let exr = exr::prelude::read_first_flat_layer_from_file(path).map_err(exr_error(path))?;
    let layer = &exr.layer_data;
    let size = layer.size;
    let channel = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .map(|c| &c.sample_data)
    };
    let floats = |name: &str| match channel(name) {
        Some(FlatSamples::F32(v)) => v.clone(),
        _ => Vec::new(),
    };
    let ids = |name: &str| match channel(name) {
        Some(FlatSamples::U32(v)) => v.clone(),
        _ => Vec::new(),
    };
    let (nx, ny, nz) = (floats("N.X"), floats("N.Y"), floats("N.Z"));
    let normals = nx
        .iter()
        .zip(&ny)
        .zip(&nz)
        .flat_map(|((x, y), z)| [*x, *y, *z])
        .collect();
    Ok(Aovs {
        width: size.width() as u32,
        height: size.height() as u32,
        depth: floats("Z"),
        normals,
        mesh_ids: ids("mesh.id"),
        triangle_ids: ids("triangle.id"),
    })
}

/// A band of a frame being rendered for [`write_exr_in_bands`]: rows `y0 .. y1`.
struct Band {
    y0: usize,
    y1: usize,
    pixels: Vec<[f32; 4]>,
    error: Option<Error>,
}

/// Writes a `width x height` EXR (atomically, as [`write_image`]) whose pixels `render`
/// draws `band_rows` rows at a time (into a region-sized buffer), as the writer asks for
/// them: a frame that does not fit in memory, written with one band in memory. The bytes
/// are those [`write_tile_with_progress`] writes of the whole image. An error of `render`
/// is returned and nothing is written.
pub fn write_exr_in_bands(
    path: &Path,
    (width, height): (u32, u32),
    band_rows: u32,
    tile: Option<&TileInfo>,
    progress: &mut dyn FnMut(f64),
    render: impl FnMut(Region, &mut [[f32; 4]]) -> Result<()> + Send,
) -> Result<()> {
    if file_kind(path)? != FileKind::Exr {
        return Err(Error::Encode {
            file: path.to_path_buf(),
            message: String::from("an image rendered in bands is written as .exr only"),
        });
    }
    let band_rows = band_rows.clamp(1, height.max(1)) as usize;
    let (w, h) = (width as usize, height as usize);
    let pixels = crate::memory::zeroed::<[f32; 4]>(w * band_rows, "a band of the frame")?;
    let band = std::sync::Mutex::new((
        Band {
            y0: 0,
            y1: 0,
            pixels,
            error: None,
        },
        render,
    ));
    write_atomically(path, |out| {
        exr_bytes(out, path, (width, height), tile, progress, |x, y| {
            let Ok(mut guard) = band.lock() else {
                return [0.0; 4];
            };
            let (b, render) = &mut *guard;
            if !(b.y0..b.y1).contains(&y) && b.error.is_none() {
                let y0 = y / band_rows * band_rows;
                let y1 = (y0 + band_rows).min(h);
                let region = Region::full(width, height);
                let region = Region {
                    y0: y0 as u32,
                    y1: y1 as u32,
                    ..region
                };
                (b.y0, b.y1) = (y0, y1);
                if let Err(e) = render(region, &mut b.pixels[..(y1 - y0) * w]) {
                    b.error = Some(e);
                }
            }
            if b.error.is_some() {
                return [0.0; 4];
            }
            b.pixels[(y - b.y0) * w + x]
        })?;
        match band.lock().ok().and_then(|mut g| g.0.error.take()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    })
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes a file atomically: `write` fills a temporary file in `path`'s folder, which is
/// flushed, synced and then renamed over `path`. When `write` or any step fails the
/// temporary file is removed and `path` is left as it was (absent, or the previous file).
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<()> {
    let io_err = |file: &Path| {
        let file = file.to_path_buf();
        move |source| Error::Io { file, source }
    };
    let name = path.file_name().ok_or_else(|| Error::Encode {
        file: path.to_path_buf(),
        message: String::from("not a file name"),
    })?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(name);
    temp_name.push(format!(
        ".{}-{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let temp: PathBuf = path.with_file_name(temp_name);
    let file = File::create_new(&temp).map_err(io_err(path))?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        w.flush().map_err(io_err(path))?;
        let file = w.into_inner().map_err(|e| Error::Io {
            file: path.to_path_buf(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(io_err(path))?;
        drop(file);
        std::fs::rename(&temp, path).map_err(io_err(path))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

fn decode(path: &Path, format: ImageFormat) -> Result<image::DynamicImage> {
    let file = File::open(path).map_err(|source| Error::Io {
        file: path.to_path_buf(),
        source,
    })?;
    image::ImageReader::with_format(BufReader::new(file), format)
        .decode()
        .map_err(|e| Error::Encode {
            file: path.to_path_buf(),
            message: format!("cannot decode: {e}"),
        })
}

/// Reads a PNG as direct values (byte / 255 per channel), so that an image written with
/// `Encoding::Direct` and read back holds the bytes it was written as.
pub fn read_png(path: &Path) -> Result<Image> {
    let img = decode(path, ImageFormat::Png)?.to_rgba8();
    let (width, height) = img.dimensions();
    Image::from_rgba8(width, height, img.as_raw())
}

/// Reads an EXR as linear f32 RGBA (alpha 1 where the file has none).
pub fn read_exr(path: &Path) -> Result<Image> {
    let img = decode(path, ImageFormat::OpenExr)?.to_rgba32f();
    let (width, height) = img.dimensions();
    let pixels = img
        .as_raw()
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2], p[3]])
        .collect();
    Ok(Image {
        width,
        height,
        pixels,
    })
}

/// The [`TileInfo`] a tile file records (PNG or EXR, by extension), read from its header
/// only; an error naming the file where it is not a tile.
pub fn read_tile_info(path: &Path) -> Result<TileInfo> {
    match file_kind(path)? {
        FileKind::Png => {
            let reader = png_reader(path)?;
            let text = &reader.info().uncompressed_latin1_text;
            TileInfo::from_entries(path, |key| {
                text.iter()
                    .find(|c| c.keyword == key)
                    .map(|c| c.text.clone())
            })
        }
        FileKind::Exr => {
            let meta =
                exr::meta::MetaData::read_from_file(path, false).map_err(|e| Error::Encode {
                    file: path.to_path_buf(),
                    message: format!("cannot read the EXR header: {e}"),
                })?;
            // Written as image attributes; the reader files unknown ones under the layer.
            let header = meta.headers.first();
            TileInfo::from_entries(path, |key| {
                let h = header?;
                let key = exr::meta::attribute::Text::from(key);
                let value = h
                    .own_attributes
                    .other
                    .get(&key)
                    .or_else(|| h.shared_attributes.other.get(&key))?;
                match value {
                    exr::meta::attribute::AttributeValue::Text(t) => Some(t.to_string()),
                    _ => None,
                }
            })
        }
    }
}

/// A tile file's [`TileInfo`] and pixels (RGBA8 for a PNG, exactly its bytes; linear f32
/// for an EXR, exactly its values); an error where the pixels do not match the region.
pub fn read_tile(path: &Path) -> Result<(TileInfo, TilePixels)> {
    let info = read_tile_info(path)?;
    let pixels = match file_kind(path)? {
        FileKind::Png => {
            let img = decode(path, ImageFormat::Png)?.to_rgba8();
            let (width, height) = img.dimensions();
            let pixels = img
                .as_raw()
                .chunks_exact(4)
                .map(|p| [p[0], p[1], p[2], p[3]])
                .collect();
            TilePixels::Rgba8(Rgba8Image {
                width,
                height,
                pixels,
            })
        }
        FileKind::Exr => TilePixels::Linear(read_exr(path)?),
    };
    let (w, h) = match &pixels {
        TilePixels::Rgba8(i) => (i.width, i.height),
        TilePixels::Linear(i) => (i.width, i.height),
    };
    if (w, h) != (info.region.width(), info.region.height()) {
        return Err(Error::Invalid(format!(
            "{}: a {w}x{h} image for the region {} ({}x{})",
            path.display(),
            info.region,
            info.region.width(),
            info.region.height()
        )));
    }
    Ok((info, pixels))
}

/// A PNG decoder past the file's header chunks (its text included).
fn png_reader(path: &Path) -> Result<png::Reader<BufReader<File>>> {
    let file = File::open(path).map_err(|source| Error::Io {
        file: path.to_path_buf(),
        source,
    })?;
    png::Decoder::new(BufReader::new(file))
        .read_info()
        .map_err(|e| Error::Encode {
            file: path.to_path_buf(),
            message: format!("cannot decode: {e}"),
        })
}
