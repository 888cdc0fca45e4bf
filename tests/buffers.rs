//! Rendering into a caller's buffers: 8-bit RGBA or BGRA with a row stride, linear f32
//! with a stride, give exactly the bytes of the renderer's own images, leave the bytes
//! between rows alone, and refuse a buffer that does not fit; a renderer on the caller's
//! rayon pool, or on the current one, gives the same bytes as one with its own threads.

use std::path::Path;
use std::sync::Arc;

use machband::scene::Encoding;
use machband::{ByteOrder, Error, PixelLayout, Prepared, Renderer, Scene};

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
    let p = Prepared::new(&s).expect("prepare");
    let stride = w * 4 + 12;
    for order in [ByteOrder::Rgba, ByteOrder::Bgra] {
        // Exactly as long as needed: no padding after the last row.
        let mut buf = vec![0xa5u8; (h - 1) * stride + w * 4];
        let layout = PixelLayout {
            width: w as u32,
            height: h as u32,
            stride,
        };
        r.render_bytes(&p, &mut buf, layout, order, s.output.encoding)
            .expect("render");
        for y in 0..h - 1 {
            let pad = &buf[y * stride + w * 4..(y + 1) * stride];
            assert!(
                pad.iter().all(|&b| b == 0xa5),
                "row {y}'s padding was written"
            );
        }
        let mut got = unpad(&buf, w, h, stride);
        if order == ByteOrder::Bgra {
            got.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
        }
        let differing = got.iter().zip(&expected).filter(|(a, b)| a != b).count();
        assert_eq!(
            differing, 0,
            "{order:?}: {differing} bytes differ from render_rgba8"
        );
    }
}

#[test]
fn strided_floats_are_the_linear_image() {
    let s = scene();
    let (w, h) = (s.output.width as usize, s.output.height as usize);
    let mut r = Renderer::new(2).expect("pool");
    let expected = r.render_image(&s).expect("image");
    let p = Prepared::new(&s).expect("prepare");
    let stride_floats = w * 4 + 8;
    let mut buf = vec![-7.0f32; (h - 1) * stride_floats + w * 4];
    let layout = PixelLayout {
        width: w as u32,
        height: h as u32,
        stride: stride_floats * 4,
    };
    r.render_floats(&p, &mut buf, layout).expect("render");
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
    assert_eq!(differing, 0, "{differing} floats differ from render_image");
}

#[test]
fn buffers_that_do_not_fit_are_errors() {
    let s = scene();
    let (w, h) = (s.output.width, s.output.height);
    let p = Prepared::new(&s).expect("prepare");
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
        match r.render_bytes(&p, &mut buf, layout, ByteOrder::Bgra, Encoding::Direct) {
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
        r.render_floats(&p, &mut floats, bad),
        Err(Error::Buffer(_))
    ));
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
