//! Tests of `scene::mesh::build`: takes `MeshDesc` literals (and small OBJ files written to
//! a temp dir), checks the exact layouts of docs/scene-format.md (Geometry, Normals), the
//! transforms, `array`, the normal rules, the teapot's orientation and the OBJ reader's
//! forms and errors.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use machband::Error;
use machband::internals::mesh::{self, Mesh, MeshDesc, MeshSource, NormalRule, build, face_normal};
use machband::internals::teapot;

/// Exact f64 equality is meant where the formula is the format's own; otherwise this.
const TOL: f64 = 1e-12;

fn desc(source: MeshSource) -> MeshDesc {
    MeshDesc {
        file_materials: false,
        ..MeshDesc::new(source)
    }
}

fn sphere(radius: f64, segments: u32, rings: u32) -> MeshSource {
    MeshSource::Sphere {
        radius,
        segments,
        rings,
    }
}

fn ok(d: &MeshDesc) -> Mesh {
    match build(d) {
        Ok(m) => m,
        Err(e) => panic!("build failed: {e}\n{d:?}"),
    }
}

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).abs().max_element() <= tol
}

fn assert_unit_normals(m: &Mesh) {
    assert_eq!(m.normals.len(), m.positions.len());
    for (i, n) in m.normals.iter().enumerate() {
        assert!(
            (n.length() - 1.0).abs() <= TOL,
            "normal {i} = {n} has length {}",
            n.length()
        );
    }
}

fn assert_valid_indices(m: &Mesh) {
    for (t, tri) in m.triangles.iter().enumerate() {
        for &i in tri {
            assert!(
                (i as usize) < m.positions.len(),
                "triangle {t} = {tri:?} indexes past {} vertices",
                m.positions.len()
            );
        }
    }
}

/// Twice the triangle's area (zero for degenerate ones).
fn area2(m: &Mesh, t: usize) -> f64 {
    let [a, b, c] = m.triangles[t].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).length()
}

fn centroid(m: &Mesh, t: usize) -> DVec3 {
    m.triangles[t]
        .iter()
        .map(|&i| m.positions[i as usize])
        .sum::<DVec3>()
        / 3.0
}

// ---------------------------------------------------------------- procedural layouts

/// The sphere's vertex formula, transcribed from the format.
fn sphere_vertex(radius: f64, segments: u32, rings: u32, i: u32, j: u32) -> (DVec3, DVec3) {
    let theta = PI * i as f64 / rings as f64;
    let phi = 2.0 * PI * j as f64 / segments as f64;
    let n = DVec3::new(
        theta.sin() * phi.sin(),
        theta.cos(),
        theta.sin() * phi.cos(),
    );
    (radius * n, n)
}

#[test]
fn sphere_64x32_layout_and_triangle_order() {
    let (r, s, q) = (1.5, 64u32, 32u32);
    let m = ok(&desc(sphere(r, s, q)));
    assert_eq!(m.positions.len(), 65 * 33);
    assert_eq!(m.triangles.len(), 3968, "64 * (2 * 32 - 2)");
    for i in 0..=q {
        for j in 0..=s {
            let k = (i * (s + 1) + j) as usize;
            let (p, n) = sphere_vertex(r, s, q, i, j);
            assert_eq!(m.positions[k], p, "vertex ({i}, {j})");
            assert!(
                close(m.normals[k], n, TOL),
                "normal ({i}, {j}): {} vs {n}",
                m.normals[k]
            );
        }
    }
    // Hand-worked: the first ring has only (a, b, c); then both; the last only (a, c, d).
    assert_eq!(m.triangles[0], [0, 65, 66]);
    assert_eq!(m.triangles[63], [63, 128, 129]);
    assert_eq!(m.triangles[64], [65, 130, 131]);
    assert_eq!(m.triangles[65], [65, 131, 66]);
    let last = m.triangles.len() - 1;
    assert_eq!(
        m.triangles[last],
        [31 * 65 + 63, 32 * 65 + 64, 31 * 65 + 64]
    );
    // The whole order, by the format's rule.
    let mut expected = Vec::new();
    for i in 0..q {
        for j in 0..s {
            let a = i * (s + 1) + j;
            let (b, c, d) = (a + s + 1, a + s + 2, a + 1);
            if i != q - 1 {
                expected.push([a, b, c]);
            }
            if i != 0 {
                expected.push([a, c, d]);
            }
        }
    }
    assert_eq!(m.triangles, expected);
    // Poles: sin(pi) is not 0 in f64, the format's formula stands as written.
    assert_eq!(m.positions[0], DVec3::new(0.0, r, 0.0));
    assert!((m.positions[(32 * 65) as usize].y + r).abs() <= TOL);
}

#[test]
fn sphere_normals_unit_outward_and_triangles_ccw_from_outside() {
    let m = ok(&desc(sphere(2.0, 17, 9)));
    assert_unit_normals(&m);
    assert_valid_indices(&m);
    for (i, (p, n)) in m.positions.iter().zip(&m.normals).enumerate() {
        assert!(
            close(*n, *p / 2.0, TOL),
            "vertex {i}: normal {n} vs p/r {}",
            *p / 2.0
        );
    }
    for t in 0..m.triangles.len() {
        assert!(area2(&m, t) > 1e-6, "triangle {t} is degenerate");
        let d = m.face_normal(t).dot(centroid(&m, t).normalize());
        assert!(d > 0.9, "triangle {t} faces inwards: dot {d}");
    }
}

#[test]
fn plane_layout() {
    let (sx, sz, nx, nz) = (2.0, 4.0, 2u32, 3u32);
    let m = ok(&desc(MeshSource::Plane {
        size: [sx, sz],
        subdivisions: [nx, nz],
    }));
    assert_eq!(m.positions.len(), 12);
    assert_eq!(m.triangles.len(), 12);
    for iz in 0..=nz {
        for ix in 0..=nx {
            let k = (iz * (nx + 1) + ix) as usize;
            let p = DVec3::new(
                -sx / 2.0 + sx * ix as f64 / nx as f64,
                0.0,
                -sz / 2.0 + sz * iz as f64 / nz as f64,
            );
            assert_eq!(m.positions[k], p, "vertex ({ix}, {iz})");
            assert_eq!(m.normals[k], DVec3::Y);
        }
    }
    assert_eq!(m.positions[5], DVec3::new(1.0, 0.0, -2.0 + 4.0 / 3.0));
    // Quad (0, 0): a = 0, b = (0, 1) = 3, c = (1, 1) = 4, d = (1, 0) = 1; then quad (1, 0).
    assert_eq!(
        &m.triangles[..4],
        &[[0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2]]
    );
    // Row iz = 1 starts at triangle 4.
    assert_eq!(m.triangles[4], [3, 6, 7]);
    for t in 0..m.triangles.len() {
        assert!(
            close(m.face_normal(t), DVec3::Y, TOL),
            "triangle {t}: {}",
            m.face_normal(t)
        );
    }
}

#[test]
fn torus_layout_normals_and_winding() {
    let (big, small, seg, sides) = (1.0, 0.25, 12u32, 7u32);
    let m = ok(&desc(MeshSource::Torus {
        major: big,
        minor: small,
        segments: seg,
        sides,
    }));
    assert_eq!(m.positions.len(), 13 * 8);
    assert_eq!(m.triangles.len(), 2 * 12 * 7);
    for j in 0..=seg {
        for k in 0..=sides {
            let idx = (j * (sides + 1) + k) as usize;
            let phi = 2.0 * PI * j as f64 / seg as f64;
            let theta = 2.0 * PI * k as f64 / sides as f64;
            let n = DVec3::new(
                theta.cos() * phi.cos(),
                theta.sin(),
                theta.cos() * phi.sin(),
            );
            let p = (big + small * theta.cos()) * DVec3::new(phi.cos(), 0.0, phi.sin())
                + DVec3::new(0.0, small * theta.sin(), 0.0);
            assert!(close(m.positions[idx], p, TOL), "vertex ({j}, {k})");
            assert!(close(m.normals[idx], n, TOL), "normal ({j}, {k})");
            // Analytic normal: away from the tube's centre line.
            let centre = big * DVec3::new(phi.cos(), 0.0, phi.sin());
            assert!(close(m.normals[idx], (p - centre) / small, 1e-12));
        }
    }
    // a = (0, 0) = 0, b = (0, 1) = 1, c = (1, 1) = 9, d = (1, 0) = 8.
    assert_eq!(&m.triangles[..3], &[[0, 1, 9], [0, 9, 8], [1, 2, 10]]);
    assert_eq!(m.triangles[14], [8, 9, 17]);
    for t in 0..m.triangles.len() {
        let c = centroid(&m, t);
        let ring = DVec3::new(c.x, 0.0, c.z).normalize() * big;
        let d = m.face_normal(t).dot((c - ring).normalize());
        assert!(d > 0.8, "triangle {t} faces into the tube: dot {d}");
    }
}

#[test]
fn cube_layout() {
    let m = ok(&desc(MeshSource::Cube { size: 2.0 }));
    assert_eq!(m.positions.len(), 24);
    assert_eq!(m.triangles.len(), 12);
    let faces = [
        (DVec3::X, DVec3::NEG_Z, DVec3::Y),
        (DVec3::NEG_X, DVec3::Z, DVec3::Y),
        (DVec3::Y, DVec3::X, DVec3::NEG_Z),
        (DVec3::NEG_Y, DVec3::X, DVec3::Z),
        (DVec3::Z, DVec3::X, DVec3::Y),
        (DVec3::NEG_Z, DVec3::NEG_X, DVec3::Y),
    ];
    for (f, (n, u, v)) in faces.iter().enumerate() {
        for (k, (su, sv)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .enumerate()
        {
            let i = 4 * f + k;
            assert_eq!(
                m.positions[i],
                *n + *su * *u + *sv * *v,
                "face {f} corner {k}"
            );
            assert_eq!(m.normals[i], *n);
        }
        let b = 4 * f as u32;
        assert_eq!(m.triangles[2 * f], [b, b + 1, b + 2]);
        assert_eq!(m.triangles[2 * f + 1], [b, b + 2, b + 3]);
        for t in [2 * f, 2 * f + 1] {
            assert!(
                close(m.face_normal(t), *n, TOL),
                "face {f} triangle {t} winds wrongly"
            );
        }
    }
    // Hand-worked: +x face corner 0 is (1/2)(+x + z - y) * 2.
    assert_eq!(m.positions[0], DVec3::new(1.0, -1.0, 1.0));
}

// ---------------------------------------------------------------- teapot

fn teapot_mesh(n: u32, rule: NormalRule) -> Mesh {
    let mut d = desc(MeshSource::Teapot { subdivisions: n });
    d.normals = rule;
    ok(&d)
}

#[test]
fn teapot_counts_extent_and_layout() {
    for n in [1u32, 2, 8] {
        let m = teapot_mesh(n, NormalRule::Auto);
        let nn = n as usize;
        assert_eq!(m.positions.len(), 32 * (nn + 1) * (nn + 1), "n = {n}");
        assert_eq!(
            m.triangles.len(),
            64 * nn * nn - 8 * nn,
            "n = {n}: pole triangles skipped"
        );
        assert_unit_normals(&m);
        assert_valid_indices(&m);
        // At n = 1 the spout tip's corners are collinear (4 zero-area triangles).
        let degenerate = (0..m.triangles.len())
            .filter(|&t| area2(&m, t) <= 1e-12)
            .count();
        assert_eq!(
            degenerate,
            if n == 1 { 4 } else { 0 },
            "n = {n}: degenerate triangles"
        );
    }
    let m = teapot_mesh(8, NormalRule::Auto);
    let (lo, hi) = m
        .positions
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    // The data's own coordinates, y up: handle at x = -3, spout tip near x = 3.5,
    // bottom at y = 0, lid knob at 3.15, body radius 2 in z.
    assert!(
        (lo.y - 0.0).abs() <= TOL && (hi.y - 3.15).abs() <= TOL,
        "y {lo} {hi}"
    );
    assert!(
        (lo.x + 3.0).abs() <= 1e-3 && hi.x > 3.4 && hi.x < 3.53,
        "x {lo} {hi}"
    );
    assert!(
        (lo.z + 2.0).abs() <= 1e-3 && (hi.z - 2.0).abs() <= 1e-3,
        "z {lo} {hi}"
    );
    // Patch k owns vertices k*81 .. (k+1)*81 and its triangles come in patch order.
    let per = 81u32;
    let mut last_patch = 0;
    for (t, tri) in m.triangles.iter().enumerate() {
        let k = tri[0] / per;
        assert!(
            tri.iter().all(|&i| i / per == k),
            "triangle {t} spans patches"
        );
        assert!(k >= last_patch, "triangle {t} out of patch order");
        last_patch = k;
    }
    // Vertex (r, c) of patch k is the oriented patch at (r/n, c/n).
    let patches = teapot::patches().expect("embedded teapot");
    assert_eq!(patches.len(), teapot::PATCH_COUNT);
    for (k, patch) in patches.iter().enumerate() {
        for (r, c) in [(0, 0), (3, 5), (8, 8)] {
            let i = k * 81 + r * 9 + c;
            let s = patch.eval(r as f64 / 8.0, c as f64 / 8.0);
            assert_eq!(m.positions[i], s.p, "patch {k} vertex ({r}, {c})");
        }
    }
}

/// Ray parity against all (non-degenerate) triangles: an independent inside test.
fn inside(m: &Mesh, q: DVec3, d: DVec3) -> bool {
    let mut hits = 0;
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-300 {
            continue;
        }
        let s = q - a;
        let u = s.dot(p) / det;
        let qv = s.cross(e1);
        let v = d.dot(qv) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && e2.dot(qv) / det > 0.0 {
            hits += 1;
        }
    }
    hits % 2 == 1
}

#[test]
fn teapot_normals_point_out_and_agree_with_the_winding() {
    // Vertex normals (analytic) agree with each face's winding, and with the averaged ones
    // (from n = 6 on; coarser grids cut across the spout's curled lip).
    for n in [6, 8, 16] {
        let m = teapot_mesh(n, NormalRule::Auto);
        let avg = teapot_mesh(n, NormalRule::Average);
        let mut worst = f64::INFINITY;
        for t in 0..m.triangles.len() {
            let f = m.face_normal(t);
            for &i in &m.triangles[t] {
                let (a, b) = (m.normals[i as usize], avg.normals[i as usize]);
                worst = worst.min(f.dot(a)).min(f.dot(b));
                assert!(
                    f.dot(a) > 0.0,
                    "n = {n}, triangle {t}: face {f} vs analytic {a}"
                );
                assert!(
                    f.dot(b) > 0.0,
                    "n = {n}, triangle {t}: face {f} vs averaged {b}"
                );
            }
        }
        eprintln!("n = {n}: worst face/vertex normal dot {worst}");
    }
    let m = teapot_mesh(8, NormalRule::Auto);
    // Body (patches 4..12): away from the axis; bottom (28..32): down; the poles. Patch k's vertices are k*81 .. (k+1)*81.
    for k in 4..12 {
        for i in k * 81..(k + 1) * 81 {
            let (p, n) = (m.positions[i], m.normals[i]);
            let radial = DVec3::new(p.x, 0.0, p.z).normalize();
            assert!(n.dot(radial) > 0.2, "body patch {k} vertex {i}: {n} at {p}");
        }
    }
    for k in 28..32 {
        for i in k * 81..(k + 1) * 81 {
            // Down, tilting outwards where the bottom curves up into the body.
            let (p, n) = (m.positions[i], m.normals[i]);
            let d = n.dot((p - DVec3::new(0.0, 1.0, 0.0)).normalize());
            assert!(
                n.y <= 1e-12 && d > 0.5,
                "bottom patch {k} vertex {i}: {n} at {p}"
            );
        }
    }
    // Poles: the degenerate normal took the neighbouring row's (near-vertical, not (0,0,1)).
    let top = m
        .positions
        .iter()
        .position(|p| (p.y - 3.15).abs() < 1e-12)
        .expect("lid pole");
    assert!(m.normals[top].y > 0.9, "lid pole normal {}", m.normals[top]);
    let bottom = (28 * 81..32 * 81)
        .find(|&i| m.positions[i].length() < 1e-12)
        .expect("bottom pole");
    assert!(
        m.normals[bottom].y < -0.9,
        "bottom pole normal {}",
        m.normals[bottom]
    );

    // Every patch, independently of the code's own check: a point just off the middle of
    // each triangle along its face normal is outside (ray parity, majority of 3 rays).
    let dirs = [
        DVec3::new(0.267, 0.534, 0.802).normalize(),
        DVec3::new(-0.71, 0.31, -0.63).normalize(),
        DVec3::new(0.13, -0.91, 0.39).normalize(),
    ];
    let coarse = teapot_mesh(4, NormalRule::Auto);
    let per = 25;
    for k in 0..32 {
        let mut votes = 0i32;
        for t in 0..coarse.triangles.len() {
            if coarse.triangles[t][0] as usize / per != k {
                continue;
            }
            let q = centroid(&coarse, t);
            let n = coarse.face_normal(t);
            for d in dirs {
                votes += if inside(&coarse, q + 1e-4 * n, d) {
                    -1
                } else {
                    1
                };
                votes += if inside(&coarse, q - 1e-4 * n, d) {
                    1
                } else {
                    -1
                };
            }
        }
        assert!(
            votes > 0,
            "patch {k}: its face normals point into the teapot ({votes} votes)"
        );
    }
}

#[test]
fn teapot_is_consistently_oriented_across_patches() {
    // Weld by position: every edge that two triangles share is traversed once each way
    // (a consistently oriented surface); edges used more often are not allowed.
    let m = teapot_mesh(6, NormalRule::Auto);
    let key = |p: DVec3| {
        let q = (p * 1e9).round();
        (q.x as i64, q.y as i64, q.z as i64)
    };
    let mut directed = std::collections::HashMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for e in 0..3 {
            let a = key(m.positions[tri[e] as usize]);
            let b = key(m.positions[tri[(e + 1) % 3] as usize]);
            let prev = directed.insert((a, b), t);
            assert!(
                prev.is_none(),
                "edge {a:?}->{b:?} used twice in one direction ({prev:?}, {t})"
            );
        }
    }
    let shared = directed
        .keys()
        .filter(|(a, b)| directed.contains_key(&(*b, *a)))
        .count();
    let open = directed.len() - shared;
    // Open edges: the spout's mouth, the handle's and spout's ends on the body, the lid's
    // and the rim's free edges; most of the surface is closed.
    assert!(
        shared > 9 * open,
        "{shared} shared vs {open} open directed edges"
    );
    // Signed volume of the body, rim and bottom (patches 0..12 and 28..32), closed by the
    // lid opening's disc: positive for an outward orientation.
    let mut vol = 0.0;
    for tri in &m.triangles {
        let k = tri[0] / 49;
        if !(12..28).contains(&k) {
            let [a, b, c] = tri.map(|i| m.positions[i as usize]);
            vol += a.dot(b.cross(c)) / 6.0;
        }
    }
    // The open top (the rim's inner edge, radius 1.4 at height 2.4) closed by a disc: the
    // cone from the origin over it adds h * area / 3.
    vol += 2.4 * PI * 1.4 * 1.4 / 3.0;
    eprintln!("signed volume of body + rim + bottom: {vol}");
    assert!(vol > 15.0, "signed volume of the body {vol}");
}

// ---------------------------------------------------------------- transforms

#[test]
fn non_uniform_scale_normals_use_the_inverse_transpose() {
    // A sphere scaled 1e4 : 1 : 3, rotated: the exact ellipsoid normal is
    // R * normalize(q.x / a^2, q.y / b^2, q.z / c^2) for q = S n.
    let s = DVec3::new(1e4, 1.0, 3.0);
    let mut d = desc(sphere(1.0, 24, 12));
    d.scale = s;
    d.rotate_deg = DVec3::new(10.0, 20.0, 30.0);
    d.translate = DVec3::new(5.0, -6.0, 7.0);
    let m = ok(&d);
    let r = DMat3::from_rotation_z(30f64.to_radians())
        * DMat3::from_rotation_y(20f64.to_radians())
        * DMat3::from_rotation_x(10f64.to_radians());
    let base = ok(&desc(sphere(1.0, 24, 12)));
    let mut worst = 0.0f64;
    for i in 0..m.positions.len() {
        let q = s * base.positions[i];
        assert!(
            close(m.positions[i], r * q + d.translate, 1e-9 * 1e4),
            "vertex {i}: {} vs {}",
            m.positions[i],
            r * q + d.translate
        );
        let expected = r * (q / (s * s)).normalize();
        let err = (m.normals[i] - expected).length();
        worst = worst.max(err);
        assert!(
            err <= 1e-12,
            "vertex {i}: normal {} vs {expected} (err {err})",
            m.normals[i]
        );
    }
    assert_unit_normals(&m);
    // And not by M itself: that would lean the normals towards x.
    let wrong = r * (s * base.normals[30]).normalize();
    assert!(
        (m.normals[30] - wrong).length() > 0.1,
        "normal 30 looks transformed by M"
    );
    eprintln!("worst normal error {worst:e}");
}

#[test]
fn rotation_order_is_x_then_y_then_z_then_translate() {
    let dir = tempdir("rotation");
    let obj = write(&dir, "tri.obj", "v 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n");
    let mut d = desc(MeshSource::Obj(obj));
    d.rotate_deg = DVec3::new(90.0, 90.0, 0.0);
    d.translate = DVec3::new(10.0, 0.0, 0.0);
    let m = ok(&d);
    // Rx(90) x = x, then Ry(90) x = -z. (Ry first would give Rx(90)(-z) = +y.)
    assert!(
        close(m.positions[0], DVec3::new(10.0, 0.0, -1.0), 1e-15),
        "{}",
        m.positions[0]
    );
    // y: Rx(90) y = z, Ry(90) z = x.
    assert!(
        close(m.positions[1], DVec3::new(11.0, 0.0, 0.0), 1e-15),
        "{}",
        m.positions[1]
    );
    // z: Rx(90) z = -y, Ry(90) -y = -y.
    assert!(
        close(m.positions[2], DVec3::new(10.0, -1.0, 0.0), 1e-15),
        "{}",
        m.positions[2]
    );
    d.rotate_deg = DVec3::new(0.0, 0.0, 90.0);
    let m = ok(&d);
    assert!(
        close(m.positions[0], DVec3::new(10.0, 1.0, 0.0), 1e-15),
        "Rz: {}",
        m.positions[0]
    );
}

#[test]
fn negative_scale_reverses_the_winding_and_keeps_normals_outward() {
    let base = ok(&desc(sphere(1.0, 16, 8)));
    for s in [
        DVec3::new(-1.0, 1.0, 1.0),
        DVec3::new(2.0, -3.0, 1.0),
        DVec3::new(-1.0, -1.0, -2.0),
    ] {
        let mut d = desc(sphere(1.0, 16, 8));
        d.scale = s;
        let m = ok(&d);
        let mirrored = s.x * s.y * s.z < 0.0;
        for (t, tri) in m.triangles.iter().enumerate() {
            let [a, b, c] = base.triangles[t];
            let expected = if mirrored { [a, c, b] } else { [a, b, c] };
            assert_eq!(*tri, expected, "scale {s}: triangle {t}");
            let d = m.face_normal(t).dot(centroid(&m, t).normalize());
            assert!(d > 0.3, "scale {s}: triangle {t} faces inwards ({d})");
        }
        for (i, (p, n)) in m.positions.iter().zip(&m.normals).enumerate() {
            let exact = (*p / (s * s)).normalize();
            assert!(
                close(*n, exact, 1e-12),
                "scale {s}: normal {i} {n} vs {exact}"
            );
        }
    }
}

#[test]
fn array_copies_x_fastest_with_offset_indices() {
    let mut d = desc(MeshSource::Cube { size: 1.0 });
    d.array_count = [2, 3, 2];
    d.array_spacing = DVec3::new(10.0, 20.0, 30.0);
    d.translate = DVec3::new(1.0, 2.0, 3.0);
    d.material = 4;
    d.back_material = 7;
    let m = ok(&d);
    let one = ok(&desc(MeshSource::Cube { size: 1.0 }));
    assert_eq!(m.positions.len(), 12 * 24);
    assert_eq!(m.triangles.len(), 12 * 12);
    assert_eq!((m.material, m.back_material), (4, 7));
    let mut copy = 0;
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..2 {
                let off = DVec3::new(
                    1.0 + 10.0 * i as f64,
                    2.0 + 20.0 * j as f64,
                    3.0 + 30.0 * k as f64,
                );
                for v in 0..24 {
                    let w = copy * 24 + v;
                    assert_eq!(
                        m.positions[w],
                        one.positions[v] + off,
                        "copy ({i},{j},{k}) vertex {v}"
                    );
                    assert_eq!(m.normals[w], one.normals[v]);
                }
                for t in 0..12 {
                    let expected = one.triangles[t].map(|x| x + 24 * copy as u32);
                    assert_eq!(
                        m.triangles[copy * 12 + t],
                        expected,
                        "copy {copy} triangle {t}"
                    );
                }
                copy += 1;
            }
        }
    }
}

#[test]
fn face_rule_unindexes_with_world_space_face_normals() {
    let mut d = desc(sphere(1.0, 8, 4));
    d.normals = NormalRule::Face;
    d.scale = DVec3::new(3.0, 1.0, -0.5);
    d.array_count = [2, 1, 1];
    d.array_spacing = DVec3::new(100.0, 0.0, 0.0);
    let m = ok(&d);
    let t_count = 8 * (2 * 4 - 2);
    assert_eq!(m.triangles.len(), 2 * t_count);
    assert_eq!(m.positions.len(), 3 * m.triangles.len());
    for (t, tri) in m.triangles.iter().enumerate() {
        let b = 3 * t as u32;
        assert_eq!(*tri, [b, b + 1, b + 2]);
        let f = face_normal(
            m.positions[tri[0] as usize],
            m.positions[tri[1] as usize],
            m.positions[tri[2] as usize],
        );
        for &i in tri {
            assert_eq!(m.normals[i as usize], f, "triangle {t}");
        }
        // Outward from its copy's centre despite the mirror.
        let centre = DVec3::new(if t < t_count { 0.0 } else { 100.0 }, 0.0, 0.0);
        assert!(
            f.dot(centroid(&m, t) - centre) > 0.0,
            "triangle {t} faces inwards"
        );
    }
}

#[test]
fn average_rule_per_vertex_index() {
    let dir = tempdir("average");
    // Vertex 1..3 a corner of three right angles (a tetrahedron corner at the origin),
    // vertex 5 used by two opposite triangles, vertex 8 by no triangle, a degenerate
    // triangle that must not count.
    let text = "\
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
v 5 5 5
v 6 5 5
v 5 6 5
v 9 9 9
f 1 3 2
f 1 2 4
f 1 4 3
f 5 6 7
f 5 7 6
f 1 2 2
";
    let obj = write(&dir, "avg.obj", text);
    let m = ok(&desc(MeshSource::Obj(obj)));
    assert_eq!(m.positions.len(), 8);
    assert_eq!(m.triangles.len(), 6);
    assert_unit_normals(&m);
    let expected = -DVec3::ONE.normalize();
    assert!(
        close(m.normals[0], expected, TOL),
        "corner: {}",
        m.normals[0]
    );
    // Vertex 2 (1 0 0) in faces 1 (-z) and 2 (-y).
    assert!(
        close(m.normals[1], DVec3::new(0.0, -1.0, -1.0).normalize(), TOL),
        "{}",
        m.normals[1]
    );
    // Opposite triangles sum to zero: the first one's normal (+z).
    for i in 4..7 {
        assert!(
            close(m.normals[i], DVec3::Z, TOL),
            "vertex {i}: {}",
            m.normals[i]
        );
    }
    assert_eq!(m.normals[7], DVec3::Z, "unused vertex");

    // Procedural + "average": per index, the sphere's seam is not welded.
    let mut d = desc(sphere(1.0, 8, 4));
    d.normals = NormalRule::Average;
    let m = ok(&d);
    let (seam0, seam8) = (9, 9 + 8); // vertices (1, 0) and (1, 8)
    assert_eq!(m.positions[seam0].y, m.positions[seam8].y);
    assert!(
        (m.normals[seam0] - m.normals[seam8]).length() > 0.1,
        "seam vertices welded: {} {}",
        m.normals[seam0],
        m.normals[seam8]
    );
    assert_unit_normals(&m);
}

#[test]
fn absurd_sizes_are_invalid_not_a_crash() {
    let cases = [
        desc(sphere(1.0, u32::MAX, u32::MAX)),
        desc(MeshSource::Teapot {
            subdivisions: 20_000,
        }),
        {
            let mut d = desc(MeshSource::Cube { size: 1.0 });
            d.array_count = [1 << 16, 1 << 16, 2];
            d
        },
        {
            let mut d = desc(MeshSource::Plane {
                size: [1.0, 1.0],
                subdivisions: [40_000, 40_000],
            });
            d.normals = NormalRule::Face;
            d
        },
    ];
    for d in &cases {
        match build(d) {
            Err(Error::Invalid(msg)) => assert!(msg.contains("u32"), "{msg}"),
            other => panic!(
                "{d:?}: expected Error::Invalid, got {:?}",
                other.map(|m| m.triangles.len())
            ),
        }
    }
    assert_eq!(mesh::MAX_ELEMENTS, u32::MAX as u64 - 1);
}

#[test]
fn bad_descs_are_invalid() {
    let mut bad = vec![
        desc(sphere(0.0, 8, 4)),
        desc(sphere(1.0, 2, 4)),
        desc(sphere(1.0, 8, 1)),
        desc(sphere(f64::NAN, 8, 4)),
        desc(MeshSource::Plane {
            size: [1.0, 1.0],
            subdivisions: [0, 1],
        }),
        desc(MeshSource::Torus {
            major: 1.0,
            minor: 0.2,
            segments: 3,
            sides: 2,
        }),
        desc(MeshSource::Cube { size: -1.0 }),
        desc(MeshSource::Teapot { subdivisions: 0 }),
    ];
    let mut d = desc(MeshSource::Cube { size: 1.0 });
    d.scale = DVec3::new(1.0, 0.0, 1.0);
    bad.push(d.clone());
    d.scale = DVec3::ONE;
    d.array_count = [1, 0, 1];
    bad.push(d.clone());
    d.array_count = [1, 1, 1];
    d.translate = DVec3::new(f64::INFINITY, 0.0, 0.0);
    bad.push(d.clone());
    // Finite inputs whose sum overflows: the second copy sits at 2e308.
    d.translate = DVec3::new(1e308, 0.0, 0.0);
    d.array_spacing = DVec3::new(1e308, 0.0, 0.0);
    d.array_count = [2, 1, 1];
    bad.push(d.clone());
    for d in &bad {
        match build(d) {
            Err(Error::Invalid(msg)) => assert!(msg.starts_with("mesh"), "{msg}"),
            other => panic!(
                "{d:?}: expected Error::Invalid, got {:?}",
                other.map(|m| m.triangles.len())
            ),
        }
    }
}

// ---------------------------------------------------------------- OBJ

fn tempdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("machband-mesh-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write temp OBJ");
    p
}

fn obj(dir: &Path, name: &str, text: &str) -> machband::Result<Mesh> {
    let mut d = desc(MeshSource::Obj(write(dir, name, text)));
    d.normals = NormalRule::Auto;
    build(&d)
}

#[test]
fn obj_face_forms_negative_indices_and_fans() {
    let dir = tempdir("forms");
    let text = "\
# a comment
mtllib nothing.mtl
o thing
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0 1.0
v 0.5 1.5 0 0.1 0.2 0.3
vt 0 0
vt 1 0
vn 0 0 1
g part
usemtl red
s 1
f 1 2 3
f 1/1 3/2 4/1
f 1//1 2//1 3//1
f 1/2/1 2/1/1 3/2/1   # trailing comment
f -5 -4 -3
f 1 2 3 5 4
l 1 2 3
p 1
";
    let m = obj(&dir, "forms.obj", text).expect("valid OBJ");
    // Not every corner has a normal: average, vertices = the v entries.
    assert_eq!(m.positions.len(), 5);
    assert_eq!(
        m.positions[4],
        DVec3::new(0.5, 1.5, 0.0),
        "w / colour values ignored"
    );
    assert_eq!(m.positions[3], DVec3::new(0.0, 1.0, 0.0));
    let expected = vec![
        [0, 1, 2],
        [0, 2, 3],
        [0, 1, 2],
        [0, 1, 2],
        [0, 1, 2], // -5 -4 -3 with 5 vertices defined
        [0, 1, 2], // the fan (c0, ci, ci+1) of 1 2 3 5 4
        [0, 2, 4],
        [0, 4, 3],
    ];
    assert_eq!(m.triangles, expected, "`l` and `p` are ignored");
    assert_unit_normals(&m);
    for n in &m.normals {
        assert!(close(*n, DVec3::Z, TOL), "{n}");
    }
    // Negative indices are relative to the vertices defined before the face's line.
    let m = obj(
        &dir,
        "rel.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nv 6 5 5\nv 5 6 5\nf -3 -2 -1\nf 1 -1 -6\n",
    )
    .expect("valid OBJ");
    assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5], [0, 5, 0]]);
    // Positive indices may point forward.
    let m =
        obj(&dir, "fwd.obj", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").expect("forward reference");
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    // CRLF line ends.
    let m = obj(
        &dir,
        "crlf.obj",
        "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n",
    )
    .expect("CRLF");
    assert_eq!(m.triangles.len(), 1);
}

#[test]
fn obj_corner_normals_are_used_split_by_pair_and_normalised() {
    let dir = tempdir("normals");
    // Vertex 1 is used with two different normals: it becomes two vertices.
    let text = "\
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
vn 0 0 -2
vn 0 -3 0
vn 1 1 1
f 1//1 3//1 2//1
f 1//2 2//2 4//2
f 2//3 3//3 4//3
";
    let m = obj(&dir, "n.obj", text).expect("valid OBJ");
    // Pairs in order of first use: (1,1) (3,1) (2,1) (1,2) (2,2) (4,2) (2,3) (3,3) (4,3).
    assert_eq!(m.positions.len(), 9);
    assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5], [6, 7, 8]]);
    assert_eq!(m.positions[3], DVec3::ZERO);
    assert_eq!(m.normals[0], DVec3::NEG_Z);
    assert_eq!(m.normals[3], DVec3::NEG_Y);
    assert!(close(m.normals[8], DVec3::ONE.normalize(), TOL));
    // Shared pairs are one vertex.
    let m = obj(
        &dir,
        "shared.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 4//1 3//1\n",
    )
    .expect("valid OBJ");
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    // "average" ignores the file's normals and keeps the v entries.
    let mut d = desc(MeshSource::Obj(dir.join("n.obj")));
    d.normals = NormalRule::Average;
    let m = ok(&d);
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3]]);
    // A zero-length normal that "auto" would use gets the averaged normal of the faces
    // using its vertex (here the one face's normal); tests/defects.rs checks its warning.
    let m = obj(
        &dir,
        "zero.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 0\nf 1//1 2//2 3//1\n",
    )
    .expect("a zero normal is repaired");
    assert_eq!(m.normals, vec![DVec3::Z; 3]);
    // ... but not under "average", nor when some corner lacks a normal.
    let mut d = desc(MeshSource::Obj(dir.join("zero.obj")));
    d.normals = NormalRule::Average;
    ok(&d);
    obj(
        &dir,
        "zero2.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3\n",
    )
    .expect("mixed");
}

fn assert_mesh_error(e: Error, file: &str, line: usize, needle: &str) {
    let text = e.to_string();
    match &e {
        Error::Mesh {
            file: f,
            line: l,
            message,
        } => {
            assert!(f.ends_with(file), "{text}: wrong file");
            assert_eq!(*l, line, "{text}: wrong line");
            assert!(message.contains(needle), "{text}: expected '{needle}'");
        }
        other => panic!("expected Error::Mesh, got {other:?}"),
    }
    assert!(text.contains(&format!("{file}:{line}:")), "display: {text}");
}

#[test]
fn obj_errors_name_file_and_line() {
    let dir = tempdir("errors");
    let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases: &[(&str, &str, usize, &str)] = &[
        ("past.obj", "f 1 2 4\n", 4, "vertex index 4 is out of range"),
        ("past_late.obj", "f 1 2 3\n\nf 1 2 9\n", 6, "vertex index 9"),
        ("neg.obj", "f -1 -2 -4\n", 4, "relative vertex index -4"),
        ("zero.obj", "f 0 1 2\n", 4, "index 0"),
        (
            "vn.obj",
            "vn 0 0 1\nf 1//1 2//2 3//1\n",
            5,
            "normal index 2",
        ),
        (
            "vnneg.obj",
            "f 1//-1 2//1 3//1\n",
            4,
            "relative normal index -1",
        ),
        ("nan.obj", "v nan 0 0\n", 4, "not finite"),
        ("inf.obj", "v 0 1e999 0\n", 4, "not finite"),
        ("vninf.obj", "vn 0 0 inf\n", 4, "not finite"),
        ("text.obj", "v 0 zero 0\n", 4, "not a number"),
        ("short.obj", "v 0 0\n", 4, "expected x y z"),
        ("two.obj", "f 1 2\n", 4, "at least 3 corners"),
        ("form.obj", "f 1/1/1/1 2 3\n", 4, "expected v, v/vt"),
        ("int.obj", "f 1.5 2 3\n", 4, "not an integer"),
        ("slash.obj", "f 1// 2 3\n", 4, "normal index ''"),
    ];
    for (name, tail, line, needle) in cases {
        let e = obj(&dir, name, &format!("{head}{tail}")).expect_err(name);
        assert_mesh_error(e, name, *line, needle);
    }
    // Invalid UTF-8 in an ignored statement is fine; in a v line it is an error.
    let p = dir.join("latin1.obj");
    std::fs::write(
        &p,
        b"# caf\xe9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 \xe9 0\nf 1 2 3\n",
    )
    .expect("write");
    let e = build(&desc(MeshSource::Obj(p))).expect_err("latin1");
    assert_mesh_error(e, "latin1.obj", 5, "UTF-8");
    // Missing file / a directory: Error::Io naming the path.
    for p in [dir.join("missing.obj"), dir.clone()] {
        match build(&desc(MeshSource::Obj(p.clone()))) {
            Err(Error::Io { file, .. }) => assert_eq!(file, p),
            other => panic!(
                "{}: expected Error::Io, got {:?}",
                p.display(),
                other.map(|m| m.triangles.len())
            ),
        }
    }
}

#[test]
fn obj_without_faces_is_an_empty_mesh() {
    let dir = tempdir("empty");
    let m = obj(&dir, "empty.obj", "").expect("empty");
    assert!(m.positions.is_empty() && m.triangles.is_empty());
    let m = obj(&dir, "points.obj", "v 0 0 0\nv 1 1 1\n").expect("no faces");
    assert_eq!(m.triangles.len(), 0);
    assert_eq!(m.positions.len(), 2);
    assert_eq!(
        m.normals,
        vec![DVec3::Z; 2],
        "vertices of no triangle get (0, 0, 1)"
    );
}

fn bunny_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/bunny.obj")
}

#[test]
fn bunny_loads_and_matches_tobj() {
    let m = ok(&desc(MeshSource::Obj(bunny_path())));
    assert_eq!(m.triangles.len(), 3674);
    assert_eq!(m.positions.len(), 1839);
    assert_unit_normals(&m);
    assert_valid_indices(&m);
    assert_eq!(m.positions[0], DVec3::new(1.301895, 0.122622, 2.550061));
    // tobj reads the same file into the same triangle corners, in the same order.
    let (models, _) = tobj::load_obj(
        bunny_path(),
        &tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        },
    )
    .expect("tobj reads the bunny");
    assert_eq!(models.len(), 1);
    let tm = &models[0].mesh;
    assert_eq!(tm.indices.len(), 3 * 3674);
    for (t, tri) in m.triangles.iter().enumerate() {
        for (k, &i) in tri.iter().enumerate() {
            let j = tm.indices[3 * t + k] as usize;
            let theirs = DVec3::new(
                tm.positions[3 * j] as f64,
                tm.positions[3 * j + 1] as f64,
                tm.positions[3 * j + 2] as f64,
            );
            assert!(
                close(m.positions[i as usize], theirs, 1e-6),
                "triangle {t} corner {k}"
            );
        }
    }
    // Averaged normals agree with the faces (the file winds counter-clockwise).
    let mut disagree = 0;
    for t in 0..m.triangles.len() {
        let f = m.face_normal(t);
        if m.triangles[t]
            .iter()
            .any(|&i| f.dot(m.normals[i as usize]) <= 0.0)
        {
            disagree += 1;
        }
    }
    assert!(
        disagree * 100 < m.triangles.len(),
        "{disagree} triangles disagree with their vertex normals"
    );
}
