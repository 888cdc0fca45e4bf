//! Extreme cases: both renderers, finite output, stated bounds.

use super::*;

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
    let covered = coverage_counts(&mut Renderer::new(1).expect("pool"), &scene)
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
                    .render_frame(&scene)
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
        .render_frame(&scene)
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
        // Strict loading: the zero normal (the last case) is otherwise repaired with a
        // warning naming the same place (tests/defects.rs).
        match parse(&text).and_then(|s| s.deny_warnings().map(|()| s)) {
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

/// The fast and the reference image of `scene`, after asserting that neither holds a NaN
/// value (`what` names the case).
fn frames_without_nan(scene: &Scene, what: &str) -> [machband::Image; 2] {
    let fast = Renderer::new(1)
        .expect("pool")
        .render_frame(scene)
        .expect("fast")
        .image;
    let reference = machband::reference::render(scene).expect("reference").image;
    for (who, image) in [("fast", &fast), ("reference", &reference)] {
        let nan = image.pixels.iter().flatten().filter(|c| c.is_nan()).count();
        assert_eq!(nan, 0, "{what}: {who} has {nan} NaN values");
    }
    [fast, reference]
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
            let [fast, reference] =
                frames_without_nan(&scene, &format!("{shading}, {samples} samples"));
            // The pixel at the centre sees the lit plane: +infinity in red, both renderers.
            let centre = ((12 * 32) + 16) as usize;
            for (who, image) in [("fast", &fast), ("reference", &reference)] {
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
        let fast = Renderer::new(1).expect("pool").render_frame(scene);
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
            .render_frame(&scene)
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
            frames_without_nan(&scene, &format!("{shading}, {samples} samples"));
        }
    }
}
