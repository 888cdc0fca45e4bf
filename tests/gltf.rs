//! glTF 2.0 meshes (`gltf = "..."` in a `[[mesh]]`): the files of `tests/data/gltf/`
//! (written by `make.py` with pygltflib) loaded through scene text: node transforms
//! (TRS, matrix, a mirroring scale), normals from the file or by the rule, the material
//! mapping, one warning per kind of thing skipped.

use crate::common;

use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3};
use machband::Scene;
use machband::scene::SpecularWeight;

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf")
}

/// A scene of one `[[mesh]]` naming `file` of tests/data/gltf, with `extra` keys.
fn scene(file: &str, extra: &str) -> machband::Result<Scene> {
    let text = format!(
        "format = 1\n[[material]]\nname = \"grey\"\n[[mesh]]\ngltf = \"{file}\"\n{extra}\n"
    );
    Scene::from_str(&text, &data().join("scene.toml"), &data())
}

/// The cube of make.py: 24 vertices, 4 per face, the face's normal on each.
fn cube_corner(i: usize) -> (DVec3, DVec3) {
    let axis = i / 8;
    let sign = if (i / 4).is_multiple_of(2) { 1.0 } else { -1.0 };
    let mut n = DVec3::ZERO;
    n[axis] = sign;
    let (mut u, mut v) = (DVec3::ZERO, DVec3::ZERO);
    u[(axis + 1) % 3] = 1.0;
    v[(axis + 2) % 3] = 1.0;
    if sign < 0.0 {
        std::mem::swap(&mut u, &mut v);
    }
    let (a, b) = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)][i % 4];
    (0.5 * (n + a * u + b * v), n)
}

/// The cube vertex behind corner `i` of make.py's non-indexed cube (triangles (0, 1, 2),
/// (0, 2, 3) of each face's four).
fn make_py_flat(i: usize) -> usize {
    let face = i / 6;
    4 * face + [0, 1, 2, 0, 2, 3][i % 6]
}

/// Every triangle's face normal points away from `centre` (the winding is CCW from
/// outside), and every vertex normal is a unit vector on the triangle's side.
fn assert_outward(scene: &Scene, centre: DVec3) {
    for (k, mesh) in scene.meshes.iter().enumerate() {
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let n = mesh.face_normal(t);
            let c = tri
                .iter()
                .map(|&i| mesh.positions[i as usize])
                .sum::<DVec3>()
                / 3.0;
            assert!(
                n.dot(c - centre) > 0.0,
                "mesh {k} triangle {t}: face normal {n} points inwards (centroid {c})"
            );
            for &i in tri {
                let vn = mesh.normals[i as usize];
                assert!((vn.length() - 1.0).abs() < 1e-12, "normal {vn} is not unit");
                assert!(vn.dot(n) > 0.5, "vertex normal {vn} against face {n}");
            }
        }
    }
}

#[test]
fn a_glb_node_trs_places_the_cube_and_keeps_its_normals() {
    let s = scene("cube_trs.glb", "").expect("scene");
    assert_eq!(s.meshes.len(), 1, "one material: one mesh");
    let m = &s.meshes[0];
    assert_eq!((m.positions.len(), m.triangles.len()), (24, 12));
    let half = 30f64.to_radians() / 2.0;
    let q = [0.0, half.sin() as f32, 0.0, half.cos() as f32].map(f64::from);
    let world = DMat4::from_scale_rotation_translation(
        DVec3::new(1.5, 1.0, 0.75),
        DQuat::from_xyzw(q[0], q[1], q[2], q[3]),
        DVec3::new(0.25, -0.5, 0.0),
    );
    let normal_matrix = glam::DMat3::from_mat4(world).inverse().transpose();
    for i in 0..24 {
        let (p, n) = cube_corner(i);
        let want = world.transform_point3(p);
        let want_n = (normal_matrix * n).normalize();
        assert!(
            (m.positions[i] - want).length() < 1e-6,
            "vertex {i}: {} != {want}",
            m.positions[i]
        );
        assert!(
            (m.normals[i] - want_n).length() < 1e-6,
            "normal {i}: {} != {want_n}",
            m.normals[i]
        );
    }
    assert_outward(&s, DVec3::new(0.25, -0.5, 0.0));
    assert!(s.warnings.is_empty(), "warnings: {:?}", s.warnings);
}

#[test]
fn the_material_mapping_of_the_docs() {
    let s = scene("cube_trs.glb", "").expect("scene");
    let mat = &s.materials[s.meshes[0].material as usize];
    // base (0.75, 0.5, 0.25), metallic 0, roughness 0.5.
    let base = DVec3::new(0.75, 0.5, 0.25);
    assert_eq!(mat.name, "m0");
    assert_eq!(mat.ambient, base);
    assert_eq!(mat.diffuse, base, "(1 - metallic) * base");
    assert_eq!(mat.specular, DVec3::splat(0.04), "a dielectric's F0");
    assert_eq!(mat.shininess, DVec3::splat(30.0), "2 / r^4 - 2 at r = 0.5");
    assert_eq!(mat.emission, DVec3::ZERO);
    assert_eq!(mat.specular_weight, SpecularWeight::Schlick);
    assert_eq!(s.meshes[0].back_material, s.meshes[0].material);

    let s = scene("mirrored.gltf", "").expect("scene");
    let mat = &s.materials[s.meshes[0].material as usize];
    // base (0.25, 0.5, 1.0), metallic 1, roughness 0.25, emissive (0.0625, 0, 0).
    let base = DVec3::new(0.25, 0.5, 1.0);
    assert_eq!(mat.ambient, base);
    assert_eq!(mat.diffuse, DVec3::ZERO, "a metal has no diffuse term");
    assert_eq!(mat.specular, base, "a metal's F0 is its base colour");
    assert_eq!(mat.shininess, DVec3::splat(2.0 / 0.25f64.powi(4) - 2.0));
    assert_eq!(mat.emission, DVec3::new(0.0625, 0.0, 0.0));
}

#[test]
fn a_scene_material_wins_over_the_files() {
    let s = scene("cube_trs.glb", "material = \"grey\"").expect("scene");
    assert_eq!(s.meshes.len(), 1);
    assert_eq!(s.materials[s.meshes[0].material as usize].name, "grey");
    assert_eq!(s.materials.len(), 2, "no file material added");
}

#[test]
fn a_mirroring_child_node_reverses_the_winding_and_normals_follow_the_rule() {
    // Parent: a matrix translating by (0.5, 0.25, -0.5); child: scale (-1, 1, 1);
    // non-indexed triangles without NORMAL: "auto" averages (per vertex, unwelded: each
    // vertex gets its own triangle's normal).
    let s = scene("mirrored.gltf", "").expect("scene");
    let m = &s.meshes[0];
    assert_eq!((m.positions.len(), m.triangles.len()), (36, 12));
    assert_outward(&s, DVec3::new(0.5, 0.25, -0.5));
    let placed = |i: usize| {
        let p = cube_corner(make_py_flat(i)).0;
        DVec3::new(-p.x + 0.5, p.y + 0.25, p.z - 0.5)
    };
    // Triangle 0 (corners 0, 1, 2 of the file) reversed: 0, 2, 1.
    let t0 = m.triangles[0].map(|i| m.positions[i as usize]);
    assert_eq!(t0, [placed(0), placed(2), placed(1)], "reversed");
    for t in 0..12 {
        let n = m.face_normal(t);
        for &i in &m.triangles[t] {
            assert!((m.normals[i as usize] - n).length() < 1e-12);
        }
    }
    // The mesh's own transform goes on top of the file's.
    let moved = scene(
        "mirrored.gltf",
        "translate = [1.0, 0.0, 0.0]\nscale = [1.0, 1.0, -1.0]",
    )
    .expect("scene");
    assert_outward(&moved, DVec3::new(1.5, 0.25, 0.5));
}

#[test]
fn points_lines_morph_targets_and_skins_are_skipped_with_one_warning_each() {
    let s = scene("skipped.glb", "").expect("scene");
    assert_eq!(
        s.triangle_count(),
        12,
        "only the triangle primitive is drawn"
    );
    let file = data().join("skipped.glb").display().to_string();
    let w = &s.warnings;
    assert_eq!(w.len(), 4, "warnings: {w:#?}");
    for (line, what) in w.iter().zip(["points", "lines", "morph targets", "skins"]) {
        assert!(
            line.starts_with(&file) && line.contains(what),
            "{line:?} should name {file} and {what}"
        );
    }
    // The base shape: morph weights are not applied (the target moves y by 0.1).
    let top = s.meshes[0]
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f64::MIN, f64::max);
    assert_eq!(top, 0.5);
}

/// Renders scene file `name` of tests/data/gltf with the fast renderer (RGBA8).
fn render(name: &str) -> (Vec<u8>, u32, u32) {
    let s = Scene::load(&data().join(name)).expect(name);
    let image = machband::Renderer::new(2)
        .expect("pool")
        .render_frame(&s)
        .expect("render")
        .image;
    (
        image.to_rgba8(s.output.encoding),
        s.output.width,
        s.output.height,
    )
}

/// Each pygltflib file renders as the same scene in the TOML format: its geometry as an
/// OBJ, its node transform as translate/rotate_deg/scale, its material by the mapping of
/// the docs (make.py writes both). `mirrored` (exact transforms) is byte-identical; the
/// cube's rotation is an f32 quaternion against the format's f64 degrees (vertices
/// differ by ~1e-8), so a few edge pixels may flip and colours move by a level.
#[test]
fn third_party_files_render_as_their_toml_scenes() {
    for (name, max, mean) in [("mirrored", 0u8, 0.0), ("cube_trs", 2, 0.02)] {
        let (want, w, h) = render(&format!("{name}-obj.toml"));
        let (got, gw, gh) = render(&format!("{name}.toml"));
        assert_eq!((w, h), (gw, gh));
        let lit = want.chunks_exact(4).filter(|p| p[..3] != [0, 0, 0]).count();
        assert!(
            lit > 300,
            "{name}: only {lit} lit pixels: the test sees nothing"
        );
        let d = common::assert_images_close(name, &want, &got, w, h, max, mean);
        eprintln!(
            "{name}: max {} mean {:.6} differing {}",
            d.max, d.mean, d.count
        );
    }
}

#[test]
fn an_embedded_data_uri_buffer_reads_as_its_bin_file() {
    // Khronos' Box sample, its buffer as a base64 data: URI and as a .bin beside it.
    let embedded = Scene::from_gltf(&data().join("khronos/Box-embedded.gltf")).expect("embedded");
    let separate = Scene::from_gltf(&data().join("khronos/Box.gltf")).expect("separate");
    assert!(embedded.warnings.is_empty(), "{:?}", embedded.warnings);
    assert_eq!(embedded.triangle_count(), 12);
    assert_eq!(embedded.meshes.len(), separate.meshes.len());
    for (a, b) in embedded.meshes.iter().zip(&separate.meshes) {
        assert_eq!((&a.positions, &a.normals), (&b.positions, &b.normals));
        assert_eq!(a.triangles, b.triangles);
    }
    let mut r = machband::Renderer::new(1).expect("renderer");
    let (mut e, mut s) = (embedded, separate);
    (
        e.output.width,
        e.output.height,
        s.output.width,
        s.output.height,
    ) = (32, 24, 32, 24);
    let (a, b) = (
        r.render_rgba8(&e).expect("render"),
        r.render_rgba8(&s).expect("render"),
    );
    assert!(a.pixels == b.pixels, "the two Boxes render differently");
}

#[test]
fn khr_materials_emissive_strength_scales_the_emission() {
    let dir = std::env::temp_dir().join(format!("machband-gltf-{}-emissive", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let boxed = std::fs::read_to_string(data().join("khronos/Box-embedded.gltf")).expect("Box");
    let with = |material: &str| {
        let text = boxed.replace(
            r#""pbrMetallicRoughness""#,
            &format!(r#"{material}, "pbrMetallicRoughness""#),
        );
        let text = text.replacen(
            r#""asset""#,
            r#""extensionsUsed": ["KHR_materials_emissive_strength"], "extensionsRequired": ["KHR_materials_emissive_strength"], "asset""#,
            1,
        );
        let path = dir.join("e.gltf");
        std::fs::write(&path, text).expect("write");
        Scene::from_gltf(&path)
    };
    let factor = r#""emissiveFactor": [0.5, 0.25, 0.0]"#;
    let strength = |s: &str| {
        format!(
            r#"{factor}, "extensions": {{"KHR_materials_emissive_strength": {{"emissiveStrength": {s}}}}}"#
        )
    };
    let plain = with(factor).expect("plain");
    let strong = with(&strength("4.0")).expect("strong");
    assert!(
        strong.warnings.is_empty(),
        "a required, supported extension: {:?}",
        strong.warnings
    );
    let emission = |s: &Scene| s.materials[s.meshes[0].material as usize].emission;
    assert_eq!(emission(&plain), DVec3::new(0.5, 0.25, 0.0));
    assert_eq!(emission(&strong), DVec3::new(2.0, 1.0, 0.0));
    let e = with(&strength("-1.0")).expect_err("a negative strength");
    let line = e.to_string();
    assert!(
        line.contains("materials[0].extensions.KHR_materials_emissive_strength"),
        "{line}"
    );
}

/// Writes `json` as q.gltf and `bin` as q.bin in a fresh temp folder named `test`, and
/// loads it as a whole scene.
fn load_json(test: &str, json: &str, bin: &[u8]) -> machband::Result<Scene> {
    let dir = std::env::temp_dir().join(format!("machband-gltf-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("q.gltf"), json).expect("write gltf");
    std::fs::write(dir.join("q.bin"), bin).expect("write bin");
    Scene::from_gltf(&dir.join("q.gltf"))
}

/// One triangle: `attributes`, `accessors` and `views` spliced in, buffer q.bin of `len`.
fn triangle_json(attributes: &str, accessors: &str, views: &str, len: usize) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_mesh_quantization"],
"extensionsRequired":["KHR_mesh_quantization"],"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0,"scale":[2,2,2]}}],"meshes":[{{"primitives":[{{"attributes":{{{attributes}}}}}]}}],
"buffers":[{{"uri":"q.bin","byteLength":{len}}}],"bufferViews":[{views}],"accessors":[{accessors}]}}"#
    )
}

#[test]
fn khr_mesh_quantization_normalized_shorts_and_bytes() {
    // POSITION: normalized i16 VEC3 at stride 8; NORMAL: normalized i8 VEC3 at stride 4.
    let q = [(0i16, 0i16, 0i16), (32767, 0, 0), (0, 16384, -32768)];
    let mut bin = Vec::new();
    for (x, y, z) in q {
        for c in [x, y, z, 0] {
            bin.extend(c.to_le_bytes());
        }
    }
    for _ in 0..3 {
        bin.extend([0u8, 0, 127, 0]);
    }
    let json = triangle_json(
        r#""POSITION":0,"NORMAL":1"#,
        r#"{"bufferView":0,"componentType":5122,"normalized":true,"count":3,"type":"VEC3","min":[0,0,-1],"max":[1,1,0]},
{"bufferView":1,"componentType":5120,"normalized":true,"count":3,"type":"VEC3"}"#,
        r#"{"buffer":0,"byteOffset":0,"byteLength":24,"byteStride":8},{"buffer":0,"byteOffset":24,"byteLength":12,"byteStride":4}"#,
        36,
    );
    let s = load_json("quantized", &json, &bin).expect("a quantized file loads");
    let unquantized = |c: i16| (f64::from(c) / 32767.0).max(-1.0) * 2.0;
    let expected: Vec<DVec3> = q
        .iter()
        .map(|&(x, y, z)| DVec3::new(unquantized(x), unquantized(y), unquantized(z)))
        .collect();
    assert_eq!(s.meshes[0].positions, expected);
    assert_eq!(s.meshes[0].positions[2].z, -2.0, "-32768 normalizes to -1");
    assert_eq!(s.meshes[0].normals, vec![DVec3::Z; 3]);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn sparse_accessors_substitute_over_their_base_or_zeros() {
    // Base: three float positions, of which the sparse part replaces element 2.
    let base = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 9.0, 9.0, 9.0];
    let mut bin: Vec<u8> = base.iter().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend(2u16.to_le_bytes());
    bin.extend([0u8; 2]);
    bin.extend([0.0f32, 1.0, 0.0].iter().flat_map(|f| f.to_le_bytes()));
    let views = r#"{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":2},
{"buffer":0,"byteOffset":40,"byteLength":12}"#;
    let sparse = r#""sparse":{"count":1,"indices":{"bufferView":1,"componentType":5123},"values":{"bufferView":2}}"#;
    let over_base = format!(
        r#"{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0],{sparse}}}"#
    );
    let s = load_json(
        "sparse",
        &triangle_json(r#""POSITION":0"#, &over_base, views, 52),
        &bin,
    )
    .expect("a sparse accessor loads");
    let expected = [
        DVec3::ZERO,
        DVec3::new(2.0, 0.0, 0.0),
        DVec3::new(0.0, 2.0, 0.0),
    ];
    assert_eq!(s.meshes[0].positions, expected);
    // Without a bufferView the base is zeros: element 1 stays at the origin.
    let over_zeros = format!(
        r#"{{"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,1,0],{sparse}}}"#
    );
    let s = load_json(
        "sparse-zeros",
        &triangle_json(r#""POSITION":0"#, &over_zeros, views, 52),
        &bin,
    )
    .expect("a sparse accessor without a bufferView loads");
    assert_eq!(
        s.meshes[0].positions,
        [DVec3::ZERO, DVec3::ZERO, DVec3::new(0.0, 2.0, 0.0)]
    );
    // A sparse index past the elements is an error naming the accessor.
    let mut bad = bin.clone();
    bad[36..38].copy_from_slice(&7u16.to_le_bytes());
    let e = load_json(
        "sparse-bad",
        &triangle_json(r#""POSITION":0"#, &over_base, views, 52),
        &bad,
    )
    .expect_err("an index past the elements");
    let line = e.to_string();
    assert!(
        line.contains("accessors[0]") && line.contains("sparse.indices: element 0 is 7"),
        "{line}"
    );
}

#[test]
fn compressed_geometry_is_an_error_naming_the_extension() {
    let dir = std::env::temp_dir().join(format!("machband-gltf-{}-draco", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let boxed = std::fs::read_to_string(data().join("khronos/Box-embedded.gltf")).expect("Box");
    for name in ["KHR_draco_mesh_compression", "EXT_meshopt_compression"] {
        let required =
            format!(r#""extensionsUsed": ["{name}"], "extensionsRequired": ["{name}"], "asset""#);
        let path = dir.join("c.gltf");
        std::fs::write(&path, boxed.replacen(r#""asset""#, &required, 1)).expect("write");
        let line = Scene::from_gltf(&path).expect_err("compressed").to_string();
        assert!(
            line.contains("c.gltf") && line.contains("extensionsRequired") && line.contains(name),
            "{line}"
        );
    }
}
