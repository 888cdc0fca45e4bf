//! Degenerate and tiny triangles, a huge triangle beside a tiny one, the eye inside a mesh.

use super::*;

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
        let counts = coverage_counts(&mut r, &scene).expect("counts");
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
        let enclosed = coverage_counts(&mut r, &scene)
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
                    let counts = coverage_counts(&mut r, &scene).expect("counts");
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
