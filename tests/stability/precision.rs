//! Precision at high resolution.

use super::*;

/// A Phong sphere (64 x 32 segments) under a point and a directional light, shininess 20,
/// filling most of a square frame of `size`; background magenta (never a lit grey).
fn precision_scene(size: u32) -> Scene {
    let text = format!(
        "format = 1\n[output]\nwidth = {size}\nheight = {size}\nbackground = [1.0, 0.0, 1.0]\n\
         [render]\nshading = \"phong\"\n[camera]\neye = [0.0, 0.0, 3.2]\nfovy_deg = 45.0\n\
         [[light]]\nposition = [2.0, 3.0, 4.0, 1.0]\nspecular = [1.0, 1.0, 1.0]\n\
         [[light]]\nposition = [-1.0, 0.5, 1.0, 0.0]\ndiffuse = [0.3, 0.3, 0.3]\n\
         [[material]]\nname = \"m\"\ndiffuse = [0.6, 0.6, 0.6]\nspecular = [0.7, 0.7, 0.7]\nshininess = 20.0\n\
         [[mesh]]\nsphere = {{ radius = 1.0, segments = 64, rings = 32 }}\nmaterial = \"m\"\n"
    );
    parse(&text).expect("precision scene")
}

/// The big image box-filtered by `k` x `k` against the small one, over interior pixels
/// (the small pixel and all k^2 big ones on the sphere): (max, mean) difference in 8-bit
/// levels of the clamped linear colour, and the number of interior pixels.
fn box_filter_against(small: &machband::Image, big: &machband::Image, k: u32) -> (f64, f64, usize) {
    let bg = [1.0f32, 0.0, 1.0];
    let is_bg = |p: &[f32; 4]| p[..3] == bg;
    let (mut max, mut sum, mut n) = (0f64, 0f64, 0usize);
    for y in 0..small.height {
        for x in 0..small.width {
            let s = small.pixel(x, y);
            // Interior: the pixel and its 8 neighbours on the sphere (the shading's
            // curvature peaks at the silhouette, where the surface turns away).
            let edge = (x == 0 || y == 0 || x + 1 == small.width || y + 1 == small.height)
                || (0..9).any(|i| is_bg(&small.pixel(x + i % 3 - 1, y + i / 3 - 1)));
            if edge {
                continue;
            }
            let mut acc = [0f64; 3];
            let mut interior = true;
            for by in 0..k {
                for bx in 0..k {
                    let p = big.pixel(x * k + bx, y * k + by);
                    interior &= !is_bg(&p);
                    for c in 0..3 {
                        acc[c] += f64::from(p[c]).clamp(0.0, 1.0);
                    }
                }
            }
            if !interior {
                continue;
            }
            for c in 0..3 {
                let d = (acc[c] / f64::from(k * k) - f64::from(s[c]).clamp(0.0, 1.0)).abs() * 255.0;
                max = max.max(d);
                sum += d;
            }
            n += 1;
        }
    }
    (max, sum / (3 * n.max(1)) as f64, n)
}

/// Precision at high resolution: the scene at 512 x 512 against 4096 x 4096 box-filtered
/// 8 x 8 down, over interior pixels (a pixel and its 8 neighbours on the sphere:
/// silhouette pixels differ by aliasing). All finite. The box mean of a smooth colour
/// equals its centre sample up to (1/24) |c_xx + c_yy| px^2, the shading's curvature
/// within one small pixel (largest near the silhouette, where the surface turns away),
/// plus the kinks of the per-triangle interpolation at triangle edges: max 1 level, mean
/// 0.02. A precision loss at the larger coordinates (up to 2^22 units of 1/256 pixel at
/// 16384) would show as a difference across the whole interior.
#[test]
fn precision_512_against_4096_box_filtered() {
    precision_case(512, 8);
}

/// The same at 16384 x 16384 (4 GiB of linear f32, about 15 s on 2 cores), filtered
/// 32 x 32 down to 512.
#[test]
#[ignore = "4 GiB, run once for docs/stability.md"]
fn precision_512_against_16384_box_filtered() {
    precision_case(512, 32);
}

fn precision_case(small_size: u32, k: u32) {
    let mut r = Renderer::new(2).expect("pool");
    let small = linear_image(&mut r, &precision_scene(small_size)).expect("small");
    let big = linear_image(&mut r, &precision_scene(small_size * k)).expect("big");
    let finite = |i: &machband::Image| i.pixels.iter().flatten().all(|v| v.is_finite());
    assert!(finite(&small) && finite(&big), "non-finite output");
    let (max, mean, n) = box_filter_against(&small, &big, k);
    eprintln!(
        "{small_size} against {} box-filtered {k}x{k}: {n} interior pixels, max {max:.4} levels, mean {mean:.5}",
        small_size * k
    );
    assert!(
        n > 100_000 && max <= 1.0 && mean <= 0.02,
        "{small_size} against {}: {n} interior pixels, max {max} levels, mean {mean}",
        small_size * k
    );
}

/// A small Phong triangle with three different vertex normals, lit by a directional light
/// with an infinite viewer (so the colour depends only on the window position within the
/// triangle), its vertices at window (ox, oy) + fixed sub-pixel offsets, in an
/// orthographic frame of `w` x `h` whose world units are pixels.
fn far_triangle_scene(w: u32, h: u32, (ox, oy): (f64, f64), shading: Shading) -> Scene {
    let lit = parse(
        "format = 1\n[[light]]\nposition = [0.3, 0.5, 1.0, 0.0]\nspecular = [1.0, 1.0, 1.0]\n\
         [[material]]\nname = \"m\"\ndiffuse = [0.7, 0.5, 0.3]\nspecular = [0.8, 0.8, 0.8]\nshininess = 12.0\n",
    )
    .expect("lights");
    let pts = [(0.3125, 0.7421875), (23.5, 3.25), (6.0390625, 19.87109375)]
        .map(|(x, y)| (ox + x, oy + y));
    let mut mesh = window_mesh(w, h, &pts, vec![[0, 1, 2]]);
    mesh.normals = vec![
        DVec3::new(-0.5, 0.2, 1.0).normalize(),
        DVec3::new(0.6, -0.1, 1.0).normalize(),
        DVec3::new(0.1, 0.7, 0.8).normalize(),
    ];
    let mut scene = ortho_scene(w, h, 1, vec![mesh]);
    scene.render.shading = shading;
    scene.render.local_viewer = false;
    scene.lights = lit.lights;
    scene.materials = lit.materials;
    scene
}

/// Renders the triangle at `at` in a `w` x `h` frame with the fast renderer and compares
/// its 32 x 32 pixel neighbourhood with `truth` (the triangle at (40, 40) of a 128 x 128
/// frame): (max difference in levels, the pixel block).
fn far_triangle_block(w: u32, h: u32, at: (u32, u32), shading: Shading) -> Vec<[f32; 4]> {
    let scene = far_triangle_scene(w, h, (f64::from(at.0), f64::from(at.1)), shading);
    let image = linear_image(&mut Renderer::new(2).expect("pool"), &scene).expect("far triangle");
    let mut block = Vec::new();
    for y in 0..32 {
        for x in 0..32 {
            block.push(image.pixel(at.0 - 4 + x, at.1 - 4 + y));
        }
    }
    block
}

fn block_diff(a: &[[f32; 4]], b: &[[f32; 4]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |c| (f64::from(p[c]) - f64::from(q[c])).abs() * 255.0))
        .fold(
            0.0,
            |m, d| if d.is_nan() { f64::INFINITY } else { m.max(d) },
        )
}

/// Attribute interpolation far from the screen origin: the same small triangle (same
/// sub-pixel offsets) near (0, 0) and near 16000 in x, in y, and (ignored test) in both of
/// a 16384-wide frame, Gouraud and Phong, against the reference renderer's image of it at
/// (40, 40) of a 128 x 128 frame: every placement within 0.01 level of the reference, and
/// the far placement equal to the near one within 1e-6 levels (plane offsets are exact
/// below 65536 pixels, so the values are bit-identical).
#[test]
fn attribute_interpolation_far_from_the_origin_16384_strips() {
    far_origin_case(&[
        (16384, 48, (40, 8), (16000, 8)),
        (48, 16384, (8, 40), (8, 16000)),
    ]);
}

#[test]
#[ignore = "4 GiB, run once for docs/stability.md"]
fn attribute_interpolation_far_from_the_origin_16384_square() {
    far_origin_case(&[(16384, 16384, (40, 40), (16000, 16000))]);
}

type Placement = (u32, u32, (u32, u32), (u32, u32));

fn far_origin_case(cases: &[Placement]) {
    for shading in [Shading::Gouraud, Shading::Phong] {
        let truth_scene = far_triangle_scene(128, 128, (40.0, 40.0), shading);
        let truth = machband::reference::render(&truth_scene).expect("reference");
        let truth: Vec<[f32; 4]> = (0..32 * 32)
            .map(|i| truth.image.pixel(36 + i % 32, 36 + i / 32))
            .collect();
        for &(w, h, near, far) in cases {
            let a = far_triangle_block(w, h, near, shading);
            let b = far_triangle_block(w, h, far, shading);
            let (en, ef, nf) = (
                block_diff(&a, &truth),
                block_diff(&b, &truth),
                block_diff(&a, &b),
            );
            eprintln!(
                "{shading:?} {w}x{h}: near {near:?} vs reference {en:.6} levels, far {far:?} vs reference {ef:.6}, near vs far {nf:e}"
            );
            assert!(
                en <= 0.01 && ef <= 0.01 && nf <= 1e-6,
                "{shading:?} {w}x{h}: near {en}, far {ef}, near vs far {nf} levels"
            );
        }
    }
}
