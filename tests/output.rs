//! Tests of image output (`machband::output`): the direct and sRGB byte encodings of known
//! values, PNG and EXR round trips (EXR keeps unclamped HDR values exactly), and atomic
//! writes: a failed write leaves the previous file as it was and no temporary file behind.

use std::path::{Path, PathBuf};

use machband::output::{Image, read_exr, read_png, write_atomically, write_image};
use machband::scene::Encoding;
use machband::{Error, Frame};

/// A fresh, empty folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "machband-output-test-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read scratch folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn one_row(values: &[[f32; 4]]) -> Image {
    Image {
        width: values.len() as u32,
        height: 1,
        pixels: values.to_vec(),
    }
}

#[test]
fn direct_encoding_rounds_clamped_values() {
    let values = [
        0.0,
        1.0,
        0.5,
        -1.0,
        2.0,
        f32::NAN,
        0.25,
        1.0 / 255.0,
        0.499 / 255.0,
    ];
    // round(clamp(c, 0, 1) * 255); NaN writes 0. 0.5 * 255 = 127.5 rounds away from zero.
    let want = [0u8, 255, 128, 0, 255, 0, 64, 1, 0];
    let img = one_row(&values.map(|c| [c, c, c, c]));
    let bytes = img.to_rgba8(Encoding::Direct);
    let got: Vec<u8> = bytes.chunks(4).map(|p| p[0]).collect();
    assert_eq!(got, want, "direct bytes of {values:?}");
    assert!(
        bytes
            .chunks(4)
            .all(|p| p[0] == p[1] && p[1] == p[2] && p[2] == p[3])
    );
}

#[test]
fn srgb_encoding_applies_the_transfer_curve_to_colour_not_alpha() {
    // Known values of the sRGB curve times 255: 0.5 -> 187.516, 0.18 -> 117.646,
    // 0.001 -> 3.295 (linear segment), 0.0031308 -> 10.315 (the joint), 0.05 -> 63.189,
    // 0.75 -> 224.610.
    let values = [0.0, 1.0, 0.5, 0.18, 0.001, 0.0031308, 0.05, 0.75, 2.0, -0.5];
    let want = [0u8, 255, 188, 118, 3, 10, 63, 225, 255, 0];
    let img = one_row(&values.map(|c| [c, c, c, 0.5]));
    let bytes = img.to_rgba8(Encoding::Srgb);
    let got: Vec<u8> = bytes.chunks(4).map(|p| p[0]).collect();
    assert_eq!(got, want, "sRGB bytes of {values:?}");
    assert!(
        bytes.chunks(4).all(|p| p[3] == 128),
        "alpha stays direct: {bytes:?}"
    );
}

#[test]
fn png_round_trip_keeps_the_bytes() {
    let dir = scratch("png");
    let (w, h) = (7u32, 5u32);
    let pixels = (0..w * h)
        .map(|i| {
            let f = i as f32 / (w * h) as f32;
            [f, 1.0 - f, f * f, 1.0]
        })
        .collect();
    let img = Image {
        width: w,
        height: h,
        pixels,
    };
    for encoding in [Encoding::Direct, Encoding::Srgb] {
        let path = dir.join("round.PNG"); // the extension is case-insensitive
        write_image(&img, &path, encoding).expect("write png");
        let back = read_png(&path).expect("read png");
        assert_eq!((back.width, back.height), (w, h));
        assert_eq!(
            back.to_rgba8(Encoding::Direct),
            img.to_rgba8(encoding),
            "{encoding:?}: bytes read back"
        );
    }
    assert_eq!(entries(&dir), vec!["round.PNG"], "no temporary files left");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn exr_round_trip_keeps_unclamped_values() {
    let dir = scratch("exr");
    let img = Image {
        width: 3,
        height: 2,
        pixels: vec![
            [2.5, -0.25, 1e4, 1.0],
            [1e-8, 0.0, 1.0, 0.5],
            [65504.0, 1e30, -3.0, 1.0],
            [0.1, 0.2, 0.3, 1.0],
            [f32::INFINITY, 7.0, 0.333_333_34, 1.0],
            [0.0, 0.0, 0.0, 0.0],
        ],
    };
    let path = dir.join("hdr.exr");
    // The encoding applies to PNG only.
    write_image(&img, &path, Encoding::Srgb).expect("write exr");
    let back = read_exr(&path).expect("read exr");
    assert_eq!(back, img, "EXR values read back");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rendered-size EXR (many PIZ blocks, compressed on several threads) is lossless to
/// the bit, NaN and signed zero included, and its file bytes are the same every time
/// (blocks are written in order however the threads finish).
#[test]
fn exr_is_lossless_to_the_bit_and_the_same_bytes_every_time() {
    let dir = scratch("exr-piz");
    let (w, h) = (301u32, 517u32);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let pixels = (0..w * h)
        .map(|i| {
            let mut v = [0f32; 4];
            for c in &mut v {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                // Smooth areas (a gradient) and noise (random bits), as renders have.
                *c = if i % 7 < 4 {
                    (i % w) as f32 / w as f32
                } else {
                    f32::from_bits(state as u32)
                };
            }
            v
        })
        .collect();
    let img = Image {
        width: w,
        height: h,
        pixels,
    };
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    write_image(&img, &a, Encoding::Direct).expect("write exr");
    write_image(&img, &b, Encoding::Direct).expect("write exr");
    let (fa, fb) = (std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
    assert!(
        fa == fb,
        "two writes of one image differ ({} and {} bytes)",
        fa.len(),
        fb.len()
    );
    let back = read_exr(&a).expect("read exr");
    let differ = back
        .pixels
        .iter()
        .zip(&img.pixels)
        .filter(|(x, y)| x.map(f32::to_bits) != y.map(f32::to_bits))
        .count();
    assert_eq!(
        (back.width, back.height, differ),
        (w, h, 0),
        "pixels read back differently"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn failed_writes_leave_the_previous_file_intact() {
    let dir = scratch("atomic");
    let path = dir.join("frame.png");
    let good = one_row(&[[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]]);
    write_image(&good, &path, Encoding::Direct).expect("write the first file");
    let before = std::fs::read(&path).expect("read the first file");

    // A write that fails half way through.
    let r = write_atomically(&path, |w| {
        use std::io::Write;
        w.write_all(b"half a file")
            .expect("write to the temporary file");
        Err(Error::Invalid(String::from("simulated failure")))
    });
    assert!(r.is_err(), "the failure is reported");
    assert_eq!(
        std::fs::read(&path).expect("read"),
        before,
        "after a failed write"
    );

    // An image the encoder rejects (zero size), and one whose pixels do not match its size.
    let empty = Image {
        width: 0,
        height: 0,
        pixels: vec![],
    };
    let e = write_image(&empty, &path, Encoding::Direct);
    assert!(e.is_err(), "zero-size PNG: {e:?}");
    let bad = Image {
        width: 3,
        height: 3,
        pixels: vec![[0.0; 4]; 2],
    };
    let e = write_image(&bad, &path, Encoding::Direct);
    assert!(e.is_err(), "mismatched pixel count");
    assert_eq!(
        std::fs::read(&path).expect("read"),
        before,
        "after failed encodes"
    );

    // An unknown extension names the path and the supported ones.
    let tiff = dir.join("frame.tiff");
    let msg = write_image(&good, &tiff, Encoding::Direct)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        msg.contains("frame.tiff") && msg.contains(".png") && msg.contains(".exr"),
        "unsupported extension message: {msg:?}"
    );
    // A folder that does not exist: an I/O error naming the file.
    let missing = dir.join("no-such-folder").join("x.png");
    match write_image(&good, &missing, Encoding::Direct) {
        Err(Error::Io { file, .. }) => assert_eq!(file, missing),
        other => panic!("write into a missing folder: {other:?}"),
    }

    assert_eq!(
        entries(&dir),
        vec!["frame.png"],
        "nothing but the good file is left"
    );
    // A successful write replaces the file.
    let other = one_row(&[[0.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]]);
    write_image(&other, &path, Encoding::Direct).expect("replace the file");
    let back = read_png(&path).expect("read");
    assert_eq!(
        back.to_rgba8(Encoding::Direct),
        other.to_rgba8(Encoding::Direct)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn frame_coverage_is_pixel_major() {
    let f = Frame {
        image: Image::filled(3, 2, [0.0, 0.0, 0.0, 1.0]),
        samples: 4,
        coverage: (0..24).collect(),
    };
    assert_eq!(f.coverage_at(0, 0, 0), 0);
    assert_eq!(f.coverage_at(2, 0, 3), 11);
    assert_eq!(f.coverage_at(1, 1, 2), 18);
    assert_eq!(f.image.pixel(2, 1), [0.0, 0.0, 0.0, 1.0]);
}
