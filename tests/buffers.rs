//! Rendering into a caller's buffers: 8-bit RGBA or BGRA with a row stride, linear f32
//! with a stride, give exactly the bytes of the renderer's own images, leave the bytes
//! between rows alone, and refuse a buffer that does not fit; a renderer on the caller's
//! rayon pool, or on the current one, gives the same bytes as one with its own threads.

use std::path::Path;
use std::sync::Arc;

use machband::scene::Encoding;
use machband::{Dest, Error, Image, PixelLayout, Prepared, Region, Renderer, Rgba8Image, Scene};

fn scene() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/msaa4.toml");
    let mut s = Scene::load(&path).expect("scene");
    // Not a multiple of the 64-pixel tile either way.
    s.output.width = 150;
    s.output.height = 70;
    s
}

/// Rows of `w` 4-byte pixels taken out of a strided buffer.
fn unpad(bytes: &[u8], w: usize, h: usize, stride: usize) -> Vec<u8> {
    (0..h)
        .flat_map(|y| bytes[y * stride..][..w * 4].to_vec())
        .collect()
}

#[test]
fn strided_rgba_and_bgra_bytes_are_the_rgba8_image() {
    let s = scene();
    let (w, h) = (s.output.width as usize, s.output.height as usize);
    let mut r = Renderer::new(2).expect("pool");
    let expected = r.render_rgba8(&s).expect("rgba8");
    let expected: Vec<u8> = expected.pixels.as_flattened().to_vec();
    let p = Prepared::new(s.clone()).expect("prepare");
    let stride = w * 4 + 12;
    for bgra in [false, true] {
        // Exactly as long as needed: no padding after the last row.
        let mut buf = vec![0xa5u8; (h - 1) * stride + w * 4];
        let layout = PixelLayout {
            width: w as u32,
            height: h as u32,
            stride,
        };
        let enc = s.output.encoding;
        let dest = if bgra {
            Dest::bgra8(&mut buf, layout, enc)
        } else {
            Dest::rgba8(&mut buf, layout, enc)
        };
        r.render(&p, dest).expect("render");
        for y in 0..h - 1 {
            let pad = &buf[y * stride + w * 4..(y + 1) * stride];
            assert!(
                pad.iter().all(|&b| b == 0xa5),
                "row {y}'s padding was written"
            );
        }
        let mut got = unpad(&buf, w, h, stride);
        if bgra {
            got.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
        }
        let differing = got.iter().zip(&expected).filter(|(a, b)| a != b).count();
        assert_eq!(
            differing, 0,
            "BGRA {bgra}: {differing} bytes differ from render_rgba8"
        );
    }
}

#[test]
fn strided_floats_are_the_linear_image() {
    let s = scene();
    let (w, h) = (s.output.width as usize, s.output.height as usize);
    let mut r = Renderer::new(2).expect("pool");
    let expected = r.render_frame(&s).expect("image").image;
    let p = Prepared::new(s.clone()).expect("prepare");
    let stride_floats = w * 4 + 8;
    let mut buf = vec![-7.0f32; (h - 1) * stride_floats + w * 4];
    let layout = PixelLayout {
        width: w as u32,
        height: h as u32,
        stride: stride_floats * 4,
    };
    r.render(&p, Dest::linear(&mut buf, layout))
        .expect("render");
    let mut differing = 0;
    for y in 0..h {
        let row = &buf[y * stride_floats..][..w * 4];
        let want = expected.pixels[y * w..][..w].as_flattened();
        differing += row
            .iter()
            .zip(want)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        if y + 1 < h {
            assert!(
                buf[y * stride_floats + w * 4..(y + 1) * stride_floats]
                    .iter()
                    .all(|&f| f == -7.0)
            );
        }
    }
    assert_eq!(
        differing, 0,
        "{differing} floats differ from render_frame's image"
    );
}

#[test]
fn buffers_that_do_not_fit_are_errors() {
    let s = scene();
    let (w, h) = (s.output.width, s.output.height);
    let p = Prepared::new(s.clone()).expect("prepare");
    let mut r = Renderer::new(1).expect("pool");
    let row = w as usize * 4;
    let cases = [
        (
            PixelLayout::packed(w, h, 4),
            row * h as usize - 1,
            "at least",
        ),
        (
            PixelLayout {
                width: w,
                height: h,
                stride: row - 4,
            },
            row * h as usize,
            "stride",
        ),
        (
            PixelLayout {
                width: w,
                height: h,
                stride: row + 2,
            },
            (row + 2) * h as usize,
            "multiple of 4",
        ),
        (
            PixelLayout::packed(w + 1, h, 4),
            row * 2 * h as usize,
            "scene renders",
        ),
    ];
    for (layout, len, needle) in cases {
        let mut buf = vec![0u8; len];
        match r.render(&p, Dest::bgra8(&mut buf, layout, Encoding::Direct)) {
            Err(Error::Buffer(m)) => assert!(m.contains(needle), "{layout:?}, {len} bytes: {m}"),
            other => panic!("{layout:?}, {len} bytes: expected Error::Buffer, got {other:?}"),
        }
        assert!(
            buf.iter().all(|&b| b == 0),
            "{layout:?}: a refused buffer was written"
        );
    }
    let mut floats = vec![0f32; w as usize * 4 * h as usize];
    let bad = PixelLayout {
        width: w,
        height: h,
        stride: row * 4 + 4,
    };
    assert!(matches!(
        r.render(&p, Dest::linear(&mut floats, bad)),
        Err(Error::Buffer(_))
    ));
    // Coverage of another length than the region's samples, and coverage ids asked of
    // the coverage counts, are refused too, and nothing is written.
    let n = w as usize * h as usize * s.output.samples as usize;
    let mut image = Rgba8Image::default();
    let mut ids = vec![7u32; n - 1];
    match r.render(&p, Dest::image(&mut image).coverage(&mut ids)) {
        Err(Error::Buffer(m)) => assert!(m.contains("needs exactly"), "{m}"),
        other => panic!("short coverage: expected Error::Buffer, got {other:?}"),
    }
    assert!(ids.iter().all(|&i| i == 7) && image.pixels.is_empty());
    let (mut counts, mut ids) = (vec![7u32; n], vec![7u32; n]);
    match r.render(&p, Dest::coverage_counts(&mut counts).coverage(&mut ids)) {
        Err(Error::Buffer(m)) => assert!(m.contains("coverage counts"), "{m}"),
        other => panic!("counts with ids: expected Error::Buffer, got {other:?}"),
    }
    assert!(counts.iter().chain(&ids).all(|&i| i == 7));
}

/// An owned image is sized to the region it is rendered with: allocated at the first
/// frame and when the size changes, kept (the same allocation) while it does not, its
/// pixels those of the caller's-buffer render.
#[test]
fn owned_images_take_the_regions_size_and_keep_their_pixels() {
    let s = scene();
    let (w, h) = (s.output.width, s.output.height);
    let p = Prepared::new(s.clone()).expect("prepare");
    let mut r = Renderer::new(2).expect("pool");
    let mut image = Rgba8Image::default();
    r.render(&p, Dest::image(&mut image)).expect("frame");
    assert_eq!((image.width, image.height), (w, h));
    assert_eq!(image, r.render_rgba8(&s).expect("rgba8"));
    let at = image.pixels.as_ptr();
    r.render(&p, Dest::image(&mut image)).expect("again");
    assert_eq!(
        image.pixels.as_ptr(),
        at,
        "a frame of the same size reallocated"
    );
    let region = Region::new(3, 5, 100, 41, w, h).expect("region");
    r.render(&p, Dest::image(&mut image).region(region))
        .expect("region");
    assert_eq!((image.width, image.height), (97, 36));
    let whole = r.render_rgba8(&s).expect("rgba8");
    for y in 0..36 {
        let want = &whole.pixels[(5 + y) * w as usize + 3..][..97];
        assert_eq!(&image.pixels[y * 97..][..97], want, "row {y}");
    }
    let mut linear = Image::default();
    r.render(&p, Dest::linear_image(&mut linear).region(region))
        .expect("linear");
    let frame = r.render_frame(&s).expect("frame");
    assert_eq!((linear.width, linear.height), (97, 36));
    for y in 0..36 {
        let want = &frame.image.pixels[(5 + y) * w as usize + 3..][..97];
        assert_eq!(&linear.pixels[y * 97..][..97], want, "linear row {y}");
    }
}

#[test]
fn the_callers_pool_and_the_current_pool_give_the_same_bytes() {
    let s = scene();
    let own = Renderer::new(3)
        .expect("pool")
        .render_rgba8(&s)
        .expect("own");
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("pool"),
    );
    let mut on_pool = Renderer::on_pool(pool.clone());
    assert_eq!(on_pool.threads(), 2);
    assert_eq!(on_pool.render_rgba8(&s).expect("on pool"), own);
    let current = pool.install(|| Renderer::on_current_pool().render_rgba8(&s));
    assert_eq!(current.expect("current"), own);
    let global = Renderer::on_current_pool()
        .render_rgba8(&s)
        .expect("global");
    assert_eq!(global, own);
}
