//! Watertightness against the exact outline.

use super::*;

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
    let counts = coverage_counts(r, &scene).expect("coverage counts");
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
        let counts = coverage_counts(&mut r, &scene).expect("counts");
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
        let counts = coverage_counts(&mut r, &scene).expect("counts");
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
        let front = coverage_counts(&mut r, &scene).expect("counts");
        scene.render.cull = Cull::Front;
        let back = coverage_counts(&mut r, &scene).expect("counts");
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
