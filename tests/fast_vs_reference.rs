//! The fast renderer against the reference renderer, scene by scene.
//!
//! Each case renders one scene (at a test size) with the reference renderer and with the
//! fast renderer at 1, 2 and 7 threads, and asserts:
//! - coverage: every sample's owning triangle is the reference's, except where either
//!   owner is a triangle that needed near/far clipping (clipped pieces snap differently);
//! - colour: max difference 1 (flat, Gouraud) or 2 (Phong) in 8-bit units, mean below 0.05;
//! - the fast images and coverage at 1, 2 and 7 threads are identical (bytes).
//!
//! On failure it prints the figures and writes expected | difference | actual under
//! `target/test-diffs/`.

use crate::common;

use std::path::{Path, PathBuf};

use glam::DVec4;
use machband::Renderer;
use machband::Scene;
use machband::output::NO_TRIANGLE;
use machband::scene::Shading;

const MEAN_ALLOWED: f64 = 0.05;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Which triangles (global submission index) have a vertex outside near or far.
fn clipped_triangles(scene: &Scene) -> Vec<bool> {
    let vp = scene
        .camera
        .view_projection(scene.output.width, scene.output.height);
    let mut out = Vec::new();
    for m in &scene.meshes {
        for t in &m.triangles {
            out.push(t.iter().any(|&i| {
                let c = vp * DVec4::from((m.positions[i as usize], 1.0));
                c.z < -c.w || c.z > c.w
            }));
        }
    }
    out
}

fn check(name: &str, path: &Path, shading: Option<Shading>, size: Option<(u32, u32)>) {
    let mut scene = Scene::load(path).unwrap_or_else(|e| panic!("{name}: {e}"));
    if let Some(s) = shading {
        scene.render.shading = s;
    }
    if let Some((w, h)) = size {
        scene.output.width = w;
        scene.output.height = h;
    }
    let (w, h) = (scene.output.width, scene.output.height);
    let reference =
        machband::reference::render(&scene).unwrap_or_else(|e| panic!("{name}: reference: {e}"));
    let mut fast = Vec::new();
    for threads in [1, 2, 7] {
        let mut r = Renderer::new(threads).expect("thread pool");
        fast.push(
            r.render_frame(&scene)
                .unwrap_or_else(|e| panic!("{name}: fast ({threads} threads): {e}")),
        );
    }
    for (k, f) in fast.iter().enumerate().skip(1) {
        let same_pixels = f
            .image
            .pixels
            .iter()
            .zip(&fast[0].image.pixels)
            .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits));
        assert!(
            same_pixels && f.coverage == fast[0].coverage,
            "{name}: the fast renderer's output at {} threads differs from 1 thread",
            [1, 2, 7][k]
        );
    }
    let f = &fast[0];
    // Coverage.
    let clipped = clipped_triangles(&scene);
    let is_clipped = |id: u32| id != NO_TRIANGLE && clipped[id as usize];
    let mut mismatches = 0usize;
    let mut first = None;
    for (i, (&a, &b)) in reference.coverage.iter().zip(&f.coverage).enumerate() {
        if a != b && !is_clipped(a) && !is_clipped(b) {
            mismatches += 1;
            first.get_or_insert((i, a, b));
        }
    }
    // Colour.
    let enc = scene.output.encoding;
    let expected = common::encode_rgba8(&reference.image, enc);
    let actual = common::encode_rgba8(&f.image, enc);
    let max_allowed = if scene.render.shading == Shading::Phong {
        2
    } else {
        1
    };
    let d = common::compare_rgba8(&expected, &actual, w, h);
    eprintln!(
        "{name}: {w}x{h}, {} samples, {:?}: coverage mismatches {mismatches}, colour max {} mean {:.5} differing pixels {}",
        scene.output.samples, scene.render.shading, d.max, d.mean, d.count
    );
    if mismatches > 0 {
        let _ = common::write_triptych(&common::triptych_path(name), &expected, &actual, w, h);
        let (i, a, b) = first.unwrap_or_default();
        let s = scene.output.samples as usize;
        panic!(
            "{name}: {mismatches} samples owned by a different triangle; first at pixel ({}, {}) sample {}: reference {a}, fast {b}",
            (i / s) % w as usize,
            (i / s) / w as usize,
            i % s
        );
    }
    common::assert_images_close(name, &expected, &actual, w, h, max_allowed, MEAN_ALLOWED);
}

macro_rules! cases {
    ($($name:ident: $path:expr, $shading:expr, $size:expr;)*) => {$(
        #[test]
        fn $name() {
            check(stringify!($name), &root().join($path), $shading, $size);
        }
    )*};
}

const SMALL: Option<(u32, u32)> = Some((256, 256));
const WIDE: Option<(u32, u32)> = Some((480, 270));
use Shading::{Flat, Gouraud, Phong};

cases! {
    default_scene: "assets/scenes/default.toml", None, Some((320, 180));
    point: "assets/scenes/point.toml", None, SMALL;
    directional: "assets/scenes/directional.toml", None, SMALL;
    spot: "assets/scenes/spot.toml", None, SMALL;
    distributed: "assets/scenes/distributed.toml", None, SMALL;
    soft_shadows: "assets/scenes/soft-shadows.toml", None, SMALL;
    soft_shadows_one_sample: "tests/scenes/soft-one-sample.toml", None, SMALL;
    two_sided: "assets/scenes/two-sided.toml", None, SMALL;
    schlick: "assets/scenes/schlick.toml", None, SMALL;
    per_channel_shininess: "assets/scenes/per-channel-shininess.toml", None, SMALL;
    materials_grid: "assets/scenes/materials-grid.toml", None, SMALL;
    light_position: "assets/scenes/light-position.toml", None, SMALL;
    sphere_flat: "assets/scenes/bench/sphere.toml", Some(Flat), WIDE;
    sphere_gouraud: "assets/scenes/bench/sphere.toml", Some(Gouraud), WIDE;
    sphere_phong: "assets/scenes/bench/sphere.toml", Some(Phong), WIDE;
    bunny_flat: "assets/scenes/bench/bunny.toml", Some(Flat), WIDE;
    bunny_gouraud: "assets/scenes/bench/bunny.toml", Some(Gouraud), WIDE;
    bunny_phong: "assets/scenes/bench/bunny.toml", Some(Phong), WIDE;
    near_clipping: "tests/scenes/near-clipping.toml", None, None;
    orthographic: "tests/scenes/orthographic.toml", None, None;
    linear_interpolation: "tests/scenes/linear-interpolation.toml", None, None;
    multisample_4: "tests/scenes/msaa4.toml", None, None;
    multisample_16: "tests/scenes/msaa16.toml", None, None;
    cull_front_two_sided: "tests/scenes/cull-front.toml", None, None;
    shadows_flat: "tests/scenes/shadows.toml", Some(Flat), None;
    giant_triangles: "tests/scenes/giant.toml", None, None;
    fill_clipped_walls: "assets/scenes/bench/fill.toml", Some(Phong), Some((320, 180));
    shadows_gouraud: "tests/scenes/shadows.toml", Some(Gouraud), None;
    shadows_phong: "tests/scenes/shadows.toml", Some(Phong), None;
    diffuse_points: "tests/scenes/diffuse-points.toml", None, None;
    diffuse_points_gouraud: "tests/scenes/diffuse-points.toml", Some(Gouraud), None;
    phong_local_viewer: "tests/scenes/phong-local.toml", None, None;
    directional_diffuse: "assets/scenes/bench/directional-diffuse.toml", Some(Phong), Some((320, 180));
}

/// A linear image without coverage (`Dest::linear_image`, what the CLI renders for an
/// EXR) has the same pixels as `render_frame`'s, which comes with the coverage.
#[test]
fn linear_image_equals_the_frame_image() {
    let scene = Scene::load(&root().join("tests/scenes/msaa4.toml")).expect("scene");
    let frame = Renderer::new(2)
        .expect("pool")
        .render_frame(&scene)
        .expect("frame");
    let prepared = machband::Prepared::new(scene).expect("prepare");
    let mut image = machband::Image::default();
    Renderer::new(2)
        .expect("pool")
        .render(&prepared, machband::Dest::linear_image(&mut image))
        .expect("image");
    assert!(
        image == frame.image,
        "the linear image differs from render_frame's"
    );
}
