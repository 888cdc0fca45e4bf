//! Tests of the reference renderer (`machband::reference::render`) against oracles written
//! here, from the scene format's rules, without calling the renderer's internals: coverage
//! against a brute-force edge-function test with the top-left rule, watertight meshes,
//! the lighting formula on a full-screen quad, perspective-correct interpolation, near
//! clipping and the guard band, depth order and ties, multisampling, shadows.
//!
//! Scenes are built as struct literals. Most use an orthographic camera that maps world
//! (x, y) to window (x, height - y) exactly for coordinates on the 1/256 pixel grid, so the
//! oracles can take window coordinates as the snapped vertices.

use std::time::Instant;

use glam::{DVec2, DVec3};
use machband::Frame;
use machband::output::NO_TRIANGLE;
use machband::reference::render;
use machband::scene::{
    Camera, Cull, Encoding, Light, LightPosition, Material, Mesh, Output, Projection,
    RenderOptions, Scene, Shading, SpecularModel, SpecularWeight,
};

// ---------------------------------------------------------------------------------------
// Scene helpers

/// A scene with an orthographic camera mapping world (x, y) to window (x, height - y),
/// no lights, the default material, black background, cull none, one sample.
fn ortho_scene(width: u32, height: u32) -> Scene {
    let (w, h) = (f64::from(width), f64::from(height));
    Scene {
        output: Output {
            width,
            height,
            background: DVec3::ZERO,
            encoding: Encoding::Direct,
            samples: 1,
        },
        render: RenderOptions {
            shading: Shading::Gouraud,
            specular: SpecularModel::Blinn,
            local_viewer: false,
            two_sided: false,
            cull: Cull::None,
            perspective_correct: true,
            shadows: false,
            clamp: true,
        },
        camera: Camera {
            eye: DVec3::new(w / 2.0, h / 2.0, 10.0),
            target: DVec3::new(w / 2.0, h / 2.0, 0.0),
            up: DVec3::Y,
            projection: Projection::Orthographic { height: h },
            near: 1.0,
            far: 100.0,
        },
        ambient: DVec3::splat(0.2),
        lights: vec![],
        materials: vec![Material::default()],
        meshes: vec![],
        warnings: vec![],
    }
}

/// A perspective camera at the origin looking down -z, 90 degrees field of view.
fn perspective_scene(width: u32, height: u32, near: f64) -> Scene {
    let mut s = ortho_scene(width, height);
    s.camera = Camera {
        eye: DVec3::ZERO,
        target: DVec3::new(0.0, 0.0, -1.0),
        up: DVec3::Y,
        projection: Projection::Perspective { fovy_deg: 90.0 },
        near,
        far: 100.0,
    };
    s
}

/// A mesh of triangles given in window coordinates (y down) at world depth z, normals +z.
fn window_mesh(height: u32, z: f64, tris: &[[DVec2; 3]]) -> Mesh {
    let h = f64::from(height);
    let mut m = Mesh::default();
    for t in tris {
        let base = m.positions.len() as u32;
        for p in t {
            m.positions.push(DVec3::new(p.x, h - p.y, z));
            m.normals.push(DVec3::Z);
        }
        m.triangles.push([base, base + 1, base + 2]);
    }
    m
}

fn material(emission: [f64; 3]) -> Material {
    Material {
        ambient: DVec3::ZERO,
        diffuse: DVec3::ZERO,
        emission: DVec3::from(emission),
        ..Material::default()
    }
}

fn render_ok(scene: &Scene) -> Frame {
    match render(scene) {
        Ok(f) => f,
        Err(e) => panic!("render failed: {e}"),
    }
}

/// A small deterministic generator (64-bit LCG, high bits).
struct Lcg(u64);

impl Lcg {
    fn next_u32(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 32) as u32
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        f64::from(self.next_u32()) / 4294967296.0
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: u32) -> u32 {
        self.next_u32() % n
    }
}

/// Rounds to a multiple of 1/`grid` pixel.
fn on_grid(v: f64, grid: f64) -> f64 {
    (v * grid).round() / grid
}

// ---------------------------------------------------------------------------------------
// The coverage oracle: edge functions with the top-left rule, in 1/256 pixel units.

/// The standard sample offsets of Direct3D and Vulkan in 1/16 pixel from the pixel centre.
fn standard_offsets(samples: u32) -> Vec<(i64, i64)> {
    let t: &[(i64, i64)] = match samples {
        1 => &[(0, 0)],
        4 => &[(-2, -6), (6, -2), (-6, 2), (2, 6)],
        8 => &[
            (1, -3),
            (-1, 3),
            (5, 1),
            (-3, -5),
            (-5, 5),
            (-7, -1),
            (3, 7),
            (7, -7),
        ],
        16 => &[
            (1, 1),
            (-1, -3),
            (-3, 2),
            (4, -1),
            (-5, -2),
            (2, 5),
            (5, 3),
            (3, -5),
            (-2, 6),
            (0, -7),
            (-4, -6),
            (-6, 4),
            (-8, 0),
            (7, -4),
            (6, 7),
            (-7, -8),
        ],
        _ => panic!("no such sample count {samples}"),
    };
    t.to_vec()
}

/// Snapped window position (1/256 px) of a window coordinate.
fn snap(p: DVec2) -> (i128, i128) {
    (
        (p.x * 256.0).round_ties_even() as i128,
        (p.y * 256.0).round_ties_even() as i128,
    )
}

/// Twice the signed area with y down.
fn area_y_down(v: [(i128, i128); 3]) -> i128 {
    (v[1].0 - v[0].0) * (v[2].1 - v[0].1) - (v[2].0 - v[0].0) * (v[1].1 - v[0].1)
}

/// Whether the sample at (px, py) (1/256 px) belongs to the triangle: inside every edge,
/// or on an edge that is a top edge (horizontal, triangle below) or a left edge (the
/// triangle to its right), in the window with y down.
fn oracle_covers(v: [(i128, i128); 3], px: i128, py: i128) -> bool {
    let area = area_y_down(v);
    if area == 0 {
        return false;
    }
    // Orient so that the interior is where every edge function is positive.
    let v = if area > 0 { v } else { [v[0], v[2], v[1]] };
    for i in 0..3 {
        let (a, b) = (v[i], v[(i + 1) % 3]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        // Positive towards the interior, whose direction from the edge is (-dy, dx).
        let e = dx * (py - a.1) - dy * (px - a.0);
        if e < 0 {
            return false;
        }
        if e == 0 {
            let top = dy == 0 && dx > 0; // interior below (+y) a horizontal edge
            let left = dy < 0; // interior towards +x
            if !(top || left) {
                return false;
            }
        }
    }
    true
}

/// Front-facing: counter-clockwise as seen on the screen (y up), i.e. negative area with
/// y down.
fn oracle_front(v: [(i128, i128); 3]) -> bool {
    area_y_down(v) < 0
}

/// The oracle's coverage of one triangle over a whole frame, per sample, pixel-major.
fn oracle_frame(width: u32, height: u32, samples: u32, tri: [DVec2; 3], cull: Cull) -> Vec<bool> {
    let v = tri.map(snap);
    let visible = match cull {
        Cull::None => true,
        Cull::Back => oracle_front(v),
        Cull::Front => !oracle_front(v),
    };
    let offsets = standard_offsets(samples);
    let mut out = Vec::with_capacity((width * height * samples) as usize);
    for y in 0..i128::from(height) {
        for x in 0..i128::from(width) {
            for &(ox, oy) in &offsets {
                let (px, py) = (
                    256 * x + 128 + 16 * i128::from(ox),
                    256 * y + 128 + 16 * i128::from(oy),
                );
                out.push(visible && oracle_covers(v, px, py));
            }
        }
    }
    out
}

/// A random triangle in window coordinates. With `ties`, some vertices sit halfway between
/// snapping positions (1/512 pixel), where rounding goes to even: only for window sizes
/// whose mapping from world to window is exact (powers of two), where the oracle's
/// snapping of the window coordinates is the renderer's.
fn random_triangle(rng: &mut Lcg, width: u32, height: u32, ties: bool) -> [DVec2; 3] {
    let (w, h) = (f64::from(width), f64::from(height));
    let mode = rng.below(6);
    let grid = match rng.below(5) {
        0 => 256.0,
        1 => 16.0,
        2 => 2.0,
        3 if ties => 512.0,
        _ => 1.0,
    };
    let pt = |rng: &mut Lcg, spread: f64| {
        DVec2::new(
            on_grid(rng.range(-spread, w + spread), grid),
            on_grid(rng.range(-spread, h + spread), grid),
        )
    };
    let mut t = match mode {
        // large: vertices far outside the window
        0 => [0, 1, 2].map(|_| pt(rng, 2000.0)),
        // sliver: two vertices close together
        1 => {
            let a = pt(rng, 4.0);
            let b = pt(rng, 4.0);
            let c = DVec2::new(
                on_grid(a.x + rng.range(-0.3, 0.3), 256.0),
                on_grid(a.y + rng.range(-0.3, 0.3), 256.0),
            );
            [a, b, c]
        }
        // small: within a few pixels
        2 => {
            let a = pt(rng, 2.0);
            [
                a,
                DVec2::new(
                    on_grid(a.x + rng.range(-3.0, 3.0), grid),
                    on_grid(a.y + rng.range(-3.0, 3.0), grid),
                ),
                DVec2::new(
                    on_grid(a.x + rng.range(-3.0, 3.0), grid),
                    on_grid(a.y + rng.range(-3.0, 3.0), grid),
                ),
            ]
        }
        _ => [0, 1, 2].map(|_| pt(rng, 8.0)),
    };
    // Axis-aligned edges now and then, to exercise top and left edges exactly.
    match rng.below(5) {
        0 => t[1].y = t[0].y,
        1 => t[1].x = t[0].x,
        2 => {
            t[1].y = t[0].y;
            t[2].x = t[0].x;
        }
        _ => {}
    }
    t
}

fn compare_coverage(frame: &Frame, expected: &[bool], what: &str) {
    assert_eq!(
        frame.coverage.len(),
        expected.len(),
        "{what}: coverage length"
    );
    let s = frame.samples as usize;
    let w = frame.image.width as usize;
    let mut mismatches = 0;
    let mut first = None;
    for (i, (&got, &want)) in frame.coverage.iter().zip(expected).enumerate() {
        let got_covered = match got {
            0 => true,
            NO_TRIANGLE => false,
            other => panic!("{what}: sample {i} owned by triangle {other}, only 0 exists"),
        };
        if got_covered != want {
            mismatches += 1;
            first.get_or_insert((i / s % w, i / s / w, i % s, got_covered, want));
        }
    }
    assert_eq!(
        mismatches, 0,
        "{what}: {mismatches} samples differ from the oracle; first (x, y, sample, renderer, oracle) = {first:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Coverage

#[test]
fn hand_checked_square_follows_the_top_left_rule() {
    // The square [0.5, 2.5]^2 in the window, edges through pixel centres: the left and top
    // edges are inclusive, the right and bottom edges exclusive, so exactly pixels
    // (0..2, 0..2) are covered; the diagonal is shared by the two triangles, each centre
    // on it is covered once.
    let mut s = ortho_scene(4, 4);
    let (a, b, c, d) = (
        DVec2::new(0.5, 0.5),
        DVec2::new(2.5, 0.5),
        DVec2::new(2.5, 2.5),
        DVec2::new(0.5, 2.5),
    );
    s.meshes.push(window_mesh(4, 0.0, &[[a, d, c], [a, c, b]]));
    let f = render_ok(&s);
    let mut got = vec![];
    for y in 0..4 {
        for x in 0..4 {
            got.push(f.coverage_at(x, y, 0));
        }
    }
    let n = NO_TRIANGLE;
    // Pixel (1, 1)'s centre lies on the diagonal a-c; pixel (0, 0) is the corner a.
    // The corner a and the top edge a-b belong to the upper-right triangle (1), for which
    // a-b is a top edge and the diagonal a-c a left edge; the left edge a-d to the lower
    // left one (0), for which the diagonal is a right edge.
    let want = vec![1, 1, n, n, 0, 1, n, n, n, n, n, n, n, n, n, n];
    assert_eq!(got, want, "coverage rows of a 4x4 window");
}

#[test]
fn random_triangles_match_the_edge_function_oracle() {
    let mut rng = Lcg(0x5eed_1234);
    let mut covered = 0usize;
    let mut total = 0usize;
    for (width, height, ties) in [(64, 32, true), (37, 29, false)] {
        for i in 0..1500 {
            let tri = random_triangle(&mut rng, width, height, ties);
            let samples = [1, 1, 4, 8, 16][rng.below(5) as usize];
            let cull = [Cull::None, Cull::Back, Cull::Front][rng.below(3) as usize];
            let mut s = ortho_scene(width, height);
            s.output.samples = samples;
            s.render.cull = cull;
            s.meshes.push(window_mesh(height, 0.0, &[tri]));
            let frame = render_ok(&s);
            let expected = oracle_frame(width, height, samples, tri, cull);
            covered += expected.iter().filter(|&&c| c).count();
            total += expected.len();
            compare_coverage(
                &frame,
                &expected,
                &format!(
                    "{width}x{height}, triangle {i} {tri:?}, {samples} samples, cull {cull:?}"
                ),
            );
        }
    }
    // The test is only meaningful if a fair share of samples was covered.
    assert!(
        covered * 20 > total,
        "only {covered} of {total} samples covered"
    );
}

/// Counts, per sample, how many triangles of `tris` cover it, rendering each alone; also
/// renders them all at once (same depth) and checks that each sample's owner is the one
/// triangle that covers it.
fn coverage_counts(width: u32, height: u32, samples: u32, tris: &[[DVec2; 3]]) -> Vec<u32> {
    let n = (width * height * samples) as usize;
    let mut counts = vec![0u32; n];
    let mut owner = vec![NO_TRIANGLE; n];
    for (i, t) in tris.iter().enumerate() {
        let mut s = ortho_scene(width, height);
        s.output.samples = samples;
        s.meshes.push(window_mesh(height, 0.0, &[*t]));
        let f = render_ok(&s);
        for (k, &c) in f.coverage.iter().enumerate() {
            if c != NO_TRIANGLE {
                counts[k] += 1;
                owner[k] = i as u32;
            }
        }
    }
    let mut s = ortho_scene(width, height);
    s.output.samples = samples;
    s.meshes.push(window_mesh(height, 0.0, tris));
    let all = render_ok(&s);
    for k in 0..n {
        if counts[k] == 1 {
            assert_eq!(
                all.coverage[k], owner[k],
                "sample {k}: owner in the full render"
            );
        }
    }
    counts
}

/// Whether a sample (1/256 px) is inside a simple polygon (y down), with the top-left rule
/// for points exactly on its boundary. Points at its vertices are not allowed.
fn oracle_in_polygon(poly: &[(i128, i128)], px: i128, py: i128) -> bool {
    let n = poly.len();
    let area: i128 = (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = if area > 0 {
            (poly[i], poly[(i + 1) % n])
        } else {
            (poly[(i + 1) % n], poly[i])
        };
        assert!((px, py) != a, "sample at a polygon vertex");
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let e = dx * (py - a.1) - dy * (px - a.0);
        let within =
            px >= a.0.min(b.0) && px <= a.0.max(b.0) && py >= a.1.min(b.1) && py <= a.1.max(b.1);
        if e == 0 && within {
            return (dy == 0 && dx > 0) || dy < 0;
        }
        // Crossing number along +x.
        if (a.1 <= py) != (b.1 <= py) {
            // x of the edge at py compared with px, exactly: sign of e, oriented by dy.
            let right_of_point = if dy > 0 { e > 0 } else { e < 0 };
            if right_of_point {
                inside = !inside;
            }
        }
    }
    inside
}

fn check_counts(
    width: u32,
    height: u32,
    samples: u32,
    counts: &[u32],
    inside: impl Fn(i128, i128) -> bool,
    what: &str,
) {
    let offsets = standard_offsets(samples);
    let mut inside_count = 0;
    for y in 0..height as usize {
        for x in 0..width as usize {
            for (s, &(ox, oy)) in offsets.iter().enumerate() {
                let k = (y * width as usize + x) * samples as usize + s;
                let (px, py) = (
                    256 * x as i128 + 128 + 16 * i128::from(ox),
                    256 * y as i128 + 128 + 16 * i128::from(oy),
                );
                let want = u32::from(inside(px, py));
                inside_count += want;
                assert_eq!(
                    counts[k], want,
                    "{what}: pixel ({x}, {y}) sample {s} covered {} times, expected {want}",
                    counts[k]
                );
            }
        }
    }
    assert!(
        inside_count > 1000,
        "{what}: only {inside_count} samples inside"
    );
}

#[test]
fn fan_of_1000_triangles_covers_each_sample_inside_exactly_once() {
    let (width, height) = (256, 256);
    // The shared centre sits exactly on a pixel centre: exactly one triangle may own it.
    let c = DVec2::new(128.5, 127.5);
    let mut rim: Vec<DVec2> = (0..1000)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 1000.0;
            let r = 100.0 + 17.0 * (5.0 * a).sin();
            let mut p = DVec2::new(
                on_grid(c.x + r * a.cos(), 256.0),
                on_grid(c.y + r * a.sin(), 256.0),
            );
            // Keep rim vertices off sample positions (the polygon oracle needs that).
            if (p.x * 256.0).rem_euclid(256.0) == 128.0 {
                p.x += 1.0 / 256.0;
            }
            p
        })
        .collect();
    rim.dedup();
    let tris: Vec<[DVec2; 3]> = (0..rim.len())
        .map(|k| [c, rim[k], rim[(k + 1) % rim.len()]])
        .collect();
    let counts = coverage_counts(width, height, 1, &tris);
    let poly: Vec<(i128, i128)> = rim.iter().map(|&p| snap(p)).collect();
    let centre_index = (127 * width + 128) as usize;
    assert_eq!(counts[centre_index], 1, "the shared centre vertex's pixel");
    check_counts(
        width,
        height,
        1,
        &counts,
        |x, y| oracle_in_polygon(&poly, x, y),
        "fan",
    );
}

/// A jittered (n+1) x (n+1) grid over [x0, x1] x [y0, y1], random diagonals; boundary
/// vertices move only along the boundary, interior vertices sometimes onto sample
/// positions.
fn jittered_grid(rng: &mut Lcg, n: usize, lo: DVec2, hi: DVec2) -> Vec<[DVec2; 3]> {
    let cell = (hi - lo) / n as f64;
    let mut v = vec![DVec2::ZERO; (n + 1) * (n + 1)];
    for j in 0..=n {
        for i in 0..=n {
            let mut p = lo + cell * DVec2::new(i as f64, j as f64);
            let jit = DVec2::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3)) * cell;
            if i != 0 && i != n {
                p.x += jit.x;
            }
            if j != 0 && j != n {
                p.y += jit.y;
            }
            let grid = if rng.below(3) == 0 { 2.0 } else { 256.0 };
            let mut q = DVec2::new(on_grid(p.x, grid), on_grid(p.y, grid));
            // The boundary stays exactly where it is.
            if i == 0 || i == n {
                q.x = if i == 0 { lo.x } else { hi.x };
            }
            if j == 0 || j == n {
                q.y = if j == 0 { lo.y } else { hi.y };
            }
            v[j * (n + 1) + i] = q;
        }
    }
    let mut tris = vec![];
    for j in 0..n {
        for i in 0..n {
            let a = v[j * (n + 1) + i];
            let b = v[j * (n + 1) + i + 1];
            let c = v[(j + 1) * (n + 1) + i + 1];
            let d = v[(j + 1) * (n + 1) + i];
            let pair = if rng.below(2) == 0 {
                [[a, b, c], [a, c, d]]
            } else {
                [[a, b, d], [b, c, d]]
            };
            for t in pair {
                // A valid tiling: every triangle wound the same way (none folded over).
                let area = area_y_down(t.map(snap));
                assert!(area > 0, "jitter folded a triangle: {t:?}");
                // Mixed windings, as a mesh may have with cull none.
                tris.push(if rng.below(2) == 0 {
                    t
                } else {
                    [t[0], t[2], t[1]]
                });
            }
        }
    }
    tris
}

#[test]
fn jittered_grid_mesh_covers_each_sample_inside_exactly_once() {
    let mut rng = Lcg(77);
    // Boundary through pixel centres: left and top inclusive, right and bottom exclusive.
    let (lo, hi) = (DVec2::new(10.5, 7.5), DVec2::new(240.5, 250.5));
    let tris = jittered_grid(&mut rng, 16, lo, hi);
    let counts = coverage_counts(256, 256, 1, &tris);
    let inside = |x: i128, y: i128| {
        x >= (lo.x * 256.0) as i128
            && x < (hi.x * 256.0) as i128
            && y >= (lo.y * 256.0) as i128
            && y < (hi.y * 256.0) as i128
    };
    check_counts(256, 256, 1, &counts, inside, "grid");
}

#[test]
fn jittered_grid_mesh_covers_each_msaa_sample_exactly_once() {
    let mut rng = Lcg(78);
    // Boundary on 1/16-pixel positions that samples of the 16x pattern occupy.
    let (lo, hi) = (
        DVec2::new(3.5 - 8.0 / 16.0, 2.5 + 2.0 / 16.0),
        DVec2::new(60.5 + 4.0 / 16.0, 61.5 - 7.0 / 16.0),
    );
    let tris = jittered_grid(&mut rng, 8, lo, hi);
    for samples in [4, 16] {
        let counts = coverage_counts(64, 64, samples, &tris);
        let inside = |x: i128, y: i128| {
            x >= (lo.x * 256.0) as i128
                && x < (hi.x * 256.0) as i128
                && y >= (lo.y * 256.0) as i128
                && y < (hi.y * 256.0) as i128
        };
        check_counts(
            64,
            64,
            samples,
            &counts,
            inside,
            &format!("grid, {samples} samples"),
        );
    }
}

// ---------------------------------------------------------------------------------------
// Lighting and shading

/// Two triangles covering the whole window (and beyond), counter-clockwise on screen.
fn full_screen_quad(width: u32, height: u32, z: f64) -> Mesh {
    let (w, h) = (f64::from(width), f64::from(height));
    let (a, b, c, d) = (
        DVec2::new(-10.0, h + 10.0),
        DVec2::new(w + 10.0, h + 10.0),
        DVec2::new(w + 10.0, -10.0),
        DVec2::new(-10.0, -10.0),
    );
    // Window y down: a (bottom left) -> b (bottom right) -> c (top right) is
    // counter-clockwise on the screen.
    window_mesh(height, z, &[[a, b, c], [a, c, d]])
}

fn test_material() -> Material {
    Material {
        name: String::from("test"),
        ambient: DVec3::new(0.1, 0.2, 0.3),
        diffuse: DVec3::new(0.5, 0.6, 0.7),
        specular: DVec3::new(0.3, 0.25, 0.2),
        emission: DVec3::new(0.01, 0.02, 0.03),
        shininess: DVec3::new(8.0, 8.0, 8.0),
        specular_weight: SpecularWeight::Constant,
    }
}

fn directional(dir: DVec3, diffuse: DVec3) -> Light {
    Light {
        position: LightPosition::Directional(dir.normalize()),
        ambient: DVec3::new(0.05, 0.04, 0.03),
        diffuse,
        specular: DVec3::ONE,
        attenuation: DVec3::new(1.0, 0.0, 0.0),
        spot_direction: DVec3::new(0.0, 0.0, -1.0),
        spot_exponent: 0.0,
        spot_cutoff_deg: 180.0,
        area: None,
    }
}

fn assert_all_pixels(frame: &Frame, want: DVec3, tol: f64, what: &str) {
    for y in 0..frame.image.height {
        for x in 0..frame.image.width {
            let p = frame.image.pixel(x, y);
            let got = DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            assert!(
                (got - want).abs().max_element() <= tol && p[3] == 1.0,
                "{what}: pixel ({x}, {y}) = {p:?}, expected {want} (tolerance {tol})"
            );
        }
    }
}

#[test]
fn full_screen_quad_under_a_directional_light_has_the_formula_colour() {
    let l = DVec3::new(0.3, 0.4, 0.866).normalize();
    let m = test_material();
    let ld = DVec3::new(0.9, 0.8, 0.7);
    let light = directional(l, ld);
    // By hand: N = +z, V = +z (infinite viewer along the camera's backward axis), Blinn.
    let n = DVec3::Z;
    let h = (l + DVec3::Z).normalize();
    let ia = DVec3::splat(0.2);
    let want = m.emission
        + m.ambient * ia
        + m.ambient * light.ambient
        + n.dot(l) * m.diffuse * ld
        + m.specular * light.specular * n.dot(h).powf(8.0);
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for samples in [1, 4] {
            let mut s = ortho_scene(24, 16);
            s.render.shading = shading;
            s.render.cull = Cull::Back;
            s.output.samples = samples;
            s.lights.push(light.clone());
            s.materials.push(m.clone());
            let mut q = full_screen_quad(24, 16, 0.0);
            q.material = 1;
            q.back_material = 1;
            s.meshes.push(q);
            let f = render_ok(&s);
            assert_all_pixels(&f, want, 1e-6, &format!("{shading:?}, {samples} samples"));
        }
    }
}

#[test]
fn clamp_limits_the_colour_and_clamp_off_keeps_it() {
    let l = DVec3::Z;
    let mut light = directional(l, DVec3::splat(3.0));
    light.ambient = DVec3::ZERO;
    let m = Material {
        ambient: DVec3::ZERO,
        diffuse: DVec3::new(0.2, 0.5, 1.0),
        specular: DVec3::ZERO,
        emission: DVec3::ZERO,
        ..Material::default()
    };
    for (clamp, want) in [
        (true, DVec3::new(0.6, 1.0, 1.0)),
        (false, DVec3::new(0.6, 1.5, 3.0)),
    ] {
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            let mut s = ortho_scene(8, 8);
            s.ambient = DVec3::ZERO;
            s.render.clamp = clamp;
            s.render.shading = shading;
            s.lights.push(light.clone());
            s.materials[0] = m.clone();
            s.meshes.push(full_screen_quad(8, 8, 0.0));
            let f = render_ok(&s);
            assert_all_pixels(&f, want, 1e-6, &format!("clamp {clamp}, {shading:?}"));
        }
    }
}

#[test]
fn two_sided_lights_back_faces_with_minus_n_and_the_back_material() {
    // The quad wound clockwise on the screen, with vertex normals -z to match: a surface
    // whose front faces away from the camera, seen from behind. Two-sided, it is lit with
    // -N = +z (towards the light) and the back material; one-sided, with N = -z (away from
    // the light: ambient and emission only) and the front material.
    let l = DVec3::new(0.0, 0.6, 0.8);
    let light = directional(l, DVec3::ONE);
    let front = test_material();
    let back = Material {
        emission: DVec3::new(0.3, 0.1, 0.0),
        diffuse: DVec3::new(0.2, 0.6, 0.4),
        ..test_material()
    };
    let ia = DVec3::splat(0.2);
    let la = light.ambient;
    let want_two_sided = {
        let n = DVec3::Z;
        let h = (l + DVec3::Z).normalize();
        back.emission
            + back.ambient * ia
            + back.ambient * la
            + n.dot(l) * back.diffuse
            + back.specular * n.dot(h).powf(8.0)
    };
    let want_one_sided = front.emission + front.ambient * ia + front.ambient * la;
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for (two_sided, want) in [(true, want_two_sided), (false, want_one_sided)] {
            let mut s = ortho_scene(12, 10);
            s.render.shading = shading;
            s.render.two_sided = two_sided;
            s.lights.push(light.clone());
            s.materials.push(front.clone());
            s.materials.push(back.clone());
            let mut q = full_screen_quad(12, 10, 0.0);
            for t in &mut q.triangles {
                t.swap(1, 2);
            }
            for n in &mut q.normals {
                *n = -*n;
            }
            q.material = 1;
            q.back_material = 2;
            s.meshes.push(q);
            let f = render_ok(&s);
            assert_all_pixels(
                &f,
                want,
                1e-6,
                &format!("{shading:?}, two_sided {two_sided}"),
            );
        }
    }
}

#[test]
fn culling_removes_back_or_front_faces() {
    for (cull, ccw_drawn, cw_drawn) in [
        (Cull::Back, true, false),
        (Cull::Front, false, true),
        (Cull::None, true, true),
    ] {
        for (clockwise, want) in [(false, ccw_drawn), (true, cw_drawn)] {
            let mut s = ortho_scene(8, 8);
            s.render.cull = cull;
            let mut q = full_screen_quad(8, 8, 0.0);
            if clockwise {
                for t in &mut q.triangles {
                    t.swap(1, 2);
                }
            }
            s.meshes.push(q);
            let f = render_ok(&s);
            let drawn = f.coverage.iter().filter(|&&c| c != NO_TRIANGLE).count();
            assert_eq!(
                drawn,
                if want { 64 } else { 0 },
                "cull {cull:?}, clockwise {clockwise}: samples drawn"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Interpolation

/// A floor quad at y = -1 from z = -1 to z = -9 (x over +-20), whose Gouraud colour is 0
/// on its near edge and 1 on its far edge: vertex normals +x (N.L = 0) and +z (N.L = 1)
/// under a directional light along +z, no ambient. So the colour is the world-space
/// fraction of the way from the near edge to the far edge.
fn receding_quad_scene(perspective_correct: bool) -> Scene {
    let mut s = perspective_scene(64, 64, 0.5);
    s.ambient = DVec3::ZERO;
    s.render.perspective_correct = perspective_correct;
    let mut light = directional(DVec3::Z, DVec3::ONE);
    light.ambient = DVec3::ZERO;
    light.specular = DVec3::ZERO;
    s.lights.push(light);
    s.materials[0] = Material {
        ambient: DVec3::ZERO,
        diffuse: DVec3::ONE,
        specular: DVec3::ZERO,
        emission: DVec3::ZERO,
        ..Material::default()
    };
    s.meshes.push(Mesh {
        positions: vec![
            DVec3::new(-20.0, -1.0, -1.0),
            DVec3::new(20.0, -1.0, -1.0),
            DVec3::new(20.0, -1.0, -9.0),
            DVec3::new(-20.0, -1.0, -9.0),
        ],
        normals: vec![DVec3::X, DVec3::X, DVec3::Z, DVec3::Z],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
        back_material: 0,
    });
    s
}

#[test]
fn perspective_correct_interpolation_follows_the_projection() {
    let correct = render_ok(&receding_quad_scene(true));
    let linear = render_ok(&receding_quad_scene(false));
    // Window rows: the far edge (z = -9) projects to y_far = (1 + 1/9)/2 * 64, the near
    // edge (z = -1) to 64; the world midpoint (z = -5) to (1 + 1/5)/2 * 64 = 38.4.
    let y_far = (1.0 + 1.0 / 9.0) / 2.0 * 64.0;
    let x = 32;
    let mut checked = 0;
    for row in 36..64u32 {
        let yc = f64::from(row) + 0.5;
        let ndc_y = 1.0 - yc / 32.0;
        // The eye ray through the row's centre meets y = -1 at distance s = 1 / -ndc_y.
        let dist = -1.0 / ndc_y;
        let t_projection = (dist - 1.0) / 8.0;
        let t_screen = (64.0 - yc) / (64.0 - y_far);
        let got = f64::from(correct.image.pixel(x, row)[0]);
        let got_linear = f64::from(linear.image.pixel(x, row)[0]);
        assert!(
            (got - t_projection).abs() < 2e-3,
            "row {row}: perspective-correct {got}, projection says {t_projection}"
        );
        assert!(
            (got_linear - t_screen).abs() < 2e-3,
            "row {row}: screen-linear {got_linear}, expected {t_screen}"
        );
        checked += 1;
    }
    assert_eq!(checked, 28);
    // The world midpoint: colour 0.5 where the projection puts z = -5 (y = 38.4), between
    // rows 37 (centre 37.5) and 38 (centre 38.5); screen-linear interpolation puts 0.5
    // about 11 rows lower.
    let c37 = correct.image.pixel(x, 37)[0];
    let c38 = correct.image.pixel(x, 38)[0];
    assert!(
        c37 > 0.5 && c38 < 0.5,
        "colour 0.5 not between rows 37 and 38: {c37}, {c38}"
    );
    let l38 = linear.image.pixel(x, 38)[0];
    assert!(l38 > 0.85, "screen-linear colour at row 38: {l38}");
}

#[test]
fn msaa_shades_once_at_the_pixel_centre_extrapolating_outside() {
    // A quad from window x = 10.75 to 50.75 whose Gouraud colour rises linearly from 0 to
    // 1 across it (clamp off): pixel column 10 has its centre at 10.5, outside the quad, so
    // its covered samples hold the colour extrapolated there, (10.5 - 10.75) / 40.
    let (w, h) = (64, 16);
    let mut s = ortho_scene(w, h);
    s.ambient = DVec3::ZERO;
    s.render.clamp = false;
    let mut light = directional(DVec3::Z, DVec3::ONE);
    light.ambient = DVec3::ZERO;
    light.specular = DVec3::ZERO;
    s.lights.push(light);
    s.materials[0] = Material {
        ambient: DVec3::ZERO,
        diffuse: DVec3::ONE,
        specular: DVec3::ZERO,
        emission: DVec3::ZERO,
        ..Material::default()
    };
    let hh = f64::from(h);
    let (x0, x1) = (10.75, 50.75);
    s.meshes.push(Mesh {
        positions: vec![
            DVec3::new(x0, hh + 4.0, 0.0),
            DVec3::new(x1, hh + 4.0, 0.0),
            DVec3::new(x1, -4.0, 0.0),
            DVec3::new(x0, -4.0, 0.0),
        ],
        normals: vec![DVec3::X, DVec3::Z, DVec3::Z, DVec3::X],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
        back_material: 0,
    });
    for samples in [4u32, 8, 16] {
        s.output.samples = samples;
        let f = render_ok(&s);
        let offsets = standard_offsets(samples);
        let y = 8;
        for x in [10u32, 11, 30] {
            let k = offsets
                .iter()
                .filter(|&&(ox, _)| f64::from(x) + 0.5 + ox as f64 / 16.0 >= x0)
                .count();
            let covered = (0..samples)
                .filter(|&s| f.coverage_at(x, y, s) != NO_TRIANGLE)
                .count();
            assert_eq!(covered, k, "{samples} samples, pixel {x}: covered samples");
            let centre = (f64::from(x) + 0.5 - x0) / (x1 - x0);
            let want = centre * k as f64 / f64::from(samples);
            let got = f64::from(f.image.pixel(x, y)[0]);
            assert!(
                (got - want).abs() < 1e-6,
                "{samples} samples, pixel {x}: {got}, expected {want} ({k} samples of {centre})"
            );
        }
    }
}

#[test]
fn msaa_half_covered_pixel_resolves_to_the_mean() {
    // A large triangle whose left edge is the vertical line x = 10.5 through the centre of
    // pixel column 10: covered are the samples with x offset >= 0 (left edges inclusive,
    // so the 16x sample at offset 0 is covered).
    let (w, h) = (32, 32);
    let tri = [
        DVec2::new(10.5, -100.0),
        DVec2::new(10.5, 100.0),
        DVec2::new(200.0, 0.0),
    ];
    let bg = DVec3::new(0.1, 0.2, 0.3);
    let colour = DVec3::new(0.9, 0.5, 0.0);
    for samples in [1u32, 4, 8, 16] {
        let mut s = ortho_scene(w, h);
        s.output.samples = samples;
        s.output.background = bg;
        s.materials[0] = material(colour.to_array());
        s.meshes.push(window_mesh(h, 0.0, &[tri]));
        let f = render_ok(&s);
        assert_eq!(f.samples, samples);
        assert_eq!(f.coverage.len(), (w * h * samples) as usize);
        let offsets = standard_offsets(samples);
        let expected_mask: Vec<bool> = offsets.iter().map(|&(ox, _)| ox >= 0).collect();
        let k = expected_mask.iter().filter(|&&c| c).count();
        for y in [0u32, 15, 31] {
            let mask: Vec<bool> = (0..samples).map(|s| f.coverage_at(10, y, s) == 0).collect();
            assert_eq!(mask, expected_mask, "{samples} samples, pixel (10, {y})");
            let want = colour * (k as f64 / f64::from(samples))
                + bg * (1.0 - k as f64 / f64::from(samples));
            let p = f.image.pixel(10, y);
            let got = DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            assert!(
                (got - want).abs().max_element() < 1e-6,
                "{samples} samples, pixel (10, {y}): {got}, expected {want}"
            );
            assert!((0..samples).all(|s| f.coverage_at(9, y, s) == NO_TRIANGLE));
            assert!((0..samples).all(|s| f.coverage_at(11, y, s) == 0));
        }
    }
}

// ---------------------------------------------------------------------------------------
// Clipping

/// Whether window point p is inside the convex polygon (either winding): Some(inside)
/// when p is at least `margin` pixels from every edge line it could be near, None when
/// too close to the boundary to tell (the renderer's snapping moves edges by up to 1/512
/// pixel).
fn in_convex(poly: &[DVec2], p: DVec2, margin: f64) -> Option<bool> {
    let n = poly.len();
    let area: f64 = (0..n).map(|i| poly[i].perp_dot(poly[(i + 1) % n])).sum();
    let mut near_edge = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        // Positive inside; measured from the nearer end, for edges with a far-away end.
        let base = if (p - a).length() < (p - b).length() {
            a
        } else {
            b
        };
        let d = (b - a).perp_dot(p - base) / (b - a).length() * area.signum();
        if d <= -margin {
            return Some(false);
        }
        if d < margin {
            near_edge = true;
        }
    }
    if near_edge { None } else { Some(true) }
}

/// Projects an eye-space point of `perspective_scene(w, h, _)` (fovy 90) to the window.
fn project(p: DVec3, w: u32, h: u32) -> DVec2 {
    let aspect = f64::from(w) / f64::from(h);
    let ndc = DVec2::new(p.x / (-p.z * aspect), p.y / -p.z);
    DVec2::new(
        (ndc.x + 1.0) / 2.0 * f64::from(w),
        (1.0 - ndc.y) / 2.0 * f64::from(h),
    )
}

fn check_against_polygon(f: &Frame, poly: &[DVec2], margin: f64, what: &str) {
    let mut inside = 0;
    for y in 0..f.image.height {
        for x in 0..f.image.width {
            let p = DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
            let got = f.coverage_at(x, y, 0) != NO_TRIANGLE;
            if let Some(want) = in_convex(poly, p, margin) {
                assert_eq!(
                    got, want,
                    "{what}: pixel ({x}, {y}) against polygon {poly:?}"
                );
                inside += usize::from(want);
            }
        }
    }
    assert!(
        inside > 20,
        "{what}: only {inside} pixels inside {poly:?}; coverage {}",
        f.coverage.iter().filter(|&&c| c != NO_TRIANGLE).count()
    );
}

#[test]
fn near_clipping_of_a_triangle_crossing_the_near_plane() {
    let (w, h) = (64, 64);
    let mut s = perspective_scene(w, h, 1.0);
    let (p0, p1, p2) = (
        DVec3::new(-2.0, -1.0, -3.0),
        DVec3::new(2.0, -1.0, -3.0),
        DVec3::new(0.0, 1.0, 2.0), // behind the eye
    );
    s.meshes.push(Mesh {
        positions: vec![p0, p1, p2],
        normals: vec![DVec3::Z; 3],
        triangles: vec![[0, 1, 2]],
        material: 0,
        back_material: 0,
    });
    let f = render_ok(&s);
    // The part in front of the near plane z = -1: p0, p1 and the points where the edges
    // to p2 cross z = -1 (t = 0.4 from p0 and p1).
    let q1 = p1 + 0.4 * (p2 - p1);
    let q0 = p0 + 0.4 * (p2 - p0);
    let poly: Vec<DVec2> = [p0, p1, q1, q0].iter().map(|&p| project(p, w, h)).collect();
    check_against_polygon(&f, &poly, 5e-3, "near-clipped triangle");

    // Entirely behind the eye, or entirely beyond the far plane: nothing.
    for z in [0.5, 2.0, -150.0] {
        let mut s = perspective_scene(w, h, 1.0);
        s.meshes.push(Mesh {
            positions: vec![
                DVec3::new(-200.0, -200.0, z),
                DVec3::new(200.0, -200.0, z),
                DVec3::new(0.0, 200.0, z),
            ],
            normals: vec![DVec3::Z; 3],
            triangles: vec![[0, 1, 2]],
            material: 0,
            back_material: 0,
        });
        let f = render_ok(&s);
        assert!(
            f.coverage.iter().all(|&c| c == NO_TRIANGLE),
            "triangle at z = {z} outside near/far was drawn"
        );
    }
}

#[test]
fn a_mesh_crossing_the_near_plane_stays_watertight() {
    // A floor grid at y = -1 from z = +3 (behind the eye) to z = -21, x in [-12, 12],
    // near = 1: its shared edges are clipped in both triangles that use them, which must
    // make the same vertices. Each pixel is covered at most once; those whose eye ray
    // meets the floor well inside it and beyond the near plane exactly once; those above
    // the horizon never.
    let (w, h) = (48u32, 40u32);
    let n = 8;
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let x = -12.0 + 24.0 * f64::from(i) / f64::from(n);
            let z = 3.0 - 24.0 * f64::from(j) / f64::from(n);
            m.positions
                .push(DVec3::new(x + 0.37 * f64::from(j % 3), -1.0, z));
            m.normals.push(DVec3::Y);
        }
    }
    let mut tris = vec![];
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            tris.push([a, a + 1, a + n + 2]);
            tris.push([a, a + n + 2, a + n + 1]);
        }
    }
    let mut counts = vec![0u32; (w * h) as usize];
    for t in &tris {
        let mut s = perspective_scene(w, h, 1.0);
        let mut one = m.clone();
        one.triangles = vec![*t];
        s.meshes.push(one);
        let f = render_ok(&s);
        for (k, &c) in f.coverage.iter().enumerate() {
            counts[k] += u32::from(c != NO_TRIANGLE);
        }
    }
    let aspect = f64::from(w) / f64::from(h);
    let mut once = 0;
    for y in 0..h {
        for x in 0..w {
            let c = counts[(y * w + x) as usize];
            assert!(c <= 1, "pixel ({x}, {y}) covered {c} times");
            let ndc = DVec2::new(
                (f64::from(x) + 0.5) / f64::from(w) * 2.0 - 1.0,
                1.0 - (f64::from(y) + 0.5) / f64::from(h) * 2.0,
            );
            if ndc.y > 0.0 {
                assert_eq!(c, 0, "pixel ({x}, {y}) above the horizon");
                continue;
            }
            // The eye ray (ndc.x * aspect, ndc.y, -1) * d meets y = -1 at d = -1 / ndc.y.
            let d = -1.0 / ndc.y;
            let hit = DVec3::new(ndc.x * aspect * d, -1.0, -d);
            // The grid's rows are sheared by up to 0.74 in x: stay within [-11, 11].
            if hit.x.abs() < 11.0 && hit.z < -1.05 && hit.z > -20.5 {
                assert_eq!(c, 1, "pixel ({x}, {y}), floor point {hit}");
                once += 1;
            }
        }
    }
    assert!(once > 300, "only {once} pixels checked inside");
}

#[test]
fn far_clipping_and_guard_band_keep_the_visible_part() {
    let (w, h) = (48, 40);
    // Crossing the far plane (100): the visible part is cut at z = -100.
    let mut s = perspective_scene(w, h, 1.0);
    let (p0, p1, p2) = (
        DVec3::new(-30.0, -20.0, -50.0),
        DVec3::new(40.0, -20.0, -50.0),
        DVec3::new(0.0, 100.0, -150.0),
    );
    s.meshes.push(Mesh {
        positions: vec![p0, p1, p2],
        normals: vec![DVec3::Z; 3],
        triangles: vec![[0, 1, 2]],
        material: 0,
        back_material: 0,
    });
    let f = render_ok(&s);
    let q1 = p1 + 0.5 * (p2 - p1);
    let q0 = p0 + 0.5 * (p2 - p0);
    let poly: Vec<DVec2> = [p0, p1, q1, q0].iter().map(|&p| project(p, w, h)).collect();
    check_against_polygon(&f, &poly, 5e-3, "far-clipped triangle");

    // Vertices 1e30 units away in the plane z = -2 (about 1e31 pixels off screen: snapped
    // as they are, they would overflow i64). First two far vertices and one near the
    // middle: clipped to the guard band from the near vertex outwards, the two edges
    // through the window keep their directions. Then an edge through the window between
    // two far vertices, nearly horizontal so that its clip y is exact: the vertices made on
    // it by the guard band lie exactly on the band (x = +-G w) rather than at x
    // interpolated between +-1e30. Both to within the rounding of the new vertices (1/512
    // pixel).
    let cases = [
        [
            DVec3::new(0.1, -0.4, -2.0),
            DVec3::new(1e30, 0.5e30, -2.0),
            DVec3::new(-1e30, 1e30, -2.0),
        ],
        [
            DVec3::new(-1e30, -0.4, -2.0),
            DVec3::new(1e30, 0.1, -2.0),
            DVec3::new(0.3, 1e30, -2.0),
        ],
    ];
    for (i, corners) in cases.iter().enumerate() {
        let mut s = perspective_scene(w, h, 1.0);
        s.meshes.push(Mesh {
            positions: corners.to_vec(),
            normals: vec![DVec3::Z; 3],
            triangles: vec![[0, 1, 2]],
            material: 0,
            back_material: 0,
        });
        let f = render_ok(&s);
        let poly: Vec<DVec2> = corners.iter().map(|&p| project(p, w, h)).collect();
        check_against_polygon(&f, &poly, 1e-2, &format!("guard-band triangle {i}"));
    }
}

// ---------------------------------------------------------------------------------------
// Depth

#[test]
fn depth_ties_keep_the_first_submitted_triangle() {
    let (w, h) = (16, 16);
    let tri = [
        DVec2::new(1.0, 1.0),
        DVec2::new(1.0, 15.0),
        DVec2::new(15.0, 8.0),
    ];
    for perspective in [false, true] {
        let mut s = if perspective {
            perspective_scene(w, h, 0.5)
        } else {
            ortho_scene(w, h)
        };
        s.materials = vec![material([1.0, 0.0, 0.0]), material([0.0, 1.0, 0.0])];
        let mut a = if perspective {
            // The same triangle in the plane z = -3, tilted so depth varies.
            let mut m = window_mesh(h, 0.0, &[tri]);
            for p in &mut m.positions {
                *p = DVec3::new((p.x - 8.0) / 2.0, (p.y - 8.0) / 2.0, -3.0 - p.x / 8.0);
            }
            m
        } else {
            window_mesh(h, 0.0, &[tri])
        };
        let mut b = a.clone();
        a.material = 0;
        b.material = 1;
        s.meshes = vec![a, b];
        let f = render_ok(&s);
        let covered: Vec<usize> = (0..f.coverage.len())
            .filter(|&i| f.coverage[i] != NO_TRIANGLE)
            .collect();
        assert!(
            covered.len() > 30,
            "perspective {perspective}: {} samples",
            covered.len()
        );
        for &i in &covered {
            assert_eq!(f.coverage[i], 0, "perspective {perspective}: sample {i}");
            let p = f.image.pixels[i];
            assert_eq!(
                [p[0], p[1]],
                [1.0, 0.0],
                "perspective {perspective}: pixel {i}"
            );
        }
    }
}

#[test]
fn nearer_triangle_wins_in_either_order() {
    let (w, h) = (16, 16);
    let tri = [
        DVec2::new(0.0, 0.0),
        DVec2::new(0.0, 16.0),
        DVec2::new(16.0, 8.0),
    ];
    for perspective in [false, true] {
        for far_first in [true, false] {
            let mut s = if perspective {
                perspective_scene(w, h, 0.5)
            } else {
                ortho_scene(w, h)
            };
            s.materials = vec![material([1.0, 0.0, 0.0]), material([0.0, 1.0, 0.0])];
            // Ortho: the eye is at z = 10, so z = 1 is nearer than z = 0. Perspective: the
            // eye is at the origin looking down -z; scale the triangle with its depth so it
            // covers the same pixels.
            let make = |z: f64, mat: u32| {
                let mut m = window_mesh(h, 0.0, &[tri]);
                for p in &mut m.positions {
                    if perspective {
                        // 2 (z = 1, nearer) or 3 units in front of the eye, scaled to cover
                        // the same pixels.
                        let d = if z == 1.0 { 2.0 } else { 3.0 };
                        *p = DVec3::new((p.x - 8.0) / 8.0 * d, (p.y - 8.0) / 8.0 * d, -d);
                    } else {
                        p.z = z;
                    }
                }
                m.material = mat;
                m
            };
            let near = make(1.0, 1);
            let far = make(0.0, 0);
            s.meshes = if far_first {
                vec![far, near]
            } else {
                vec![near, far]
            };
            let near_id = if far_first { 1 } else { 0 };
            let f = render_ok(&s);
            let mut n = 0;
            for (i, &c) in f.coverage.iter().enumerate() {
                if c != NO_TRIANGLE {
                    n += 1;
                    assert_eq!(
                        c, near_id,
                        "perspective {perspective}, far first {far_first}: sample {i}"
                    );
                    assert_eq!(f.image.pixels[i][1], 1.0);
                }
            }
            assert!(n > 50, "only {n} samples covered");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Shadows

#[test]
fn shadows_of_a_triangle_on_a_floor() {
    // Top-down orthographic view of the floor z = 0; an occluder triangle at z = 1; a point
    // light at z = 3 (then a directional light). Phong shading evaluates the shadow test
    // per pixel. The shadow region on the floor is the occluder projected from the light.
    let (w, h) = (64u32, 64u32);
    let occ = [
        DVec2::new(20.0, 20.0),
        DVec2::new(40.0, 24.0),
        DVec2::new(26.0, 40.0),
    ];
    let lp = DVec3::new(30.0, 30.0, 3.0);
    // Low in the sky, so that the shadow falls beside the occluder (offset (-10, -5)).
    let dir = DVec3::new(1.0, 0.5, 0.1).normalize();
    let mut point = directional(DVec3::Z, DVec3::ONE);
    point.position = LightPosition::Point(lp);
    point.ambient = DVec3::ZERO;
    point.specular = DVec3::ZERO;
    let mut sun = directional(dir, DVec3::ONE);
    sun.ambient = DVec3::ZERO;
    sun.specular = DVec3::ZERO;
    for light in [point, sun] {
        let mut s = ortho_scene(w, h);
        s.render.shading = Shading::Phong;
        s.render.shadows = true;
        s.ambient = DVec3::ZERO;
        s.materials[0] = Material {
            ambient: DVec3::ZERO,
            diffuse: DVec3::ONE,
            specular: DVec3::ZERO,
            emission: DVec3::ZERO,
            ..Material::default()
        };
        s.lights.push(light.clone());
        let floor = full_screen_quad(w, h, 0.0);
        let floor_tris = floor.triangles.len() as u32;
        s.meshes.push(floor);
        // World coordinates = window x, h - y; the occluder faces +z too.
        s.meshes
            .push(window_mesh(h, 1.0, &[[occ[0], occ[2], occ[1]]]));
        let f = render_ok(&s);
        let occ_world: Vec<DVec2> = occ
            .iter()
            .map(|p| DVec2::new(p.x, f64::from(h) - p.y))
            .collect();
        let (mut lit, mut dark) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                if f.coverage_at(x, y, 0) >= floor_tris {
                    continue; // the occluder itself
                }
                let pw = DVec3::new(f64::from(x) + 0.5, f64::from(h - y) - 0.5, 0.0);
                // Where the ray towards the light crosses z = 1.
                let (towards, lambert) = match light.position {
                    LightPosition::Point(l) => {
                        let d = l - pw;
                        (d / d.z, d.normalize().z)
                    }
                    LightPosition::Directional(d) => (d / d.z, d.z),
                };
                let hit = pw + towards;
                let Some(shadowed) = in_convex(&occ_world, hit.truncate(), 1e-3) else {
                    continue;
                };
                let want = if shadowed { 0.0 } else { lambert };
                let got = f64::from(f.image.pixel(x, y)[0]);
                assert!(
                    (got - want).abs() < 1e-6,
                    "{:?}: pixel ({x}, {y}) = {got}, expected {want} (shadowed {shadowed})",
                    light.position
                );
                if shadowed {
                    dark += 1;
                } else {
                    lit += 1;
                }
            }
        }
        assert!(
            dark > 50 && lit > 50,
            "{:?}: {dark} shadowed, {lit} lit",
            light.position
        );
    }
}

#[test]
fn a_tilted_plane_does_not_shadow_itself() {
    // A finely tessellated plane through the origin, tilted about an oblique axis (so that
    // interpolated positions are off it by rounding), lit by a point light in front of it
    // and a directional light: with shadows on, every pixel equals the render without.
    let mut s = perspective_scene(64, 48, 0.5);
    s.render.shading = Shading::Phong;
    s.materials[0] = test_material();
    let axis = DVec3::new(0.3, 0.8, 0.1).normalize();
    let rot = glam::DQuat::from_axis_angle(axis, 0.7);
    let normal = rot * DVec3::Z;
    let mut m = Mesh::default();
    let n = 12;
    for j in 0..=n {
        for i in 0..=n {
            let local = DVec3::new(
                f64::from(i) / f64::from(n) * 6.0 - 3.0,
                f64::from(j) / f64::from(n) * 6.0 - 3.0,
                0.0,
            );
            m.positions.push(rot * local + DVec3::new(0.1, -0.2, -4.0));
            m.normals.push(normal);
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            m.triangles.push([a, a + 1, a + n + 2]);
            m.triangles.push([a, a + n + 2, a + n + 1]);
        }
    }
    s.meshes.push(m);
    let mut point = directional(DVec3::Z, DVec3::ONE);
    point.position = LightPosition::Point(
        DVec3::new(0.1, -0.2, -4.0) + normal * 2.0 + DVec3::new(0.5, 0.3, 0.0),
    );
    s.lights.push(point);
    s.lights.push(directional(
        normal + DVec3::new(0.2, 0.1, 0.3),
        DVec3::splat(0.5),
    ));
    let plain = render_ok(&s);
    s.render.shadows = true;
    let shadowed = render_ok(&s);
    let drawn = plain.coverage.iter().filter(|&&c| c != NO_TRIANGLE).count();
    assert!(drawn > 1000, "only {drawn} pixels drawn");
    let differ = (0..plain.image.pixels.len())
        .filter(|&i| plain.image.pixels[i] != shadowed.image.pixels[i])
        .count();
    assert_eq!(
        differ, 0,
        "{differ} of {drawn} pixels darkened by the plane's own shadow"
    );
}

// ---------------------------------------------------------------------------------------
// Errors and speed

#[test]
fn bad_scenes_are_errors_not_panics() {
    let mut s = ortho_scene(8, 8);
    s.output.samples = 3;
    assert!(render(&s).is_err(), "samples = 3");
    let mut s = ortho_scene(8, 8);
    s.output.width = 0;
    assert!(render(&s).is_err(), "width = 0");
    let mut s = ortho_scene(8, 8);
    let mut m = full_screen_quad(8, 8, 0.0);
    m.material = 5;
    s.meshes.push(m);
    let e = render(&s).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("mesh[0].material"), "bad material index: {e:?}");
    let mut s = ortho_scene(8, 8);
    let mut m = full_screen_quad(8, 8, 0.0);
    m.triangles.push([0, 1, 99]);
    s.meshes.push(m);
    let e = render(&s).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("triangles[2]"), "bad vertex index: {e:?}");
    // An empty scene is the background.
    let mut s = ortho_scene(3, 2);
    s.output.background = DVec3::new(0.25, 0.5, 0.75);
    let f = render_ok(&s);
    assert!(f.image.pixels.iter().all(|p| *p == [0.25, 0.5, 0.75, 1.0]));
    assert!(f.coverage.iter().all(|&c| c == NO_TRIANGLE));
}

/// A UV sphere built here (not by the mesh builder), `segments` x `rings`.
fn sphere(radius: f64, centre: DVec3, segments: u32, rings: u32) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..=rings {
        for j in 0..=segments {
            let th = std::f64::consts::PI * f64::from(i) / f64::from(rings);
            let ph = std::f64::consts::TAU * f64::from(j) / f64::from(segments);
            let n = DVec3::new(th.sin() * ph.sin(), th.cos(), th.sin() * ph.cos());
            m.positions.push(centre + radius * n);
            m.normals.push(n);
        }
    }
    for i in 0..rings {
        for j in 0..segments {
            let a = i * (segments + 1) + j;
            let b = (i + 1) * (segments + 1) + j;
            let (c, d) = (b + 1, a + 1);
            if i != rings - 1 {
                m.triangles.push([a, b, c]);
            }
            if i != 0 {
                m.triangles.push([a, c, d]);
            }
        }
    }
    m
}

fn lit_sphere_scene(width: u32, height: u32, shading: Shading) -> Scene {
    let mut s = perspective_scene(width, height, 0.5);
    s.render.shading = shading;
    s.render.cull = Cull::Back;
    s.lights
        .push(directional(DVec3::new(-1.0, 1.0, 1.0), DVec3::ONE));
    let mut l = directional(DVec3::Z, DVec3::splat(0.5));
    l.position = LightPosition::Point(DVec3::new(2.0, 2.0, 0.0));
    s.lights.push(l);
    s.materials[0] = test_material();
    // About 20k triangles: 142 segments x 72 rings.
    s.meshes
        .push(sphere(1.5, DVec3::new(0.0, 0.0, -4.0), 142, 72));
    s
}

#[test]
fn renders_20k_triangles_at_256x256_quickly() {
    let s = lit_sphere_scene(256, 256, Shading::Gouraud);
    let n = s.triangle_count();
    assert!((19_000..21_000).contains(&n), "{n} triangles");
    let start = Instant::now();
    let f = render_ok(&s);
    let secs = start.elapsed().as_secs_f64();
    println!("256x256, {n} triangles: {secs:.3} s");
    let covered = f.coverage.iter().filter(|&&c| c != NO_TRIANGLE).count();
    assert!(covered > 5_000, "{covered} samples covered");
    // Generous: the target is well under a second on an idle core.
    assert!(secs < 3.0, "256x256 with {n} triangles took {secs:.3} s");
}

#[test]
#[ignore = "timing report: cargo test --release --test main -- reference:: --ignored --nocapture"]
fn timing_1920x1080_20k_triangles() {
    // The sphere close enough to fill most of the frame's height, in front of a backdrop.
    for (shading, samples, shadows) in [
        (Shading::Gouraud, 1, false),
        (Shading::Phong, 1, false),
        (Shading::Gouraud, 4, false),
        (Shading::Gouraud, 16, false),
        (Shading::Gouraud, 1, true),
    ] {
        let mut s = lit_sphere_scene(1920, 1080, shading);
        s.meshes[0] = sphere(1.5, DVec3::new(0.0, 0.0, -2.2), 142, 72);
        let mut back = full_screen_quad(1, 1, 0.0);
        for p in &mut back.positions {
            *p = DVec3::new(p.x * 1000.0, p.y * 1000.0, -50.0);
        }
        s.meshes.push(back);
        s.output.samples = samples;
        s.render.shadows = shadows;
        let start = Instant::now();
        let f = render_ok(&s);
        let secs = start.elapsed().as_secs_f64();
        let on_sphere = f.coverage.iter().filter(|&&c| c < 20164).count();
        println!(
            "1920x1080, {} triangles, {shading:?}, {samples} samples, shadows {shadows}: {secs:.3} s ({:.0}% of samples on the sphere)",
            s.triangle_count(),
            100.0 * on_sphere as f64 / f.coverage.len() as f64
        );
    }
}
