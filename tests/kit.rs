//! Tests of the image-test kit (`tests/common`): the figures of [`common::Diff`], the
//! RGBA8 encoding rules, the triptych file and the panic message of
//! [`common::assert_images_close`].

use crate::common;

use machband::output::Image;
use machband::scene::Encoding;

use common::{Diff, assert_images_close, compare_rgba8, encode_rgba8};

/// A w x h RGBA8 test pattern: every byte different-ish, alpha opaque.
fn pattern(w: u32, h: u32) -> Vec<u8> {
    let mut v = Vec::new();
    for y in 0..h {
        for x in 0..w {
            v.extend_from_slice(&[
                (x * 40) as u8,
                (y * 50) as u8,
                ((x + y) * 7 + 100) as u8,
                255,
            ]);
        }
    }
    v
}

#[test]
fn identical_buffers_do_not_differ() {
    let a = pattern(5, 3);
    let d = compare_rgba8(&a, &a, 5, 3);
    assert_eq!(
        d,
        Diff {
            max: 0,
            mean: 0.0,
            count: 0,
            width: 5,
            height: 3
        },
        "identical buffers"
    );
}

#[test]
fn one_level_in_one_channel_of_one_pixel() {
    let (w, h) = (4, 3);
    let a = pattern(w, h);
    for delta in [1i16, -1] {
        let mut b = a.clone();
        let i = (2 * w as usize + 1) * 4 + 2; // pixel (1, 2), blue
        b[i] = (i16::from(b[i]) + delta) as u8;
        let d = compare_rgba8(&a, &b, w, h);
        // mean = 1 level / (4 x 3 pixels x 4 channels) = 1/48.
        assert_eq!(
            d,
            Diff {
                max: 1,
                mean: 1.0 / 48.0,
                count: 1,
                width: w,
                height: h
            },
            "one-level shift by {delta}"
        );
    }
}

#[test]
fn count_is_pixels_not_channels_and_max_is_absolute() {
    let (w, h) = (2, 2);
    let a = vec![100u8; 16];
    let mut b = a.clone();
    b[0] = 90; // pixel 0: -10 in red ...
    b[1] = 103; // ... and +3 in green
    b[15] = 99; // pixel 3: -1 in alpha
    let d = compare_rgba8(&a, &b, w, h);
    assert_eq!(d.max, 10, "{d:?}");
    assert_eq!(d.count, 2, "{d:?}");
    assert_eq!(d.mean, 14.0 / 16.0, "{d:?}");
}

#[test]
fn encoding_rules() {
    let img = Image {
        width: 3,
        height: 1,
        pixels: vec![
            [0.5, 1.2, -0.1, 1.0],
            [0.2, 0.0031308, 1.0, 0.5],
            [f32::NAN, 0.0, 0.25, 0.0],
        ],
    };
    // direct: round(clamp(c, 0, 1) * 255); 0.5 * 255 = 127.5 rounds up, 0.2 * 255 = 51.
    assert_eq!(
        encode_rgba8(&img, Encoding::Direct),
        vec![128, 255, 0, 255, 51, 1, 255, 128, 0, 0, 64, 0],
        "direct"
    );
    // srgb of 0.5 = 1.055 * 0.5^(1/2.4) - 0.055 = 0.73536 -> 187.52 -> 188;
    // 0.2 -> 0.48453 -> 123.56 -> 124; 0.0031308 -> 12.92 * it = 0.04045 -> 10.3 -> 10;
    // 0.25 -> 0.53709 -> 136.96 -> 137. Alpha is not curved.
    assert_eq!(
        encode_rgba8(&img, Encoding::Srgb),
        vec![188, 255, 0, 255, 124, 10, 255, 128, 0, 0, 137, 0],
        "srgb"
    );
}

#[test]
fn triptych_has_expected_difference_and_actual_side_by_side() {
    let (w, h) = (3, 2);
    let a = pattern(w, h);
    let mut b = a.clone();
    b[4] += 1; // pixel (1, 0), red, one level
    let path = common::triptych_path("kit-self-test");
    common::write_triptych(&path, &a, &b, w, h).expect("write the triptych");
    let (t, tw, th) = common::read_png_rgba8(&path).expect("read the triptych back");
    assert_eq!((tw, th), (3 * w, h), "triptych size");
    let px = |x: u32, y: u32| {
        let i = ((y * tw + x) * 4) as usize;
        [t[i], t[i + 1], t[i + 2], t[i + 3]]
    };
    let src = |buf: &[u8], x: u32, y: u32| {
        let i = ((y * w + x) * 4) as usize;
        [buf[i], buf[i + 1], buf[i + 2], buf[i + 3]]
    };
    for y in 0..h {
        for x in 0..w {
            assert_eq!(px(x, y), src(&a, x, y), "expected panel at ({x}, {y})");
            assert_eq!(
                px(2 * w + x, y),
                src(&b, x, y),
                "actual panel at ({x}, {y})"
            );
            let want = if (x, y) == (1, 0) {
                [16, 0, 0, 255]
            } else {
                [0, 0, 0, 255]
            };
            assert_eq!(px(w + x, y), want, "difference panel at ({x}, {y})");
        }
    }
}

#[test]
fn close_images_pass() {
    let (w, h) = (10, 10);
    let a = pattern(w, h);
    let mut b = a.clone();
    b[0] += 1; // max 1, mean 1/400 = 0.0025
    let d = assert_images_close("kit-close", &a, &b, w, h, 1, 0.01);
    assert_eq!((d.max, d.count), (1, 1), "{d:?}");
}

/// Out of tolerance (by max, then by mean): a panic that gives the figures, the
/// tolerances and the triptych's path, and the triptych exists.
#[test]
fn images_out_of_tolerance_panic_with_the_figures() {
    let (w, h) = (10, 10);
    let a = pattern(w, h);
    let mut by_max = a.clone();
    by_max[0] += 2; // max 2 > 1, mean 0.005
    let mut by_mean = a.clone();
    for px in by_mean.chunks_exact_mut(4).take(20) {
        px[1] += 1; // max 1, mean 20/400 = 0.05 > 0.01
    }
    for (name, b, figures) in [
        (
            "kit-out-by-max",
            &by_max,
            "max 2 (allowed 1), mean 0.005000 (allowed 0.01), 1 of 100 pixels",
        ),
        (
            "kit-out-by-mean",
            &by_mean,
            "max 1 (allowed 1), mean 0.050000 (allowed 0.01), 20 of 100 pixels",
        ),
    ] {
        let path = common::triptych_path(name);
        let _ = std::fs::remove_file(&path);
        let result = std::panic::catch_unwind(|| {
            assert_images_close(name, &a, b, w, h, 1, 0.01);
        });
        let payload = result.expect_err("out of tolerance must panic");
        let msg = payload
            .downcast_ref::<String>()
            .cloned()
            .unwrap_or_else(|| String::from("<not a String>"));
        assert!(
            msg.contains(figures),
            "{name}: message lacks {figures:?}: {msg}"
        );
        assert!(
            msg.contains(&path.display().to_string()),
            "{name}: message lacks the triptych path {}: {msg}",
            path.display()
        );
        assert!(path.is_file(), "{name}: no triptych at {}", path.display());
    }
}
