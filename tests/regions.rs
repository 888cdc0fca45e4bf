//! Regions and tiles of a frame (`Dest::region`): every region's pixels, their coverage
//! and their coverage counts are byte for byte those pixels of the whole-frame render, for every scene of the project (shadows, multisampling, each
//! shading mode) and regions whose edges fall anywhere (on tile edges, inside tiles, one
//! pixel wide), in both targets and in a caller's strided BGRA8 buffer (its padding left
//! alone); the tiles of `Region::tile` put together are the frame.

use crate::common;

use machband::scene::{Encoding, Scene, Shading};
use machband::{Dest, Image, PixelLayout, Prepared, Region, Renderer};

/// The scene's frame, small enough for many regions (at most about 200 pixels wide).
fn small(path: &std::path::Path, shading: Shading, samples: u32) -> Scene {
    let mut scene = Scene::load(path).expect("scene loads");
    scene.render.shading = shading;
    scene.output.samples = samples;
    let k = (scene.output.width / 200).max(1);
    scene.output.width = (scene.output.width / k).max(1);
    scene.output.height = (scene.output.height / k).max(1);
    scene
}

/// The regions tried on a `w x h` frame: tile-aligned and not, thin, at the corners.
fn regions(w: u32, h: u32) -> Vec<Region> {
    let mut out = vec![Region::full(w, h)];
    let cands = [
        (0, 0, w.min(64), h.min(64)),
        (w / 3, h / 5, w - w / 7, h - h / 9),
        (w.saturating_sub(1), 0, w, h),
        (0, h / 2, w, h / 2 + 1),
        (5.min(w - 1), 3.min(h - 1), w.min(70), h.min(67)),
        (w / 2, h / 2, w / 2 + 1, h / 2 + 1),
    ];
    for (x0, y0, x1, y1) in cands {
        if let Ok(r) = Region::new(x0, y0, x1, y1, w, h) {
            out.push(r);
        }
    }
    for n in [2, 3, 7] {
        for i in 0..n {
            if let Ok(r) = Region::tile(i, n, w, h) {
                out.push(r);
            }
        }
    }
    out
}

/// The pixels (with `per` values each) of `region` cut out of a whole frame `w` wide.
fn cut<T: Copy>(whole: &[T], w: u32, per: usize, region: Region) -> Vec<T> {
    let mut out = Vec::with_capacity(region.pixels() * per);
    for y in region.y0..region.y1 {
        let row = (y * w) as usize * per;
        out.extend_from_slice(
            &whole[row + region.x0 as usize * per..row + region.x1 as usize * per],
        );
    }
    out
}

/// How many values differ, and the first (index in the region, whole, region).
fn differences<T: PartialEq + Copy + std::fmt::Debug>(want: &[T], got: &[T]) -> String {
    let bad: Vec<_> = (0..want.len()).filter(|&i| want[i] != got[i]).collect();
    match bad.first() {
        None => String::new(),
        Some(&i) => format!(
            "{} differ, first at {i}: {:?} vs {:?}",
            bad.len(),
            want[i],
            got[i]
        ),
    }
}

/// What [`render`] gives of a region.
struct Rendered {
    linear: Vec<[f32; 4]>,
    coverage: Vec<u32>,
    bytes: Vec<[u8; 4]>,
    counts: Vec<u32>,
}

/// `region` of `p`'s frame: linear pixels with their coverage, 8-bit pixels in `enc`,
/// and the coverage counts.
fn render(r: &mut Renderer, p: &Prepared, region: Region, enc: Encoding) -> Rendered {
    let ids = region.pixels() * p.scene().output.samples as usize;
    let (mut linear, mut coverage) = (Image::default(), vec![0u32; ids]);
    let dest = Dest::linear_image(&mut linear).region(region);
    r.render(p, dest.coverage(&mut coverage)).expect("renders");
    let mut bytes = vec![[0u8; 4]; region.pixels()];
    let layout = PixelLayout::packed(region.width(), region.height(), 4);
    let dest = Dest::rgba8(bytes.as_flattened_mut(), layout, enc).region(region);
    r.render(p, dest).expect("renders");
    let mut counts = vec![0u32; ids];
    r.render(p, Dest::coverage_counts(&mut counts).region(region))
        .expect("counts");
    Rendered {
        linear: linear.pixels,
        coverage,
        bytes,
        counts,
    }
}

/// Padding bytes after each row of [`strided_bgra`]'s buffer, and their value.
const PAD: usize = 12;
const PAD_BYTE: u8 = 0xa5;

/// `region` through `Dest::bgra8` as BGRA8 in sRGB, rows `PAD` bytes longer
/// than the pixels, turned back into RGBA pixels (the padding checked untouched).
fn strided_bgra(r: &mut Renderer, p: &Prepared, region: Region) -> Vec<[u8; 4]> {
    let (rw, rh) = (region.width() as usize, region.height() as usize);
    let stride = rw * 4 + PAD;
    let mut buf = vec![PAD_BYTE; stride * rh];
    let layout = PixelLayout {
        width: rw as u32,
        height: rh as u32,
        stride,
    };
    let dest = Dest::bgra8(&mut buf, layout, Encoding::Srgb).region(region);
    r.render(p, dest).expect("region renders into bytes");
    let mut out = Vec::with_capacity(rw * rh);
    for row in buf.chunks_exact(stride) {
        let (px, pad) = row.split_at(rw * 4);
        assert!(
            pad.iter().all(|&b| b == PAD_BYTE),
            "region {region}: padding written"
        );
        out.extend(px.chunks_exact(4).map(|b| [b[2], b[1], b[0], b[3]]));
    }
    out
}

#[test]
fn every_region_is_the_same_bytes_as_the_whole_frame() {
    let mut r = Renderer::new(2).expect("pool");
    let mut compared = 0;
    for path in common::scene_files() {
        for (shading, samples) in [
            (Shading::Phong, 1),
            (Shading::Gouraud, 4),
            (Shading::Flat, 16),
            (Shading::Flat, 1),
        ] {
            let scene = small(&path, shading, samples);
            let (w, h) = (scene.output.width, scene.output.height);
            let s = samples as usize;
            let p = Prepared::new(scene.clone()).expect("prepares");
            let whole = render(&mut r, &p, Region::full(w, h), Encoding::Srgb);
            for region in regions(w, h) {
                let got = render(&mut r, &p, region, Encoding::Srgb);
                let bits =
                    |v: &[[f32; 4]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
                let what = format!(
                    "{} {shading:?} {samples} spp {w}x{h} region {region}",
                    path.display()
                );
                let d = differences(&bits(&cut(&whole.linear, w, 1, region)), &bits(&got.linear));
                assert!(d.is_empty(), "{what}: linear pixels: {d}");
                let d = differences(&cut(&whole.coverage, w, s, region), &got.coverage);
                assert!(d.is_empty(), "{what}: coverage: {d}");
                let d = differences(&cut(&whole.bytes, w, 1, region), &got.bytes);
                assert!(d.is_empty(), "{what}: RGBA8 pixels: {d}");
                let d = differences(&cut(&whole.counts, w, s, region), &got.counts);
                assert!(d.is_empty(), "{what}: coverage counts: {d}");
                let bgra = strided_bgra(&mut r, &p, region);
                let d = differences(&cut(&whole.bytes, w, 1, region), &bgra);
                assert!(d.is_empty(), "{what}: strided BGRA8: {d}");
                compared += 1;
            }
        }
    }
    assert!(compared > 200, "only {compared} regions compared");
}

#[test]
fn regions_are_the_same_bytes_at_1_2_and_7_threads() {
    // Shadows of point, spot and directional lights; a jittered distributed light.
    for file in [
        "tests/scenes/shadows.toml",
        "assets/scenes/soft-shadows.toml",
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let scene = small(&path, Shading::Phong, 4);
        let (w, h) = (scene.output.width, scene.output.height);
        let region = Region::new(w / 5, h / 4, w - 3, h - 2, w, h).expect("region");
        let p = Prepared::new(scene.clone()).expect("prepares");
        let mut first: Option<Vec<[u8; 4]>> = None;
        for threads in [1, 2, 7] {
            let mut r = Renderer::new(threads).expect("pool");
            let px = render(&mut r, &p, region, Encoding::Direct).bytes;
            match &first {
                None => first = Some(px),
                Some(f) => assert!(
                    f == &px,
                    "{file}, {threads} threads: {}",
                    differences(f, &px)
                ),
            }
        }
    }
}

#[test]
fn a_bad_region_or_target_is_an_error_not_a_panic() {
    let scene = small(&common::scene_files()[0], Shading::Phong, 1);
    let (w, h) = (scene.output.width, scene.output.height);
    let p = Prepared::new(scene.clone()).expect("prepares");
    let mut r = Renderer::new(1).expect("pool");
    let outside = Region {
        x0: 0,
        y0: 0,
        x1: w + 1,
        y1: h,
    };
    let empty = Region {
        x0: 3,
        y0: 3,
        x1: 3,
        y1: 9,
    };
    for (region, want) in [(outside, "outside"), (empty, "empty")] {
        let mut image = Image::default();
        let e = r
            .render(&p, Dest::linear_image(&mut image).region(region))
            .expect_err("bad region");
        assert!(e.to_string().contains(want), "{e}");
        let mut counts = vec![0u32; 64];
        let e = r
            .render(&p, Dest::coverage_counts(&mut counts).region(region))
            .expect_err("bad region");
        assert!(e.to_string().contains(want), "{e}");
    }
    let region = Region::new(0, 0, 10, 10, w, h).expect("region");
    let mut image = Image::default();
    let mut ids = vec![0u32; 99];
    let dest = Dest::linear_image(&mut image).region(region);
    let e = r
        .render(&p, dest.coverage(&mut ids))
        .expect_err("wrong coverage size");
    assert!(e.to_string().contains("needs exactly 100"), "{e}");
    let mut counts = vec![0u32; 101];
    let e = r
        .render(&p, Dest::coverage_counts(&mut counts).region(region))
        .expect_err("wrong counts size");
    assert!(e.to_string().contains("needs exactly 100"), "{e}");
    // The caller's-buffer form: a bad region, a layout of the frame's size instead of the
    // region's, a buffer one byte short.
    let mut bytes = vec![0u8; 4 * (w * h) as usize];
    let enc = Encoding::Direct;
    let frame = PixelLayout::packed(w, h, 4);
    let e = r
        .render(&p, Dest::bgra8(&mut bytes, frame, enc).region(outside))
        .expect_err("bad region");
    assert!(e.to_string().contains("outside"), "{e}");
    let e = r
        .render(&p, Dest::bgra8(&mut bytes, frame, enc).region(region))
        .expect_err("the frame's layout for a region");
    assert!(e.to_string().contains("the region is 10x10"), "{e}");
    let ten = PixelLayout::packed(10, 10, 4);
    let e = r
        .render(&p, Dest::bgra8(&mut bytes[..399], ten, enc).region(region))
        .expect_err("short buffer");
    assert!(e.to_string().contains("at least 400 bytes"), "{e}");
    assert!(
        bytes.iter().all(|&b| b == 0),
        "a refused buffer was written"
    );
}
