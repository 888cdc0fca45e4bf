//! Real files' small defects: where the picture stays well defined, a defect is one
//! warning line with a count, not a refused model, and the picture is the one the file
//! means; `Scene::deny_warnings` (the CLI's `--strict`) refuses the same scene, naming each
//! warning, and writes nothing.

use std::path::Path;

use machband::{Error, Renderer, Scene};

use crate::common::{machband, scratch};

const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

/// A scene of one OBJ file `m.obj` in `dir`, framed from the front (24 x 24, Phong).
fn scene(dir: &Path) -> machband::Result<Scene> {
    let text = "format = 1\n[output]\nwidth = 24\nheight = 24\n[render]\nshading = \"phong\"\n\
                [camera]\neye = [0.5, 0.5, 2.0]\ntarget = [0.5, 0.5, 0.0]\n\
                [[light]]\nposition = [0.3, 0.4, 1.0, 0.0]\n\
                [[mesh]]\nobj = \"m.obj\"\n";
    Scene::from_str(text, &dir.join("scene.toml"), dir)
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).expect("write a temp file");
}

fn pixels(scene: &Scene) -> Vec<u8> {
    let mut r = Renderer::new(1).expect("renderer");
    r.render_rgba8(scene).expect("render").pixels.concat()
}

/// Loads `obj` (and `mtl` as x.mtl), expecting exactly one warning containing every
/// needle; checks that `deny_warnings` refuses it with that warning. Returns the image.
fn one_warning(test: &str, obj: &str, mtl: Option<&str>, needles: &[&str]) -> Vec<u8> {
    let dir = scratch(test);
    write(&dir, "m.obj", obj);
    if let Some(mtl) = mtl {
        write(&dir, "x.mtl", mtl);
    }
    let s = scene(&dir).unwrap_or_else(|e| panic!("{test}: refused: {e}"));
    assert_eq!(s.warnings.len(), 1, "{test}: warnings {:?}", s.warnings);
    for n in needles {
        assert!(
            s.warnings[0].contains(n),
            "{test}: {:?} lacks {n:?}",
            s.warnings[0]
        );
    }
    match s.deny_warnings() {
        Err(Error::Strict { warnings }) => assert_eq!(warnings, s.warnings),
        other => panic!("{test}: deny_warnings gave {other:?}"),
    }
    pixels(&s)
}

/// The image of the same file without the defect.
fn clean(test: &str, obj: &str) -> Vec<u8> {
    let dir = scratch(test);
    write(&dir, "m.obj", obj);
    let s = scene(&dir).expect("the clean file loads");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert!(s.deny_warnings().is_ok());
    pixels(&s)
}

#[test]
fn a_zero_length_normal_gets_the_averaged_normal_of_its_faces() {
    // Two of the quad's corners use zero-length normals (vn 2 and 3, lines 6 and 7).
    let bad = format!("{QUAD}vn 0 0 1\nvn 0 0 0\nvn 0 0 0\nf 1//1 2//2 3//3\nf 1//1 3//3 4//1\n");
    let good = format!("{QUAD}vn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n");
    let needles = [
        "m.obj:6:",
        "2 zero-length normal(s)",
        "face on line 8",
        "2 vertices",
    ];
    let image = one_warning("zero-normal", &bad, None, &needles);
    assert!(
        image == clean("zero-normal-clean", &good),
        "the repaired normals are the face's"
    );
}

#[test]
fn an_undefined_material_gives_its_faces_the_meshs_material() {
    let plain = format!("{QUAD}f 1 2 3\nf 1 3 4\n");
    let expected = clean("usemtl-clean", &plain);
    let cases: [(&str, String, Option<&str>, &[&str]); 2] = [
        (
            "usemtl-undefined",
            format!("mtllib x.mtl\n{QUAD}usemtl b\nf 1 2 3\nf 1 3 4\n"),
            Some("newmtl a\nKd 0 1 0\n"),
            &[
                "m.obj: usemtl: 1 material name",
                "\"b\" (line 6)",
                "define: a",
                "2 face(s)",
            ],
        ),
        (
            "usemtl-no-mtllib",
            format!("{QUAD}usemtl b\nf 1 2 3\nf 1 3 4\n"),
            None,
            &["\"b\" (line 5)", "the file has no mtllib"],
        ),
    ];
    for (test, obj, mtl, needles) in cases {
        assert!(
            one_warning(test, &obj, mtl, needles) == expected,
            "{test}: image"
        );
    }
}

#[test]
fn an_unreadable_mtl_file_is_a_warning_and_its_names_are_undefined() {
    let dir = scratch("mtl-missing");
    write(
        &dir,
        "m.obj",
        &format!("mtllib none.mtl\n{QUAD}usemtl a\nf 1 2 3\n"),
    );
    let s = scene(&dir).expect("a missing MTL file is repaired");
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    assert!(
        s.warnings[0].contains("m.obj:1: mtllib: cannot read"),
        "{:?}",
        s.warnings
    );
    assert!(
        s.warnings[1].contains("the mtllib files define none"),
        "{:?}",
        s.warnings
    );
    assert!(matches!(s.deny_warnings(), Err(Error::Strict { warnings }) if warnings.len() == 2));
}

#[test]
fn cli_strict_refuses_a_scene_with_warnings_and_writes_nothing() {
    let dir = scratch("cli-strict");
    write(&dir, "m.obj", &format!("{QUAD}usemtl b\nf 1 2 3\n"));
    let text = "format = 1\n[output]\nwidth = 8\nheight = 8\n[[light]]\n\
                position = [0.0, 0.0, 1.0, 0.0]\n[[mesh]]\nobj = \"m.obj\"\n";
    write(&dir, "s.toml", text);
    let out = machband(&dir, &["render", "s.toml", "-o", "a.png", "--strict"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(2) && err.contains("strict") && err.contains("\"b\" (line 5)"),
        "--strict: {:?}: {err}",
        out.status
    );
    assert!(!dir.join("a.png").exists(), "--strict wrote an image");
    let out = machband(&dir, &["render", "s.toml", "-o", "a.png"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("warning: "), "{err}");
    assert!(dir.join("a.png").exists());
}

/// A glTF of one triangle with `NORMAL`s `normals` (f32 x 9), as a `[[mesh]]` of a scene.
fn gltf_triangle(dir: &Path, normals: [f32; 9]) -> machband::Result<Scene> {
    let positions = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let bytes: Vec<u8> = positions
        .iter()
        .chain(&normals)
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let gltf = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1}}]}],
"buffers":[{"uri":"t.bin","byteLength":72}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":36}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"}]}"#;
    write(dir, "t.gltf", gltf);
    std::fs::write(dir.join("t.bin"), bytes).expect("write bin");
    let text = "format = 1\n[output]\nwidth = 16\nheight = 16\n[render]\nshading = \"phong\"\n\
                [camera]\neye = [0.3, 0.3, 2.0]\ntarget = [0.3, 0.3, 0.0]\n\
                [[light]]\nposition = [0.3, 0.4, 1.0, 0.0]\n[[mesh]]\ngltf = \"t.gltf\"\n";
    Scene::from_str(text, &dir.join("scene.toml"), dir)
}

#[test]
fn a_zero_gltf_normal_gets_the_averaged_normal_of_its_faces() {
    let dir = scratch("gltf-zero");
    let s = gltf_triangle(&dir, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]).expect("repaired");
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    let w = &s.warnings[0];
    let needles = ["t.gltf", "NORMAL", "1 zero-length normal(s)", "element 1"];
    assert!(
        needles.iter().all(|n| w.contains(n)),
        "{w:?} lacks one of {needles:?}"
    );
    assert_eq!(s.meshes[0].normals, vec![glam::DVec3::Z; 3]);
    assert!(matches!(s.deny_warnings(), Err(Error::Strict { .. })));
    let good = gltf_triangle(
        &scratch("gltf-zero-clean"),
        [0.0, 0.0, 1.0].repeat(3).try_into().unwrap(),
    )
    .expect("clean");
    assert!(good.warnings.is_empty(), "{:?}", good.warnings);
    assert!(
        pixels(&s) == pixels(&good),
        "the repaired normal is the face's"
    );
}
