//! Tiles through the binary: `render --tile I/N` and `--region` files stitched back by
//! `machband stitch` are byte for byte the file of the whole-frame render (PNG and EXR,
//! both renderers, multisampling and shadows); the bad inputs (a region outside the frame
//! or empty, a tile index >= N, a stitch of tiles that overlap, leave a gap, differ in
//! frame size or come from another render) fail with exit code 2, one error line, and
//! write nothing.

use crate::common;

use std::path::Path;

use common::{bad_input, ok, scratch};

const SHADOWS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scenes/shadows.toml");

fn same_file(dir: &Path, a: &str, b: &str) {
    let (x, y) = (
        std::fs::read(dir.join(a)).expect("read"),
        std::fs::read(dir.join(b)).expect("read"),
    );
    let first = x.iter().zip(&y).position(|(p, q)| p != q);
    assert!(
        x == y,
        "{a} ({} bytes) and {b} ({} bytes) differ, first at byte {first:?}",
        x.len(),
        y.len()
    );
}

#[test]
fn stitched_tiles_are_the_whole_frames_bytes() {
    let dir = scratch("stitch");
    let cases: &[(&str, &str, &str, u32)] = &[
        ("fast", "png", "4", 3),
        ("fast", "exr", "16", 4),
        ("fast", "png", "1", 7),
        ("reference", "png", "4", 2),
        ("reference", "exr", "1", 3),
    ];
    for &(renderer, ext, samples, n) in cases {
        let base = [
            "render",
            SHADOWS,
            "--renderer",
            renderer,
            "--samples",
            samples,
        ];
        let whole = format!("whole-{renderer}-{samples}.{ext}");
        let mut args = base.to_vec();
        args.extend(["-o", &whole]);
        ok(&dir, &args);
        let names: Vec<String> = (0..n)
            .map(|i| format!("t{i}-{renderer}-{samples}.{ext}"))
            .collect();
        for (i, name) in names.iter().enumerate() {
            let tile = format!("{i}/{n}");
            let mut args = base.to_vec();
            args.extend(["--tile", &tile, "-o", name]);
            ok(&dir, &args);
        }
        let out = format!("stitched-{renderer}-{samples}.{ext}");
        let mut args = vec!["stitch", "-o", &out];
        // Any order.
        args.extend(names.iter().rev().map(String::as_str));
        ok(&dir, &args);
        same_file(&dir, &whole, &out);
    }
    // Regions with edges inside the renderer's tiles (a 200x150 frame, 4 samples).
    let regions = [
        "0,0,37,150",
        "37,0,200,61",
        "37,61,111,150",
        "111,61,200,150",
    ];
    for (k, r) in regions.iter().enumerate() {
        let name = format!("r{k}.png");
        ok(
            &dir,
            &[
                "render",
                SHADOWS,
                "--samples",
                "4",
                "--region",
                r,
                "-o",
                &name,
            ],
        );
    }
    ok(
        &dir,
        &[
            "stitch",
            "-o",
            "regions.png",
            "r0.png",
            "r1.png",
            "r2.png",
            "r3.png",
        ],
    );
    same_file(&dir, "whole-fast-4.png", "regions.png");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An EXR rendered in bands as it is written (`--band-rows`, what a frame too large for
/// the memory gets) is the whole render's bytes, for bands that cut the renderer's tiles,
/// and for a tile rendered in bands.
#[test]
fn an_exr_rendered_in_bands_is_the_whole_renders_bytes() {
    let dir = scratch("bands");
    let base = [
        "render",
        SHADOWS,
        "--samples",
        "4",
        "--width",
        "333",
        "--height",
        "251",
    ];
    let run = |extra: &[&str], out: &str| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        args.extend(["-o", out]);
        ok(&dir, &args);
    };
    run(&[], "whole.exr");
    for rows in ["7", "64", "100", "251"] {
        let out = format!("bands-{rows}.exr");
        run(&["--band-rows", rows], &out);
        same_file(&dir, "whole.exr", &out);
    }
    run(&["--tile", "0/2"], "t0.exr");
    run(&["--tile", "1/2", "--band-rows", "40"], "t1.exr");
    ok(&dir, &["stitch", "-o", "stitched.exr", "t0.exr", "t1.exr"]);
    same_file(&dir, "whole.exr", "stitched.exr");
    let mut args = base.to_vec();
    args.extend(["--band-rows", "64", "-o", "no.png"]);
    bad_input(&dir, &args, "only an EXR");
    assert!(!dir.join("no.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_regions_tiles_and_stitches_fail_with_code_2_and_write_nothing() {
    let dir = scratch("bad");
    let r = |region: &str, out: &str| {
        ok(&dir, &["render", SHADOWS, "--region", region, "-o", out]);
    };
    r("0,0,200,100", "top.png");
    r("0,100,200,150", "bottom.png");
    r("0,90,200,150", "lower.png");
    r("0,0,200,100", "top.exr");
    ok(
        &dir,
        &[
            "render",
            SHADOWS,
            "--width",
            "100",
            "--region",
            "0,100,100,150",
            "-o",
            "narrow.png",
        ],
    );
    ok(
        &dir,
        &[
            "render",
            SHADOWS,
            "--shading",
            "flat",
            "--region",
            "0,100,200,150",
            "-o",
            "flat.png",
        ],
    );
    ok(&dir, &["render", SHADOWS, "-o", "whole.png"]);
    let before = b"an older image that must stay".to_vec();
    std::fs::write(dir.join("keep.png"), &before).expect("write");
    let renders: &[(&[&str], &str)] = &[
        (&["--region", "0,0,201,10"], "outside the 200x150 frame"),
        (&["--region", "10,0,10,10"], "empty"),
        (&["--region", "1,2,3"], "X0,Y0,X1,Y1"),
        (&["--tile", "3/3"], "tile 3/3"),
        (&["--tile", "0/0"], "tile 0/0"),
        (&["--tile", "1-3"], "I/N"),
        (&["--tile", "0/151"], "151 tiles"),
    ];
    for (extra, needle) in renders {
        let mut args = vec!["render", SHADOWS, "-o", "keep.png"];
        args.extend_from_slice(extra);
        bad_input(&dir, &args, needle);
    }
    let stitches: &[(&[&str], &str)] = &[
        (&["top.png", "lower.png"], "overlaps"),
        (&["top.png"], "gap"),
        (&["top.png", "narrow.png"], "100x150 frame"),
        (&["top.png", "flat.png"], "another scene"),
        (&["top.png", "whole.png"], "not a tile"),
        (&["top.exr", "bottom.png"], "both PNG or both EXR"),
    ];
    for (tiles, needle) in stitches {
        let mut args = vec!["stitch", "-o", "keep.png"];
        args.extend_from_slice(tiles);
        bad_input(&dir, &args, needle);
    }
    assert_eq!(
        std::fs::read(dir.join("keep.png")).expect("read"),
        before,
        "a failed run changed keep.png"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .expect("list")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporary files left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tile file records the render it is part of by what decides its pixels, the scene as
/// loaded: tiles rendered before and after an edit of an OBJ file the scene names are
/// from different renders, though the scene file's text is the same.
#[test]
fn tiles_from_before_and_after_a_model_edit_do_not_stitch() {
    let dir = scratch("model-edit");
    let scene = "format = 1\n\n[output]\nwidth = 64\nheight = 48\n\n[camera]\neye = [0, 0, 3]\n\n\
                 [[light]]\nposition = [0, 0, 1, 0]\n\n\
                 [[mesh]]\nobj = \"tri.obj\"\n";
    std::fs::write(dir.join("s.toml"), scene).expect("write scene");
    let model = |top: f64| format!("v -1 -1 0\nv 1 -1 0\nv 0 {top} 0\nf 1 2 3\n");
    let obj = dir.join("tri.obj");
    std::fs::write(&obj, model(1.0)).expect("write model");
    ok(&dir, &["render", "s.toml", "--tile", "0/2", "-o", "a0.png"]);
    ok(&dir, &["render", "s.toml", "--tile", "1/2", "-o", "a1.png"]);
    ok(&dir, &["stitch", "-o", "a.png", "a0.png", "a1.png"]);
    std::fs::write(&obj, model(0.9)).expect("edit model");
    ok(&dir, &["render", "s.toml", "--tile", "1/2", "-o", "b1.png"]);
    bad_input(
        &dir,
        &["stitch", "-o", "b.png", "a0.png", "b1.png"],
        "another scene",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
