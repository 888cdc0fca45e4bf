//! Tests of the scene parser (`machband::internals::parse::parse_desc`): takes scene texts,
//! good and bad, and checks that good ones give exactly the values the format says
//! (defaults, every key, the benchmark scenes) and that each kind of bad one gives an
//! `Error::Scene` naming the file, line, column and dotted key, with a message saying what
//! was expected.

use std::path::{Path, PathBuf};

use glam::DVec3;
use machband::Error;
use machband::internals::mesh::{MeshSource, NormalRule};
use machband::internals::parse::{SceneDesc, parse_desc};
use machband::scene::{
    Area, Cull, Encoding, LightPosition, Projection, Shading, SpecularModel, SpecularWeight,
};

const FILE: &str = "dir/scene.toml";
const DIR: &str = "/scenes/dir";

fn parse(text: &str) -> machband::Result<SceneDesc> {
    parse_desc(text, Path::new(FILE), Path::new(DIR))
}

fn ok(text: &str) -> SceneDesc {
    match parse(text) {
        Ok(d) => d,
        Err(e) => panic!("expected this scene to parse, got: {e}\n--- scene ---\n{text}"),
    }
}

/// Parses `text`, expects an `Error::Scene` at `line` (and `column` where given) for
/// `key`, with a message containing `needle`, and a Display string naming all of them.
#[track_caller]
fn fails(text: &str, line: usize, column: Option<usize>, key: &str, needle: &str) {
    let err = match parse(text) {
        Ok(_) => panic!("expected an error for key {key}, but the scene parsed:\n{text}"),
        Err(e) => e,
    };
    let shown = err.to_string();
    let Error::Scene {
        file,
        line: l,
        column: c,
        key: k,
        message,
    } = err
    else {
        panic!("expected Error::Scene, got {shown}");
    };
    let what = format!("error: {shown}\n--- scene ---\n{text}");
    assert_eq!(file, PathBuf::from(FILE), "file; {what}");
    assert_eq!(l, line, "line; {what}");
    if let Some(column) = column {
        assert_eq!(c, column, "column; {what}");
    }
    assert!(c >= 1, "column must be 1-based; {what}");
    assert_eq!(k, key, "key; {what}");
    assert!(
        message.contains(needle),
        "message should contain {needle:?}; {what}"
    );
    let prefix = format!("{FILE}:{line}:{c}: {key}: ");
    assert!(
        shown.starts_with(&prefix),
        "Display should start with {prefix:?}; {what}"
    );
}

/// A minimal valid scene with `extra` appended.
fn with(extra: &str) -> String {
    format!("format = 1\n{extra}")
}

// ---------------------------------------------------------------- syntax and format

#[test]
fn toml_syntax_error_has_line_and_column() {
    fails(
        "format = 1\n[output\nwidth = 3\n",
        2,
        Some(8),
        "(syntax)",
        "invalid TOML",
    );
    fails("format = 1\nx = = 2\n", 2, None, "(syntax)", "invalid TOML");
    // A duplicate key is a TOML error too.
    fails(
        "format = 1\n[output]\nwidth = 3\nwidth = 4\n",
        4,
        Some(1),
        "(syntax)",
        "duplicate",
    );
}

#[test]
fn format_missing_or_wrong() {
    fails(
        "[output]\nwidth = 3\n",
        1,
        Some(1),
        "format",
        "missing required key",
    );
    fails("format = 2\n", 1, Some(10), "format", "format 1");
    fails(
        "format = 1.0\n",
        1,
        Some(10),
        "format",
        "expected an integer",
    );
    fails(
        "format = \"1\"\n",
        1,
        Some(10),
        "format",
        "expected an integer",
    );
    // The version is checked before unknown keys.
    fails("bogus = 3\nformat = 2\n", 2, Some(10), "format", "format 1");
}

// ---------------------------------------------------------------- unknown keys

#[test]
fn unknown_key_everywhere() {
    fails(
        &with("colour = 3\n"),
        2,
        Some(1),
        "colour",
        "unknown key `colour`",
    );
    fails(
        &with("[output]\nwidht = 3\n"),
        3,
        Some(1),
        "output.widht",
        "expected one of: width, height",
    );
    fails(
        &with("[render]\nshade = \"flat\"\n"),
        3,
        Some(1),
        "render.shade",
        "unknown key",
    );
    fails(
        &with("[camera]\nfov = 3\n"),
        3,
        Some(1),
        "camera.fov",
        "unknown key",
    );
    fails(
        &with("[ambient]\ncolor = [0, 0, 0]\nextra = 1\n"),
        4,
        Some(1),
        "ambient.extra",
        "unknown key",
    );
    fails(
        &with("[[light]]\n[[light]]\nposition = [0, 0, 1, 0]\ncolor = [1, 1, 1]\n"),
        5,
        Some(1),
        "light[1].color",
        "unknown key",
    );
    fails(
        &with("[[light]]\nposition = [0, 0, 0, 1]\narea = { u = [1, 0, 0], w = [0, 0, 1] }\n"),
        4,
        Some(25),
        "light[0].area.w",
        "expected one of: u, v, samples, jitter",
    );
    fails(
        &with("[[material]]\nname = \"a\"\nshiny = 3\n"),
        4,
        Some(1),
        "material[0].shiny",
        "unknown key",
    );
    fails(
        &with("[[mesh]]\nsphere = { radius = 1.0, segs = 3 }\n"),
        3,
        Some(26),
        "mesh[0].sphere.segs",
        "expected one of: radius, segments, rings",
    );
    fails(
        &with("[[mesh]]\ncube = {}\narray = { count = [1, 1, 1], step = 1 }\n"),
        4,
        Some(30),
        "mesh[0].array.step",
        "unknown key",
    );
    fails(
        &with("[[mesh]]\ncube = {}\ncolor = 1\n"),
        4,
        Some(1),
        "mesh[0].color",
        "unknown key",
    );
    // The first unknown key in the file is the one reported.
    fails(
        &with("[output]\nzz = 1\naa = 2\n"),
        3,
        Some(1),
        "output.zz",
        "unknown key",
    );
}

// ---------------------------------------------------------------- types

#[test]
fn wrong_type() {
    fails(
        &with("[output]\nwidth = \"big\"\n"),
        3,
        Some(9),
        "output.width",
        "expected an integer, got a string",
    );
    fails(
        &with("[render]\nlocal_viewer = 1\n"),
        3,
        Some(16),
        "render.local_viewer",
        "expected true or false",
    );
    fails(
        &with("[output]\nbackground = \"red\"\n"),
        3,
        Some(14),
        "output.background",
        "expected an array of 3 numbers",
    );
    fails(
        &with("[output]\nencoding = 5\n"),
        3,
        Some(12),
        "output.encoding",
        "expected one of \"direct\", \"srgb\"",
    );
    fails(
        &with("[output]\nbackground = [0, \"a\", 0]\n"),
        3,
        Some(18),
        "output.background",
        "expected a number",
    );
    fails(
        &with("output = 3\n"),
        2,
        Some(10),
        "output",
        "expected a table",
    );
    fails(
        &with("[light]\nposition = [0, 0, 1, 0]\n"),
        2,
        None,
        "light",
        "expected an array of tables (`[[light]]`)",
    );
    fails(
        &with("[[mesh]]\nsphere = 1.0\n"),
        3,
        Some(10),
        "mesh[0].sphere",
        "expected a table",
    );
    fails(
        &with("[[mesh]]\nobj = 3\n"),
        3,
        Some(7),
        "mesh[0].obj",
        "expected a string",
    );
    fails(
        &with("[[material]]\nname = \"a\"\nshininess = \"high\"\n"),
        4,
        Some(13),
        "material[0].shininess",
        "expected a number or an array of 3 numbers",
    );
    fails(
        &with("[[mesh]]\ncube = {}\nscale = true\n"),
        4,
        Some(9),
        "mesh[0].scale",
        "expected a number or an array of 3 numbers",
    );
    fails(
        &with("[[mesh]]\ncube = {}\nmaterial = 1\n"),
        4,
        Some(12),
        "mesh[0].material",
        "expected a string",
    );
}

#[test]
fn integers_accepted_for_floats_floats_rejected_for_integers() {
    let d = ok(&with(
        "[camera]\nfovy_deg = 60\nnear = 1\nfar = 10\n[[mesh]]\nsphere = { radius = 2 }\n",
    ));
    assert_eq!(
        d.scene.camera.projection,
        Projection::Perspective { fovy_deg: 60.0 }
    );
    assert_eq!((d.scene.camera.near, d.scene.camera.far), (1.0, 10.0));
    assert!(matches!(d.meshes[0].source, MeshSource::Sphere { radius, .. } if radius == 2.0));

    fails(
        &with("[[mesh]]\nsphere = { segments = 32.0 }\n"),
        3,
        Some(23),
        "mesh[0].sphere.segments",
        "expected an integer, got a float (32.0)",
    );
    fails(
        &with("[output]\nwidth = 640.0\n"),
        3,
        Some(9),
        "output.width",
        "expected an integer",
    );
    fails(
        &with("[[mesh]]\ncube = {}\narray = { count = [2, 1.5, 1] }\n"),
        4,
        Some(23),
        "mesh[0].array.count",
        "expected an integer",
    );
}

#[test]
fn nan_and_infinity_rejected() {
    for (text, line, column, key) in [
        (
            "[output]\nbackground = [nan, 0, 0]\n",
            3,
            15,
            "output.background",
        ),
        ("[camera]\neye = [0, inf, 5]\n", 3, 11, "camera.eye"),
        ("[camera]\nnear = -inf\n", 3, 8, "camera.near"),
        ("[ambient]\ncolor = [0, 0, +nan]\n", 3, 16, "ambient.color"),
        (
            "[[mesh]]\nsphere = { radius = -inf }\n",
            3,
            21,
            "mesh[0].sphere.radius",
        ),
        (
            "[[mesh]]\ncube = {}\ntranslate = [nan, 0, 0]\n",
            4,
            14,
            "mesh[0].translate",
        ),
        (
            "[[light]]\nposition = [0, 0, 1, 1]\nspot_exponent = nan\n",
            4,
            17,
            "light[0].spot_exponent",
        ),
        (
            "[[material]]\nname = \"m\"\nshininess = inf\n",
            4,
            13,
            "material[0].shininess",
        ),
    ] {
        fails(&with(text), line, Some(column), key, "finite");
    }
    // Too large for an f64 without being written as inf.
    fails(
        &with("[camera]\nfar = 1e400\n"),
        3,
        Some(7),
        "camera.far",
        "finite",
    );
}

#[test]
fn arrays_of_wrong_length() {
    fails(
        &with("[camera]\neye = [0, 5]\n"),
        3,
        Some(7),
        "camera.eye",
        "expected an array of 3 numbers, got 2 elements",
    );
    fails(
        &with("[[light]]\nposition = [0, 0, 1]\n"),
        3,
        Some(12),
        "light[0].position",
        "expected an array of 4 numbers, got 3 elements",
    );
    fails(
        &with("[[mesh]]\nplane = { size = [1, 2, 3] }\n"),
        3,
        Some(18),
        "mesh[0].plane.size",
        "expected an array of 2 numbers",
    );
    fails(
        &with("[[mesh]]\ncube = {}\nscale = [1, 2]\n"),
        4,
        Some(9),
        "mesh[0].scale",
        "expected an array of 3 numbers",
    );
    fails(
        &with("[[light]]\nposition = [0, 0, 0, 1]\narea = { samples = [4] }\n"),
        4,
        Some(20),
        "light[0].area.samples",
        "expected an array of 2 integers",
    );
}

// ---------------------------------------------------------------- ranges: output, render

#[test]
fn output_ranges() {
    fails(
        &with("[output]\nwidth = 0\n"),
        3,
        Some(9),
        "output.width",
        "1 ..= 32768",
    );
    fails(
        &with("[output]\nheight = 32769\n"),
        3,
        Some(10),
        "output.height",
        "1 ..= 32768",
    );
    fails(
        &with("[output]\nsamples = 3\n"),
        3,
        Some(11),
        "output.samples",
        "1, 4, 8 or 16",
    );
    fails(
        &with("[output]\nsamples = 32\n"),
        3,
        Some(11),
        "output.samples",
        "1, 4, 8 or 16",
    );
    fails(
        &with("[output]\nsamples = -4\n"),
        3,
        Some(11),
        "output.samples",
        "1, 4, 8 or 16",
    );
    fails(
        &with("[output]\nencoding = \"linear\"\n"),
        3,
        Some(12),
        "output.encoding",
        "\"direct\", \"srgb\"",
    );
    fails(
        &with("[output]\nwidth = 99999999999999999999\n"),
        3,
        Some(9),
        "output.width",
        "out of range",
    );
    for w in [1, 32768] {
        let d = ok(&with(&format!("[output]\nwidth = {w}\n")));
        assert_eq!(d.scene.output.width, w);
    }
    for s in [1, 4, 8, 16] {
        let d = ok(&with(&format!("[output]\nsamples = {s}\n")));
        assert_eq!(d.scene.output.samples, s);
    }
}

#[test]
fn render_enums() {
    fails(
        &with("[render]\nshading = \"smooth\"\n"),
        3,
        Some(11),
        "render.shading",
        "\"flat\", \"gouraud\", \"phong\"",
    );
    fails(
        &with("[render]\nspecular = \"cook\"\n"),
        3,
        Some(12),
        "render.specular",
        "\"blinn\", \"phong\"",
    );
    fails(
        &with("[render]\ncull = \"both\"\n"),
        3,
        Some(8),
        "render.cull",
        "\"back\", \"front\", \"none\"",
    );
}

// ---------------------------------------------------------------- camera

#[test]
fn camera_projection_rules() {
    fails(
        &with("[camera]\nfovy_deg = 30\northo_height = 2\n"),
        4,
        Some(1),
        "camera.ortho_height",
        "camera.fovy_deg and camera.ortho_height are both set",
    );
    fails(
        &with("[camera]\northo_height = 2\nfovy_deg = 30\n"),
        4,
        Some(1),
        "camera.fovy_deg",
        "camera.fovy_deg and camera.ortho_height",
    );
    for bad in ["0", "180", "-10", "200"] {
        fails(
            &with(&format!("[camera]\nfovy_deg = {bad}\n")),
            3,
            Some(12),
            "camera.fovy_deg",
            "0 < fovy_deg < 180",
        );
    }
    fails(
        &with("[camera]\northo_height = 0\n"),
        3,
        Some(16),
        "camera.ortho_height",
        "> 0",
    );
    fails(
        &with("[camera]\nnear = 0\n"),
        3,
        Some(8),
        "camera.near",
        "near > 0",
    );
    fails(
        &with("[camera]\nnear = 10\nfar = 10\n"),
        4,
        Some(7),
        "camera.far",
        "near < far",
    );
    // With far at its default, the near that is set takes the blame.
    fails(
        &with("[camera]\nnear = 200\n"),
        3,
        Some(8),
        "camera.near",
        "near < far",
    );
    // Orthographic: any near < far, negative included.
    let d = ok(&with("[camera]\northo_height = 3\nnear = -5\nfar = 5\n"));
    assert_eq!(
        d.scene.camera.projection,
        Projection::Orthographic { height: 3.0 }
    );
    assert_eq!((d.scene.camera.near, d.scene.camera.far), (-5.0, 5.0));
    fails(
        &with("[camera]\northo_height = 3\nnear = 5\nfar = -5\n"),
        5,
        Some(7),
        "camera.far",
        "near < far",
    );
}

#[test]
fn camera_orientation_rules() {
    fails(
        &with("[camera]\neye = [1, 2, 3]\ntarget = [1, 2, 3]\n"),
        4,
        Some(10),
        "camera.target",
        "target - eye must be a nonzero",
    );
    fails(
        &with("[camera]\neye = [0, 5, 0]\n"),
        3,
        Some(7),
        "camera.eye",
        "parallel",
    );
    fails(
        &with("[camera]\neye = [0, 0, 5]\nup = [0, 0, -2]\n"),
        4,
        Some(6),
        "camera.up",
        "parallel to the view direction",
    );
    fails(
        &with("[camera]\nup = [0, 0, 0]\n"),
        3,
        Some(6),
        "camera.up",
        "nonzero",
    );
    // Nearly, but not exactly, parallel is allowed.
    ok(&with("[camera]\neye = [0, 5, 0.001]\n"));
}

// ---------------------------------------------------------------- lights

#[test]
fn light_position_w() {
    for w in ["0.5", "2", "-1"] {
        fails(
            &with(&format!("[[light]]\nposition = [1, 2, 3, {w}]\n")),
            3,
            Some(22),
            "light[0].position",
            "w (the 4th number) must be 1 (a point light) or 0",
        );
    }
    fails(
        &with("[[light]]\nposition = [0, 0, 0, 0]\n"),
        3,
        Some(12),
        "light[0].position",
        "nonzero direction",
    );
    let d = ok(&with(
        "[[light]]\nposition = [0, 3, 4, 0.0]\n[[light]]\nposition = [1, 2, 3, 1.0]\n",
    ));
    assert_eq!(
        d.scene.lights[0].position,
        LightPosition::Directional(DVec3::new(0.0, 0.6, 0.8))
    );
    assert_eq!(
        d.scene.lights[1].position,
        LightPosition::Point(DVec3::new(1.0, 2.0, 3.0))
    );
    // A huge direction normalises without overflow.
    let d = ok(&with("[[light]]\nposition = [1e300, 1e300, 0, 0]\n"));
    let LightPosition::Directional(v) = d.scene.lights[0].position else {
        panic!("expected a directional light");
    };
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (v - DVec3::new(h, h, 0.0)).length() < 1e-15,
        "normalised {v}, expected [{h}, {h}, 0] within 1e-15"
    );
}

#[test]
fn directional_light_rejects_point_only_keys() {
    for (key, value) in [
        ("attenuation", "[1, 0, 0]"),
        ("spot_direction", "[0, 0, -1]"),
        ("spot_exponent", "2"),
        ("spot_cutoff_deg", "180"),
        ("area", "{ samples = [2, 2] }"),
    ] {
        fails(
            &with(&format!(
                "[[light]]\nposition = [0, 1, 0, 0]\n{key} = {value}\n"
            )),
            4,
            Some(1),
            &format!("light[0].{key}"),
            "only allowed on a point light",
        );
    }
}

#[test]
fn point_light_ranges() {
    let l = |extra: &str| with(&format!("[[light]]\nposition = [0, 0, 0, 1]\n{extra}\n"));
    fails(
        &l("attenuation = [1, -0.5, 0]"),
        4,
        Some(19),
        "light[0].attenuation",
        ">= 0",
    );
    fails(
        &l("spot_direction = [0, 0, 0]"),
        4,
        Some(18),
        "light[0].spot_direction",
        "nonzero",
    );
    fails(
        &l("spot_exponent = 10001"),
        4,
        Some(17),
        "light[0].spot_exponent",
        "0 ..= 10000",
    );
    fails(
        &l("spot_exponent = -1"),
        4,
        Some(17),
        "light[0].spot_exponent",
        "0 ..= 10000",
    );
    for c in ["91", "179.9", "-1", "181"] {
        fails(
            &l(&format!("spot_cutoff_deg = {c}")),
            4,
            Some(19),
            "light[0].spot_cutoff_deg",
            "180 (not a spot light) or an angle in 0 ..= 90",
        );
    }
    for c in [0.0, 45.0, 90.0, 180.0] {
        let d = ok(&l(&format!("spot_cutoff_deg = {c:?}")));
        assert_eq!(d.scene.lights[0].spot_cutoff_deg, c);
    }
    fails(
        &l("area = { samples = [0, 4] }"),
        4,
        Some(21),
        "light[0].area.samples",
        "an integer >= 1",
    );
    fails(
        &l("area = { samples = [1000, 1000] }"),
        4,
        Some(20),
        "light[0].area.samples",
        "at most 65536",
    );
    let d = ok(&l("spot_direction = [0, -2, 0]\nattenuation = [0, 0, 0]"));
    assert_eq!(d.scene.lights[0].spot_direction, DVec3::NEG_Y);
    assert_eq!(d.scene.lights[0].attenuation, DVec3::ZERO);
}

// ---------------------------------------------------------------- materials

#[test]
fn material_rules() {
    fails(
        &with("[[material]]\ndiffuse = [1, 1, 1]\n"),
        2,
        Some(1),
        "material[0].name",
        "missing required key `name`",
    );
    fails(
        &with(
            "[[material]]\nname = \"a\"\n[[material]]\nname = \"b\"\n[[material]]\nname = \"a\"\n",
        ),
        7,
        Some(8),
        "material[2].name",
        "already used by material[0]",
    );
    fails(
        &with("[[material]]\nname = 3\n"),
        3,
        Some(8),
        "material[0].name",
        "expected a string",
    );
    fails(
        &with("[[material]]\nname = \"a\"\nshininess = 10001\n"),
        4,
        Some(13),
        "material[0].shininess",
        "0 ..= 10000",
    );
    fails(
        &with("[[material]]\nname = \"a\"\nshininess = [1, -2, 3]\n"),
        4,
        Some(17),
        "material[0].shininess",
        "0 ..= 10000",
    );
    fails(
        &with("[[material]]\nname = \"a\"\nspecular_weight = \"fresnel\"\n"),
        4,
        Some(19),
        "material[0].specular_weight",
        "\"constant\", \"schlick\"",
    );
    // Colours may be any finite numbers.
    let d = ok(&with(
        "[[material]]\nname = \"a\"\ndiffuse = [-1, 2.5, 1e6]\nshininess = [1, 2, 3]\n",
    ));
    let m = &d.scene.materials[1];
    assert_eq!(m.diffuse, DVec3::new(-1.0, 2.5, 1e6));
    assert_eq!(m.shininess, DVec3::new(1.0, 2.0, 3.0));
}

#[test]
fn mesh_material_references() {
    let base = "[[material]]\nname = \"red\"\n[[material]]\nname = \"blue\"\n";
    let d = ok(&with(&format!(
        "{base}[[mesh]]\ncube = {{}}\n[[mesh]]\ncube = {{}}\nmaterial = \"blue\"\n\
         [[mesh]]\ncube = {{}}\nmaterial = \"red\"\nback_material = \"blue\"\n"
    )));
    assert_eq!(d.scene.materials.len(), 3);
    assert_eq!(d.scene.materials[0].name, "default");
    assert_eq!(d.scene.materials[1].name, "red");
    assert_eq!(d.scene.materials[2].name, "blue");
    let refs: Vec<(u32, u32)> = d
        .meshes
        .iter()
        .map(|m| (m.material, m.back_material))
        .collect();
    assert_eq!(refs, [(0, 0), (2, 2), (1, 2)]);

    fails(
        &with(&format!(
            "{base}[[mesh]]\ncube = {{}}\nmaterial = \"green\"\n"
        )),
        8,
        Some(12),
        "mesh[0].material",
        "no material named \"green\"; known materials: blue, red",
    );
    fails(
        &with("[[mesh]]\ncube = {}\nback_material = \"x\"\n"),
        4,
        Some(17),
        "mesh[0].back_material",
        "no material named \"x\"",
    );
}

// ---------------------------------------------------------------- meshes

#[test]
fn mesh_needs_exactly_one_source() {
    fails(
        &with("[[mesh]]\ncube = {}\n[[mesh]]\ntranslate = [1, 2, 3]\n"),
        4,
        Some(1),
        "mesh[1]",
        "no geometry source; expected exactly one of obj, gltf, sphere, plane, torus, cube, teapot",
    );
    fails(
        &with("[[mesh]]\nsphere = {}\nobj = \"a.obj\"\n"),
        4,
        Some(1),
        "mesh[0].obj",
        "more than one geometry source (`sphere` and `obj`)",
    );
    fails(
        &with("[[mesh]]\nobj = \"\"\n"),
        3,
        Some(7),
        "mesh[0].obj",
        "non-empty path",
    );
}

#[test]
fn mesh_count_and_size_ranges() {
    for (src, line_col, key, needle) in [
        (
            "sphere = { segments = 2 }",
            23,
            "mesh[0].sphere.segments",
            ">= 3",
        ),
        ("sphere = { rings = 1 }", 20, "mesh[0].sphere.rings", ">= 2"),
        (
            "sphere = { radius = 0 }",
            21,
            "mesh[0].sphere.radius",
            "> 0",
        ),
        (
            "plane = { size = [1, -1] }",
            22,
            "mesh[0].plane.size",
            "> 0",
        ),
        (
            "plane = { subdivisions = [1, 0] }",
            30,
            "mesh[0].plane.subdivisions",
            ">= 1",
        ),
        ("torus = { major = 0 }", 19, "mesh[0].torus.major", "> 0"),
        ("torus = { minor = -1 }", 19, "mesh[0].torus.minor", "> 0"),
        (
            "torus = { segments = 2 }",
            22,
            "mesh[0].torus.segments",
            ">= 3",
        ),
        ("torus = { sides = 2 }", 19, "mesh[0].torus.sides", ">= 3"),
        ("cube = { size = 0 }", 17, "mesh[0].cube.size", "> 0"),
        (
            "teapot = { subdivisions = 0 }",
            27,
            "mesh[0].teapot.subdivisions",
            ">= 1",
        ),
        (
            "cube = {}\narray = { count = [1, 0, 1] }",
            23,
            "mesh[0].array.count",
            ">= 1",
        ),
        (
            "cube = {}\nnormals = \"smooth\"",
            11,
            "mesh[0].normals",
            "\"auto\", \"average\", \"face\"",
        ),
    ] {
        let line = if src.contains('\n') { 4 } else { 3 };
        fails(
            &with(&format!("[[mesh]]\n{src}\n")),
            line,
            Some(line_col),
            key,
            needle,
        );
    }
}

#[test]
fn zero_scale_is_an_error() {
    fails(
        &with("[[mesh]]\ncube = {}\nscale = 0\n"),
        4,
        Some(9),
        "mesh[0].scale",
        "zero scale factor",
    );
    fails(
        &with("[[mesh]]\ncube = {}\nscale = [1, 2, 0.0]\n"),
        4,
        Some(16),
        "mesh[0].scale",
        "zero scale factor",
    );
    let d = ok(&with("[[mesh]]\ncube = {}\nscale = -2\n"));
    assert_eq!(d.meshes[0].scale, DVec3::splat(-2.0));
}

#[test]
fn absurd_sizes_are_capped() {
    fails(
        &with("[[mesh]]\nsphere = { segments = 100000, rings = 100000 }\n"),
        3,
        Some(10),
        "mesh[0].sphere",
        "at most 268435456",
    );
    fails(
        &with("[[mesh]]\ncube = {}\narray = { count = [100000, 100000, 1] }\n"),
        4,
        Some(9),
        "mesh[0].array",
        "mesh too large",
    );
    fails(
        &with(
            "[[mesh]]\nobj = \"a.obj\"\narray = { count = [4294967295, 4294967295, 4294967295] }\n",
        ),
        4,
        Some(9),
        "mesh[0].array",
        "mesh too large",
    );
    fails(
        &with("[[mesh]]\nteapot = { subdivisions = 4294967295 }\n"),
        3,
        Some(10),
        "mesh[0].teapot",
        "mesh too large",
    );
    // Each mesh under the cap, the scene over it: 8 x 2^25 triangles.
    let one = "[[mesh]]\nplane = { subdivisions = [4096, 4096] }\n";
    let text = with(&one.repeat(9));
    fails(&text, 2 + 2 * 8, Some(1), "mesh[8]", "2^28");
    // Just under the per-mesh cap is fine (nothing is built here).
    ok(&with("[[mesh]]\nplane = { subdivisions = [8192, 8191] }\n"));
}

#[test]
fn obj_path_resolves_against_dir() {
    let d = ok(&with(
        "[[mesh]]\nobj = \"models/bunny.obj\"\n[[mesh]]\nobj = \"/abs/x.obj\"\n",
    ));
    assert_eq!(
        d.meshes[0].source,
        MeshSource::Obj(Path::new(DIR).join("models/bunny.obj"))
    );
    assert_eq!(
        d.meshes[1].source,
        MeshSource::Obj(PathBuf::from("/abs/x.obj"))
    );
}

#[test]
fn columns_count_characters_and_errors_point_at_values() {
    // "é" is 2 bytes; the column counts characters.
    fails(
        "format = 1 # é\n[output]\nbackground = [0, 0, \"é\"]  \n",
        3,
        Some(21),
        "output.background",
        "expected a number",
    );
    fails(
        "# café\nformat = 1\n[output]  # é\n  samples = 5 # ü\n",
        4,
        Some(13),
        "output.samples",
        "1, 4, 8 or 16",
    );
    // Dotted keys and sub-tables in header form are the same keys.
    let d = ok("format = 1\noutput.width = 64\n[[mesh]]\n[mesh.sphere]\nrings = 5\n");
    assert_eq!(d.scene.output.width, 64);
    assert!(matches!(
        d.meshes[0].source,
        MeshSource::Sphere { rings: 5, .. }
    ));
    fails(
        "format = 1\n[[mesh]]\n[mesh.sphere]\nring = 5\n",
        4,
        Some(1),
        "mesh[0].sphere.ring",
        "unknown key",
    );
}

// ---------------------------------------------------------------- good scenes

#[test]
fn defaults_are_the_formats() {
    let d = ok(
        "format = 1\n[[light]]\n[[material]]\nname = \"m\"\n[[mesh]]\nsphere = {}\n\
                [[mesh]]\nplane = {}\n[[mesh]]\ntorus = {}\n[[mesh]]\ncube = {}\n\
                [[mesh]]\nteapot = {}\n[[light]]\nposition = [0, 0, 0, 1]\narea = {}\n",
    );
    let s = &d.scene;
    assert_eq!((s.output.width, s.output.height), (1920, 1080));
    assert_eq!(s.output.background, DVec3::ZERO);
    assert_eq!(s.output.encoding, Encoding::Direct);
    assert_eq!(s.output.samples, 1);

    let r = &s.render;
    assert_eq!(r.shading, Shading::Gouraud);
    assert_eq!(r.specular, SpecularModel::Blinn);
    assert!(!r.local_viewer && !r.two_sided && !r.shadows);
    assert_eq!(r.cull, Cull::Back);
    assert!(r.perspective_correct && r.clamp);

    let c = &s.camera;
    assert_eq!(c.eye, DVec3::new(0.0, 0.0, 5.0));
    assert_eq!(c.target, DVec3::ZERO);
    assert_eq!(c.up, DVec3::Y);
    assert_eq!(c.projection, Projection::Perspective { fovy_deg: 45.0 });
    assert_eq!((c.near, c.far), (0.1, 100.0));
    assert_eq!(s.ambient, DVec3::splat(0.2));

    let l = &s.lights[0];
    assert_eq!(l.position, LightPosition::Directional(DVec3::Z));
    assert_eq!(l.ambient, DVec3::ZERO);
    assert_eq!(l.diffuse, DVec3::ONE);
    assert_eq!(l.specular, DVec3::ONE);
    assert_eq!(l.attenuation, DVec3::X);
    assert_eq!(l.spot_direction, DVec3::NEG_Z);
    assert_eq!(l.spot_exponent, 0.0);
    assert_eq!(l.spot_cutoff_deg, 180.0);
    assert_eq!(l.area, None);
    let l = &s.lights[1];
    assert_eq!(l.position, LightPosition::Point(DVec3::ZERO));
    assert_eq!(l.attenuation, DVec3::X);
    assert_eq!(l.spot_direction, DVec3::NEG_Z);
    assert_eq!(
        l.area,
        Some(Area {
            u: DVec3::X,
            v: DVec3::Z,
            samples: [4, 4],
            jitter: false,
        })
    );

    assert_eq!(s.materials.len(), 2);
    for m in &s.materials {
        assert_eq!(m.ambient, DVec3::splat(0.2));
        assert_eq!(m.diffuse, DVec3::splat(0.8));
        assert_eq!(m.specular, DVec3::ZERO);
        assert_eq!(m.emission, DVec3::ZERO);
        assert_eq!(m.shininess, DVec3::ZERO);
        assert_eq!(m.specular_weight, SpecularWeight::Constant);
    }
    assert_eq!(s.materials[1].name, "m");
    assert!(s.meshes.is_empty());

    let sources: Vec<&MeshSource> = d.meshes.iter().map(|m| &m.source).collect();
    assert_eq!(
        sources,
        [
            &MeshSource::Sphere {
                radius: 1.0,
                segments: 32,
                rings: 16
            },
            &MeshSource::Plane {
                size: [2.0, 2.0],
                subdivisions: [1, 1]
            },
            &MeshSource::Torus {
                major: 1.0,
                minor: 0.25,
                segments: 48,
                sides: 24
            },
            &MeshSource::Cube { size: 1.0 },
            &MeshSource::Teapot { subdivisions: 8 },
        ]
    );
    for m in &d.meshes {
        assert_eq!(m.normals, NormalRule::Auto);
        assert_eq!(m.translate, DVec3::ZERO);
        assert_eq!(m.rotate_deg, DVec3::ZERO);
        assert_eq!(m.scale, DVec3::ONE);
        assert_eq!(m.array_count, [1, 1, 1]);
        assert_eq!(m.array_spacing, DVec3::ZERO);
        assert_eq!((m.material, m.back_material), (0, 0));
    }

    // `format = 1` alone is a scene (no lights, materials or meshes).
    let d = ok("format = 1\n");
    assert!(d.scene.lights.is_empty() && d.meshes.is_empty());
    assert_eq!(d.scene.materials.len(), 1);
}

const EVERY_KEY: &str = r#"
format = 1

[output]
width = 640
height = 480
background = [0.1, 0.2, 0.3]
encoding = "srgb"
samples = 8

[render]
shading = "phong"
specular = "phong"
local_viewer = true
two_sided = true
cull = "front"
perspective_correct = false
shadows = true
clamp = false

[camera]
eye = [1.0, 2.0, 3.0]
target = [0.5, -0.5, 0.25]
up = [0.0, 0.0, 1.0]
ortho_height = 7.5
near = -2.0
far = 20.0

[ambient]
color = [0.3, 0.4, 0.5]

[[light]]
position = [1.0, 2.0, 3.0, 1.0]
ambient = [0.01, 0.02, 0.03]
diffuse = [0.4, 0.5, 0.6]
specular = [0.7, 0.8, 0.9]
attenuation = [0.5, 0.25, 0.125]
spot_direction = [0.0, -3.0, 0.0]
spot_exponent = 12.5
spot_cutoff_deg = 30.0
area = { u = [2.0, 0.0, 0.0], v = [0.0, 0.0, 3.0], samples = [3, 5], jitter = true }

[[light]]
position = [0.0, 0.0, -2.0, 0]
ambient = [0.1, 0.1, 0.1]
diffuse = [0.2, 0.2, 0.2]
specular = [0.3, 0.3, 0.3]

[[material]]
name = "first"
ambient = [0.11, 0.12, 0.13]
diffuse = [0.21, 0.22, 0.23]
specular = [0.31, 0.32, 0.33]
emission = [0.41, 0.42, 0.43]
shininess = [5.0, 6.0, 7.0]
specular_weight = "schlick"

[[material]]
name = "second"
shininess = 99.5

[[mesh]]
obj = "models/thing.obj"
material = "second"
back_material = "first"
normals = "face"
translate = [1.0, 2.0, 3.0]
rotate_deg = [10.0, 20.0, 30.0]
scale = [2.0, -3.0, 4.0]
array = { count = [2, 3, 4], spacing = [1.5, 2.5, 3.5] }

[[mesh]]
sphere = { radius = 2.5, segments = 7, rings = 5 }
normals = "average"
scale = 0.5

[[mesh]]
plane = { size = [3.0, 4.0], subdivisions = [5, 6] }

[[mesh]]
torus = { major = 2.0, minor = 0.5, segments = 9, sides = 11 }

[[mesh]]
cube = { size = 3.25 }

[[mesh]]
teapot = { subdivisions = 3 }
"#;

#[test]
fn every_key_is_read() {
    let d = ok(EVERY_KEY);
    let s = &d.scene;
    assert_eq!((s.output.width, s.output.height), (640, 480));
    assert_eq!(s.output.background, DVec3::new(0.1, 0.2, 0.3));
    assert_eq!(s.output.encoding, Encoding::Srgb);
    assert_eq!(s.output.samples, 8);

    let r = &s.render;
    assert_eq!(r.shading, Shading::Phong);
    assert_eq!(r.specular, SpecularModel::Phong);
    assert!(r.local_viewer && r.two_sided && r.shadows);
    assert_eq!(r.cull, Cull::Front);
    assert!(!r.perspective_correct && !r.clamp);

    let c = &s.camera;
    assert_eq!(c.eye, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(c.target, DVec3::new(0.5, -0.5, 0.25));
    assert_eq!(c.up, DVec3::Z);
    assert_eq!(c.projection, Projection::Orthographic { height: 7.5 });
    assert_eq!((c.near, c.far), (-2.0, 20.0));
    assert_eq!(s.ambient, DVec3::new(0.3, 0.4, 0.5));

    assert_eq!(s.lights.len(), 2);
    let l = &s.lights[0];
    assert_eq!(l.position, LightPosition::Point(DVec3::new(1.0, 2.0, 3.0)));
    assert_eq!(l.ambient, DVec3::new(0.01, 0.02, 0.03));
    assert_eq!(l.diffuse, DVec3::new(0.4, 0.5, 0.6));
    assert_eq!(l.specular, DVec3::new(0.7, 0.8, 0.9));
    assert_eq!(l.attenuation, DVec3::new(0.5, 0.25, 0.125));
    assert_eq!(l.spot_direction, DVec3::NEG_Y);
    assert_eq!(l.spot_exponent, 12.5);
    assert_eq!(l.spot_cutoff_deg, 30.0);
    assert_eq!(
        l.area,
        Some(Area {
            u: DVec3::new(2.0, 0.0, 0.0),
            v: DVec3::new(0.0, 0.0, 3.0),
            samples: [3, 5],
            jitter: true,
        })
    );
    let l = &s.lights[1];
    assert_eq!(l.position, LightPosition::Directional(DVec3::NEG_Z));
    assert_eq!(l.ambient, DVec3::splat(0.1));
    assert_eq!(l.diffuse, DVec3::splat(0.2));
    assert_eq!(l.specular, DVec3::splat(0.3));

    assert_eq!(s.materials.len(), 3);
    let m = &s.materials[1];
    assert_eq!(m.name, "first");
    assert_eq!(m.ambient, DVec3::new(0.11, 0.12, 0.13));
    assert_eq!(m.diffuse, DVec3::new(0.21, 0.22, 0.23));
    assert_eq!(m.specular, DVec3::new(0.31, 0.32, 0.33));
    assert_eq!(m.emission, DVec3::new(0.41, 0.42, 0.43));
    assert_eq!(m.shininess, DVec3::new(5.0, 6.0, 7.0));
    assert_eq!(m.specular_weight, SpecularWeight::Schlick);
    assert_eq!(s.materials[2].name, "second");
    assert_eq!(s.materials[2].shininess, DVec3::splat(99.5));

    assert_eq!(d.meshes.len(), 6);
    let m = &d.meshes[0];
    assert_eq!(
        m.source,
        MeshSource::Obj(Path::new(DIR).join("models/thing.obj"))
    );
    assert_eq!((m.material, m.back_material), (2, 1));
    assert_eq!(m.normals, NormalRule::Face);
    assert_eq!(m.translate, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(m.rotate_deg, DVec3::new(10.0, 20.0, 30.0));
    assert_eq!(m.scale, DVec3::new(2.0, -3.0, 4.0));
    assert_eq!(m.array_count, [2, 3, 4]);
    assert_eq!(m.array_spacing, DVec3::new(1.5, 2.5, 3.5));
    let m = &d.meshes[1];
    assert_eq!(
        m.source,
        MeshSource::Sphere {
            radius: 2.5,
            segments: 7,
            rings: 5
        }
    );
    assert_eq!(m.normals, NormalRule::Average);
    assert_eq!(m.scale, DVec3::splat(0.5));
    assert_eq!(
        d.meshes[2].source,
        MeshSource::Plane {
            size: [3.0, 4.0],
            subdivisions: [5, 6]
        }
    );
    assert_eq!(
        d.meshes[3].source,
        MeshSource::Torus {
            major: 2.0,
            minor: 0.5,
            segments: 9,
            sides: 11
        }
    );
    assert_eq!(d.meshes[4].source, MeshSource::Cube { size: 3.25 });
    assert_eq!(d.meshes[5].source, MeshSource::Teapot { subdivisions: 3 });
}

#[test]
fn bench_scenes_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("assets/scenes/bench exists") {
        let path = entry.expect("readable dir entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).expect("readable scene");
            if let Err(e) = parse_desc(&text, &path, &dir) {
                panic!("{} should parse: {e}", path.display());
            }
            names.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    names.sort();
    for want in [
        "bunny.toml",
        "directional-diffuse.toml",
        "fill.toml",
        "offscreen.toml",
        "overdraw-back.toml",
        "overdraw-front.toml",
        "sphere.toml",
        "stress.toml",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from assets/scenes/bench: {names:?}"
        );
    }

    let text = std::fs::read_to_string(dir.join("stress.toml")).expect("stress.toml");
    let d = parse_desc(&text, &dir.join("stress.toml"), &dir).expect("stress parses");
    assert_eq!((d.scene.output.width, d.scene.output.height), (3840, 2160));
    let copies: u32 = d
        .meshes
        .iter()
        .map(|m| m.array_count.iter().product::<u32>())
        .sum();
    assert_eq!(copies, 252, "the stress scene has 252 spheres");
    assert_eq!(
        d.meshes.iter().map(|m| m.material).collect::<Vec<_>>(),
        [1, 2, 3, 4]
    );

    let text = std::fs::read_to_string(dir.join("bunny.toml")).expect("bunny.toml");
    let d = parse_desc(&text, &dir.join("bunny.toml"), &dir).expect("bunny parses");
    assert_eq!(d.meshes[0].source, MeshSource::Obj(dir.join("bunny.obj")));
    assert_eq!(d.meshes[0].scale, DVec3::splat(0.28));
    assert_eq!(d.scene.lights.len(), 3);
}

#[test]
fn builtin_default_scene_parses() {
    let d = parse_desc(
        machband::scene::DEFAULT_SCENE,
        Path::new("<built-in default scene>"),
        Path::new("."),
    );
    if let Err(e) = d {
        panic!("the built-in default scene should parse: {e}");
    }
}
