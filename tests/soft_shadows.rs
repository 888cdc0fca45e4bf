//! Soft shadows that read as soft (`area.jitter`): a straight slab edge casts a penumbra
//! on a floor, seen from straight above (orthographic, 256 px per world unit), lit by a
//! 1 x 1 distributed light of 4 x 4 points. Across the penumbra (about 55 pixels) each
//! column's share of the light (the pixel over the same pixel without shadows: the
//! floor's own shading gradient divides out), averaged over 192 rows, is a profile from
//! the umbra (0) to full light (1).
//!
//! With the fixed grid the 4 points of a column of cells cross the edge together: the
//! profile is 4 hard steps of about 1/4 each (a 4 x 4 grid draws at most 17 levels, 0 to
//! 16 of its points visible, whatever the edge). With `area.jitter = true` each pixel
//! places its points anew within their cells: the rows' noise averages out and the
//! profile is a ramp. Measured in both renderers:
//! - distinct levels: the profile's values, to 1/255, over the columns; the grid must
//!   show at most 17 (so the measure sees its steps), the jittered light more than 32
//!   (twice the 16 steps);
//! - the largest jump between neighbouring columns and the hard steps (jumps above 1/10
//!   of the rise): the grid must show at least 3 steps, the jittered light none, with
//!   its largest jump below 1/12.
//!
//! With jitter off the jittered case is the grid's and fails. The jittered frame is also
//! checked for the same bytes at 1, 2 and 7 threads and in any region or tile split (the
//! points are hashed from the frame's pixel, not a tile's), and fast against reference
//! at the tolerances of `tests/fast_vs_reference.rs`.

use crate::common;

use std::collections::BTreeSet;
use std::path::Path;

use machband::{Dest, Image, Prepared, Region, Renderer, Scene};

const SCENE: &str = r#"
format = 1
[output]
width = 256
height = 256
[render]
shading = "phong"
shadows = SHADOWS
[camera]
eye = [0.45, 5.0, 0.0]
target = [0.45, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
ortho_height = 1.0
near = 1.0
far = 10.0
[ambient]
color = [0.0, 0.0, 0.0]
[[light]]
position = [-1.0, 3.0, 0.0, 1.0]
diffuse = [1.0, 1.0, 1.0]
area = { u = [1.0, 0.0, 0.0], v = [0.0, 0.0, 1.0], samples = [4, 4], jitter = JITTER }
[[material]]
name = "floor"
ambient = [0.0, 0.0, 0.0]
diffuse = [1.0, 1.0, 1.0]
[[mesh]]
plane = { size = [6.0, 6.0], subdivisions = [2, 2] }
material = "floor"
[[mesh]]
cube = { size = 1.0 }
scale = [4.0, 0.2, 6.0]
translate = [-2.0, 1.0, 0.0]
"#;

/// The columns measured: the floor from inside the umbra (x = 0.11) to full light (x = 0.93).
const COLUMNS: std::ops::Range<usize> = 40..250;
const ROWS: std::ops::Range<usize> = 32..224;

/// The measures of a profile (see the module doc).
#[derive(Debug)]
struct Penumbra {
    levels: usize,
    rise: f64,
    largest: f64,
    hard: usize,
}

/// The profile of `shadowed` over `lit` (the same frame without shadows), and its measures.
fn penumbra(shadowed: &[[f32; 4]], lit: &[[f32; 4]], width: usize) -> Penumbra {
    let profile: Vec<f64> = COLUMNS
        .map(|x| {
            let sum: f64 = ROWS
                .map(|y| {
                    let i = y * width + x;
                    f64::from(shadowed[i][0]) / f64::from(lit[i][0])
                })
                .sum();
            sum / ROWS.len() as f64
        })
        .collect();
    let levels: BTreeSet<i64> = profile.iter().map(|v| (v * 255.0).round() as i64).collect();
    let lo = profile.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = profile.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let rise = hi - lo;
    let jumps: Vec<f64> = profile
        .windows(2)
        .map(|w| (w[1] - w[0]).abs() / rise)
        .collect();
    Penumbra {
        levels: levels.len(),
        rise,
        largest: jumps.iter().copied().fold(0.0, f64::max),
        hard: jumps.iter().filter(|&&j| j > 0.1).count(),
    }
}

fn scene(jitter: bool, shadows: bool) -> Scene {
    let text = SCENE
        .replace("JITTER", &jitter.to_string())
        .replace("SHADOWS", &shadows.to_string());
    Scene::from_str(&text, Path::new("soft.toml"), Path::new(".")).expect("test scene parses")
}

#[test]
fn a_jittered_light_draws_a_smooth_penumbra_where_the_grid_draws_steps() {
    let mut r = Renderer::new(2).expect("pool");
    for jitter in [false, true] {
        let [shadowed, lit] = [true, false].map(|shadows| {
            let s = scene(jitter, shadows);
            let fast = r.render_frame(&s).expect("fast renders").image.pixels;
            let reference = machband::reference::render(&s)
                .expect("reference renders")
                .image
                .pixels;
            [fast, reference]
        });
        let w = scene(jitter, true).output.width as usize;
        for (k, name) in ["fast", "reference"].into_iter().enumerate() {
            let st = penumbra(&shadowed[k], &lit[k], w);
            eprintln!("jitter {jitter}, {name}: {st:?}");
            assert!(
                st.rise > 0.9,
                "jitter {jitter}, {name}: no penumbra seen: {st:?}"
            );
            if jitter {
                assert!(
                    st.levels > 32 && st.hard == 0 && st.largest < 1.0 / 12.0,
                    "{name}: the jittered light's penumbra has steps: {st:?}"
                );
            } else {
                assert!(
                    st.levels <= 17 && st.hard >= 3 && st.largest > 1.0 / 6.0,
                    "{name}: the fixed grid's steps are not seen: {st:?}"
                );
            }
        }
    }
}

#[test]
fn the_jittered_penumbra_is_the_same_bytes_at_any_thread_count_and_split() {
    let mut s = scene(true, true);
    s.output.samples = 4;
    let (w, h) = (s.output.width, s.output.height);
    let p = Prepared::new(s.clone()).expect("prepares");
    let bits = |v: &[[f32; 4]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    let mut whole = Image::default();
    Renderer::new(1)
        .expect("pool")
        .render(&p, Dest::linear_image(&mut whole))
        .expect("renders");
    let whole = whole.pixels;
    let mut splits = vec![Region::new(37, 11, 203, 250, w, h).expect("region")];
    splits.extend((0..3).map(|i| Region::tile(i, 3, w, h).expect("tile")));
    for threads in [1, 2, 7] {
        let mut r = Renderer::new(threads).expect("pool");
        let mut frame = Image::default();
        r.render(&p, Dest::linear_image(&mut frame))
            .expect("renders");
        assert!(
            bits(&frame.pixels) == bits(&whole),
            "{threads} threads: the frame is not 1 thread's"
        );
        for &region in &splits {
            let mut got = Image::default();
            r.render(&p, Dest::linear_image(&mut got).region(region))
                .expect("region renders");
            let got = got.pixels;
            let mut want = Vec::with_capacity(region.pixels());
            for y in region.y0..region.y1 {
                let row = (y * w) as usize;
                want.extend_from_slice(&whole[row + region.x0 as usize..row + region.x1 as usize]);
            }
            assert!(
                bits(&got) == bits(&want),
                "{threads} threads, region {region}: not the whole frame's pixels"
            );
        }
    }
}

#[test]
fn fast_and_reference_agree_on_the_jittered_penumbra() {
    let mut r = Renderer::new(2).expect("pool");
    for samples in [1, 4] {
        let mut s = scene(true, true);
        s.output.samples = samples;
        let (w, h) = (s.output.width, s.output.height);
        let enc = s.output.encoding;
        let fast = r.render_frame(&s).expect("fast renders").image;
        let reference = machband::reference::render(&s)
            .expect("reference renders")
            .image;
        let (e, a) = (
            common::encode_rgba8(&reference, enc),
            common::encode_rgba8(&fast, enc),
        );
        // Phong's tolerances in tests/fast_vs_reference.rs: max 2 levels, mean 0.05.
        let d = common::assert_images_close(&format!("soft-{samples}spp"), &e, &a, w, h, 2, 0.05);
        eprintln!("{samples} spp: {d:?}");
    }
}
