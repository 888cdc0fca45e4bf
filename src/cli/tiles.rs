//! Tiles of a frame on the command line: `--tile I/N` parsed, the identifier that tile files
//! record of the render they are part of, and `machband stitch`, which puts tile files
//! back together (checking that they cover the frame exactly once and come from one
//! render) into the bytes the whole-frame render writes.

use std::path::{Path, PathBuf};

use machband::Region;
use machband::internals::memory;
use machband::output::{Rgba8Image, TileInfo, TilePixels, read_tile, read_tile_info};
use machband::{Error, Image, Scene};

use crate::Failure;

/// `I/N` of `--tile`: tile I (from 0) of N.
pub fn parse_tile(text: &str) -> Result<(u32, u32), String> {
    text.split_once('/')
        .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)))
        .ok_or_else(|| format!("'{text}': expected I/N, tile I (from 0) of N"))
}

/// The identifier of a render, recorded in its tiles so that tiles of different renders
/// are not stitched together: a 64-bit FNV-1a hash, as 16 hex digits, of what decides the
/// pixels: the frame's scene as loaded (so an edited OBJ, MTL or glTF file it names
/// counts, not just the scene file's text) and `options` (renderer, frame number).
pub fn render_id(scene: &Scene, options: &str) -> String {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    h.bytes(options.as_bytes());
    let settings = (&scene.output, &scene.render, &scene.camera, scene.ambient);
    h.bytes(format!("{settings:?} {:?} {:?}", scene.lights, scene.materials).as_bytes());
    for mesh in &scene.meshes {
        for c in mesh
            .positions
            .iter()
            .chain(&mesh.normals)
            .flat_map(|v| v.to_array())
        {
            h.bytes(&c.to_bits().to_le_bytes());
        }
        for i in mesh.triangles.iter().flatten() {
            h.bytes(&i.to_le_bytes());
        }
        h.bytes(
            &[mesh.material, mesh.back_material]
                .map(u32::to_le_bytes)
                .concat(),
        );
    }
    format!("{:016x}", h.0)
}

/// The FNV-1a hash's state.
struct Fnv(u64);

impl Fnv {
    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// `machband stitch -o OUT TILES...`: checks the tiles, assembles them and writes OUT (a
/// PNG from PNG tiles, an EXR from EXR tiles) as the whole-frame render would; returns the
/// summary line.
pub fn stitch(output: &Path, tiles: &[PathBuf]) -> Result<String, Failure> {
    crate::check_extension(output).map_err(Failure::input)?;
    let png = crate::is_png(output);
    for t in tiles {
        if crate::is_png(t) != png {
            return Err(Failure::input(format!(
                "{}: a {} tile for a {} image (tiles and output must be both PNG or both EXR)",
                t.display(),
                if png { "non-PNG" } else { "PNG" },
                if png { "PNG" } else { "EXR" }
            )));
        }
    }
    let infos = tiles
        .iter()
        .map(|t| read_tile_info(t).map_err(|e| Failure::of("cannot read tile", &e)))
        .collect::<Result<Vec<_>, _>>()?;
    check_cover(tiles, &infos).map_err(Failure::input)?;
    let (w, h) = (infos[0].width, infos[0].height);
    let n = w as usize * h as usize;
    let what = "the stitched image";
    let alloc_err = |e: Error| Failure::of("cannot stitch", &e);
    if png {
        memory::check(memory::bytes_of::<[u8; 4]>(n), what).map_err(alloc_err)?;
        let mut out = Rgba8Image {
            width: w,
            height: h,
            pixels: memory::zeroed::<[u8; 4]>(n, what).map_err(alloc_err)?,
        };
        for t in tiles {
            match read(t)? {
                (info, TilePixels::Rgba8(img)) => {
                    place(&mut out.pixels, w, info.region, &img.pixels)
                }
                _ => unreachable!("a PNG tile reads as RGBA8"),
            }
        }
        out.write_png(output)
    } else {
        memory::check(memory::bytes_of::<[f32; 4]>(n), what).map_err(alloc_err)?;
        let mut out = Image {
            width: w,
            height: h,
            pixels: memory::zeroed::<[f32; 4]>(n, what).map_err(alloc_err)?,
        };
        for t in tiles {
            match read(t)? {
                (info, TilePixels::Linear(img)) => {
                    place(&mut out.pixels, w, info.region, &img.pixels)
                }
                _ => unreachable!("an EXR tile reads as linear"),
            }
        }
        // The encoding applies to PNG only: an EXR holds the linear values.
        machband::output::write_image(&out, output, machband::scene::Encoding::Direct)
    }
    .map_err(|e| Failure::of("cannot write image", &e))?;
    Ok(format!(
        "{}: {w}x{h} from {} tile{}",
        output.display(),
        tiles.len(),
        if tiles.len() == 1 { "" } else { "s" }
    ))
}

fn read(t: &Path) -> Result<(TileInfo, TilePixels), Failure> {
    read_tile(t).map_err(|e| Failure::of("cannot read tile", &e))
}

/// Copies a region's pixels into a frame `width` wide.
fn place<T: Copy>(frame: &mut [T], width: u32, r: Region, px: &[T]) {
    let rw = r.width() as usize;
    for (k, y) in (r.y0..r.y1).enumerate() {
        let at = y as usize * width as usize + r.x0 as usize;
        frame[at..at + rw].copy_from_slice(&px[k * rw..(k + 1) * rw]);
    }
}

/// The tiles come from one render (frame size and identifier) and cover its frame exactly
/// once (no two overlap, their areas add up to the frame's).
fn check_cover(tiles: &[PathBuf], infos: &[TileInfo]) -> Result<(), String> {
    let Some(first) = infos.first() else {
        return Err(String::from("no tiles given"));
    };
    let name = |k: usize| tiles[k].display().to_string();
    for (k, t) in infos.iter().enumerate() {
        if (t.width, t.height) != (first.width, first.height) {
            return Err(format!(
                "{}: a tile of a {}x{} frame, but {} is of a {}x{} frame",
                name(k),
                t.width,
                t.height,
                name(0),
                first.width,
                first.height
            ));
        }
        if t.scene != first.scene {
            return Err(format!(
                "{}: a tile of render {}, but {} is of render {} (another scene, frame or options)",
                name(k),
                t.scene,
                name(0),
                first.scene
            ));
        }
        for (j, u) in infos[..k].iter().enumerate() {
            let (a, b) = (t.region, u.region);
            if a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1 {
                return Err(format!(
                    "{} (region {a}) overlaps {} (region {b})",
                    name(k),
                    name(j)
                ));
            }
        }
    }
    let covered: u64 = infos.iter().map(|t| t.region.pixels() as u64).sum();
    let frame = u64::from(first.width) * u64::from(first.height);
    if covered != frame {
        return Err(format!(
            "the tiles leave a gap: they cover {covered} of the {}x{} frame's {frame} pixels",
            first.width, first.height
        ));
    }
    Ok(())
}
