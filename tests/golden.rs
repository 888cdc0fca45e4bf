//! Golden-image tests: each scene of `assets/scenes/*.toml` (not the subfolders), at
//! 256 x 256 (every other setting as the file says), rendered by the reference renderer,
//! encoded to RGBA8 as the scene's `encoding` says, against `tests/golden/<stem>.png`.
//!
//! Tolerance: at most 1 level in any channel of any pixel, and at most 0.01 levels on
//! average over all channels of all pixels (8-bit units); otherwise the test fails with
//! the figures and a triptych (expected | difference x16 | actual) under
//! `target/test-diffs/`.
//!
//! `MACHBAND_BLESS=1 cargo test --release --test golden` (re)writes the golden files from
//! the current reference renderer instead of comparing; a missing golden file is a failure.

use crate::common;

use std::path::{Path, PathBuf};

use machband::Scene;

/// Golden images are rendered at this size, whatever the scene file says.
const SIZE: u32 = 256;
/// Largest difference allowed in any channel of any pixel, in 8-bit levels.
const MAX_ALLOWED: u8 = 1;
/// Largest mean difference allowed over all channels of all pixels, in 8-bit levels.
const MEAN_ALLOWED: f64 = 0.01;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn golden_path(stem: &str) -> PathBuf {
    root()
        .join("tests")
        .join("golden")
        .join(format!("{stem}.png"))
}

fn blessing() -> bool {
    std::env::var("MACHBAND_BLESS").is_ok_and(|v| v == "1")
}

/// Renders `assets/scenes/<stem>.toml` at SIZE x SIZE and compares it with (or, when
/// blessing, writes it as) its golden image.
fn check_scene(stem: &str) {
    let scene_path = root()
        .join("assets")
        .join("scenes")
        .join(format!("{stem}.toml"));
    let mut scene = Scene::load(&scene_path)
        .unwrap_or_else(|e| panic!("{stem}: cannot load {}: {e}", scene_path.display()));
    scene.output.width = SIZE;
    scene.output.height = SIZE;
    let frame = machband::reference::render(&scene)
        .unwrap_or_else(|e| panic!("{stem}: the reference renderer failed: {e}"));
    let (w, h) = (frame.image.width, frame.image.height);
    assert_eq!(
        (w, h),
        (SIZE, SIZE),
        "{stem}: the renderer made a {w}x{h} image"
    );
    assert_eq!(
        frame.image.pixels.len(),
        (w * h) as usize,
        "{stem}: pixel count of a {w}x{h} image"
    );
    let actual = common::encode_rgba8(&frame.image, scene.output.encoding);
    let golden = golden_path(stem);
    if blessing() {
        common::write_png_rgba8(&golden, &actual, w, h).unwrap_or_else(|e| panic!("{stem}: {e}"));
        eprintln!("{stem}: blessed {}", golden.display());
        return;
    }
    if !golden.exists() {
        panic!(
            "{stem}: no golden image {}; if the reference renderer is right, write it with \
             MACHBAND_BLESS=1 cargo test --release --test golden",
            golden.display()
        );
    }
    let (expected, gw, gh) =
        common::read_png_rgba8(&golden).unwrap_or_else(|e| panic!("{stem}: {e}"));
    assert_eq!(
        (gw, gh),
        (w, h),
        "{stem}: golden image {} is {gw}x{gh}, the render {w}x{h}; re-bless with MACHBAND_BLESS=1",
        golden.display()
    );
    common::assert_images_close(
        &format!("golden-{stem}"),
        &expected,
        &actual,
        w,
        h,
        MAX_ALLOWED,
        MEAN_ALLOWED,
    );
}

/// One #[test] per scene: `fn_name => "file stem"`.
macro_rules! golden_tests {
    ($($name:ident => $stem:literal),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                check_scene($stem);
            }
        )*
        /// Every scene the macro lists.
        const SCENES: &[&str] = &[$($stem),*];
    };
}

golden_tests! {
    default => "default",
    point => "point",
    directional => "directional",
    spot => "spot",
    distributed => "distributed",
    two_sided => "two-sided",
    schlick => "schlick",
    per_channel_shininess => "per-channel-shininess",
    materials_grid => "materials-grid",
    light_position => "light-position",
    soft_shadows => "soft-shadows",
}

/// A scene added to `assets/scenes/` must be added to the list above too.
#[test]
fn every_scene_file_has_a_golden_test() {
    let dir = root().join("assets").join("scenes");
    let entries =
        std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
    let mut missing = Vec::new();
    let mut seen = 0;
    for entry in entries {
        let path = entry
            .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
            .path();
        if path.is_file() && path.extension().is_some_and(|x| x == "toml") {
            seen += 1;
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or_default();
            if !SCENES.contains(&stem) {
                missing.push(stem.to_owned());
            }
        }
    }
    assert!(seen > 0, "no scene files in {}", dir.display());
    assert!(
        missing.is_empty(),
        "scenes in {} without a golden test (add them to golden_tests!): {missing:?}",
        dir.display()
    );
}
