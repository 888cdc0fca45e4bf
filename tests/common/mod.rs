//! The shared kit of the image tests (`crate::common` in the modules of `tests/main.rs`):
//! takes RGBA8 buffers (4 bytes a pixel, row-major, row 0 at the top) or a linear
//! [`Image`], and gives
//! - [`encode_rgba8`]: an [`Image`] as RGBA8 by the format's rule (direct or sRGB);
//! - [`compare_rgba8`]: the [`Diff`] of two buffers in 8-bit units;
//! - [`write_triptych`]: one PNG, expected | difference x16 | actual, to look at;
//! - [`assert_images_close`]: a panic with the figures and the triptych's path when two
//!   buffers differ by more than the stated tolerances;
//! - [`read_png_rgba8`] / [`write_png_rgba8`]: PNG files through the `image` crate.
//!
//! It encodes PNGs itself (not through `machband::output`), so that the tests of the
//! output module and this kit do not share their mistakes.

// Each test file uses a different part of the kit.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use machband::output::Image;
use machband::scene::Encoding;

/// How two RGBA8 buffers differ, in 8-bit units, per channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diff {
    /// The largest absolute difference of any channel of any pixel.
    pub max: u8,
    /// The mean absolute difference over all 4 channels of all pixels.
    pub mean: f64,
    /// Pixels with any channel differing.
    pub count: usize,
    pub width: u32,
    pub height: u32,
}

/// Compares two RGBA8 buffers of `w` x `h` pixels. Panics when a buffer is not
/// `w * h * 4` bytes long (a broken test, not a difference).
pub fn compare_rgba8(expected: &[u8], actual: &[u8], w: u32, h: u32) -> Diff {
    let len = w as usize * h as usize * 4;
    assert_eq!(
        expected.len(),
        len,
        "expected buffer: {} bytes for {w}x{h} RGBA8",
        expected.len()
    );
    assert_eq!(
        actual.len(),
        len,
        "actual buffer: {} bytes for {w}x{h} RGBA8",
        actual.len()
    );
    let mut max = 0u8;
    let mut sum = 0u64;
    let mut count = 0usize;
    for (e, a) in expected.chunks_exact(4).zip(actual.chunks_exact(4)) {
        let mut differs = false;
        for (&e, &a) in e.iter().zip(a) {
            let d = e.abs_diff(a);
            max = max.max(d);
            sum += u64::from(d);
            differs |= d != 0;
        }
        count += usize::from(differs);
    }
    let mean = if len == 0 {
        0.0
    } else {
        sum as f64 / len as f64
    };
    Diff {
        max,
        mean,
        count,
        width: w,
        height: h,
    }
}

/// The sRGB transfer curve (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(c: f64) -> f64 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// A linear [`Image`] as RGBA8: each colour channel by the format's rule
/// (`direct`: round(clamp(c, 0, 1) * 255); `srgb`: the sRGB curve of clamp(c, 0, 1), then
/// the same), alpha always directly. NaN becomes 0.
pub fn encode_rgba8(image: &Image, encoding: Encoding) -> Vec<u8> {
    let byte = |c: f64| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    let mut out = Vec::with_capacity(image.pixels.len() * 4);
    for px in &image.pixels {
        for (i, &c) in px.iter().enumerate() {
            let c = f64::from(c);
            let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
            out.push(match encoding {
                Encoding::Srgb if i < 3 => byte(srgb_encode(c)),
                _ => byte(c),
            });
        }
    }
    out
}

/// Every scene file of the project (`assets/scenes`, its `bench/`, `tests/scenes`), sorted
/// per folder.
pub fn scene_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();
    for dir in ["assets/scenes", "assets/scenes/bench", "tests/scenes"] {
        let mut found: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .expect("scene folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        found.sort();
        v.extend(found);
    }
    v
}

/// Reads a PNG as RGBA8: (bytes, width, height).
pub fn read_png_rgba8(path: &Path) -> Result<(Vec<u8>, u32, u32), String> {
    let img = image::open(path).map_err(|e| format!("{}: cannot read PNG: {e}", path.display()))?;
    let rgba = img.to_rgba8();
    let (w, h) = rgba.dimensions();
    Ok((rgba.into_raw(), w, h))
}

/// Writes an RGBA8 buffer as a PNG, creating the folders above it.
pub fn write_png_rgba8(path: &Path, rgba: &[u8], w: u32, h: u32) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    image::save_buffer(path, rgba, w, h, image::ExtendedColorType::Rgba8)
        .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
}

/// How much [`write_triptych`] amplifies a difference: one 8-bit level shows as 16.
pub const DIFF_GAIN: u8 = 16;

/// Writes one PNG of 3w x h pixels: expected | |expected - actual| * [`DIFF_GAIN`] per
/// channel on black (opaque; a one-level difference shows as 16) | actual.
pub fn write_triptych(
    path: &Path,
    expected: &[u8],
    actual: &[u8],
    w: u32,
    h: u32,
) -> Result<(), String> {
    let (wu, hu) = (w as usize, h as usize);
    assert_eq!(
        expected.len(),
        wu * hu * 4,
        "expected buffer size for {w}x{h}"
    );
    assert_eq!(actual.len(), wu * hu * 4, "actual buffer size for {w}x{h}");
    let mut out = Vec::with_capacity(wu * hu * 12);
    for y in 0..hu {
        let row = y * wu * 4..(y + 1) * wu * 4;
        let (e, a) = (&expected[row.clone()], &actual[row]);
        out.extend_from_slice(e);
        for (pe, pa) in e.chunks_exact(4).zip(a.chunks_exact(4)) {
            for c in 0..3 {
                out.push(pe[c].abs_diff(pa[c]).saturating_mul(DIFF_GAIN));
            }
            out.push(255);
        }
        out.extend_from_slice(a);
    }
    write_png_rgba8(path, &out, w * 3, h)
}

/// Where the triptych of a named comparison goes: `target/test-diffs/<name>.png` under
/// the package root.
pub fn triptych_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("test-diffs")
        .join(format!("{name}.png"))
}

/// Panics, with the figures and the path of a triptych it writes, when `actual` differs
/// from `expected` by more than `max_allowed` levels in any channel or more than
/// `mean_allowed` levels on average (8-bit units). Returns the [`Diff`] otherwise.
pub fn assert_images_close(
    name: &str,
    expected: &[u8],
    actual: &[u8],
    w: u32,
    h: u32,
    max_allowed: u8,
    mean_allowed: f64,
) -> Diff {
    let d = compare_rgba8(expected, actual, w, h);
    if d.max <= max_allowed && d.mean <= mean_allowed {
        return d;
    }
    let path = triptych_path(name);
    let written = match write_triptych(&path, expected, actual, w, h) {
        Ok(()) => format!(
            "triptych (expected | diff x{DIFF_GAIN} | actual): {}",
            path.display()
        ),
        Err(e) => format!("could not write the triptych: {e}"),
    };
    panic!(
        "{name}: images differ: max {} (allowed {max_allowed}), mean {:.6} (allowed {mean_allowed}), \
         {} of {} pixels ({}x{}) differ; {written}",
        d.max,
        d.mean,
        d.count,
        u64::from(w) * u64::from(h),
        d.width,
        d.height,
    );
}

/// A fresh, empty temp folder for one test (named after the calling test file and `test`).
#[track_caller]
pub fn scratch(test: &str) -> PathBuf {
    // The caller's file, not this module's path: every test file is a module of one
    // binary (tests/main.rs), so the crate name would be the same for all of them.
    let caller = Path::new(std::panic::Location::caller().file());
    let krate = caller
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("test");
    let dir = std::env::temp_dir().join(format!("machband-{krate}-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test's temp folder");
    dir
}

/// Runs the `machband` binary with `args` in `dir`.
pub fn machband(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_machband"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run the machband binary")
}

/// A run of the binary that must succeed (exit 0); its stdout.
pub fn ok(dir: &Path, args: &[&str]) -> String {
    let out = machband(dir, args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: stderr:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A failed run: exit code 2 and one `machband: error:` line containing `needle`.
pub fn bad_input(dir: &Path, args: &[&str], needle: &str) {
    let out = machband(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(2)
            && err.lines().count() == 1
            && err.starts_with("machband: error: ")
            && err.contains(needle),
        "{args:?}: expected exit 2 and one line containing {needle:?}, got {:?}: {err}",
        out.status
    );
}
