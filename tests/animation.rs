//! Animation: the scene of each frame (`machband::internals::anim`) and frame ranges through
//! the binary. A frame rendered alone is byte for byte the same frame rendered in a range
//! (and as stitched tiles), and the same as the frame's scene prepared afresh through the
//! library (the CLI prepares once per run and updates the prepared scene per frame); keys
//! interpolate linearly and the turntable orbits the eye;
//! `--skip-existing` leaves existing frames; a bad frame spec or animation key is a
//! one-line error naming it, with exit code 2 and no file written.

use crate::common;

use std::path::{Path, PathBuf};

use common::{bad_input, ok, scratch};

use glam::DVec3;
use machband::scene::Animated;
use machband::scene::LightPosition;

const TURNTABLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/scenes/animation/turntable.toml"
);

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A small copy of the turntable scene (64 x 48) in `dir`.
fn small_turntable(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(TURNTABLE).expect("scene");
    let text = text
        .replace("width = 320", "width = 64")
        .replace("height = 240", "height = 48");
    let path = dir.join("tt.toml");
    std::fs::write(&path, text).expect("write");
    path
}

#[test]
fn frames_interpolate_their_keys_and_the_turntable_orbits() {
    let a = Animated::load(Path::new(TURNTABLE)).expect("loads");
    assert_eq!((a.animation.frames, a.animation.turntable), (24, true));
    let first = a.frame(1).expect("frame 1");
    assert_eq!(
        first.camera.eye, a.scene.camera.eye,
        "frame 1 is the still's camera"
    );
    let f13 = a.frame(13).expect("frame 13");
    // Half a turn about +y around the target (0, 0.5, 0): eye (0, 3, 7) -> (0, 3, -7).
    let want = DVec3::new(0.0, 3.0, -7.0);
    assert!(
        (f13.camera.eye - want).length() < 1e-12,
        "frame 13 eye {}",
        f13.camera.eye
    );
    // Light 0's diffuse: white at 1, (1, 0.5, 0.1) at 24; frame 13 is 12/23 of the way.
    let t = 12.0 / 23.0;
    let d = DVec3::ONE + (DVec3::new(1.0, 0.5, 0.1) - DVec3::ONE) * t;
    assert_eq!(f13.lights[0].diffuse, d);
    assert!(matches!(f13.lights[0].position, LightPosition::Point(_)));
    // The keyed sphere moved and grew; the teapot (not keyed) is untouched.
    assert_ne!(f13.meshes[1].positions, first.meshes[1].positions);
    assert_eq!(f13.meshes[0].positions, first.meshes[0].positions);
    let e = a.frame(25).expect_err("frame 25").to_string();
    assert!(e.contains("frame 25") && e.contains("1-24"), "{e}");
    // A still has one frame.
    let still = Animated::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/point.toml"
    )))
    .expect("loads");
    assert_eq!(still.animation.frames, 1);
}

#[test]
fn a_frame_alone_is_the_same_bytes_as_in_a_range_and_as_tiles() {
    let dir = scratch("alone");
    let scene = small_turntable(&dir);
    let scene = scene.to_str().expect("utf-8");
    let out = ok(
        &dir,
        &["render", scene, "--frames", "1-24x5,24", "-o", "r_###.png"],
    );
    assert_eq!(out.lines().count(), 6, "{out}");
    let range: Vec<Vec<u8>> = [1, 6, 11, 16, 21, 24]
        .iter()
        .map(|f| read(&dir, &format!("r_{f:03}.png")))
        .collect();
    assert!(
        range.windows(2).all(|w| w[0] != w[1]),
        "frames should differ"
    );
    for (k, f) in [1, 6, 11, 16, 21, 24].iter().enumerate() {
        ok(
            &dir,
            &[
                "render",
                scene,
                "--frames",
                &f.to_string(),
                "-o",
                "alone_##.png",
            ],
        );
        let alone = read(&dir, &format!("alone_{f:02}.png"));
        assert!(
            alone == range[k],
            "frame {f} alone differs from frame {f} in the range"
        );
    }
    // Frame 11 in two tiles, stitched.
    for i in 0..2 {
        let tile = format!("{i}/2");
        ok(
            &dir,
            &[
                "render",
                scene,
                "--frames",
                "11",
                "--tile",
                &tile,
                "-o",
                &format!("t{i}_#.exr"),
            ],
        );
    }
    ok(&dir, &["render", scene, "--frames", "11", "-o", "w_#.exr"]);
    ok(&dir, &["stitch", "-o", "s.exr", "t0_11.exr", "t1_11.exr"]);
    assert!(
        read(&dir, "s.exr") == read(&dir, "w_11.exr"),
        "stitched frame 11 differs"
    );
    // Tiles of different frames are different renders.
    ok(
        &dir,
        &[
            "render", scene, "--frames", "12", "--tile", "1/2", "-o", "t1_#.exr",
        ],
    );
    bad_input(
        &dir,
        &["stitch", "-o", "x.exr", "t0_11.exr", "t1_12.exr"],
        "another scene",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The CLI prepares the scene once per run and takes each frame's changes in place: a
/// range's frames (camera on a turntable, a light moving and changing colour, a mesh
/// moving, growing and turning, with shadows and 4 samples) are, pixel for pixel, the
/// library's render of each frame's scene prepared from scratch.
#[test]
fn a_range_is_the_frames_prepared_afresh() {
    let dir = scratch("afresh");
    let text = std::fs::read_to_string(small_turntable(&dir)).expect("scene");
    // Key the light's position and the teapot's turn too.
    let text = text
        .replace(
            "light = [{ index = 0, diffuse = [1.0, 1.0, 1.0] }]",
            "light = [{ index = 0, diffuse = [1.0, 1.0, 1.0], position = [3.0, 5.0, 4.0, 1.0] }]",
        )
        .replace(
            "light = [{ index = 0, diffuse = [1.0, 0.5, 0.1] }]",
            "light = [{ index = 0, diffuse = [1.0, 0.5, 0.1], position = [-4.0, 3.0, 2.0, 1.0] }]",
        )
        .replace(
            "mesh = [{ index = 1, translate = [-1.5, 0.3, 1.0], scale = 1.0 }]",
            "mesh = [{ index = 1, translate = [-1.5, 0.3, 1.0], scale = 1.0 }, \
             { index = 0, rotate_deg = [0.0, 0.0, 0.0] }]",
        )
        .replace(
            "mesh = [{ index = 1, translate = [1.5, 0.6, 1.0], scale = 2.0 }]",
            "mesh = [{ index = 1, translate = [1.5, 0.6, 1.0], scale = 2.0 }, \
             { index = 0, rotate_deg = [0.0, 270.0, 0.0] }]",
        );
    assert_eq!(text.matches("rotate_deg").count(), 2, "the keys were added");
    let path = dir.join("moving.toml");
    std::fs::write(&path, &text).expect("write");
    let scene = path.to_str().expect("utf-8");
    let frames = [1, 5, 9, 13, 17, 21, 24];
    ok(
        &dir,
        &["render", scene, "--frames", "1-24x4,24", "-o", "m_##.png"],
    );
    let a = Animated::load(&path).expect("loads");
    let mut renderer = machband::Renderer::new(2).expect("pool");
    for f in frames {
        let fresh = a.frame(f).expect("frame");
        let (w, h) = (fresh.output.width, fresh.output.height);
        let prepared = machband::Prepared::new(fresh).expect("prepare");
        let mut want = machband::Rgba8Image::default();
        renderer
            .render(&prepared, machband::Dest::image(&mut want))
            .expect("render");
        let want = want.pixels;
        let (got, gw, gh) =
            common::read_png_rgba8(&dir.join(format!("m_{f:02}.png"))).expect("frame file");
        assert_eq!((gw, gh), (w, h));
        assert!(
            got == want.concat(),
            "frame {f} of the range differs from the frame's scene prepared afresh"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn skip_existing_leaves_frames_that_exist() {
    let dir = scratch("skip");
    let scene = small_turntable(&dir);
    let scene = scene.to_str().expect("utf-8");
    std::fs::write(dir.join("f_2.png"), b"kept").expect("write");
    let out = ok(
        &dir,
        &[
            "render",
            scene,
            "--frames",
            "1-3",
            "--skip-existing",
            "-o",
            "f_#.png",
        ],
    );
    assert!(out.contains("f_2.png: exists, skipped"), "{out}");
    assert_eq!(read(&dir, "f_2.png"), b"kept");
    assert!(dir.join("f_1.png").exists() && dir.join("f_3.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_frame_specs_and_keys_fail_with_code_2_and_write_nothing() {
    let dir = scratch("bad");
    let scene = small_turntable(&dir);
    let scene = scene.to_str().expect("utf-8");
    for (spec, needle) in [
        ("0", "frame 0 is outside the scene's frames 1-24"),
        ("25", "outside"),
        ("20-30", "frame 25"),
        ("3-1", "empty"),
        ("1-5x0", "empty"),
        ("abc", "'abc'"),
        ("", "''"),
        ("1,,2", "'1,,2'"),
    ] {
        bad_input(
            &dir,
            &["render", scene, "--frames", spec, "-o", "b_#.png"],
            needle,
        );
    }
    bad_input(
        &dir,
        &["render", scene, "--frames", "1-2", "-o", "one.png"],
        "put #",
    );
    let still = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/point.toml");
    bad_input(
        &dir,
        &["render", still, "--frames", "2", "-o", "b_#.png"],
        "frames 1-1",
    );
    let base = std::fs::read_to_string(scene).expect("read");
    let keys: &[(&str, &str, &str)] = &[
        ("frame = 24\n", "frame = 25\n", "frame"),
        (
            "index = 0, diffuse = [1.0, 0.5",
            "index = 1, diffuse = [1.0, 0.5",
            "index",
        ),
        ("frame = 24\n", "frame = 1\n", "both key frame 1"),
        ("frames = 24\n", "", "missing `frames`"),
        (
            "light = [{ index = 0, diffuse = [1.0, 1.0, 1.0] }]",
            "light = [{ index = 0, position = [0.0, 1.0, 0.0, 0.0] }]",
            "w = 0",
        ),
        (
            "light = [{ index = 0, diffuse = [1.0, 1.0, 1.0] }]",
            "camera = { ortho_height = 3.0 }",
            "ortho_height",
        ),
        ("scale = 2.0", "scale = 0.0", "scale"),
        ("turntable = true", "turntable = true\nloop = true", "loop"),
    ];
    for (from, to, needle) in keys {
        assert!(base.contains(from), "{from}");
        std::fs::write(dir.join("bad.toml"), base.replacen(from, to, 1)).expect("write");
        bad_input(
            &dir,
            &["render", "bad.toml", "--frames", "1", "-o", "b_#.png"],
            needle,
        );
    }
    let written: Vec<_> = std::fs::read_dir(&dir)
        .expect("list")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    assert!(written.is_empty(), "files written: {written:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
