//! glTF files rendered directly (`Scene::from_gltf`, `machband render model.glb`): the
//! pygltflib files of `tests/data/gltf/` (`make.py`) with their cameras (perspective
//! without zfar under a parent node, orthographic by a quaternion) and
//! `KHR_lights_punctual` lights (point, spot, directional), and one without either (the
//! framing camera and the default rig), each against the same scene written in TOML
//! (`NAME-scene.toml`, the mapping of docs/scene-format.md computed by make.py); the CLI
//! on a `.glb` with its options; bad camera and light values as errors naming the file
//! and the JSON path.

use crate::common;

use std::path::{Path, PathBuf};

use glam::DVec4;
use machband::Scene;
use machband::scene::Projection;

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf")
}

/// `scene` rendered by the fast renderer at a tenth of its size (RGBA8).
fn render_small(mut scene: Scene) -> (Vec<u8>, u32, u32) {
    scene.output.width /= 10;
    scene.output.height /= 10;
    let image = machband::Renderer::new(2)
        .expect("pool")
        .render_frame(&scene)
        .expect("render")
        .image;
    let (w, h) = (scene.output.width, scene.output.height);
    (image.to_rgba8(scene.output.encoding), w, h)
}

/// The three direct files: the camera, the lights and their output size equal those
/// of the TOML twin exactly, and the pictures are byte-identical.
#[test]
fn glb_and_gltf_files_render_as_their_toml_scenes() {
    for file in ["camera_lights.glb", "ortho.glb", "mirrored.gltf"] {
        let stem = file.split('.').next().unwrap_or(file);
        let got = Scene::from_gltf(&data().join(file)).expect(file);
        let want = Scene::load(&data().join(format!("{stem}-scene.toml"))).expect(stem);
        assert_eq!(got.camera, want.camera, "{file}: camera");
        assert_eq!(
            format!("{:?}", got.lights),
            format!("{:?}", want.lights),
            "{file}: lights"
        );
        assert_eq!(
            (got.output.width, got.output.height, got.output.encoding),
            (want.output.width, want.output.height, want.output.encoding),
            "{file}: output"
        );
        let (a, w, h) = render_small(want);
        let (b, ..) = render_small(got);
        let lit = a.chunks_exact(4).filter(|p| p[..3] != [0, 0, 0]).count();
        assert!(
            lit > 500,
            "{file}: only {lit} lit pixels: the test sees nothing"
        );
        let d = common::assert_images_close(file, &a, &b, w, h, 0, 0.0);
        assert_eq!(d.count, 0, "{file}: {d:?}");
    }
}

#[test]
fn the_first_camera_in_node_order_wins_and_range_is_reported() {
    let s = Scene::from_gltf(&data().join("camera_lights.glb")).expect("scene");
    // cameras[1] (perspective) is placed by nodes[3], before cameras[0] by nodes[7].
    assert!(matches!(
        s.camera.projection,
        Projection::Perspective { .. }
    ));
    assert_eq!(s.lights.len(), 3);
    let w = &s.warnings;
    assert_eq!(w.len(), 2, "warnings: {w:#?}");
    assert!(
        w[0].contains("2 cameras placed") && w[0].contains("nodes[3]"),
        "{w:?}"
    );
    assert!(w[1].contains("range of 1 lights approximated"), "{w:?}");
    // The point light's range 20 as the linear term 0.15 * 20; the others without one.
    let linear: Vec<f64> = s.lights.iter().map(|l| l.attenuation.y).collect();
    assert_eq!(linear, [0.15 * 20.0, 0.0, 0.0]);
}

/// Without a camera the view frames the bounds: every vertex projects inside the
/// window and between the near and far planes, and the picture shows the model lit,
/// its pixels' bounding box clear of the frame's edges.
#[test]
fn the_framing_camera_sees_every_vertex() {
    for file in ["mirrored.gltf", "cube_trs.glb", "skipped.glb"] {
        let s = Scene::from_gltf(&data().join(file)).expect(file);
        assert_eq!(s.lights.len(), 2, "{file}: the rig");
        let (image, w, h) = render_small(s.clone());
        let (mut x0, mut y0, mut x1, mut y1, mut lit) = (w, h, 0, 0, 0);
        for (i, p) in image.chunks_exact(4).enumerate() {
            if p[..3] != [0, 0, 0] {
                let (x, y) = (i as u32 % w, i as u32 / w);
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                lit += 1;
            }
        }
        assert!(
            lit > (w * h) as usize / 20,
            "{file}: {lit} of {w}x{h} pixels lit"
        );
        assert!(
            x0 > 0 && y0 > 0 && x1 < w - 1 && y1 < h - 1,
            "{file}: the model's pixels span ({x0}, {y0})-({x1}, {y1}) of {w}x{h}"
        );
        let vp = s.camera.view_projection(s.output.width, s.output.height);
        for p in s.meshes.iter().flat_map(|m| &m.positions) {
            let c = vp * DVec4::new(p.x, p.y, p.z, 1.0);
            let ndc = c.truncate() / c.w;
            assert!(
                c.w > 0.0 && ndc.abs().max_element() < 1.0,
                "{file}: vertex {p} at NDC {ndc} (w {})",
                c.w
            );
        }
    }
}

#[test]
fn the_command_line_renders_a_glb_with_its_options() {
    let dir = common::scratch("cli");
    let file = data().join("camera_lights.glb");
    let twin = data().join("camera_lights-scene.toml");
    let size = ["--width", "81", "--height", "54", "--samples", "4"];
    let run = |scene: &Path, out: &str, extra: &[&str]| {
        let mut args = vec!["render", scene.to_str().expect("path"), "-o", out];
        args.extend_from_slice(&size);
        args.extend_from_slice(extra);
        common::ok(&dir, &args)
    };
    let printed = run(&file, "glb.png", &[]);
    assert!(printed.contains("81x54"), "{printed}");
    run(&twin, "toml.png", &[]);
    let read = |name: &str| std::fs::read(dir.join(name)).expect(name);
    assert!(
        read("glb.png") == read("toml.png"),
        "the glb and its TOML twin differ"
    );
    // A tile of it, and the warnings on stderr (one line each).
    run(&file, "tile.png", &["--tile", "1/3", "--shading", "flat"]);
    let out = common::machband(
        &dir,
        &["render", file.to_str().expect("path"), "-o", "w.png"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.lines().filter(|l| l.starts_with("warning: ")).count(),
        2,
        "{err}"
    );
    // A missing file: an I/O error (exit 1: a retry may help), naming it.
    let missing = dir.join("missing.glb");
    let out = common::machband(&dir, &["render", missing.to_str().expect("path")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1) && err.contains("missing.glb"),
        "{err}"
    );
}

// Bad values: one triangle with a camera and a light, one value changed at a time.

/// The glTF JSON (a .gltf beside t.bin) of one triangle, a camera node and a light node.
fn json(camera: &str, light: &str, camera_node: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_lights_punctual"],
"extensions":{{"KHR_lights_punctual":{{"lights":[{light}]}}}},
"scene":0,"scenes":[{{"nodes":[0,1,2]}}],
"nodes":[{{"mesh":0}},{camera_node},{{"translation":[1,1,1],"extensions":{{"KHR_lights_punctual":{{"light":0}}}}}}],
"cameras":[{camera}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"buffers":[{{"uri":"t.bin","byteLength":36}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}]}}"#
    )
}

const CAMERA: &str = r#"{"type":"perspective","perspective":{"yfov":0.8,"znear":0.1}}"#;
const SPOT: &str = r#"{"type":"spot","spot":{"innerConeAngle":0.1,"outerConeAngle":0.5}}"#;
const CAMERA_NODE: &str = r#"{"camera":0,"translation":[0,0,5]}"#;

/// Loads the file of `json(camera, light, node)` written to a fresh folder.
fn load(name: &str, camera: &str, light: &str, node: &str) -> (machband::Result<Scene>, PathBuf) {
    load_json(name, &json(camera, light, node))
}

/// Loads `text` as t.gltf beside the triangle's t.bin in a fresh folder.
fn load_json(name: &str, text: &str) -> (machband::Result<Scene>, PathBuf) {
    let dir = common::scratch(name);
    let bin: Vec<u8> = [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    std::fs::write(dir.join("t.bin"), bin).expect("write bin");
    let file = dir.join("t.gltf");
    std::fs::write(&file, text).expect("write gltf");
    (Scene::from_gltf(&file), file)
}

/// The error line names the file and contains every one of `parts`.
fn assert_error(name: &str, camera: &str, light: &str, node: &str, parts: &[&str]) {
    let (r, file) = load(name, camera, light, node);
    let line = match r {
        Ok(_) => panic!("{name}: loaded; expected an error with {parts:?}"),
        Err(e) => e.to_string(),
    };
    assert!(
        line.contains(&file.display().to_string()),
        "{name}: {line:?} does not name the file"
    );
    for p in parts {
        assert!(line.contains(p), "{name}: {line:?} does not contain {p:?}");
    }
}

#[test]
fn the_unchanged_file_loads_with_its_camera_and_spot() {
    let (s, _) = load("ok", CAMERA, SPOT, CAMERA_NODE);
    let s = s.expect("ok");
    assert_eq!(s.camera.eye, glam::DVec3::new(0.0, 0.0, 5.0));
    assert_eq!(s.lights.len(), 1);
    assert!(s.lights[0].spot_cutoff_deg < 90.0);
}

#[test]
fn bad_camera_values_name_their_json_path() {
    let persp = |body: &str| format!(r#"{{"type":"perspective","perspective":{{{body}}}}}"#);
    let ortho = |body: &str| format!(r#"{{"type":"orthographic","orthographic":{{{body}}}}}"#);
    let y = "cameras[0].perspective.yfov";
    for (name, camera, path) in [
        ("yfov0", persp(r#""yfov":0,"znear":0.1"#), y),
        ("yfov_neg", persp(r#""yfov":-0.5,"znear":0.1"#), y),
        ("yfov_pi", persp(r#""yfov":3.2,"znear":0.1"#), y),
        ("yfov_inf", persp(r#""yfov":1e39,"znear":0.1"#), y),
        (
            "aspect0",
            persp(r#""yfov":0.8,"znear":0.1,"aspectRatio":0"#),
            "cameras[0].perspective.aspectRatio",
        ),
        (
            "aspect_neg",
            persp(r#""yfov":0.8,"znear":0.1,"aspectRatio":-1.5"#),
            "cameras[0].perspective.aspectRatio",
        ),
        (
            "znear0",
            persp(r#""yfov":0.8,"znear":0"#),
            "cameras[0].perspective.znear",
        ),
        (
            "znear_neg",
            persp(r#""yfov":0.8,"znear":-1"#),
            "cameras[0].perspective.znear",
        ),
        (
            "zfar_short",
            persp(r#""yfov":0.8,"znear":1,"zfar":0.5"#),
            "cameras[0].perspective.zfar",
        ),
        (
            "xmag0",
            ortho(r#""xmag":0,"ymag":1,"znear":0,"zfar":10"#),
            "cameras[0].orthographic.xmag",
        ),
        (
            "ymag_neg",
            ortho(r#""xmag":1,"ymag":-1,"znear":0,"zfar":10"#),
            "cameras[0].orthographic.ymag",
        ),
        (
            "oznear_neg",
            ortho(r#""xmag":1,"ymag":1,"znear":-1,"zfar":10"#),
            "cameras[0].orthographic.znear",
        ),
        (
            "ozfar",
            ortho(r#""xmag":1,"ymag":1,"znear":2,"zfar":2"#),
            "cameras[0].orthographic.zfar",
        ),
        (
            "wrong_object",
            r#"{"type":"perspective","orthographic":{"xmag":1,"ymag":1,"znear":0,"zfar":10}}"#
                .to_string(),
            "cameras[0]: of type perspective without",
        ),
    ] {
        assert_error(name, &camera, SPOT, CAMERA_NODE, &[path]);
    }
}

#[test]
fn bad_light_values_name_their_json_path() {
    let l = "extensions.KHR_lights_punctual.lights[0]";
    let spot = |i: &str, o: &str| {
        format!(r#"{{"type":"spot","spot":{{"innerConeAngle":{i},"outerConeAngle":{o}}}}}"#)
    };
    for (name, light, path) in [
        (
            "intensity_neg",
            r#"{"type":"point","intensity":-1}"#.to_string(),
            format!("{l}.intensity"),
        ),
        (
            "intensity_inf",
            r#"{"type":"directional","intensity":1e39}"#.to_string(),
            format!("{l}.intensity"),
        ),
        (
            "color_neg",
            r#"{"type":"point","color":[1,-0.5,1]}"#.to_string(),
            format!("{l}.color[1]"),
        ),
        (
            "range0",
            r#"{"type":"point","range":0}"#.to_string(),
            format!("{l}.range"),
        ),
        (
            "outer_big",
            spot("0.1", "1.6"),
            format!("{l}.spot.outerConeAngle"),
        ),
        ("outer0", spot("0", "0"), format!("{l}.spot.outerConeAngle")),
        (
            "outer_neg",
            spot("0", "-0.5"),
            format!("{l}.spot.outerConeAngle"),
        ),
        (
            "inner_past",
            spot("0.6", "0.5"),
            format!("{l}.spot.innerConeAngle"),
        ),
        (
            "inner_eq",
            spot("0.5", "0.5"),
            format!("{l}.spot.innerConeAngle"),
        ),
        (
            "inner_neg",
            spot("-0.1", "0.5"),
            format!("{l}.spot.innerConeAngle"),
        ),
        (
            "spot_missing",
            r#"{"type":"spot"}"#.to_string(),
            format!("{l}.spot"),
        ),
    ] {
        assert_error(name, CAMERA, &light, CAMERA_NODE, &[&path]);
    }
}

#[test]
fn nan_degenerate_nodes_and_dangling_indices_are_errors() {
    // JSON has no NaN: a file that writes one (as Python's json module does) is
    // malformed JSON; the error names the value's JSON path and its line.
    let nan = r#"{"type":"perspective","perspective":{"yfov":NaN,"znear":0.1}}"#;
    let yfov = ["cameras[0].perspective.yfov: NaN", "t.gltf:5:"];
    assert_error("nan", nan, SPOT, CAMERA_NODE, &yfov);
    let color = r#"{"type":"point","color":[1, NaN,1]}"#;
    let path = "extensions.KHR_lights_punctual.lights[0].color[1]: NaN";
    assert_error(
        "nan_color",
        CAMERA,
        color,
        CAMERA_NODE,
        &[path, "t.gltf:2:"],
    );
    let inf = r#"{"type":"point","intensity":-Infinity}"#;
    let path = "extensions.KHR_lights_punctual.lights[0].intensity: -Infinity";
    assert_error("inf", CAMERA, inf, CAMERA_NODE, &[path]);
    // In a GLB, the path in its JSON chunk (the directional light's intensity 3.0).
    let glb = std::fs::read(data().join("camera_lights.glb")).expect("glb");
    let at = glb
        .windows(15)
        .position(|w| w == b"\"intensity\":3.0")
        .expect("3.0");
    let mut bad = glb.clone();
    bad[at + 12..at + 15].copy_from_slice(b"NaN");
    let file = common::scratch("nan_glb").join("nan.glb");
    std::fs::write(&file, bad).expect("write glb");
    let e = Scene::from_gltf(&file)
        .expect_err("NaN in a GLB")
        .to_string();
    let path = "extensions.KHR_lights_punctual.lights[2].intensity: NaN";
    assert!(e.contains("nan.glb") && e.contains(path), "{e}");
    // Any other syntax error stays the parser's, with its line.
    let (r, _) = load_json("syntax", "{\"asset\":{\"version\":\"2.0\"},}");
    let e = r.expect_err("a trailing comma").to_string();
    assert!(
        e.contains("malformed glTF JSON") && e.contains("t.gltf:1:"),
        "{e}"
    );
    // A camera node that flattens z has no view direction; one whose y is along z no up.
    assert_error(
        "flat",
        CAMERA,
        SPOT,
        r#"{"camera":0,"scale":[1,1,0]}"#,
        &["nodes[1]", "no direction"],
    );
    assert_error(
        "no_up",
        CAMERA,
        SPOT,
        r#"{"camera":0,"matrix":[1,0,0,0, 0,0,1,0, 0,0,1,0, 0,0,5,1]}"#,
        &["nodes[1] (cameras[0])", "parallel"],
    );
    assert_error(
        "no_camera",
        CAMERA,
        SPOT,
        r#"{"camera":3}"#,
        &["nodes[1]", "camera"],
    );
    let (r, _) = load(
        "no_light",
        CAMERA,
        SPOT,
        r#"{"extensions":{"KHR_lights_punctual":{"light":4}}}"#,
    );
    let e = r
        .expect_err("a light index past the lights is an error")
        .to_string();
    assert!(e.contains("nodes[1]"), "{e}");
}

/// A required extension other than `KHR_lights_punctual` loads with one warning line
/// naming it (the file's lights still read); one the reader knows warns of nothing.
#[test]
fn an_unknown_required_extension_is_one_warning() {
    let used = r#""extensionsUsed":["KHR_lights_punctual"]"#;
    let text = json(CAMERA, SPOT, CAMERA_NODE);
    let required = r#""extensionsRequired":["KHR_lights_punctual","EXT_made_up"]"#;
    let (r, _) = load_json(
        "required",
        &text.replace(used, &format!("{used},{required}")),
    );
    let s = r.expect("loads");
    assert_eq!(s.lights.len(), 1);
    let w: Vec<_> = s
        .warnings
        .iter()
        .filter(|w| w.contains("extension"))
        .collect();
    assert_eq!(w.len(), 1, "{:#?}", s.warnings);
    assert!(
        w[0].contains("EXT_made_up") && w[0].contains("t.gltf"),
        "{w:?}"
    );
    let only_lights = r#""extensionsRequired":["KHR_lights_punctual"]"#;
    let (r, _) = load_json(
        "lights",
        &text.replace(used, &format!("{used},{only_lights}")),
    );
    let s = r.expect("loads");
    assert!(s.warnings.is_empty(), "{:#?}", s.warnings);
}
