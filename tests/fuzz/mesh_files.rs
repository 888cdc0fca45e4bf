//! The `gltf_loader` and `mtl_loader` fuzz targets' input: bytes split into mesh files
//! (a glTF as `.glb`, and as `.gltf` JSON with its `.bin` buffer; an OBJ with its MTL
//! library), written into a folder and loaded through a scene file that names them, the
//! public loading path. Shared by the fuzz targets and by `tests/fuzz_regressions.rs`,
//! which replays every committed input through the same code.

use std::path::Path;

/// `data` up to its first NUL byte, and the rest after it (empty without one).
fn split(data: &[u8]) -> (&[u8], &[u8]) {
    match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[]),
    }
}

/// Loads `mesh_key = "file"` from `dir` under each normal rule: `Ok` when the loader
/// returns a scene, or an error whose message names one of `names` (the files written);
/// an error that names none of them is reported.
fn load(dir: &Path, mesh: &str, names: &[&str], extra: &str) -> Result<(), String> {
    for rule in ["auto", "average", "face"] {
        let text = format!(
            "format = 1\n[output]\nwidth = 4\nheight = 4\n[[mesh]]\n{mesh}\nnormals = \"{rule}\"\n{extra}"
        );
        if let Err(e) = machband::Scene::from_str(&text, &dir.join("fuzz.toml"), dir) {
            let msg = e.to_string();
            if !names.iter().any(|n| msg.contains(n)) {
                return Err(format!("an error naming none of {names:?}: {msg}\n{text}"));
            }
        }
    }
    Ok(())
}

/// The `gltf_loader` input: all of `data` as `m.glb`; up to its first NUL as `m.gltf`
/// (JSON), the rest as `m.bin` (the buffer the seeds' JSON names). Each is loaded.
pub fn load_gltf(data: &[u8], dir: &Path) -> Result<(), String> {
    let (json, bin) = split(data);
    for (name, bytes) in [("m.glb", data), ("m.gltf", json), ("m.bin", bin)] {
        if std::fs::write(dir.join(name), bytes).is_err() {
            return Ok(());
        }
    }
    load(dir, "gltf = \"m.glb\"", &["m.glb"], "")?;
    load(dir, "gltf = \"m.gltf\"", &["m.gltf", "m.bin"], "")
}

/// The `mtl_loader` input: up to its first NUL as `m.obj`, the rest as `m.mtl` (the
/// library the seeds' `mtllib` names). Loaded with the OBJ's materials (the mesh names
/// none) and with a material of the scene's (the MTL is then not read).
pub fn load_obj_mtl(data: &[u8], dir: &Path) -> Result<(), String> {
    let (obj, mtl) = split(data);
    for (name, bytes) in [("m.obj", obj), ("m.mtl", mtl)] {
        if std::fs::write(dir.join(name), bytes).is_err() {
            return Ok(());
        }
    }
    let names = ["m.obj", "m.mtl"];
    load(dir, "obj = \"m.obj\"", &names, "")?;
    load(
        dir,
        "obj = \"m.obj\"\nmaterial = \"s\"",
        &names,
        "[[material]]\nname = \"s\"\n",
    )
}
