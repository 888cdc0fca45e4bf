//! Bad glTF input: each malformed, truncated, out-of-range, non-finite or missing piece
//! gives an error naming the file and the JSON path or index, never a panic. The files
//! are one triangle written to a temp dir and changed one piece at a time.

use std::path::{Path, PathBuf};

use machband::{Error, Scene};

fn tempdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("machband-gltf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Three positions (f32 x 9) then three u16 indices: 42 bytes.
fn bin(positions: [f32; 9], indices: [u16; 3]) -> Vec<u8> {
    let mut b: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
    b.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    b
}

const TRIANGLE: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

/// The glTF JSON of one indexed triangle with `nodes`, `count` positions and `uri`, `len`.
fn json(nodes: &str, count: u32, uri: &str, len: u32) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":{nodes},
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"buffers":[{{"uri":"{uri}","byteLength":{len}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#
    )
}

const NODES: &str = r#"[{"mesh":0}]"#;

/// Loads a scene naming `t.gltf` in `dir` after writing `gltf` and `bytes` as t.bin.
fn load(dir: &Path, gltf: &str, bytes: &[u8]) -> machband::Result<Scene> {
    std::fs::write(dir.join("t.gltf"), gltf).expect("write gltf");
    std::fs::write(dir.join("t.bin"), bytes).expect("write bin");
    load_file(dir, "t.gltf")
}

fn load_file(dir: &Path, name: &str) -> machband::Result<Scene> {
    let text = format!("format = 1\n[[mesh]]\ngltf = \"{name}\"\n");
    Scene::from_str(&text, &dir.join("scene.toml"), dir)
}

/// The error's line, which must name the file and contain every one of `parts`.
fn assert_error(r: machband::Result<Scene>, file: &Path, parts: &[&str]) {
    let e = match r {
        Ok(_) => panic!(
            "{} loaded; expected an error with {parts:?}",
            file.display()
        ),
        Err(e) => e,
    };
    let line = e.to_string();
    assert!(
        line.contains(&file.display().to_string()),
        "{line:?} does not name {}",
        file.display()
    );
    for p in parts {
        assert!(line.contains(p), "{line:?} does not contain {p:?}");
    }
}

#[test]
fn the_unchanged_triangle_loads() {
    let dir = tempdir("ok");
    let s = load(
        &dir,
        &json(NODES, 3, "t.bin", 42),
        &bin(TRIANGLE, [0, 1, 2]),
    )
    .expect("ok");
    assert_eq!(s.triangle_count(), 1);
}

#[test]
fn malformed_json_names_the_line() {
    let dir = tempdir("json");
    let text = json(NODES, 3, "t.bin", 42);
    let r = load(&dir, &text[..text.len() / 2], &bin(TRIANGLE, [0, 1, 2]));
    assert!(
        matches!(&r, Err(Error::Mesh { line, .. }) if *line > 0),
        "expected a line: {r:?}"
    );
    assert_error(r, &dir.join("t.gltf"), &["malformed glTF JSON"]);
}

#[test]
fn every_truncation_of_a_glb_is_an_error_not_a_panic() {
    let dir = tempdir("glb");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf/cube_trs.glb");
    let whole = std::fs::read(data).expect("cube_trs.glb");
    let file = dir.join("cut.glb");
    for len in 0..whole.len() {
        std::fs::write(&file, &whole[..len]).expect("write");
        assert_error(load_file(&dir, "cut.glb"), &file, &[]);
    }
    let r = load_file(&dir, "cut.glb");
    assert_error(r, &file, &["GLB"]);
}

#[test]
fn an_index_past_the_vertices() {
    let dir = tempdir("index");
    let r = load(
        &dir,
        &json(NODES, 3, "t.bin", 42),
        &bin(TRIANGLE, [0, 7, 2]),
    );
    assert_error(
        r,
        &dir.join("t.gltf"),
        &[
            "meshes[0].primitives[0].indices",
            "accessors[1]",
            "element 1 is 7",
        ],
    );
}

#[test]
fn an_accessor_index_past_the_accessors() {
    let dir = tempdir("accessor-index");
    let text = json(NODES, 3, "t.bin", 42).replace(r#""POSITION":0"#, r#""POSITION":9"#);
    let r = load(&dir, &text, &bin(TRIANGLE, [0, 1, 2]));
    assert_error(
        r,
        &dir.join("t.gltf"),
        &["meshes[0].primitives[0].attributes"],
    );
}

#[test]
fn an_accessor_past_its_buffer_view() {
    let dir = tempdir("accessor-range");
    let r = load(
        &dir,
        &json(NODES, 30, "t.bin", 42),
        &bin(TRIANGLE, [0, 1, 2]),
    );
    assert_error(
        r,
        &dir.join("t.gltf"),
        &["accessors[0]", "outside bufferViews[0]"],
    );
}

#[test]
fn non_finite_positions_and_transforms() {
    let dir = tempdir("nan");
    let mut p = TRIANGLE;
    p[4] = f32::NAN;
    let r = load(&dir, &json(NODES, 3, "t.bin", 42), &bin(p, [0, 1, 2]));
    assert_error(
        r,
        &dir.join("t.gltf"),
        &["attributes.POSITION", "element 1 is not finite"],
    );
    p[4] = f32::INFINITY;
    let r = load(&dir, &json(NODES, 3, "t.bin", 42), &bin(p, [0, 1, 2]));
    assert_error(r, &dir.join("t.gltf"), &["element 1 is not finite"]);
    // 1e39 is past f32's range: infinite once read.
    let nodes = r#"[{"mesh":0,"translation":[1e39,0,0]}]"#;
    let r = load(
        &dir,
        &json(nodes, 3, "t.bin", 42),
        &bin(TRIANGLE, [0, 1, 2]),
    );
    assert_error(r, &dir.join("t.gltf"), &["nodes[0]", "not finite"]);
}

#[test]
fn a_missing_or_short_buffer_file() {
    let dir = tempdir("buffer");
    let r = load(
        &dir,
        &json(NODES, 3, "gone.bin", 42),
        &bin(TRIANGLE, [0, 1, 2]),
    );
    assert_error(r, &dir.join("t.gltf"), &["buffers[0].uri", "gone.bin"]);
    let r = load(
        &dir,
        &json(NODES, 3, "t.bin", 100),
        &bin(TRIANGLE, [0, 1, 2]),
    );
    assert_error(
        r,
        &dir.join("t.gltf"),
        &["buffers[0].byteLength", "42 bytes"],
    );
    // Malformed data: URIs (base64 ones are read: tests/gltf.rs).
    for (uri, part) in [
        ("data:application/octet-stream,AAAA", "not base64"),
        ("data:application/octet-stream;base64", "without a ','"),
        (
            "data:application/octet-stream;base64,AA*A",
            "byte 2 of its base64 data is '*'",
        ),
        ("data:application/octet-stream;base64,AAAAA", "cut short"),
    ] {
        let r = load(&dir, &json(NODES, 3, uri, 3), &[]);
        assert_error(r, &dir.join("t.gltf"), &["buffers[0].uri", part]);
    }
}

#[test]
fn a_node_cycle() {
    let dir = tempdir("cycle");
    let nodes = r#"[{"mesh":0,"children":[1]},{"children":[0]}]"#;
    let r = load(
        &dir,
        &json(nodes, 3, "t.bin", 42),
        &bin(TRIANGLE, [0, 1, 2]),
    );
    assert_error(r, &dir.join("t.gltf"), &["nodes["]);
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let dir = tempdir("missing");
    let r = load_file(&dir, "nothere.glb");
    assert!(matches!(r, Err(Error::Io { .. })), "{r:?}");
    assert_error(r, &dir.join("nothere.glb"), &[]);
}
