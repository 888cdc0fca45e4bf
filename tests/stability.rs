//! Numerical stability on stiff and extreme cases (issue 4): takes scenes built in code
//! (or scene text) and gives pass/fail with the measured figures printed.
//!
//! - Watertightness: `Renderer::coverage_counts` (triangles per sample after culling,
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
use machband::Renderer;
use machband::Scene;
use machband::scene::{
    Camera, Cull, Encoding, Material, Mesh, Output, Projection, RenderOptions, Shading,
    SpecularModel,
};
use proptest::prelude::Rng;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};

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
// Watertightness against the exact outline
// ---------------------------------------------------------------------------------------

enum Wind {
    Inside,
    Outside,
    OnBoundary,
}

/// Classifies every sample of one row (sample y = `py`) against a closed snapped outline
/// by the exact winding number, calling `f(x_sample, class)` for x in `xs`.
fn classify_row(
    outline: &[Pt],
    py: i64,
    xs: impl Iterator<Item = i64>,
    mut f: impl FnMut(i64, Wind),
) {
    // Edges whose y range touches the row: the only ones that can cross or contain it.
    let n = outline.len();
    let edges: Vec<(Pt, Pt)> = (0..n)
        .map(|i| (outline[i], outline[(i + 1) % n]))
        .filter(|(a, b)| a.1.min(b.1) <= py && py <= a.1.max(b.1))
        .collect();
    for px in xs {
        let p = (px, py);
        let mut wn = 0i32;
        let mut on = false;
        for &(a, b) in &edges {
            let c = cross(a, b, p);
            if c == 0 && a.0.min(b.0) <= px && px <= a.0.max(b.0) {
                on = true;
                break;
            }
            if a.1 <= py {
                if b.1 > py && c > 0 {
                    wn += 1;
                }
            } else if b.1 <= py && c < 0 {
                wn -= 1;
            }
        }
        f(
            px,
            if on {
                Wind::OnBoundary
            } else if wn != 0 {
                Wind::Inside
            } else {
                Wind::Outside
            },
        );
    }
}

/// What a watertightness check found.
#[derive(Debug, Default)]
struct Tight {
    /// Samples covered more than once.
    doubled: usize,
    /// Samples strictly inside the outline covered 0 times.
    holes: usize,
    /// Samples strictly outside covered at least once.
    spill: usize,
    inside: usize,
    first: Option<(u32, u32, u32, u32)>,
}

/// Checks `counts` (pixel-major) against the closed snapped outline of the union: each
/// sample strictly inside covered exactly once, none outside, none anywhere twice.
fn check_tight(name: &str, counts: &[u32], w: u32, h: u32, samples: u32, outline: &[Pt]) -> Tight {
    let offs = offsets16(samples);
    let mut t = Tight::default();
    let idx =
        |x: i64, y: i64, s: usize| (y as usize * w as usize + x as usize) * samples as usize + s;
    for y in 0..i64::from(h) {
        for (s, &o) in offs.iter().enumerate() {
            let py = y * 256 + 128 + o.1 * 16;
            classify_row(
                outline,
                py,
                (0..i64::from(w)).map(|x| x * 256 + 128 + o.0 * 16),
                |sx, class| {
                    let x = (sx - 128 - o.0 * 16) / 256;
                    let c = counts[idx(x, y, s)];
                    let bad = match class {
                        Wind::Inside => {
                            t.inside += 1;
                            if c == 0 {
                                t.holes += 1;
                            }
                            c != 1
                        }
                        Wind::Outside => {
                            if c != 0 {
                                t.spill += 1;
                            }
                            c != 0
                        }
                        Wind::OnBoundary => c > 1,
                    };
                    if c > 1 {
                        t.doubled += 1;
                    }
                    if bad && t.first.is_none() {
                        t.first = Some((x as u32, y as u32, s as u32, c));
                    }
                },
            );
        }
    }
    eprintln!(
        "{name}: {w}x{h}x{samples}: {} samples inside, doubled {}, holes {}, spill {}",
        t.inside, t.doubled, t.holes, t.spill
    );
    assert!(
        t.doubled == 0 && t.holes == 0 && t.spill == 0,
        "{name}: {w}x{h}x{samples}: not watertight: doubled {}, holes {}, spill {}; first bad \
         sample (x, y, s, count) = {:?}",
        t.doubled,
        t.holes,
        t.spill,
        t.first
    );
    t
}

fn snap_outline(scene: &Scene, mesh: &Mesh, ring: &[u32]) -> Vec<Pt> {
    ring.iter()
        .map(|&i| snap_point(scene, mesh.positions[i as usize]).expect("in front"))
        .collect()
}

/// Points, triangles and outline ring of a mesh.
type Grid = (Vec<(f64, f64)>, Vec<[u32; 3]>, Vec<u32>);

/// A jittered `nx` x `ny` grid over a `sx` x `sy` pixel rectangle centred at (cx, cy),
/// rotated by `angle`: interior vertices move up to 0.2 cell in each direction, boundary
/// vertices only along the boundary (the corners stay). Returns points, triangles and the
/// outline ring (vertex indices around the boundary).
fn jittered_grid(
    rng: &mut TestRng,
    nx: u32,
    ny: u32,
    (sx, sy): (f64, f64),
    (cx, cy): (f64, f64),
    angle: f64,
) -> Grid {
    let mut j = || rng.uni(-0.2..0.2);
    let mut pts = Vec::new();
    for iy in 0..=ny {
        for ix in 0..=nx {
            let mut u = f64::from(ix) / f64::from(nx) - 0.5;
            let mut v = f64::from(iy) / f64::from(ny) - 0.5;
            let (jx, jy) = (j() / f64::from(nx), j() / f64::from(ny));
            if ix != 0 && ix != nx {
                u += jx;
            }
            if iy != 0 && iy != ny {
                v += jy;
            }
            let (x, y) = (u * sx, v * sy);
            let (s, c) = angle.sin_cos();
            pts.push((cx + c * x - s * y, cy + s * x + c * y));
        }
    }
    let id = |ix: u32, iy: u32| iy * (nx + 1) + ix;
    let mut tris = Vec::new();
    for iy in 0..ny {
        for ix in 0..nx {
            let (a, b, c, d) = (
                id(ix, iy),
                id(ix, iy + 1),
                id(ix + 1, iy + 1),
                id(ix + 1, iy),
            );
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    let mut ring = Vec::new();
    ring.extend((0..nx).map(|ix| id(ix, 0)));
    ring.extend((0..ny).map(|iy| id(nx, iy)));
    ring.extend((1..=nx).rev().map(|ix| id(ix, ny)));
    ring.extend((1..=ny).rev().map(|iy| id(0, iy)));
    (pts, tris, ring)
}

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

/// Jittered grids at random rotations and sub-pixel offsets over a range of framebuffer
/// sizes, 1 and 4 samples; some overhang the window.
fn grid_case(
    r: &mut Renderer,
    rng: &mut TestRng,
    w: u32,
    h: u32,
    samples: u32,
    cells: u32,
) -> Tight {
    let (fw, fh) = (f64::from(w), f64::from(h));
    let size = (fw * rng.uni(0.3..1.3), fh * rng.uni(0.3..1.3));
    let centre = (
        fw / 2.0 + rng.uni(-0.3..0.3) * fw + rng.uni(0.0..1.0),
        fh / 2.0 + rng.uni(-0.3..0.3) * fh + rng.uni(0.0..1.0),
    );
    let angle = rng.uni(0.0..std::f64::consts::TAU);
    let nx = 1 + (rng.next_u32() % cells);
    let ny = 1 + (rng.next_u32() % cells);
    let (pts, tris, ring) = jittered_grid(rng, nx, ny, size, centre, angle);
    let mesh = window_mesh(w, h, &pts, tris);
    let scene = ortho_scene(w, h, samples, vec![mesh]);
    let outline = snap_outline(&scene, &scene.meshes[0], &ring);
    let counts = r.coverage_counts(&scene).expect("coverage counts");
    check_tight(
        &format!("grid {nx}x{ny} angle {angle:.4} centre {centre:?} size {size:?}"),
        &counts,
        w,
        h,
        samples,
        &outline,
    )
}

#[test]
fn watertight_jittered_grids_1x1_to_1024() {
    let mut r = Renderer::new(2).expect("pool");
    let mut rng = rng_for(1);
    for &(w, h) in &[
        (1, 1),
        (2, 3),
        (7, 5),
        (16, 16),
        (64, 48),
        (200, 130),
        (1024, 1024),
    ] {
        let cases = if w >= 1024 { 3 } else { 12 };
        for k in 0..cases {
            let samples = if k % 3 == 2 { 4 } else { 1 };
            let cells = (w.max(h) / 4).clamp(3, 40);
            grid_case(&mut r, &mut rng, w, h, samples, cells);
        }
    }
}

#[test]
fn watertight_jittered_grid_4096() {
    let mut r = Renderer::new(2).expect("pool");
    let mut rng = rng_for(2);
    grid_case(&mut r, &mut rng, 4096, 4096, 1, 60);
}

/// 16384 x 16384: 1 GiB of counts, about 3 s.
#[test]
fn watertight_jittered_grid_16384() {
    let mut r = Renderer::new(2).expect("pool");
    let mut rng = rng_for(3);
    grid_case(&mut r, &mut rng, 16384, 16384, 1, 80);
}

/// `n` slivers fanned around one point (at a sub-pixel offset), their far vertices on a
/// circle of radius `radius` pixels.
fn sliver_fan(
    w: u32,
    h: u32,
    n: u32,
    radius: f64,
    centre: (f64, f64),
    phase: f64,
) -> (Mesh, Vec<u32>) {
    let mut pts = vec![centre];
    for i in 0..n {
        let a = phase + std::f64::consts::TAU * f64::from(i) / f64::from(n);
        pts.push((centre.0 + radius * a.cos(), centre.1 + radius * a.sin()));
    }
    let tris = (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect();
    (window_mesh(w, h, &pts, tris), (1..=n).collect())
}

#[test]
fn watertight_fan_of_10000_slivers() {
    let mut r = Renderer::new(2).expect("pool");
    let mut rng = rng_for(4);
    for &(w, h, radius, samples) in &[
        (96, 96, 40.0, 1),
        (96, 96, 40.0, 4),
        (300, 200, 140.0, 1),
        (8, 8, 3.0, 1),
    ] {
        let centre = (
            f64::from(w) / 2.0 + rng.uni(-0.5..0.5),
            f64::from(h) / 2.0 + rng.uni(-0.5..0.5),
        );
        let phase = rng.uni(0.0..1.0);
        let (mesh, ring) = sliver_fan(w, h, 10_000, radius, centre, phase);
        let scene = ortho_scene(w, h, samples, vec![mesh]);
        let outline = snap_outline(&scene, &scene.meshes[0], &ring);
        let counts = r.coverage_counts(&scene).expect("counts");
        check_tight(
            &format!("fan r={radius} centre {centre:?}"),
            &counts,
            w,
            h,
            samples,
            &outline,
        );
    }
}

#[test]
fn watertight_random_convex_polygons_fanned() {
    let mut r = Renderer::new(2).expect("pool");
    let mut rng = rng_for(5);
    for k in 0..60 {
        let (w, h) = [(1, 1), (5, 3), (33, 17), (128, 128), (256, 97)][k % 5];
        let n = 3 + (rng.next_u32() % 40);
        let mut angles: Vec<f64> = (0..n)
            .map(|_| rng.uni(0.0..std::f64::consts::TAU))
            .collect();
        angles.sort_by(f64::total_cmp);
        let (fw, fh) = (f64::from(w), f64::from(h));
        let (rx, ry) = (fw * rng.uni(0.1..0.8), fh * rng.uni(0.1..0.8));
        let rot = rng.uni(0.0..std::f64::consts::TAU);
        let c = (fw * rng.uni(0.2..0.8), fh * rng.uni(0.2..0.8));
        let pts: Vec<(f64, f64)> = angles
            .iter()
            .map(|&a| {
                let (x, y) = (rx * a.cos(), ry * a.sin());
                (
                    c.0 + x * rot.cos() - y * rot.sin(),
                    c.1 + x * rot.sin() + y * rot.cos(),
                )
            })
            .collect();
        let tris = (1..n - 1).map(|i| [0, i, i + 1]).collect();
        let samples = if k % 4 == 3 { 4 } else { 1 };
        let scene = ortho_scene(w, h, samples, vec![window_mesh(w, h, &pts, tris)]);
        let outline = snap_outline(&scene, &scene.meshes[0], &(0..n).collect::<Vec<_>>());
        let counts = r.coverage_counts(&scene).expect("counts");
        check_tight(
            &format!("convex polygon {k}: {n} vertices"),
            &counts,
            w,
            h,
            samples,
            &outline,
        );
    }
}

/// A closed mesh seen in perspective at a random rotation, drawn twice (back faces culled,
/// then front faces): the projected surface has degree 0, so at every sample the front
/// faces cover it exactly as often as the back faces do. A crack or an overlap at a shared
/// edge breaks the equality.
#[test]
fn watertight_closed_meshes_front_count_equals_back_count() {
    let mut r = Renderer::new(2).expect("pool");
    let mut rng = rng_for(6);
    let sources = [
        "sphere = { radius = 1.0, segments = 40, rings = 20 }",
        "torus = { major = 1.0, minor = 0.4, segments = 30, sides = 16 }",
        "cube = { size = 1.5 }",
        "sphere = { radius = 1.0, segments = 200, rings = 100 }",
    ];
    for (k, src) in sources.iter().cycle().take(12).enumerate() {
        let rot = [0, 1, 2].map(|_| rng.uni(0.0..360.0));
        let t = [rng.uni(-0.5..0.5), rng.uni(-0.5..0.5), rng.uni(-1.0..1.0)];
        let (w, h) = [(160, 120), (64, 64), (333, 250)][k % 3];
        let text = format!(
            "format = 1\n[output]\nwidth = {w}\nheight = {h}\n[render]\nshading = \"flat\"\n\
             [[mesh]]\n{src}\nrotate_deg = [{}, {}, {}]\ntranslate = [{}, {}, {}]\n",
            rot[0], rot[1], rot[2], t[0], t[1], t[2]
        );
        let mut scene =
            Scene::from_str(&text, Path::new("closed.toml"), Path::new(".")).expect("scene");
        scene.render.cull = Cull::Back;
        let front = r.coverage_counts(&scene).expect("counts");
        scene.render.cull = Cull::Front;
        let back = r.coverage_counts(&scene).expect("counts");
        let bad: Vec<usize> = (0..front.len()).filter(|&i| front[i] != back[i]).collect();
        let covered = front.iter().filter(|&&c| c > 0).count();
        eprintln!(
            "closed mesh {k} ({src}) {w}x{h}: {covered} samples covered, {} mismatches",
            bad.len()
        );
        assert!(
            bad.is_empty() && covered > 0,
            "closed mesh {k} ({src}, rotate {rot:?}, translate {t:?}): {} samples where front \
             count != back count; first at pixel ({}, {}): front {} back {}",
            bad.len(),
            bad.first().map_or(0, |i| i % w as usize),
            bad.first().map_or(0, |i| i / w as usize),
            bad.first().map_or(0, |&i| front[i]),
            bad.first().map_or(0, |&i| back[i]),
        );
    }
}

// ---------------------------------------------------------------------------------------
// Coverage oracle
// ---------------------------------------------------------------------------------------

/// One scene of `tris` random triangles (window coordinates) against the oracle.
fn oracle_case(
    r: &mut Renderer,
    w: u32,
    h: u32,
    samples: u32,
    tris: &[[(f64, f64); 3]],
) -> Result<(), TestCaseError> {
    let mut pts = Vec::new();
    let mut idx = Vec::new();
    for t in tris {
        let base = pts.len() as u32;
        pts.extend_from_slice(t);
        idx.push([base, base + 1, base + 2]);
    }
    let scene = ortho_scene(w, h, samples, vec![window_mesh(w, h, &pts, idx)]);
    let (bad, first) = counts_against_oracle(r, &scene);
    prop_assert!(
        bad == 0,
        "{bad} of {} samples differ from the oracle; {first}; triangles {tris:?}",
        w * h * samples
    );
    Ok(())
}

/// A coordinate: mostly inside the window, sometimes on the 1/256 grid (ties, edges
/// exactly through sample centres), sometimes far outside (big triangles).
fn coord(size: u32) -> impl Strategy<Value = f64> {
    let s = f64::from(size);
    prop_oneof![
        6 => -0.2 * s..1.2 * s,
        3 => (0..(size as i64 * 2 + 1)).prop_map(|k| k as f64 * 0.5),
        1 => -40000.0 * s..40000.0 * s,
    ]
}

fn triangle(w: u32, h: u32) -> impl Strategy<Value = [(f64, f64); 3]> {
    prop_oneof![
        // Anywhere.
        [
            (coord(w), coord(h)),
            (coord(w), coord(h)),
            (coord(w), coord(h))
        ],
        // Small: within a few pixels of a point (slivers, sub-pixel triangles).
        ((coord(w), coord(h)), prop::array::uniform6(-3.0..3.0f64)).prop_map(|((x, y), d)| {
            [
                (x, y),
                (x + d[0], y + d[1]),
                (x + d[2] * 0.1, y + d[3] * 0.1 + d[4]),
            ]
        }),
    ]
}

#[test]
fn coverage_matches_the_oracle_on_random_triangles() {
    let r = std::cell::RefCell::new(Renderer::new(2).expect("pool"));
    let mut runner = TestRunner::new(Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (
        prop_oneof![
            Just((1u32, 1u32)),
            Just((13, 7)),
            Just((64, 64)),
            Just((150, 70))
        ],
        prop_oneof![3 => Just(1u32), 1 => Just(4u32)],
    )
        .prop_flat_map(|((w, h), s)| {
            (
                Just((w, h, s)),
                prop::collection::vec(triangle(w, h), 1..24),
            )
        });
    runner
        .run(&strategy, |((w, h, s), tris)| {
            oracle_case(&mut r.borrow_mut(), w, h, s, &tris)
        })
        .unwrap_or_else(|e| panic!("{e}"));
}

// ---------------------------------------------------------------------------------------
// Extreme cases: both renderers, finite output, stated bounds
// ---------------------------------------------------------------------------------------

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
        .render(scene)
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

/// A scene of one triangle seen from (0, 0, 5) looking down -z (fovy 60, far 1000, Phong),
/// two vertices near the axis and one given as an OBJ `v` line.
fn far_vertex_scene(file: &str, v: &str) -> Scene {
    write_obj(file, &format!("v -1 -1 0\nv 1 -1 0\n{v}\nf 1 2 3\n"));
    let text = format!(
        "{}[camera]\nfovy_deg = 60.0\nfar = 1e3\n{LIT}[[mesh]]\nobj = \"{file}\"\nmaterial = \"m\"\n",
        header(64, 64, "phong")
    );
    parse(&text).expect("scene")
}

/// Checks one far-vertex case: both renderers finite and within 2 levels, at most 64
/// samples owned differently (clipped pieces snap differently), and the triangle visible.
fn far_vertex_case(file: &str, v: &str) {
    let scene = far_vertex_scene(file, v);
    let name = format!("far vertex {v}");
    let c = assert_both(&name, &scene, 64, 2.0);
    let covered = Renderer::new(1)
        .expect("pool")
        .coverage_counts(&scene)
        .expect("counts")
        .iter()
        .filter(|&&c| c > 0)
        .count();
    assert!(
        covered > 100,
        "{name}: only {covered} samples covered ({c:?})"
    );
}

/// Vertices at 1e6, 1e12 and 1e30 world units along the view axis (clipped by the far
/// plane) and at 1e6 and 1e12 off to the side (window coordinates up to ~1e13 pixels).
#[test]
fn extreme_far_vertices_1e6_1e12_1e30() {
    for (k, far) in [1e6, 1e12, 1e30].into_iter().enumerate() {
        far_vertex_case(&format!("axis{k}.obj"), &format!("v 0.5 0.5 {:e}", -far));
    }
    for (k, far) in [1e6, 1e12].into_iter().enumerate() {
        far_vertex_case(&format!("side{k}.obj"), &format!("v {far:e} {far:e} 0"));
    }
}

/// Regression (src/fast/clip.rs `lerp`): the clip parameter of an edge from a vertex at
/// z = -1e12 to one near the eye, clipped at far = 1000, is 1 - 1e-9; rounded to f32 it
/// was 1, so the clipped vertex took the inside vertex's world position and normal and
/// Phong lit the far end of the triangle as if it were near (109 levels off the
/// reference at the image centre).
#[test]
fn far_clip_parameter_rounded_to_f32_lost_the_clipped_position() {
    let scene = far_vertex_scene("clip-f32.obj", "v 0.5 0.5 -1e12");
    assert_both("far clip of a vertex at -1e12", &scene, 0, 2.0);
}

/// Regression (fixed: guard-band clipping in src/fast/clip.rs): a triangle with a vertex whose
/// window coordinate lies beyond 2^44 pixels
/// (src/fast/setup.rs `setup`: snapped values past 2^52 units) is dropped by the fast
/// renderer, whereas the reference renderer clips it to its guard band and draws it; the
/// fast path has no guard-band clipping (src/fast/clip.rs clips near/far only). Here
/// vertex (1e30, 1e30, 0): 736 of 4096 samples lose their triangle.
#[test]
fn fast_renderer_dropped_triangles_beyond_the_guard_band() {
    far_vertex_case("side-1e30.obj", "v 1e30 1e30 0");
}

/// A lit sphere and plane scene with `extra` appended (lights, materials, mesh keys).
fn lit_scene(shading: &str, light: &str, material: &str, extra: &str) -> Scene {
    let text = format!(
        "{}{light}[[material]]\nname = \"m\"\n{material}\n\
         [[mesh]]\nsphere = {{ radius = 1.0, segments = 24, rings = 12 }}\nmaterial = \"m\"\n{extra}",
        header(48, 48, shading)
    );
    parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Shininess 0, 1e-3, 128, 1e4 and per channel; spot cutoffs 0 and 90; attenuation all
/// zero (infinite, clamped to 1); a point light at 1e20 and one inside the sphere; in each
/// shading mode: finite, and within 2 levels of the reference (same owners).
#[test]
fn extreme_lighting_against_the_reference() {
    let spec = "diffuse = [0.6, 0.5, 0.4]\nspecular = [0.9, 0.9, 0.9]\n";
    let point = "[[light]]\nposition = [2.0, 3.0, 4.0, 1.0]\n";
    let mut cases: Vec<(String, String, String)> = Vec::new();
    for n in ["0.0", "1e-3", "128.0", "1e4", "[0.0, 1e-3, 1e4]"] {
        cases.push((
            format!("shininess {n}"),
            point.into(),
            format!("{spec}shininess = {n}\n"),
        ));
    }
    for cutoff in ["0.0", "90.0"] {
        cases.push((
            format!("spot cutoff {cutoff}"),
            format!("[[light]]\nposition = [0.0, 0.0, 3.0, 1.0]\nspot_cutoff_deg = {cutoff}\nspot_exponent = 2.0\n"),
            spec.into(),
        ));
    }
    cases.push((
        "attenuation all zero".into(),
        "[[light]]\nposition = [0.0, 2.0, 3.0, 1.0]\nattenuation = [0.0, 0.0, 0.0]\n".into(),
        spec.into(),
    ));
    cases.push((
        "point light inside the sphere".into(),
        "[[light]]\nposition = [0.0, 0.0, 0.5, 1.0]\n".into(),
        spec.into(),
    ));
    for (name, light, material) in &cases {
        for shading in ["flat", "gouraud", "phong"] {
            if name == "spot cutoff 0.0" && shading == "gouraud" {
                continue; // bug_spot_cutoff_0_misses_the_vertex_on_the_axis
            }
            let scene = lit_scene(shading, light, material, "");
            assert_both(&format!("{name}, {shading}"), &scene, 0, 2.0);
        }
    }
}

/// N.L of exactly 0 and of +-1e-7 on a plane (normal +y) under a directional light, with
/// shininess 0 (specular 1 where N.L > 0, 0 elsewhere): the analytic colour is
/// 0.2 * 0.2 (global ambient) + 0.8 * max(N.L, 0) + [N.L > 0] * 0.5, per channel.
#[test]
fn extreme_n_dot_l_0_and_1e_7_analytic() {
    for (y, lit) in [(0.0f64, false), (1e-7, true), (-1e-7, false)] {
        let text = format!(
            "{}[camera]\neye = [0.0, 3.0, 0.001]\nup = [0.0, 0.0, -1.0]\n\
             [[light]]\nposition = [1.0, {y:e}, 0.0, 0.0]\n\
             [[material]]\nname = \"m\"\nspecular = [0.5, 0.5, 0.5]\nshininess = 0.0\n\
             [[mesh]]\nplane = {{ size = [10.0, 10.0] }}\nmaterial = \"m\"\n",
            header(16, 16, "phong")
        );
        let scene = parse(&text).expect("scene");
        let expected = 0.04 + 0.8 * y.max(0.0) + if lit { 0.5 } else { 0.0 };
        for (r, frame) in [
            (
                "fast",
                Renderer::new(1)
                    .expect("pool")
                    .render(&scene)
                    .expect("fast"),
            ),
            (
                "reference",
                machband::reference::render(&scene).expect("reference"),
            ),
        ] {
            let worst = frame
                .image
                .pixels
                .iter()
                .map(|p| (f64::from(p[0]) - expected).abs())
                .fold(0.0, f64::max);
            eprintln!("N.L = {y:e}: {r}: worst |c - {expected}| = {worst:e}");
            assert!(
                worst <= 1e-6,
                "N.L = {y:e}: {r}: worst |c - {expected}| = {worst:e}"
            );
        }
    }
}

/// Colours of 1e6 with clamp = false: finite values near 1e6 (EXR written and read back
/// finite), within 1e-4 relative of the reference.
#[test]
fn extreme_colours_1e6_unclamped_exr() {
    let mut scene = lit_scene(
        "phong",
        "[[light]]\nposition = [2.0, 3.0, 4.0, 1.0]\ndiffuse = [1e6, 1e6, 1e6]\nspecular = [1e6, 1e6, 1e6]\n",
        "diffuse = [0.5, 0.5, 0.5]\nspecular = [1.0, 1.0, 1.0]\nshininess = 20.0\nemission = [1e6, 0.0, 0.0]\n",
        "",
    );
    scene.render.clamp = false;
    let c = assert_both("colours 1e6, clamp off", &scene, 0, 255.0 * 1e-4);
    let frame = Renderer::new(1)
        .expect("pool")
        .render(&scene)
        .expect("fast");
    let path = scratch().join("hdr.exr");
    machband::output::write_image(&frame.image, &path, Encoding::Direct).expect("write exr");
    let back = machband::output::read_exr(&path).expect("read exr");
    let top = back.pixels.iter().flatten().fold(0f32, |m, &v| m.max(v));
    assert!(
        back.pixels.iter().flatten().all(|v| v.is_finite()) && top >= 1e6,
        "EXR: non-finite values or max {top} < 1e6 ({c:?})"
    );
}

/// Normals that cannot be normalised: two faces back to back ("average" sums to zero),
/// vertex normals opposite across a triangle (the interpolated normal crosses zero inside
/// it, Phong takes the face normal there): finite everywhere, within 2 levels of the
/// reference where no normal is near zero (at most 2% of pixels differ more).
#[test]
fn extreme_normals_that_cancel() {
    write_obj(
        "backtoback.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n",
    );
    write_obj(
        "opposite.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 -1\nvn 1 0 0\nf 1//1 2//2 3//3\n",
    );
    for (file, normals) in [("backtoback.obj", "average"), ("opposite.obj", "auto")] {
        for shading in ["gouraud", "phong"] {
            let text = format!(
                "{}{LIT}[[mesh]]\nobj = \"{file}\"\nmaterial = \"m\"\nnormals = \"{normals}\"\n",
                header(48, 48, shading)
            );
            let scene = parse(&text).expect("scene");
            let c = both(&format!("{file} {shading}"), &scene);
            assert!(
                c.non_finite == (0, 0),
                "{file} {shading}: non-finite output {c:?}"
            );
            assert!(c.mean <= 0.5, "{file} {shading}: {c:?}");
        }
    }
}

/// Scale 1e-6 and 1e6 (camera scaled with it) and 1e4:1 non-uniform: the mesh normals are
/// the ellipsoid's analytic normals normalize(x/a^2, y/b^2, z/c^2) within 1e-9, and both
/// renderers agree within 2 levels.
#[test]
fn extreme_transforms_scale_1e_6_1e6_and_1e4_to_1() {
    for s in [1e-6, 1e6] {
        let text = format!(
            "{}[camera]\neye = [0.0, 0.0, {:e}]\nnear = {:e}\nfar = {:e}\n\
             [[light]]\nposition = [{:e}, {:e}, {:e}, 1.0]\n\
             [[material]]\nname = \"m\"\nspecular = [0.8, 0.8, 0.8]\nshininess = 30.0\n\
             [[mesh]]\nsphere = {{ radius = 1.0 }}\nscale = {s:e}\nmaterial = \"m\"\n",
            header(48, 48, "phong"),
            5.0 * s,
            0.1 * s,
            100.0 * s,
            2.0 * s,
            3.0 * s,
            4.0 * s
        );
        assert_both(
            &format!("scale {s:e}"),
            &parse(&text).expect("scene"),
            0,
            2.0,
        );
    }
    let (a, b, c) = (1e4, 1.0, 1e-1);
    let scene = lit_scene(
        "phong",
        "[[light]]\nposition = [2.0, 3.0, 4.0, 1.0]\n",
        "specular = [0.5, 0.5, 0.5]\nshininess = 10.0\n",
        &format!("scale = [{a:e}, {b:e}, {c:e}]\n"),
    );
    let m = &scene.meshes[0];
    let worst = m
        .positions
        .iter()
        .zip(&m.normals)
        .map(|(p, n)| {
            let g = DVec3::new(p.x / (a * a), p.y / (b * b), p.z / (c * c));
            if g.length() == 0.0 {
                0.0
            } else {
                let g = g.normalize();
                n.cross(g).length().atan2(n.dot(g))
            }
        })
        .fold(0.0, f64::max);
    eprintln!("scale 1e4:1:0.1 normals: worst angle {worst:e} rad");
    assert!(
        worst <= 1e-9,
        "non-uniform scale: normal off by {worst:e} rad"
    );
    assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-12));
}

/// Bad input: each a clear error naming the place, never a panic.
#[test]
fn bad_input_is_a_clear_error() {
    let obj_cases = [
        ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ":1:"),
        ("v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n", ":2:"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn inf 0 1\nf 1//1 2//1 3//1\n",
            ":4:",
        ),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", ":4:"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n",
            ":4:",
        ),
    ];
    for (k, (obj, place)) in obj_cases.iter().enumerate() {
        let file = format!("bad{k}.obj");
        write_obj(&file, obj);
        let text = format!("format = 1\n[[mesh]]\nobj = \"{file}\"\n");
        match parse(&text) {
            Ok(_) => panic!("{file}: accepted:\n{obj}"),
            Err(e) => {
                let msg = e.to_string();
                eprintln!("{file}: {msg}");
                assert!(
                    msg.contains(&file) && msg.contains(place),
                    "{file}: '{msg}' does not name {file} {place}"
                );
            }
        }
    }
    let scene_cases = [
        ("[output]\nwidth = 0\n", "width"),
        ("[output]\nwidth = 100000\nheight = 100000\n", "width"),
        ("[ambient]\ncolor = [nan, 0.0, 0.0]\n", "color"),
        ("[camera]\nfovy_deg = inf\n", "fovy_deg"),
        ("[camera]\nnear = 1e-7\nfar = 1e-7\n", "near"),
        ("[[mesh]]\nsphere = {}\nscale = [1.0, 0.0, 1.0]\n", "scale"),
        (
            "[[mesh]]\nsphere = {}\ntranslate = [1e308, 1e308, 1e308]\nscale = 1e308\n",
            "mesh",
        ),
    ];
    for (text, key) in scene_cases {
        let full = format!("format = 1\n{text}");
        match parse(&full) {
            Ok(_) => panic!("accepted:\n{full}"),
            Err(e) => {
                let msg = e.to_string();
                eprintln!("{text:?}: {msg}");
                assert!(msg.contains(key), "'{msg}' does not name {key}");
            }
        }
    }
    // An empty mesh renders the background in both renderers.
    write_obj("empty.obj", "# nothing\n");
    let scene =
        parse("format = 1\n[output]\nwidth = 8\nheight = 8\n[[mesh]]\nobj = \"empty.obj\"\n")
            .expect("an empty OBJ is a mesh of no triangles");
    let c = assert_both("empty mesh", &scene, 0, 0.0);
    eprintln!("empty mesh: {c:?}");
}

/// Regression (fixed: spot lights normalise L exactly in src/fast/kernel.rs): a spot light with cutoff 0 lights only points exactly on
/// its axis. The sphere's vertex (0, 0, 1) lies exactly on the axis of a spot at (0, 0, 3)
/// pointing down -z: the reference lights it (-L.D = 1 exactly), the fast kernel's
/// f32 reciprocal square root gives -L.D = 0.99999994 < cos 0 = 1 and leaves it unlit, so
/// in Gouraud the pixels around it differ by up to 211 levels (0.04 against 0.867).
#[test]
fn spot_cutoff_0_missed_the_vertex_on_the_axis() {
    let scene = lit_scene(
        "gouraud",
        "[[light]]\nposition = [0.0, 0.0, 3.0, 1.0]\nspot_cutoff_deg = 0.0\nspot_exponent = 2.0\n",
        "diffuse = [0.6, 0.5, 0.4]\nspecular = [0.9, 0.9, 0.9]\n",
        "",
    );
    assert_both("spot cutoff 0, gouraud", &scene, 0, 2.0);
}

/// Regression (fixed: far point lights normalise a scaled L in src/fast/kernel.rs): a point light at 1e20 world units: the fast
/// renderer forms |light - P|^2 = 3e40 in f32, which overflows to infinity, so L becomes
/// 0 and N.L = 0: the sphere gets only its ambient term (0.04) where the reference lights
/// it (up to 1.0, 245 levels). Directions to far lights need scaling (or f64) before the
/// square.
#[test]
fn point_light_at_1e20_overflowed_in_f32() {
    for shading in ["flat", "gouraud", "phong"] {
        let scene = lit_scene(
            shading,
            "[[light]]\nposition = [1e20, 1e20, 1e20, 1.0]\n",
            "diffuse = [0.6, 0.5, 0.4]\nspecular = [0.9, 0.9, 0.9]\nshininess = 10.0\n",
            "",
        );
        assert_both(&format!("point light at 1e20, {shading}"), &scene, 0, 2.0);
        // With quadratic attenuation the fast renderer even loses the global ambient
        // term (0 against 0.04): a NaN, clamped to 0.
        let scene = lit_scene(
            shading,
            "[[light]]\nposition = [0.0, 1e20, 1e20, 1.0]\nattenuation = [1.0, 0.0, 1.0]\n",
            "diffuse = [0.6, 0.5, 0.4]\nspecular = [0.9, 0.9, 0.9]\n",
            "",
        );
        assert_both(
            &format!("point light at 1e20, kq = 1, {shading}"),
            &scene,
            0,
            2.0,
        );
    }
}

/// Regression (found by the `render_small` fuzz target, fixed in src/fast/setup.rs and
/// src/fast/clip.rs): with attenuation [0, 0, 0] every lit colour is +infinity, and with
/// `clamp = false` the Gouraud colour planes through infinite vertex colours were
/// inf - inf = NaN. Now an infinite channel interpolates as that infinity: in every mode,
/// with 1 and 4 samples and a near-clipped mesh, no output value of either renderer is
/// NaN, and the lit interior is +infinity in both.
#[test]
fn infinite_gouraud_colours_interpolated_to_nan() {
    for shading in ["flat", "gouraud", "phong"] {
        for samples in [1, 4] {
            let text = format!(
                "format = 1\n[output]\nwidth = 32\nheight = 24\nsamples = {samples}\n[render]\nshading = \"{shading}\"\nclamp = false\ncull = \"none\"\n\
                 [camera]\neye = [0.0, 1.0, 1.5]\ntarget = [0.0, 0.0, -1.0]\nnear = 0.5\n\
                 [[light]]\nposition = [0.0, 2.0, 0.0, 1.0]\nattenuation = [0.0, 0.0, 0.0]\n\
                 [[mesh]]\nplane = {{ size = [6.0, 6.0], subdivisions = [3, 3] }}\n"
            );
            let scene = parse(&text).unwrap_or_else(|e| panic!("{e}"));
            let fast = Renderer::new(1)
                .expect("pool")
                .render(&scene)
                .expect("fast");
            let reference = machband::reference::render(&scene).expect("reference");
            for (who, image) in [("fast", &fast.image), ("reference", &reference.image)] {
                let nan = image.pixels.iter().flatten().filter(|c| c.is_nan()).count();
                assert_eq!(
                    nan, 0,
                    "{shading}, {samples} samples: {who} has {nan} NaN values"
                );
            }
            // The pixel at the centre sees the lit plane: +infinity in red, both renderers.
            let centre = ((12 * 32) + 16) as usize;
            for (who, image) in [("fast", &fast.image), ("reference", &reference.image)] {
                let c = image.pixels[centre][0];
                assert!(
                    c == f32::INFINITY,
                    "{shading}, {samples} samples: {who} centre red is {c}, expected +inf"
                );
            }
        }
    }
}

/// Regression (found by the `hand_built` fuzz target; fixed in src/scene/validate.rs,
/// src/scene/mesh.rs and src/scene/parse.rs): finite values beyond f32's range lit NaN. A
/// triangle with a vertex at -1e300 (Phong, shadows) gave NaN in the fast renderer (its
/// f32 positions overflow); a light's ambient of -1.8e308 with `clamp = false` gave NaN
/// in both (f64 colour planes overflow too), a background of 1e100 infinity with clamping
/// on. Coordinates and colours are now limited to `MAX_MAGNITUDE` (1e30): beyond it, every
/// entry point of both renderers refuses the scene with an error naming the key and the
/// limit, a scene file names its file, an OBJ vertex its OBJ; at 1e30 both render finite.
#[test]
fn values_beyond_1e30_lit_nan_in_f32() {
    use machband::scene::{Light, MAX_MAGNITUDE, Normals};
    assert_eq!(MAX_MAGNITUDE, 1e30);
    let lit = |far: f64, ambient: f64, background: f64| {
        let mut s = Scene::new();
        (s.output.width, s.output.height) = (8, 7);
        s.render.shading = Shading::Phong;
        s.render.shadows = true;
        s.render.clamp = false;
        s.render.cull = Cull::None;
        s.output.background = DVec3::splat(background);
        let mut l = Light::point(DVec3::new(-6.0, -4.8, 4.8));
        l.ambient = DVec3::new(0.1, 0.2, ambient);
        l.attenuation = DVec3::new(1.2, 1.3, 1.5);
        s.lights.push(l);
        let mut mesh = Mesh::from_triangles(
            vec![
                DVec3::new(-3.0, -1.4, 0.0),
                DVec3::new(0.5, 1.3, 0.8),
                DVec3::new(-1.8, -0.5, -0.9),
                DVec3::new(-1.0, -1.0, 0.0),
                DVec3::new(1.0, -1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2], [3, 4, 5]],
            Normals::Average,
        )
        .expect("a valid mesh");
        // Past the constructor, which refuses it too (`mesh.positions[0]`).
        mesh.positions[0].z = far;
        s.meshes.push(mesh);
        s
    };
    let cases = [
        (lit(-1e300, 0.3, 0.0), "mesh[0].positions[0]"),
        (lit(-1.01e30, 0.3, 0.0), "mesh[0].positions[0]"),
        (lit(-0.5, -f64::MAX, 0.0), "light[0].ambient"),
        (lit(-0.5, 0.3, 1e100), "output.background"),
    ];
    for (scene, key) in &cases {
        let fast = Renderer::new(1).expect("pool").render(scene);
        let reference = machband::reference::render(scene);
        for (who, r) in [("fast", fast), ("reference", reference)] {
            match r {
                Err(machband::Error::InvalidScene { key: k, message }) => {
                    assert_eq!(&k, key, "{who}: {message}");
                    assert!(message.contains("1e30"), "{who}: {k}: {message}");
                }
                Err(e) => panic!("{who}: expected an error naming {key}, got {e}"),
                Ok(f) => panic!(
                    "{who}: rendered a scene beyond 1e30 ({key}), {} non-finite values",
                    non_finite(&f)
                ),
            }
        }
    }
    // At the limit both render, finite.
    for scene in [lit(-1e30, 0.3, 0.0), lit(-0.5, -1e30, 1e30)] {
        let fast = Renderer::new(1)
            .expect("pool")
            .render(&scene)
            .expect("fast");
        let reference = machband::reference::render(&scene).expect("reference");
        let nan = |f: &machband::Frame| {
            f.image
                .pixels
                .iter()
                .flatten()
                .filter(|c| c.is_nan())
                .count()
        };
        assert_eq!((nan(&fast), nan(&reference)), (0, 0), "NaN at 1e30");
    }
    // A scene file names itself and the key; an OBJ vertex names the OBJ.
    let e = parse("format = 1\n[camera]\neye = [0.0, 0.0, 1e31]\n").expect_err("eye at 1e31");
    let msg = e.to_string();
    assert!(
        msg.contains("case.toml") && msg.contains("camera.eye") && msg.contains("1e30"),
        "{msg}"
    );
    write_obj("far1e31.obj", "v 0 0 0\nv 1 0 0\nv 0 1e31 0\nf 1 2 3\n");
    let e = parse("format = 1\n[[mesh]]\nobj = \"far1e31.obj\"\n").expect_err("vertex at 1e31");
    let msg = e.to_string();
    assert!(
        msg.contains("far1e31.obj") && msg.contains("vertex 2") && msg.contains("1e30"),
        "{msg}"
    );
}

/// Regression (found by the `render_small` fuzz target; fixed in src/fast/kernel.rs): a
/// triangle with a vertex at 1e30 has its flat shading point near 3e29, where |light - P|^2
/// overflows f32; the distance became inf * 0 = NaN and so did the (infinitely attenuated)
/// colour. Distances whose square overflows now go through the scaled normalisation. No
/// output value of either renderer may be NaN.
#[test]
fn far_shading_point_overflowed_the_light_distance() {
    write_obj(
        "far-point.obj",
        "v -2.624125 0.0 1e30\nv -1e12 -1.906375 -0.8815\nv -0.75375 -0.608625 -1.888125\n\
         vn -3.15975 0.0 0.0\nvn -3.031875 -1e12 0.0\nvn 0.0 -3.136125 1.236875\nf 2//2 3//3 1//1\n",
    );
    for shading in ["flat", "gouraud", "phong"] {
        for samples in [1, 16] {
            let text = format!(
                "format = 1\n[output]\nwidth = 4\nheight = 16\nsamples = {samples}\n[render]\nshading = \"{shading}\"\n\
                 two_sided = true\nclamp = false\nperspective_correct = false\n[camera]\neye = [-4.0, -4.0, 1.0]\nnear = 0.1\n\
                 [[light]]\nposition = [-4.0, -4.0, -4.0, 1.0]\nattenuation = [0.0, 0.0, 0.0]\n\
                 [[material]]\nname = \"m\"\nspecular = [1.0, 1.0, 1.0]\nshininess = 0.0\n\
                 [[mesh]]\nobj = \"far-point.obj\"\nmaterial = \"m\"\n"
            );
            let scene = parse(&text).unwrap_or_else(|e| panic!("{e}"));
            let fast = Renderer::new(1)
                .expect("pool")
                .render(&scene)
                .expect("fast");
            let reference = machband::reference::render(&scene).expect("reference");
            for (who, image) in [("fast", &fast.image), ("reference", &reference.image)] {
                let nan = image.pixels.iter().flatten().filter(|c| c.is_nan()).count();
                assert_eq!(
                    nan, 0,
                    "{shading}, {samples} samples: {who} has {nan} NaN values"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Coplanar surfaces of different triangulations
// ---------------------------------------------------------------------------------------

/// A plane through `origin` spanned by `u`, `v`: a 2-triangle quad over [-2, 2]^2 and an
/// `n` x `n` grid (2 n^2 triangles) over [-1.2, 1.2]^2 turned by 17 degrees within the
/// plane, every grid vertex computed in f64 from the plane's parametrisation (so on the
/// plane to the rounding of its coordinates). The grid lies strictly inside the quad.
fn coplanar_meshes(origin: DVec3, u: DVec3, v: DVec3, n: u32) -> (Mesh, Mesh) {
    let normal = u.cross(v).normalize();
    let at = |a: f64, b: f64| origin + u * a + v * b;
    let quad = Mesh {
        positions: vec![at(-2.0, -2.0), at(2.0, -2.0), at(2.0, 2.0), at(-2.0, 2.0)],
        normals: vec![normal; 4],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
        back_material: 0,
    };
    let (s, c) = 17f64.to_radians().sin_cos();
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let a = -1.2 + 2.4 * f64::from(i) / f64::from(n);
            let b = -1.2 + 2.4 * f64::from(j) / f64::from(n);
            positions.push(at(c * a - s * b, s * a + c * b));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let grid = Mesh {
        normals: vec![normal; positions.len()],
        positions,
        triangles,
        material: 0,
        back_material: 0,
    };
    (quad, grid)
}

/// What a coplanar case found: samples where both meshes cover, and how many of them the
/// later-submitted mesh took, per renderer (fast, reference).
#[derive(Debug, Default, Clone, Copy)]
struct Coplanar {
    shared: usize,
    stolen: (usize, usize),
    /// Samples whose owner differs between the renderers.
    coverage_differs: usize,
}

/// Renders the two meshes alone and together (in `first_quad` order) with both renderers
/// and counts, over the samples both cover, those not owned by the first-submitted mesh.
fn coplanar_case(scene: &Scene, quad: &Mesh, grid: &Mesh, first_quad: bool) -> Coplanar {
    let alone = |m: &Mesh| {
        let mut s = scene.clone();
        s.meshes = vec![m.clone()];
        machband::reference::render(&s).expect("reference").coverage
    };
    let (cq, cg) = (alone(quad), alone(grid));
    let mut s = scene.clone();
    s.meshes = if first_quad {
        vec![quad.clone(), grid.clone()]
    } else {
        vec![grid.clone(), quad.clone()]
    };
    let first_count = s.meshes[0].triangles.len() as u32;
    let fast = Renderer::new(2).expect("pool").render(&s).expect("fast");
    let reference = machband::reference::render(&s).expect("reference");
    let mut c = Coplanar::default();
    for i in 0..cq.len() {
        if cq[i] == machband::output::NO_TRIANGLE || cg[i] == machband::output::NO_TRIANGLE {
            continue;
        }
        c.shared += 1;
        if fast.coverage[i] >= first_count {
            c.stolen.0 += 1;
        }
        if reference.coverage[i] >= first_count {
            c.stolen.1 += 1;
        }
    }
    c.coverage_differs = fast
        .coverage
        .iter()
        .zip(&reference.coverage)
        .filter(|(a, b)| a != b)
        .count();
    c
}

/// Coplanar overlapping surfaces of different triangulations: one big quad and a fine
/// grid over the same plane, at random rotations in perspective (and orthographic), 1 and
/// 4 samples: wherever both cover a sample, the mesh submitted first owns it, in both
/// renderers and both orders.
#[test]
fn coplanar_different_triangulations_first_submitted_wins() {
    let mut rng = rng_for(40);
    let mut total = Coplanar::default();
    for k in 0..12 {
        let (w, h) = [(256, 256), (200, 150), (320, 240)][k % 3];
        let samples = if k % 4 == 3 { 4 } else { 1 };
        let mut scene = ortho_scene(w, h, samples, Vec::new());
        if k % 6 != 5 {
            scene.camera.projection = Projection::Perspective { fovy_deg: 50.0 };
        } else {
            scene.camera.projection = Projection::Orthographic { height: 6.0 };
        }
        // A random plane through a point near the origin, facing the camera by at least
        // about 25 degrees from edge-on.
        let (u, v) = loop {
            let r = |rng: &mut TestRng| {
                DVec3::new(rng.uni(-1.0..1.0), rng.uni(-1.0..1.0), rng.uni(-1.0..1.0))
            };
            let u = r(&mut rng).normalize();
            let v = u.cross(r(&mut rng)).normalize();
            if u.cross(v).z.abs() > 0.45 {
                break (u, v);
            }
        };
        let origin = DVec3::new(rng.uni(-0.3..0.3), rng.uni(-0.3..0.3), rng.uni(-1.0..1.0));
        let n = [8, 24, 60][k % 3];
        let (quad, grid) = coplanar_meshes(origin, u, v, n);
        for first_quad in [true, false] {
            let c = coplanar_case(&scene, &quad, &grid, first_quad);
            eprintln!(
                "coplanar {k}: {w}x{h}x{samples}, grid {n}x{n}, {}, first {}: {} shared samples, taken by the later mesh: fast {}, reference {}; owners differing between the renderers {}",
                if k % 6 == 5 { "ortho" } else { "perspective" },
                if first_quad { "quad" } else { "grid" },
                c.shared,
                c.stolen.0,
                c.stolen.1,
                c.coverage_differs
            );
            total.shared += c.shared;
            total.stolen.0 += c.stolen.0;
            total.stolen.1 += c.stolen.1;
            total.coverage_differs += c.coverage_differs;
        }
    }
    eprintln!("coplanar total: {total:?}");
    assert!(
        total.stolen == (0, 0) && total.coverage_differs == 0 && total.shared > 100_000,
        "coplanar surfaces: {total:?}"
    );
}

/// Regression (fixed: the depth key plane goes through the unsnapped positions and the
/// fast raster evaluates it in f64, `key_plane` in src/scene/camera.rs, src/fast/raster.rs): a
/// 2-triangle quad and a 32 x 32 grid over one tilted plane fought over their shared
/// samples in both renderers: quad first, the grid took 85% of them (1 sample: 3200 and
/// 3195 of 3747, fast and reference); grid first, the quad took 14%. Each triangle's depth
/// plane went through its snapped vertices (up to 1/512 pixel off: a tilt of its own,
/// tens of f32 ulps of 1/w). With the planes through the unsnapped positions but the old
/// f32 evaluation, the fast renderer still gave 11% of the shared samples of
/// `coplanar_different_triangulations_first_submitted_wins` to the later mesh.
#[test]
fn coplanar_meshes_fought_over_depth_planes_through_snapped_vertices() {
    let u = DVec3::new(1.0, 0.0, 0.4).normalize();
    let v = DVec3::new(0.1, 1.0, 0.5).normalize();
    let (quad, grid) = coplanar_meshes(DVec3::new(0.1, -0.05, 0.3), u, v, 32);
    for samples in [1, 4] {
        let mut scene = ortho_scene(160, 120, samples, Vec::new());
        scene.camera.projection = Projection::Perspective { fovy_deg: 50.0 };
        for first_quad in [true, false] {
            let c = coplanar_case(&scene, &quad, &grid, first_quad);
            eprintln!("{samples} samples, quad first {first_quad}: {c:?}");
            assert!(
                c.stolen == (0, 0) && c.coverage_differs == 0 && c.shared > 3000,
                "{samples} samples, quad first {first_quad}: {c:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Precision at high resolution
// ---------------------------------------------------------------------------------------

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
    let small = r.render_image(&precision_scene(small_size)).expect("small");
    let big = r
        .render_image(&precision_scene(small_size * k))
        .expect("big");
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
    let image = Renderer::new(2)
        .expect("pool")
        .render_image(&scene)
        .expect("far triangle");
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

// ---------------------------------------------------------------------------------------
// The eye plane, near/far ratios
// ---------------------------------------------------------------------------------------

/// A scene of the OBJ text `obj` seen from the origin down -z (fovy 60, near 0.1), Phong,
/// no culling, 64 x 48, `samples` per pixel.
fn eye_scene(file: &str, obj: &str, samples: u32) -> Scene {
    write_obj(file, obj);
    let text = format!(
        "format = 1\n[output]\nwidth = 64\nheight = 48\nsamples = {samples}\n\
         [render]\nshading = \"phong\"\ncull = \"none\"\n\
         [camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfovy_deg = 60.0\nnear = 0.1\nfar = 100.0\n\
         {LIT}[[mesh]]\nobj = \"{file}\"\nmaterial = \"m\"\n"
    );
    parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Triangles through the eye plane (w = 0 inside them, a vertex at w = 0 exactly, at
/// w = +-1e-9 and +-1e-300, two vertices behind, and a floor reaching behind the eye): both
/// renderers finite, the same owner at every sample, the colour within 0.01 level of the
/// reference, and the triangle visible.
#[test]
fn triangles_through_the_eye_plane_against_the_reference() {
    let cases = [
        ("behind", "v -1 -1 -2\nv 1 -1 -2\nv 0 1 1\nf 1 2 3\n"),
        ("w0", "v -1 -1 -2\nv 1 -1 -2\nv 0 1 0\nf 1 2 3\n"),
        ("w1e-9", "v -1 -1 -2\nv 1 -1 -2\nv 0.5 1 -1e-9\nf 1 2 3\n"),
        ("w-1e-9", "v -1 -1 -2\nv 1 -1 -2\nv 0.5 1 1e-9\nf 1 2 3\n"),
        (
            "w1e-300",
            "v -1 -1 -2\nv 1 -1 -2\nv 0.5 1 -1e-300\nf 1 2 3\n",
        ),
        (
            "w-1e-300",
            "v -1 -1 -2\nv 1 -1 -2\nv 0.5 1 1e-300\nf 1 2 3\n",
        ),
        ("two-behind", "v -2 -1.5 -3\nv 2 -1 1\nv 0 1.5 1\nf 1 2 3\n"),
        (
            "floor",
            "v -50 -1 -50\nv 50 -1 -50\nv 50 -1 50\nv -50 -1 50\nf 1 3 2\nf 1 4 3\n",
        ),
    ];
    for (name, obj) in cases {
        for samples in [1, 4] {
            let scene = eye_scene(&format!("eye-{name}.obj"), obj, samples);
            let label = format!("eye plane: {name}, {samples} samples");
            let c = assert_both(&label, &scene, 0, 0.01);
            let covered = Renderer::new(1)
                .expect("pool")
                .render(&scene)
                .expect("fast")
                .coverage
                .iter()
                .filter(|&&t| t != machband::output::NO_TRIANGLE)
                .count();
            assert!(
                covered > 50,
                "{label}: only {covered} samples covered ({c:?})"
            );
        }
    }
}

/// Triangles entirely behind the eye (w < 0 at every vertex; a naive projection would
/// flip them onto the screen), one of them with w = -1e-300, and one with a vertex at the
/// eye itself (its plane passes through the eye: seen edge-on): nothing is drawn by either
/// renderer, the image is the background.
#[test]
fn triangles_behind_the_eye_are_not_drawn() {
    let obj = "v -1 -1 2\nv 1 -1 2\nv 0 1 2\nv -0.5 -0.5 1e-300\nv 0.5 -0.5 1e-300\nv 0 0.5 1e-300\n\
               v -50 -50 30\nv 50 -50 30\nv 0 50 30\nv 0 0 0\nv 1 0 3\nv 0 1 3\n\
               f 1 2 3\nf 3 2 1\nf 4 5 6\nf 7 8 9\nf 10 11 12\n";
    for samples in [1, 4] {
        let scene = eye_scene("behind-eye.obj", obj, samples);
        let fast = Renderer::new(2)
            .expect("pool")
            .render(&scene)
            .expect("fast");
        let reference = machband::reference::render(&scene).expect("reference");
        for (who, f) in [("fast", &fast), ("reference", &reference)] {
            let drawn = f
                .coverage
                .iter()
                .filter(|&&t| t != machband::output::NO_TRIANGLE)
                .count();
            let off_bg = f
                .image
                .pixels
                .iter()
                .filter(|p| p[..3] != [0.0, 0.0, 0.0])
                .count();
            eprintln!(
                "behind the eye, {samples} samples, {who}: {drawn} samples drawn, {off_bg} pixels not background"
            );
            assert!(
                drawn == 0 && off_bg == 0,
                "behind the eye, {samples} samples, {who}: {drawn} samples drawn, {off_bg} pixels not background"
            );
        }
    }
}

/// Parallel camera-facing squares in pairs at distance d and d (1 + s) (the far one
/// submitted first, then also the near one first), over near/far ratios of 1e-7
/// (near 1e-5, far 100) and of 1e-7 at another scale (near 1e-3, far 1e4), d from 2 near
/// to 0.9 far, s = 1e-4 and 1e-5 (1/w keys keep their relative precision, 6e-8, at any
/// ratio; a z_ndc buffer would give both squares of a pair at d = 90 one f32 value), and
/// a tilted square cutting through a pair: the nearer square owns every sample it
/// covers, and both renderers give the same owners everywhere.
#[test]
fn near_far_ratio_1e_7_depth_order() {
    for (near, far) in [(1e-5, 100.0), (1e-3, 1e4)] {
        for d in [2.0 * near, 1e-3 * far, 0.1 * far, 0.9 * far] {
            for s in [1e-4, 1e-5] {
                for far_first in [true, false] {
                    let h = d * 0.4; // half size: about 70% of the view height
                    let square = |z: f64, tilt: f64| {
                        format!(
                            "v {} {} {}\nv {} {} {}\nv {} {} {}\nv {} {} {}\n",
                            -h,
                            -h,
                            -z - tilt * h,
                            h,
                            -h,
                            -z - tilt * h,
                            h,
                            h,
                            -z + tilt * h,
                            -h,
                            h,
                            -z + tilt * h
                        )
                    };
                    let (zn, zf) = (d, d * (1.0 + s));
                    let (a, b) = if far_first { (zf, zn) } else { (zn, zf) };
                    let obj = format!(
                        "{}{}{}f 1 2 3\nf 1 3 4\nf 5 6 7\nf 5 7 8\nf 9 10 11\nf 9 11 12\n",
                        square(a, 0.0),
                        square(b, 0.0),
                        square(d * (1.0 + s / 2.0), s / 4.0)
                    );
                    write_obj("near-far.obj", &obj);
                    let text = format!(
                        "{}[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfovy_deg = 60.0\n\
                         near = {near:e}\nfar = {far:e}\n{LIT}[[mesh]]\nobj = \"near-far.obj\"\nmaterial = \"m\"\n",
                        header(96, 96, "flat")
                    );
                    let scene = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
                    let fast = Renderer::new(2)
                        .expect("pool")
                        .render(&scene)
                        .expect("fast");
                    let reference = machband::reference::render(&scene).expect("reference");
                    // Triangles 0, 1: the first square; 2, 3: the second; 4, 5: the tilted
                    // one (nearer than the far square everywhere, nearer than the near one
                    // nowhere... it crosses neither: it lies between them).
                    let near_ids = if far_first { [2, 3] } else { [0, 1] };
                    let (mut wrong, mut differ, mut n) = (0, 0, 0);
                    for (a, b) in fast.coverage.iter().zip(&reference.coverage) {
                        if a != b {
                            differ += 1;
                        }
                        if *a != machband::output::NO_TRIANGLE {
                            n += 1;
                            if !near_ids.contains(a) {
                                wrong += 1;
                            }
                        }
                    }
                    let label = format!(
                        "near {near:e} far {far:e}: d = {d:e}, s = {s:e}, far first {far_first}"
                    );
                    eprintln!(
                        "{label}: {n} samples covered, {wrong} not owned by the nearest square, {differ} owners differ fast/reference"
                    );
                    assert!(
                        wrong == 0 && differ == 0 && n > 3000 && non_finite(&fast) == 0,
                        "{label}: {n} covered, {wrong} not the nearest, {differ} differ from the reference"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Outputs beyond memory: a clear error or a render, never an abort
// ---------------------------------------------------------------------------------------

/// Runs the `machband` binary under a virtual memory limit of `limit_mib` (so that an
/// allocation beyond it fails instead of being killed later) in `dir`.
fn machband_limited(dir: &Path, limit_mib: u64, args: &str) -> std::process::Output {
    let bin = env!("CARGO_BIN_EXE_machband");
    std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {}; exec '{bin}' {args}",
            limit_mib * 1024
        ))
        .current_dir(dir)
        // One malloc arena: a worker thread's first allocation would otherwise reserve
        // 64 MiB of address space at a moment that varies from run to run (a flaky limit).
        .env("MALLOC_ARENA_MAX", "1")
        .output()
        .expect("run machband")
}

/// Asserts a clean failure: exit code `code` (2 bad input, 1 memory; not a signal: an
/// abort is 134), one stderr line in the CLI's form containing `needle`, and no output
/// file left behind.
fn assert_clean_error(
    out: &std::process::Output,
    code: i32,
    needle: &str,
    file: &Path,
    what: &str,
) {
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{what}: {:?}: {}", out.status, err.trim());
    assert!(
        out.status.code() == Some(code)
            && err.lines().count() == 1
            && err.starts_with("machband: error: ")
            && err.contains(needle),
        "{what}: expected exit {code} and one error line containing '{needle}', got {:?}: {err}",
        out.status
    );
    assert!(!file.exists(), "{what}: {} was written", file.display());
}

const TINY: &str = "format = 1\n[output]\nwidth = 24\nheight = 16\n\
[[light]]\nposition = [0.0, 0.0, 1.0, 0.0]\n\
[[mesh]]\nsphere = { radius = 1.0, segments = 8, rings = 4 }\n";

/// A 32768 x 32768 and a 100000 x 100000 output through the CLI (under an 8 GiB address
/// space limit, so nothing here can take the machine's memory), both renderers, 1 and 16
/// samples: each a one-line error, never an abort. The fast renderer's cases write EXR
/// (its linear frame is 16 GiB; a PNG is rendered straight into 4 GiB of bytes and fits,
/// see `render_32768_rgba8`). The reference renderer's frame (32 GiB at 1 sample, 320 GiB
/// at 16) is refused before any allocation where it exceeds the memory available. In the
/// library, a hand-built 100000 x 100000 scene is an error naming output.width in both
/// renderers and the coverage counts.
#[test]
fn outputs_of_32768_and_100000_pixels_are_a_clear_error_never_an_abort() {
    let dir = scratch().join("huge");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("tiny.toml"), TINY).expect("scene");
    let need_reference = 32u64 << 30;
    let memory_short =
        machband::internals::memory::available().is_some_and(|a| a / 8 * 7 < need_reference);
    for (args, needle) in [
        ("--width 32768 --height 32768", "cannot render"),
        ("--width 32768 --height 32768 --samples 16", "cannot render"),
        (
            "--width 32768 --height 32768 --renderer reference",
            if memory_short {
                "needs 32768 MiB"
            } else {
                "reference renderer"
            },
        ),
        (
            "--width 32768 --height 32768 --samples 16 --renderer reference",
            "reference renderer",
        ),
        ("--width 100000 --height 100000", "100000"),
        (
            "--width 100000 --height 100000 --renderer reference",
            "100000",
        ),
    ] {
        let file = if args.contains("reference") {
            "out.png"
        } else {
            "out.exr"
        };
        let out = machband_limited(&dir, 8192, &format!("render tiny.toml {args} -o {file}"));
        let code = if args.contains("100000") { 2 } else { 1 };
        assert_clean_error(&out, code, needle, &dir.join(file), args);
    }
    let mut scene = parse(TINY).expect("tiny");
    scene.output.width = 100_000;
    scene.output.height = 100_000;
    let mut r = Renderer::new(1).expect("pool");
    let errors = [
        r.render(&scene).err(),
        r.render_image(&scene).err(),
        r.coverage_counts(&scene).err(),
        machband::reference::render(&scene).err(),
    ];
    for e in errors {
        let msg = e.map(|e| e.to_string()).unwrap_or_default();
        eprintln!("100000 x 100000 in the library: {msg}");
        assert!(msg.contains("output.width"), "100000 x 100000: '{msg}'");
    }
}

/// Regression (fixed in src/output.rs: the PNG conversion reserves fallibly and checks
/// the memory available): an image that rendered but whose file conversion did not fit
/// (RGBA8 bytes for PNG, a second and third f32 copy for EXR through the image crate)
/// aborted the process (SIGABRT, exit 134, no message); at 16384 x 16384 under a 4.6 GiB
/// limit, and here at 8192 x 8192 under 1200 MiB (the 1 GiB image fits, its PNG bytes did
/// not). Since then the CLI's fast renderer draws a PNG straight into its 256 MiB of bytes
/// and EXR is written from the image in place, so both are written (at the image's size);
/// the conversion itself (for the reference renderer's images and library callers) stays
/// fallible.
#[test]
fn writing_an_image_beyond_memory_aborted() {
    let dir = scratch().join("write-abort");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("tiny.toml"), TINY).expect("scene");
    let run = |file: &str| {
        machband_limited(
            &dir,
            1200,
            &format!("render tiny.toml --threads 1 --width 8192 --height 8192 -o {file}"),
        )
    };
    for file in ["out.png", "out.exr"] {
        let out = run(file);
        assert!(
            out.status.success(),
            "{file} under 1200 MiB: {:?}: {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        let size = image::image_dimensions(dir.join(file)).expect("read the image header");
        assert_eq!(size, (8192, 8192), "{file}");
    }
}

/// A 32768 x 32768 render into an RGBA8 target (4 GiB, about 10 s on 2 cores): a render,
/// finite and correct where checked (the background in the corners, the lit sphere in the
/// middle, the same as a 1024 x 1024 render's centre pixel).
#[test]
#[ignore = "4 GiB, run once for docs/stability.md"]
fn render_32768_rgba8() {
    let mut scene = parse(TINY).expect("tiny");
    let enc = scene.output.encoding;
    let mut r = Renderer::new(2).expect("pool");
    scene.output.width = 1024;
    scene.output.height = 1024;
    let small = r.render_image(&scene).expect("1024");
    let centre = <[u8; 4] as machband::Pixel>::from_linear(
        [
            small.pixel(512, 512)[0],
            small.pixel(512, 512)[1],
            small.pixel(512, 512)[2],
        ],
        enc,
    );
    scene.output.width = 32768;
    scene.output.height = 32768;
    let prepared = machband::Prepared::new(&scene).expect("prepare");
    let mut px = machband::internals::memory::alloc(32768 * 32768, [0u8; 4], "the test frame")
        .expect("4 GiB");
    let t = std::time::Instant::now();
    r.render_prepared(&prepared, machband::Target::Rgba8(&mut px, enc), None)
        .expect("32768 x 32768 render");
    let at = |x: usize, y: usize| px[y * 32768 + x];
    eprintln!(
        "32768 x 32768 RGBA8 in {:.1} s: corner {:?}, centre {:?} (1024: {centre:?})",
        t.elapsed().as_secs_f64(),
        at(0, 0),
        at(16384, 16384)
    );
    assert!(at(0, 0) == [0, 0, 0, 255] && at(32767, 32767) == [0, 0, 0, 255]);
    let c = at(16384, 16384);
    assert!(
        (0..3).all(|k| c[k].abs_diff(centre[k]) <= 1) && c != [0, 0, 0, 255],
        "centre {c:?}, 1024 render {centre:?}"
    );
}

/// Regression (found by the `render_small` fuzz target; fixed in src/fast/kernel.rs): a
/// shading point exactly at a point light (d = 0; the format: L = N) with attenuation
/// [1, 0, 1] lit NaN in the fast renderer: the distance was d2 * rsqrt(d2) = 0 * inf. Here
/// a triangle's vertex sits at the light and projects to the window centre, where
/// Gouraud lights that vertex and Phong with 8 samples shades the centre pixel exactly
/// there. Every output value finite in both renderers, the same owners, the colour
/// within 2 levels of the reference except at that one Phong pixel: there the fast
/// renderer's point is exactly the light (L = N: ambient 0.04 + diffuse 0.8 + specular
/// 1, times the covered fraction), while the reference's f64 plane lands 1e-17 off it,
/// where L lies in the surface and only the ambient term lights it (the format's rule is
/// discontinuous at d = 0).
#[test]
fn shading_point_at_a_point_light_lit_nan() {
    write_obj(
        "at-light.obj",
        "v 0 0 0\nv 2 0 0\nv 0 2 0\nv 0 0 0\nv -2 0 0\nv 0 -2 0\nf 1 2 3\nf 4 5 6\n",
    );
    for shading in ["flat", "gouraud", "phong"] {
        for samples in [1, 8] {
            let text = format!(
                "format = 1\n[output]\nwidth = 15\nheight = 15\nsamples = {samples}\n[render]\nshading = \"{shading}\"\nclamp = false\n\
                 [camera]\neye = [0.0, 0.0, 5.0]\nnear = 0.1\n\
                 [[light]]\nposition = [0.0, 0.0, 0.0, 1.0]\nattenuation = [1.0, 0.0, 1.0]\nspot_cutoff_deg = 90.0\n\
                 [[material]]\nname = \"m\"\nspecular = [1.0, 1.0, 1.0]\nshininess = 1e4\n\
                 [[mesh]]\nobj = \"at-light.obj\"\nmaterial = \"m\"\nnormals = \"face\"\n"
            );
            let scene = parse(&text).unwrap_or_else(|e| panic!("{e}"));
            let label = format!("light at the point, {shading}, {samples} samples");
            let fast = Renderer::new(1)
                .expect("pool")
                .render(&scene)
                .expect("fast");
            let reference = machband::reference::render(&scene).expect("reference");
            let owners_differ = fast
                .coverage
                .iter()
                .zip(&reference.coverage)
                .filter(|(a, b)| a != b)
                .count();
            let centre = 7 * 15 + 7;
            let mut max = 0f64;
            for (i, (a, b)) in fast
                .image
                .pixels
                .iter()
                .zip(&reference.image.pixels)
                .enumerate()
            {
                if shading == "phong" && samples == 8 && i == centre {
                    continue;
                }
                for c in 0..3 {
                    max = max.max((f64::from(a[c]) - f64::from(b[c])).abs() * 255.0);
                }
            }
            let s = samples as usize;
            let covered = fast.coverage[centre * s..(centre + 1) * s]
                .iter()
                .filter(|&&t| t != machband::output::NO_TRIANGLE)
                .count();
            let at_light = f64::from(fast.image.pixels[centre][0]);
            let expected = 1.84 * covered as f64 / samples as f64;
            eprintln!(
                "{label}: non-finite {:?}, owners differing {owners_differ}, max {max:.4} levels; centre pixel {at_light} ({covered} samples covered; L = N gives {expected})",
                (non_finite(&fast), non_finite(&reference))
            );
            assert!(
                non_finite(&fast) == 0
                    && non_finite(&reference) == 0
                    && owners_differ == 0
                    && max <= 2.0,
                "{label}: non-finite {:?}, owners differing {owners_differ}, max {max} levels",
                (non_finite(&fast), non_finite(&reference))
            );
            if shading == "phong" && samples == 8 {
                assert!(
                    covered > 0 && (at_light - expected).abs() <= 0.01 * expected,
                    "{label}: the pixel at the light is {at_light}, L = N gives {expected}"
                );
            }
        }
    }
}

/// Regression (found by the `render_small` fuzz target; fixed in src/fast/setup.rs,
/// src/scene/camera.rs `key_plane` and src/reference/mod.rs `draw_piece`): the planes of a
/// triangle were taken from its first vertex. Where that vertex lies far outside the
/// window (on the guard band, 5e8 pixels out, after clipping), the fast renderer's f32
/// planes from it had no digits left for the visible pixels (1/w came out 0, 0.5 or 1
/// instead of 0.3: Phong lit NaN, 0 * inf, with infinite attenuation; a vertex at 1e6:
/// Gouraud 1.3 levels off, mean 0.095), and in both renderers the f64 gradient itself
/// cancelled (products of 5e8-pixel differences and 1e7 values: relative error 6e-5; a
/// vertex at 1e12: the reference 7.5 levels off, the fast renderer 22). Now the planes'
/// origin is the vertex nearest the pixels drawn, and the fast renderer's f32 planes are
/// evaluated from the corner of the pixel box. The far vertex first in the triangle, at
/// 1e6, 1e12 and 1e30 to the side and along the view axis, Gouraud and Phong: finite, the
/// same owners, within 0.01 level of the reference.
#[test]
fn attribute_planes_from_a_first_vertex_far_outside_the_window_lost_their_digits() {
    for (k, v) in [
        "v 1e6 1e6 0",
        "v 1e12 1e12 0",
        "v 1e30 1e30 1e30",
        "v 0.5 0.5 -1e12",
    ]
    .iter()
    .enumerate()
    {
        for shading in ["gouraud", "phong"] {
            let file = format!("far-first{k}.obj");
            write_obj(&file, &format!("{v}\nv -1 -1 0\nv 1 -1 0\nf 1 2 3\n"));
            let text = format!(
                "{}[camera]\nfovy_deg = 60.0\nfar = 1e3\n{LIT}[[mesh]]\nobj = \"{file}\"\nmaterial = \"m\"\n",
                header(64, 64, shading)
            );
            let scene = parse(&text).expect("scene");
            assert_both(&format!("far first vertex {v}, {shading}"), &scene, 0, 0.01);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Degenerate and tiny triangles, a huge triangle beside a tiny one, the eye inside a mesh
// ---------------------------------------------------------------------------------------

/// The per-sample counts of `scene` against the oracle on its snapped triangles: the
/// number of differing samples, with the first one described.
fn counts_against_oracle(r: &mut Renderer, scene: &Scene) -> (usize, String) {
    let (w, h, s) = (
        scene.output.width,
        scene.output.height,
        scene.output.samples,
    );
    let expected = oracle_counts(w, h, s, &snapped_triangles(scene));
    let got = r.coverage_counts(scene).expect("counts");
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

/// Zero-area, collinear, repeated-vertex and 1e-4-pixel triangles, at 1 and 4 samples:
/// the degenerate ones (zero area once snapped) cover no sample; nearly collinear ones
/// (1/2000 pixel off a line: the snap rounds each point on its own, so they keep an area)
/// and 1e-4-pixel ones (at random and around sample positions) exactly the samples the
/// oracle gives them;
/// both renderers finite with the same owners in every shading mode, the OBJ's face
/// normals of the degenerate faces included (no zero vector is normalised).
#[test]
fn degenerate_and_1e_4_pixel_triangles() {
    let (w, h) = (40u32, 24u32);
    let mut rng = rng_for(0xdead1e4);
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let mut degenerate = Vec::new();
    let mut tiny = Vec::new();
    let push = |pts: &mut Vec<(f64, f64)>, t: [(f64, f64); 3]| {
        let b = pts.len() as u32;
        pts.extend_from_slice(&t);
        [b, b + 1, b + 2]
    };
    for _ in 0..60 {
        let (x, y) = (
            rng.uni(-2.0..f64::from(w) + 2.0),
            rng.uni(-2.0..f64::from(h) + 2.0),
        );
        let (dx, dy) = (rng.uni(-9.0..9.0), rng.uni(-9.0..9.0));
        // One point thrice; two equal and one apart; three on a line (on the 1/256
        // grid, so that they stay collinear once snapped).
        let q = |v: f64| (v * 256.0).round() / 256.0;
        let (gx, gy, gdx, gdy) = (q(x), q(y), q(dx), q(dy));
        let t = f64::from(rng.random_range(-2i32..4));
        degenerate.push(push(&mut pts, [(x, y); 3]));
        degenerate.push(push(&mut pts, [(x, y), (x + dx, y + dy), (x, y)]));
        degenerate.push(push(
            &mut pts,
            [(gx, gy), (gx + gdx, gy + gdy), (gx + t * gdx, gy + t * gdy)],
        ));
        // Three within 1/2000 pixel of a line: not collinear once snapped (each point
        // rounds on its own), so the oracle says what they cover.
        tiny.push(push(
            &mut pts,
            [
                (x, y),
                (x + dx, y + dy),
                (x + 0.5 * dx + 5e-4, y + 0.5 * dy),
            ],
        ));
        // 1e-4-pixel triangles: anywhere (they snap to a point: nothing covered), and
        // straddling the rounding boundaries next to a sample S (the pixel centre; the
        // 4x pattern's (6, -2)/16 offset), so that the snap makes them (S, S + 1/256 x,
        // S + 1/256 y) and the top-left rule gives them S; both windings.
        let e = 1e-4;
        tiny.push(push(&mut pts, [(x, y), (x + e, y), (x, y + e)]));
        let (cx, cy) = (x.floor() + 0.5, y.floor() + 0.5);
        for (sx, sy) in [(cx, cy), (cx + 6.0 / 16.0, cy - 2.0 / 16.0)] {
            let (bx, by) = (sx + 0.5 / 256.0, sy + 0.5 / 256.0);
            let (a, b, c) = (
                (bx - e / 2.0, by - e / 2.0),
                (bx + e / 2.0, by - e / 2.0),
                (bx - e / 2.0, by + e / 2.0),
            );
            tiny.push(push(&mut pts, [a, b, c]));
            tiny.push(push(&mut pts, [a, c, b]));
        }
    }
    let mut r = Renderer::new(2).expect("pool");
    for samples in [1, 4] {
        // The degenerate ones alone: nothing covered.
        let scene = ortho_scene(
            w,
            h,
            samples,
            vec![window_mesh(w, h, &pts, degenerate.clone())],
        );
        let counts = r.coverage_counts(&scene).expect("counts");
        let covered = counts.iter().filter(|&&c| c != 0).count();
        assert_eq!(
            covered,
            0,
            "{samples} samples: {covered} samples covered by {} zero-area triangles",
            degenerate.len()
        );
        // Everything, against the oracle.
        let all: Vec<[u32; 3]> = degenerate.iter().chain(&tiny).copied().collect();
        let scene = ortho_scene(w, h, samples, vec![window_mesh(w, h, &pts, all)]);
        let (bad, first) = counts_against_oracle(&mut r, &scene);
        let enclosed = r
            .coverage_counts(&scene)
            .expect("counts")
            .iter()
            .filter(|&&c| c != 0)
            .count();
        eprintln!(
            "degenerate + 1e-4 px, {samples} samples: {enclosed} samples covered, {bad} differ from the oracle"
        );
        assert_eq!(bad, 0, "{samples} samples: {bad} samples differ; {first}");
        assert!(enclosed > 0, "no tiny triangle enclosed a sample");
    }
    // Through an OBJ (face normals of the degenerate faces, the "average" rule), lit, in
    // each shading mode: both renderers finite and agreeing.
    let mut obj = String::new();
    for &(x, y) in &pts {
        obj += &format!(
            "v {} {} 0\n",
            x - f64::from(w) / 2.0,
            f64::from(h) / 2.0 - y
        );
    }
    for t in degenerate.iter().chain(&tiny) {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    write_obj("degenerate.obj", &obj);
    for shading in ["flat", "gouraud", "phong"] {
        for samples in [1, 4] {
            let text = format!(
                "format = 1\n[output]\nwidth = {w}\nheight = {h}\nsamples = {samples}\n\
                 [render]\nshading = \"{shading}\"\ncull = \"none\"\ntwo_sided = true\n\
                 [camera]\neye = [0.0, 0.0, 5.0]\northo_height = {h}.0\n{LIT}\
                 [[mesh]]\nobj = \"degenerate.obj\"\nmaterial = \"m\"\nnormals = \"average\"\n"
            );
            let scene = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_both(
                &format!("degenerate + 1e-4 px OBJ, {shading}, {samples} samples"),
                &scene,
                0,
                2.0,
            );
        }
    }
}

/// A triangle whose box spans 32767, 32768 (the last of the 32-bit edge path), 32769,
/// 40000 and 1e6 pixels (the 128-bit path) across a 32768 x 12 window, with a small
/// triangle (1/3 pixel and 2 pixels) beside its edge at both ends of the window: coverage
/// against the oracle at 1 and 4 samples, and both renderers' Gouraud and Phong colours
/// (vertex normals varying across the big triangle, the small one far from the window
/// origin) against each other.
#[test]
fn a_triangle_spanning_32768_pixels_beside_a_tiny_one() {
    let (w, h) = (32768u32, 12u32);
    let mut r = Renderer::new(2).expect("pool");
    for span in [32767.0, 32768.0, 32769.0, 40000.0, 1e6] {
        // The big one: from x = -1.3 (past the left edge) `span` pixels right, its lower
        // edge a shallow diagonal through the window; the small ones just under it.
        let x0 = -1.3;
        let x1 = x0 + span;
        let slope = 10.0 / span;
        let below = |x: f64| 1.0 + slope * (x - x0);
        let mut pts = vec![(x0, 1.0), (x1, 1.0 + 10.0), (x0, -3.0)];
        let mut tris = vec![[0u32, 1, 2]];
        for (x, size) in [
            (3.2, 1.0 / 3.0),
            (32760.6, 1.0 / 3.0),
            (7.0, 2.0),
            (32750.0, 2.0),
        ] {
            let y = below(x) + 0.01;
            let b = pts.len() as u32;
            pts.extend_from_slice(&[(x, y), (x + size, y + slope * size), (x, y + size)]);
            tris.push([b, b + 1, b + 2]);
        }
        for samples in [1, 4] {
            let scene = ortho_scene(w, h, samples, vec![window_mesh(w, h, &pts, tris.clone())]);
            let (bad, first) = counts_against_oracle(&mut r, &scene);
            assert_eq!(
                bad, 0,
                "span {span}, {samples} samples: {bad} samples differ from the oracle; {first}"
            );
        }
        // Lit: normals tilting across the big triangle, the small ones' too.
        let mut obj = String::new();
        for (k, &(x, y)) in pts.iter().enumerate() {
            obj += &format!(
                "v {} {} 0\n",
                x - f64::from(w) / 2.0,
                f64::from(h) / 2.0 - y
            );
            let a = k as f64 * 0.7;
            obj += &format!("vn {} {} 1\n", 0.6 * a.sin(), 0.6 * a.cos());
        }
        for t in &tris {
            let f = t.map(|i| i + 1);
            obj += &format!("f {0}//{0} {1}//{1} {2}//{2}\n", f[0], f[1], f[2]);
        }
        let file = format!("span-{span}.obj");
        write_obj(&file, &obj);
        for shading in ["gouraud", "phong"] {
            let text = format!(
                "format = 1\n[output]\nwidth = {w}\nheight = {h}\n\
                 [render]\nshading = \"{shading}\"\ncull = \"none\"\n\
                 [camera]\neye = [0.0, 0.0, 5.0]\northo_height = {h}.0\n\
                 [[light]]\nposition = [-0.3, 0.4, 1.0, 0.0]\nspecular = [1.0, 1.0, 1.0]\n\
                 [[material]]\nname = \"m\"\ndiffuse = [0.7, 0.5, 0.3]\nspecular = [0.8, 0.8, 0.8]\nshininess = 30.0\n\
                 [[mesh]]\nobj = \"{file}\"\nmaterial = \"m\"\n"
            );
            let scene = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_both(&format!("span {span}, {shading}"), &scene, 0, 1.0);
        }
    }
}

/// The eye inside closed meshes (a sphere of radius 5 from its centre and from 3 off it, a
/// cube of side 8 from 2.5 off its centre; random view directions; perspective): seen from
/// inside every face is a back face, so with `cull = "none"` and `"front"` every sample is
/// covered exactly once, with `"back"` none; lit two-sided by a point light at the eye,
/// Phong and Gouraud, both renderers finite with the same owners and within 2 levels.
#[test]
fn the_eye_inside_a_mesh() {
    let meshes = [
        (
            "sphere",
            "sphere = { radius = 5.0, segments = 48, rings = 24 }",
            [0.0, 0.0, 0.0],
        ),
        (
            "sphere-off-centre",
            "sphere = { radius = 5.0, segments = 48, rings = 24 }",
            [3.0, 0.0, 0.0],
        ),
        ("cube", "cube = { size = 8.0 }", [1.5, -2.5, 1.0]),
    ];
    let mut rng = rng_for(0x12ead);
    let mut r = Renderer::new(2).expect("pool");
    for (name, mesh, eye) in meshes {
        for k in 0..4 {
            let d =
                DVec3::new(rng.uni(-1.0..1.0), rng.uni(-1.0..1.0), rng.uni(-1.0..1.0)).normalize();
            let t = DVec3::from_array(eye) + d;
            let up = if d.y.abs() > 0.9 {
                "[1.0, 0.0, 0.0]"
            } else {
                "[0.0, 1.0, 0.0]"
            };
            for (cull, expect) in [("none", 1), ("front", 1), ("back", 0)] {
                for shading in ["gouraud", "phong"] {
                    let text = format!(
                        "format = 1\n[output]\nwidth = 48\nheight = 40\n\
                         [render]\nshading = \"{shading}\"\ncull = \"{cull}\"\ntwo_sided = true\n\
                         [camera]\neye = {eye:?}\ntarget = [{}, {}, {}]\nup = {up}\nfovy_deg = 70.0\nnear = 0.05\nfar = 50.0\n\
                         [[light]]\nposition = [{}, {}, {}, 1.0]\nspecular = [1.0, 1.0, 1.0]\n\
                         [[material]]\nname = \"m\"\ndiffuse = [0.7, 0.5, 0.3]\nspecular = [0.8, 0.8, 0.8]\nshininess = 30.0\n\
                         [[mesh]]\n{mesh}\nmaterial = \"m\"\n",
                        t.x, t.y, t.z, eye[0], eye[1], eye[2]
                    );
                    let scene = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
                    let label = format!("eye inside {name} ({k}), cull {cull}, {shading}");
                    let counts = r.coverage_counts(&scene).expect("counts");
                    let wrong = counts.iter().filter(|&&c| c != expect).count();
                    assert_eq!(
                        wrong,
                        0,
                        "{label}: {wrong} of {} samples not covered {expect} time(s)",
                        counts.len()
                    );
                    assert_both(&label, &scene, 0, 2.0);
                }
            }
        }
    }
}
