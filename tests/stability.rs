//! Numerical stability on stiff and extreme cases (issue 4): takes scenes built in code
//! (or scene text) and gives pass/fail with the measured figures printed.
//!
//! - Watertightness: `Dest::coverage_counts` (triangles per sample after culling,
//!   before depth) on jittered grids, fans of slivers, fanned convex polygons and closed
//!   meshes, at random rotations and sub-pixel offsets, from 1x1 to 4096x4096 (16384x16384
//!   under `--ignored`): every sample strictly inside the union is covered exactly once,
//!   none outside, checked against an exact integer winding number of the snapped outline.
//! - Coverage oracle: random triangles against a brute-force point-in-triangle test on the
//!   snapped vertices with the top-left rule, written here from the format's words.
//! - Extreme geometry, lighting, transforms, precision and bad input: no panic, no NaN or
//!   infinity, and a stated bound against the reference renderer or an analytic answer.
//!
//! The table of cases, bounds and measured worst figures is `docs/stability.md`.

use std::path::Path;

use glam::{DVec3, DVec4};
use machband::Scene;
use machband::output::Image;
use machband::scene::{
    Camera, Cull, Encoding, Material, Mesh, Output, Projection, RenderOptions, Shading,
    SpecularModel,
};
use machband::{Dest, Prepared, Renderer};
use proptest::prelude::Rng;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};

// The topics, one file each (tests/stability/), sharing the helpers below.
mod coplanar;
mod coverage_oracle;
mod degenerate;
mod extremes;
mod eye_plane;
mod memory;
mod precision;
mod watertight;

// ---------------------------------------------------------------------------------------
// Scenes built in code
// ---------------------------------------------------------------------------------------

/// An orthographic scene whose world units are window pixels: world (x, y, 0) lands at
/// about window (x + w/2, h/2 - y). No lights, flat shading, no culling.
fn ortho_scene(w: u32, h: u32, samples: u32, meshes: Vec<Mesh>) -> Scene {
    Scene {
        output: Output {
            width: w,
            height: h,
            background: DVec3::ZERO,
            encoding: Encoding::Direct,
            samples,
        },
        render: RenderOptions {
            shading: Shading::Flat,
            specular: SpecularModel::Blinn,
            local_viewer: false,
            two_sided: false,
            cull: Cull::None,
            perspective_correct: true,
            shadows: false,
            clamp: true,
        },
        camera: Camera {
            eye: DVec3::new(0.0, 0.0, 5.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            projection: Projection::Orthographic {
                height: f64::from(h),
            },
            near: 0.1,
            far: 100.0,
        },
        ambient: DVec3::splat(0.2),
        lights: Vec::new(),
        materials: vec![Material::default()],
        meshes,
        warnings: Vec::new(),
    }
}

/// A mesh from window-space points (pixels, row 0 at the top) of an [`ortho_scene`] of
/// `w` x `h`, at depth z = 0, normals +z.
fn window_mesh(w: u32, h: u32, pts: &[(f64, f64)], triangles: Vec<[u32; 3]>) -> Mesh {
    let (hw, hh) = (f64::from(w) / 2.0, f64::from(h) / 2.0);
    Mesh {
        positions: pts
            .iter()
            .map(|&(x, y)| DVec3::new(x - hw, hh - y, 0.0))
            .collect(),
        normals: vec![DVec3::Z; pts.len()],
        triangles,
        material: 0,
        back_material: 0,
    }
}

// ---------------------------------------------------------------------------------------
// The independent oracle: snapping and the top-left rule, from docs/scene-format.md
// ---------------------------------------------------------------------------------------

/// A snapped window position in 1/256 pixel units (row 0 at the top).
type Pt = (i64, i64);

/// The format's window mapping and snap of one world point: x = (x_ndc + 1)/2 * width,
/// y = (1 - y_ndc)/2 * height, then round(v * 256) ties to even. `None` behind the eye.
fn snap_point(scene: &Scene, p: DVec3) -> Option<Pt> {
    let (w, h) = (scene.output.width, scene.output.height);
    let c = scene.camera.view_projection(w, h) * DVec4::from((p, 1.0));
    if c.w <= 0.0 {
        return None;
    }
    let x = (c.x / c.w + 1.0) / 2.0 * f64::from(w);
    let y = (1.0 - c.y / c.w) / 2.0 * f64::from(h);
    Some((
        (x * 256.0).round_ties_even() as i64,
        (y * 256.0).round_ties_even() as i64,
    ))
}

/// Standard sample offsets (1/16 pixel) of Direct3D / Vulkan for 1 and 4 samples.
fn offsets16(samples: u32) -> &'static [(i64, i64)] {
    match samples {
        1 => &[(0, 0)],
        4 => &[(-2, -6), (6, -2), (-6, 2), (2, 6)],
        _ => panic!("the oracle knows 1 and 4 samples, not {samples}"),
    }
}

/// Sample `s` of pixel (x, y) in 1/256 pixel units.
fn sample_pos(x: i64, y: i64, s: (i64, i64)) -> Pt {
    (x * 256 + 128 + s.0 * 16, y * 256 + 128 + s.1 * 16)
}

/// (b - a) x (p - a) in exact integers.
fn cross(a: Pt, b: Pt, p: Pt) -> i128 {
    i128::from(b.0 - a.0) * i128::from(p.1 - a.1) - i128::from(b.1 - a.1) * i128::from(p.0 - a.0)
}

/// Brute-force point in triangle with the top-left rule, either winding. For edge a-b with
/// opposite vertex c: inside where p lies strictly on c's side; on the edge, inside when
/// the edge is a top edge (horizontal, c below it, y down) or a left edge (not horizontal,
/// the interior lies towards +x). Zero area covers nothing.
fn oracle_covers(t: [Pt; 3], p: Pt) -> bool {
    for k in 0..3 {
        let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        let side_c = cross(a, b, c);
        if side_c == 0 {
            return false;
        }
        let side_p = cross(a, b, p);
        if side_p == 0 {
            let top = a.1 == b.1 && c.1 > a.1;
            // Moving +x from a changes cross(a, b, .) by -(b.y - a.y): the interior is
            // towards +x when that has c's sign.
            let left = a.1 != b.1 && (-(b.1 - a.1) as i128).signum() == side_c.signum();
            if !(top || left) {
                return false;
            }
        } else if side_p.signum() != side_c.signum() {
            return false;
        }
    }
    true
}

/// The expected per-sample counts (pixel-major, as `coverage_counts`) of the snapped
/// triangles by the oracle.
fn oracle_counts(w: u32, h: u32, samples: u32, tris: &[[Pt; 3]]) -> Vec<u32> {
    let offs = offsets16(samples);
    let mut out = vec![0u32; w as usize * h as usize * samples as usize];
    for t in tris {
        let lo_x = t.iter().map(|p| p.0).min().unwrap_or(0);
        let hi_x = t.iter().map(|p| p.0).max().unwrap_or(0);
        let lo_y = t.iter().map(|p| p.1).min().unwrap_or(0);
        let hi_y = t.iter().map(|p| p.1).max().unwrap_or(0);
        let px = |v: i64, size: u32| (v.div_euclid(256)).clamp(0, i64::from(size) - 1);
        for y in px(lo_y - 256, h)..=px(hi_y + 256, h) {
            for x in px(lo_x - 256, w)..=px(hi_x + 256, w) {
                for (s, &o) in offs.iter().enumerate() {
                    if oracle_covers(*t, sample_pos(x, y, o)) {
                        out[(y as usize * w as usize + x as usize) * samples as usize + s] += 1;
                    }
                }
            }
        }
    }
    out
}

/// The snapped triangles of a scene (all meshes, submission order); panics on a vertex
/// behind the eye (the oracle cases keep every vertex in front).
fn snapped_triangles(scene: &Scene) -> Vec<[Pt; 3]> {
    let mut out = Vec::new();
    for m in &scene.meshes {
        for t in &m.triangles {
            out.push(t.map(|i| {
                snap_point(scene, m.positions[i as usize]).expect("vertex in front of the eye")
            }));
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// The fast renderer on a scene
// ---------------------------------------------------------------------------------------

/// How many triangles cover each sample of `scene` (pixel-major), after culling and
/// before the depth test ([`Dest::coverage_counts`]).
fn coverage_counts(r: &mut Renderer, scene: &Scene) -> machband::Result<Vec<u32>> {
    let p = Prepared::new(scene.clone())?;
    let o = &scene.output;
    let n = o.width as usize * o.height as usize * o.samples as usize;
    let mut counts = machband::internals::memory::alloc(n, 0u32, "the coverage counts")?;
    r.render(&p, Dest::coverage_counts(&mut counts))?;
    Ok(counts)
}

/// `scene`'s linear image, without the coverage.
fn linear_image(r: &mut Renderer, scene: &Scene) -> machband::Result<Image> {
    let p = Prepared::new(scene.clone())?;
    let mut image = Image::default();
    r.render(&p, Dest::linear_image(&mut image))?;
    Ok(image)
}

/// The per-sample counts of `scene` against the oracle on its snapped triangles: the
/// number of differing samples, with the first one described.
fn counts_against_oracle(r: &mut Renderer, scene: &Scene) -> (usize, String) {
    let (w, h, s) = (
        scene.output.width,
        scene.output.height,
        scene.output.samples,
    );
    let expected = oracle_counts(w, h, s, &snapped_triangles(scene));
    let got = coverage_counts(r, scene).expect("counts");
    let bad: Vec<usize> = (0..got.len()).filter(|&i| got[i] != expected[i]).collect();
    let first = bad.first().map_or(String::new(), |&i| {
        let p = i / s as usize;
        format!(
            "first: sample {i}, pixel ({}, {}): renderer {} oracle {}",
            p % w as usize,
            p / w as usize,
            got[i],
            expected[i]
        )
    });
    (bad.len(), first)
}

// ---------------------------------------------------------------------------------------
// Shared by the topics: seeded random numbers, scene text, both renderers compared
// ---------------------------------------------------------------------------------------

fn rng_for(seed: u64) -> TestRng {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &bytes)
}

trait Uniform {
    fn uni(&mut self, r: std::ops::Range<f64>) -> f64;
}
impl Uniform for TestRng {
    fn uni(&mut self, r: std::ops::Range<f64>) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        r.start + (r.end - r.start) * u
    }
}

/// A scratch folder for OBJ files of this test binary.
fn scratch() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("machband-stability-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Parses scene text (OBJ files named in it resolve against [`scratch`]).
fn parse(text: &str) -> machband::Result<Scene> {
    Scene::from_str(text, Path::new("case.toml"), &scratch())
}

fn write_obj(name: &str, text: &str) {
    std::fs::write(scratch().join(name), text).expect("write obj");
}

/// How the fast renderer's frame compares with the reference renderer's.
#[derive(Debug)]
#[allow(dead_code)] // read through Debug in the messages
struct Cmp {
    /// Non-finite channel values (fast, reference).
    non_finite: (usize, usize),
    /// Samples owned by a different triangle.
    coverage: usize,
    /// Largest and mean absolute colour difference (linear, clamped to [0, 1]) in 8-bit
    /// levels, over pixels where both frames have the same owners.
    max: f64,
    mean: f64,
    /// Where the largest difference is: pixel, fast value, reference value.
    worst: (usize, usize, [f32; 4], [f32; 4]),
}

fn non_finite(f: &machband::Frame) -> usize {
    f.image
        .pixels
        .iter()
        .flatten()
        .filter(|c| !c.is_finite())
        .count()
}

/// Renders with both renderers and compares; panics (with the figures) only on a render
/// error. `clamp01`: compare values clamped to [0, 1] (else relative to max(1, |ref|)).
fn both(name: &str, scene: &Scene) -> Cmp {
    let fast = Renderer::new(2)
        .expect("pool")
        .render_frame(scene)
        .unwrap_or_else(|e| panic!("{name}: fast: {e}"));
    let reference =
        machband::reference::render(scene).unwrap_or_else(|e| panic!("{name}: reference: {e}"));
    let s = scene.output.samples as usize;
    let mut coverage = 0;
    let (mut max, mut sum, mut n) = (0f64, 0f64, 0usize);
    let mut worst = (0, 0, [0f32; 4], [0f32; 4]);
    for (i, (a, b)) in fast
        .image
        .pixels
        .iter()
        .zip(&reference.image.pixels)
        .enumerate()
    {
        let ca = &fast.coverage[i * s..(i + 1) * s];
        let cb = &reference.coverage[i * s..(i + 1) * s];
        let differ = ca.iter().zip(cb).filter(|(x, y)| x != y).count();
        coverage += differ;
        if differ == 0 {
            for c in 0..3 {
                let (x, y) = (f64::from(a[c]), f64::from(b[c]));
                let d = if scene.render.clamp {
                    (x.clamp(0.0, 1.0) - y.clamp(0.0, 1.0)).abs() * 255.0
                } else {
                    (x - y).abs() / y.abs().max(1.0) * 255.0
                };
                let d = if d.is_nan() { f64::INFINITY } else { d };
                if d > max {
                    let w = scene.output.width as usize;
                    worst = (i % w, i / w, *a, *b);
                }
                max = max.max(d);
                sum += d;
                n += 1;
            }
        }
    }
    let c = Cmp {
        non_finite: (non_finite(&fast), non_finite(&reference)),
        coverage,
        max,
        mean: sum / n.max(1) as f64,
        worst,
    };
    eprintln!("{name}: {c:?}");
    c
}

/// Asserts finite output in both renderers, at most `coverage` samples owned differently,
/// and the colour within `max` levels (mean within 0.05).
fn assert_both(name: &str, scene: &Scene, coverage: usize, max: f64) -> Cmp {
    let c = both(name, scene);
    assert!(
        c.non_finite == (0, 0) && c.coverage <= coverage && c.max <= max && c.mean <= 0.05,
        "{name}: {c:?}; allowed: all finite, coverage <= {coverage}, max <= {max}, mean <= 0.05"
    );
    c
}

const LIT: &str = "[[light]]\nposition = [1.0, 2.0, 3.0, 1.0]\nspecular = [1.0, 1.0, 1.0]\n\
[[material]]\nname = \"m\"\ndiffuse = [0.7, 0.5, 0.3]\nspecular = [0.8, 0.8, 0.8]\nshininess = 30.0\n";

fn header(w: u32, h: u32, shading: &str) -> String {
    format!(
        "format = 1\n[output]\nwidth = {w}\nheight = {h}\n[render]\nshading = \"{shading}\"\ncull = \"none\"\n"
    )
}
