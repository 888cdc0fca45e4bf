//! The eye plane, near/far ratios.

use super::*;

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
                .render_frame(&scene)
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
            .render_frame(&scene)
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
                        .render_frame(&scene)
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
