//! The glTF 2.0 reader: takes a `.gltf` (with its `.bin` buffers) or `.glb` file's path,
//! gives its object-space [`Geometry`]: the triangles of every mesh its scene's node
//! hierarchy places, in the file's space (node transforms applied), with the file's
//! normals where every primitive has them, its materials mapped onto the lighting model
//! (`docs/scene-format.md`, glTF), and one warning line per kind of thing skipped.
//!
//! Read: the default scene (else the first, else every root node), each node's matrix or
//! TRS composed from the root down (a node whose transform mirrors reverses its
//! triangles' order so faces stay counter-clockwise from the front), primitives of mode
//! triangles, strip and fan, indexed or not, `POSITION` and `NORMAL` (VEC3 of floats, or
//! of `KHR_mesh_quantization`'s bytes and shorts; sparse accessors too: decoded by
//! [`super::gltf_accessor`]), buffers in files, the GLB chunk or base64 `data:` URIs, and
//! the material factors (`KHR_materials_emissive_strength` included). Skipped with a
//! warning: points and lines, morph targets, skins (drawn in the bind pose), textures,
//! required extensions other than [`SUPPORTED_EXTENSIONS`]. Errors name the file and the
//! JSON path or index: malformed JSON or GLB (a `NaN` or `Infinity` by its JSON path), a
//! glTF that fails validation (the crate's JSON paths), a buffer that is missing, short
//! or a malformed `data:` URI, an accessor whose bytes lie outside its buffer or of the
//! wrong type, an index past the primitive's vertices, a non-finite value, a node cycle.
//! A zero normal that "auto" would use is one warning line with a count: its vertices get
//! the averaged normal of their faces.

use std::path::Path;

use glam::{DMat3, DMat4, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};

use super::geometry::{Geometry, NO_MATERIAL, average_normals, check_counts, unit};
use super::gltf_accessor;
use super::{Material, SpecularWeight};
use crate::{Error, Result};

/// Names the file in errors.
pub(super) struct Source<'a> {
    pub path: &'a Path,
}

impl Source<'_> {
    /// An error at `where_` (a JSON path such as `meshes[0].primitives[1].indices`).
    pub fn err(&self, where_: &str, message: impl std::fmt::Display) -> Error {
        Error::Mesh {
            file: self.path.to_path_buf(),
            line: 0,
            message: format!("{where_}: {message}"),
        }
    }
}

/// The extensions read; another in `extensionsRequired` is a warning (drawn without it).
const SUPPORTED_EXTENSIONS: [&str; 3] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_mesh_quantization",
];

/// Required extensions that compress the geometry: no maintained decoder crate serves
/// (the data lies in the extension's own buffer views), so a file that needs one is an
/// error naming it rather than a mesh drawn from missing data.
const COMPRESSION_EXTENSIONS: [&str; 3] = [
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

fn refuse_compression(src: &Source, doc: &gltf::Document) -> Result<()> {
    match doc
        .extensions_required()
        .find(|e| COMPRESSION_EXTENSIONS.contains(e))
    {
        Some(name) => Err(src.err(
            "extensionsRequired",
            format!(
                "{name}: compressed geometry is not supported; write the file uncompressed \
                 (e.g. `gltf-transform copy`, or gltfpack without -c)"
            ),
        )),
        None => Ok(()),
    }
}

/// What is gathered while walking the nodes.
struct Walk<'a> {
    src: &'a Source<'a>,
    buffers: Vec<Vec<u8>>,
    corner_normals: bool,
    geometry: Geometry,
    normals: Vec<DVec3>,
    /// Primitives drawn without a `NORMAL`.
    without_normals: usize,
    /// Vertices whose `NORMAL` is a zero vector, and the first one's accessor and element.
    zero_normals: Vec<u32>,
    first_zero_normal: Option<(String, usize)>,
    primitives: usize,
    skipped_modes: Vec<&'static str>,
    morph_targets: usize,
    skins: usize,
}

/// Reads a glTF file (see the module's documentation). With `corner_normals` and a
/// `NORMAL` on every triangle primitive, vertices carry the file's normals (transformed
/// by the inverse transpose, normalised); otherwise none. With `materials`, each
/// triangle names its primitive's material (mapped by [`material`]), or none.
pub(crate) fn load_gltf(path: &Path, corner_normals: bool, materials: bool) -> Result<Geometry> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let src = Source { path };
    let file = parse(&src, &bytes)?;
    let buffers = read_buffers(&src, &file)?;
    let doc = &file.document;
    refuse_compression(&src, doc)?;
    let mut walk = Walk {
        src: &src,
        buffers,
        corner_normals,
        geometry: Geometry::default(),
        normals: Vec::new(),
        without_normals: 0,
        zero_normals: Vec::new(),
        first_zero_normal: None,
        primitives: 0,
        skipped_modes: Vec::new(),
        morph_targets: 0,
        skins: 0,
    };
    visit_nodes(&src, doc, &mut |node, world| walk.node(node, world))?;
    let mut g = walk.finish(doc, materials)?;
    if !materials {
        g.triangle_materials.clear();
    }
    Ok(g)
}

/// The file's JSON and BIN chunk, validated (every index into the file's arrays in
/// range, the schema's required keys present).
/// A required extension the crate does not read is no error here: [`Walk::finish`]
/// warns of it (and what it changes that the reader needs fails on its own, e.g. a
/// compressed accessor without a buffer view).
pub(super) fn parse(src: &Source, bytes: &[u8]) -> Result<gltf::Gltf> {
    let file = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| match e {
        gltf::Error::Deserialize(j) => non_number_error(src, bytes, &j)
            .unwrap_or_else(|| container_error(src, gltf::Error::Deserialize(j))),
        e => container_error(src, e),
    })?;
    check_position_indices(src, file.document.as_json())?;
    let mut errors = Vec::new();
    gltf::json::validation::Validate::validate(
        file.document.as_json(),
        file.document.as_json(),
        gltf::json::Path::new,
        &mut |path, error| {
            let path = path();
            let extension = error == gltf::json::validation::Error::Unsupported
                && path.as_str().starts_with("extensionsRequired");
            if !extension {
                errors.push((path, error));
            }
        },
    );
    if !errors.is_empty() {
        return Err(container_error(src, gltf::Error::Validation(errors)));
    }
    Ok(file)
}

/// An error where a `POSITION` names an accessor past the file's: gltf-json 1.4.1's
/// validation indexes the accessors with it before it checks it (and panics).
fn check_position_indices(src: &Source, root: &gltf::json::Root) -> Result<()> {
    let positions = gltf::json::validation::Checked::Valid(Semantic::Positions);
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(i) = prim.attributes.get(&positions)
                && i.value() >= root.accessors.len()
            {
                return Err(src.err(
                    &format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                    format!(
                        "accessor {} is past the file's {} accessors",
                        i.value(),
                        root.accessors.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The malformed-file error of the crate, with its JSON path or line.
fn container_error(src: &Source, e: gltf::Error) -> Error {
    match e {
        gltf::Error::Validation(list) => {
            let (path, what) = &list[0];
            let more = match list.len() {
                1 => String::new(),
                n => format!(" (and {} more problems)", n - 1),
            };
            // gltf-json names the extension's key in camel case; the file spells it so.
            let path = path
                .to_string()
                .replace("khrLightsPunctual", "KHR_lights_punctual");
            src.err(&path, format!("{what}{more}"))
        }
        gltf::Error::Deserialize(j) => Error::Mesh {
            file: src.path.to_path_buf(),
            line: j.line(),
            message: format!("malformed glTF JSON: {j}"),
        },
        gltf::Error::Binary(b) => src.err("GLB", format!("malformed GLB container: {b}")),
        other => src.err("(file)", other),
    }
}

/// Where the JSON fails at a `NaN` or `Infinity` (which JSON has no spelling for, and
/// Python's `json` module writes): the error naming the file and the value's JSON path
/// (`extensions.KHR_lights_punctual.lights[0].color[1]`) with the line. `None` for any
/// other syntax error.
fn non_number_error(src: &Source, bytes: &[u8], j: &gltf::json::Error) -> Option<Error> {
    // A GLB's JSON is its first chunk; serde's line and column count in that chunk.
    let json = match bytes.get(..4) {
        Some(b"glTF") => {
            let len = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
            bytes.get(20..20usize.checked_add(len)?)?
        }
        _ => bytes,
    };
    let line_start = if j.line() <= 1 {
        0
    } else {
        let mut newlines = json.iter().enumerate().filter(|&(_, &b)| b == b'\n');
        newlines.nth(j.line() - 2)?.0 + 1
    };
    // serde's column is of the byte where it stopped (1-based), inside the token.
    let mut at = (line_start + j.column().saturating_sub(1)).min(json.len());
    while at > 0
        && json
            .get(at - 1)
            .is_some_and(|b| b.is_ascii_alphabetic() || *b == b'-')
    {
        at -= 1;
    }
    let token = ["NaN", "-Infinity", "Infinity", "-NaN"]
        .into_iter()
        .find(|t| {
            json.get(at..)
                .is_some_and(|rest| rest.starts_with(t.as_bytes()))
        })?;
    let path = json_path_at(json, at)?;
    Some(Error::Mesh {
        file: src.path.to_path_buf(),
        line: j.line(),
        message: format!(
            "{path}: {token} is not a number JSON can hold (expected a finite number)"
        ),
    })
}

/// The JSON path (`a.b[2].c`) of the value that starts at byte `at` of `json`, found by
/// scanning the text before it (objects' keys and arrays' element counts).
fn json_path_at(json: &[u8], at: usize) -> Option<String> {
    enum Level {
        Object(String),
        Array(usize),
    }
    let mut stack: Vec<Level> = Vec::new();
    let mut i = 0;
    let mut last_string = String::new();
    while i < at {
        match json[i] {
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < at && json[i] != b'"' {
                    i += if json[i] == b'\\' { 2 } else { 1 };
                }
                last_string = String::from_utf8_lossy(json.get(start..i)?).into_owned();
            }
            b'{' => stack.push(Level::Object(String::new())),
            b'[' => stack.push(Level::Array(0)),
            b'}' | b']' => {
                stack.pop();
            }
            b':' => {
                if let Some(Level::Object(key)) = stack.last_mut() {
                    *key = std::mem::take(&mut last_string);
                }
            }
            b',' => {
                if let Some(Level::Array(n)) = stack.last_mut() {
                    *n += 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    let mut path = String::new();
    for level in &stack {
        match level {
            Level::Object(key) if path.is_empty() => path.push_str(key),
            Level::Object(key) => {
                path.push('.');
                path.push_str(key);
            }
            Level::Array(n) => path.push_str(&format!("[{n}]")),
        }
    }
    (!path.is_empty()).then_some(path)
}

/// Every buffer's bytes: the GLB's BIN chunk, or a file beside the glTF; each at least
/// its declared length.
fn read_buffers(src: &Source, file: &gltf::Gltf) -> Result<Vec<Vec<u8>>> {
    let dir = src.path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for buffer in file.document.buffers() {
        let key = format!("buffers[{}]", buffer.index());
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => file
                .blob
                .clone()
                .ok_or_else(|| src.err(&key, "refers to the GLB's BIN chunk, which is absent"))?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                data_uri(uri).map_err(|m| src.err(&format!("{key}.uri"), m))?
            }
            gltf::buffer::Source::Uri(uri) => {
                let name = percent_decode(uri);
                let file = dir.join(&name);
                std::fs::read(&file).map_err(|e| {
                    src.err(&format!("{key}.uri"), format!("{}: {e}", file.display()))
                })?
            }
        };
        if data.len() < buffer.length() {
            return Err(src.err(
                &format!("{key}.byteLength"),
                format!(
                    "is {}, but the buffer holds {} bytes",
                    buffer.length(),
                    data.len()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// The bytes of a `data:` URI (RFC 2397) in base64 (RFC 4648, the standard alphabet,
/// padding optional), as three.js and Blender write a `.gltf`'s embedded buffers.
fn data_uri(uri: &str) -> std::result::Result<Vec<u8>, String> {
    let (header, payload) = uri
        .split_once(',')
        .ok_or("is a data: URI without a ',' before its data")?;
    if !header.ends_with(";base64") {
        return Err("is a data: URI that is not base64 (expected data:...;base64,...)".into());
    }
    let sextet = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let digits = payload.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(digits.len() / 4 * 3 + 2);
    let (mut acc, mut bits) = (0u32, 0);
    for (i, &c) in digits.iter().enumerate() {
        let v = sextet(c).ok_or_else(|| {
            format!(
                "data: URI: byte {} of its base64 data is {:?}, not a base64 digit",
                i, c as char
            )
        })?;
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    if digits.len() % 4 == 1 {
        return Err("data: URI: its base64 data is cut short (a lone last digit)".into());
    }
    Ok(out)
}

/// A relative URI's `%XX` escapes decoded (as bytes; invalid escapes kept as they are).
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The nodes to draw from: the default scene's, the first scene's, or every node that is
/// no node's child.
fn root_nodes(doc: &gltf::Document) -> Vec<gltf::Node<'_>> {
    if let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) {
        return scene.nodes().collect();
    }
    let mut child = vec![false; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            child[c.index()] = true;
        }
    }
    doc.nodes().filter(|n| !child[n.index()]).collect()
}

/// Calls `f` with every node the file's scene places ([`root_nodes`]) and its world
/// transform (each node's matrix or TRS composed from the root down), depth first,
/// children in file order: the one order of meshes, cameras and lights. An error for a
/// cycle in the hierarchy or a non-finite transform, or the first of `f`'s.
pub(super) fn visit_nodes<'d>(
    src: &Source,
    doc: &'d gltf::Document,
    f: &mut dyn FnMut(&gltf::Node<'d>, DMat4) -> Result<()>,
) -> Result<()> {
    fn visit<'d>(
        src: &Source,
        node: &gltf::Node<'d>,
        parent: DMat4,
        path: &mut Vec<usize>,
        f: &mut dyn FnMut(&gltf::Node<'d>, DMat4) -> Result<()>,
    ) -> Result<()> {
        let key = format!("nodes[{}]", node.index());
        if path.contains(&node.index()) {
            return Err(src.err(&key, "the node hierarchy has a cycle"));
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
        if !local.is_finite() {
            return Err(src.err(&key, "its matrix or TRS is not finite"));
        }
        let world = parent * local;
        f(node, world)?;
        path.push(node.index());
        for child in node.children() {
            visit(src, &child, world, path, f)?;
        }
        path.pop();
        Ok(())
    }
    for node in root_nodes(doc) {
        visit(src, &node, DMat4::IDENTITY, &mut Vec::new(), f)?;
    }
    Ok(())
}

impl Walk<'_> {
    /// Draws `node`'s mesh (if any) under `world`, its transform.
    fn node(&mut self, node: &gltf::Node, world: DMat4) -> Result<()> {
        if node.skin().is_some() {
            self.skins += 1;
        }
        if let Some(mesh) = node.mesh() {
            for p in mesh.primitives() {
                self.primitive(&mesh, &p, world)?;
            }
        }
        Ok(())
    }

    /// Appends one primitive's triangles under `world`.
    fn primitive(&mut self, mesh: &gltf::Mesh, p: &gltf::Primitive, world: DMat4) -> Result<()> {
        let key = format!("meshes[{}].primitives[{}]", mesh.index(), p.index());
        let mode = p.mode();
        let mode_name = match mode {
            Mode::Points => Some("points"),
            Mode::Lines | Mode::LineLoop | Mode::LineStrip => Some("lines"),
            _ => None,
        };
        if let Some(name) = mode_name {
            if !self.skipped_modes.contains(&name) {
                self.skipped_modes.push(name);
            }
            return Ok(());
        }
        if p.morph_targets().len() > 0 {
            self.morph_targets += 1;
        }
        let positions_acc = p.get(&Semantic::Positions).ok_or_else(|| {
            self.src
                .err(&format!("{key}.attributes"), "has no POSITION")
        })?;
        let positions = self.vec3s(&positions_acc, &format!("{key}.attributes.POSITION"))?;
        let n = positions.len();
        let normals = match p.get(&Semantic::Normals) {
            Some(acc) if self.corner_normals => {
                let k = format!("{key}.attributes.NORMAL");
                let v = self.vec3s(&acc, &k)?;
                if v.len() != n {
                    return Err(self
                        .src
                        .err(&k, format!("has {} elements, POSITION has {n}", v.len())));
                }
                Some((v, k))
            }
            _ => None,
        };
        let corners = self.indices(p, n, &key)?;
        let mut triangles = assemble(mode, &corners);

        let m3 = DMat3::from_mat4(world);
        let mirrored = m3.determinant() < 0.0;
        let normal_matrix = m3.inverse().transpose();
        let base = self.geometry.positions.len() as u64;
        check_counts(base as u128 + n as u128, 0)?;
        for (i, &q) in positions.iter().enumerate() {
            let w = world.transform_point3(q);
            if !w.is_finite() {
                return Err(self.src.err(
                    &format!("{key}.attributes.POSITION"),
                    format!("element {i} is not finite after its nodes' transforms"),
                ));
            }
            self.geometry.positions.push(w);
        }
        self.primitives += 1;
        match normals {
            Some((v, k)) => {
                for (i, &q) in v.iter().enumerate() {
                    let u = unit(normal_matrix * q);
                    if u.is_none() {
                        self.zero_normals.push((base + i as u64) as u32);
                        self.first_zero_normal.get_or_insert_with(|| (k.clone(), i));
                    }
                    self.normals.push(u.unwrap_or(DVec3::ZERO));
                }
            }
            None => {
                self.without_normals += 1;
                self.normals.extend(std::iter::repeat_n(DVec3::Z, n));
            }
        }
        if mirrored {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        let material = p.material().index().map_or(NO_MATERIAL, |i| i as u32);
        for t in triangles {
            self.geometry
                .triangles
                .push(t.map(|i| (base + u64::from(i)) as u32));
            self.geometry.triangle_materials.push(material);
        }
        check_counts(0, self.geometry.triangles.len() as u128)
    }

    /// An accessor's VEC3 elements (float, or quantized: [`gltf_accessor::floats`]).
    fn vec3s(&self, acc: &gltf::Accessor, key: &str) -> Result<Vec<DVec3>> {
        let key = format!("{key} (accessors[{}])", acc.index());
        let elements = gltf_accessor::floats::<3>(&self.buffers, acc);
        let elements = elements.map_err(|m| self.src.err(&key, m))?;
        Ok(elements.into_iter().map(DVec3::from_array).collect())
    }

    /// The primitive's vertex order: its indices (each checked < `n`), or 0..n.
    fn indices(&self, p: &gltf::Primitive, n: usize, key: &str) -> Result<Vec<u32>> {
        let Some(acc) = p.indices() else {
            return Ok((0..n as u32).collect());
        };
        let key = format!("{key}.indices (accessors[{}])", acc.index());
        let width = match acc.data_type() {
            DataType::U8 => 1,
            DataType::U16 => 2,
            DataType::U32 => 4,
            _ => 0,
        };
        if width == 0 || acc.dimensions() != Dimensions::Scalar {
            return Err(self
                .src
                .err(&key, "expected unsigned integer SCALAR elements"));
        }
        let (bytes, stride) =
            gltf_accessor::dense_bytes(&self.buffers, &acc).map_err(|m| self.src.err(&key, m))?;
        let mut out = Vec::with_capacity(acc.count());
        for i in 0..acc.count() {
            let v = gltf_accessor::unsigned(&bytes[i * stride..], width);
            if v as usize >= n {
                return Err(self.src.err(
                    &key,
                    format!("element {i} is {v}, past the primitive's {n} vertices"),
                ));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// Gives the vertices whose `NORMAL` is a zero vector the "average" rule's normal over
    /// the triangles that use them, and says so in one line.
    fn repair_zero_normals(&mut self, g: &Geometry) -> Option<String> {
        let (key, element) = self.first_zero_normal.as_ref()?;
        let averaged = average_normals(&g.positions, &g.triangles);
        for &v in &self.zero_normals {
            self.normals[v as usize] = averaged[v as usize];
        }
        Some(format!(
            "{key}: {} zero-length normal(s) (the first: element {element}); their vertices \
             get the averaged normal of their faces",
            self.zero_normals.len()
        ))
    }

    /// The geometry with its normals (all the file's, or none), its materials, and the
    /// warnings.
    fn finish(mut self, doc: &gltf::Document, with_materials: bool) -> Result<Geometry> {
        let mut g = std::mem::take(&mut self.geometry);
        let warn = |g: &mut Geometry, m: String| {
            g.warnings.push(format!("{}: {m}", self.src.path.display()))
        };
        if self.without_normals == 0 && self.corner_normals && self.primitives > 0 {
            if let Some(warning) = self.repair_zero_normals(&g) {
                warn(&mut g, warning);
            }
            g.normals = Some(std::mem::take(&mut self.normals));
        } else if self.corner_normals && self.without_normals < self.primitives {
            warn(
                &mut g,
                format!(
                    "{} of {} primitives have no NORMAL; every vertex gets the \"average\" \
                     normal",
                    self.without_normals, self.primitives
                ),
            );
        }
        for mode in &self.skipped_modes {
            warn(
                &mut g,
                format!("{mode} primitives skipped (only triangles are drawn)"),
            );
        }
        if self.morph_targets > 0 {
            warn(
                &mut g,
                format!(
                    "morph targets skipped on {} primitives (the base shape is drawn)",
                    self.morph_targets
                ),
            );
        }
        if self.skins > 0 {
            warn(
                &mut g,
                format!(
                    "skins skipped on {} nodes (drawn in the bind pose)",
                    self.skins
                ),
            );
        }
        for name in doc.extensions_required() {
            if !SUPPORTED_EXTENSIONS.contains(&name) {
                warn(
                    &mut g,
                    format!("required extension {name} not supported (drawn without it)"),
                );
            }
        }
        if doc.textures().len() > 0 {
            warn(
                &mut g,
                "textures skipped (the material factors are used)".into(),
            );
        }
        if with_materials {
            g.materials = doc
                .materials()
                .map(|m| material(&m, self.src))
                .collect::<Result<_>>()?;
        }
        Ok(g)
    }
}

/// Triangles from a primitive's vertex order by its mode (triangles, strip or fan).
fn assemble(mode: Mode, c: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (0..c.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [c[i], c[i + 1], c[i + 2]]
                } else {
                    [c[i + 1], c[i], c[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..c.len().saturating_sub(1))
            .map(|i| [c[i], c[i + 1], c[0]])
            .collect(),
        _ => c.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
    }
}

/// The reflectance at normal incidence of a dielectric in the metallic-roughness model.
const DIELECTRIC_F0: f64 = 0.04;

/// The largest shininess the mapping gives (roughness 0: a mirror).
const MAX_SHININESS: f64 = 10000.0;

/// A glTF material on the lighting model (`docs/scene-format.md`, glTF materials):
/// ambient = base colour, diffuse = (1 - metallic) * base colour, specular = the
/// reflectance at normal incidence (0.04 for dielectrics, the base colour for metals,
/// mixed by metallic) with Schlick's weight, shininess = 2 / alpha^2 - 2 with
/// alpha = roughness^2 (the Blinn-Phong lobe of the same width), emission = the
/// emissive factor.
/// A non-finite factor is an error naming the material.
fn material(m: &gltf::Material, src: &Source) -> Result<Material> {
    let pbr = m.pbr_metallic_roughness();
    let key = format!("materials[{}]", m.index().unwrap_or(0));
    let factors = [
        pbr.base_color_factor().as_slice(),
        &m.emissive_factor(),
        &[pbr.metallic_factor(), pbr.roughness_factor()],
    ]
    .concat();
    if !factors.iter().all(|f| f.is_finite()) {
        return Err(src.err(&key, "a factor is not finite"));
    }
    let [r, g, b, _alpha] = pbr.base_color_factor();
    let base = DVec3::new(r.into(), g.into(), b.into()).clamp(DVec3::ZERO, DVec3::ONE);
    let metallic = f64::from(pbr.metallic_factor()).clamp(0.0, 1.0);
    let roughness = f64::from(pbr.roughness_factor()).clamp(0.0, 1.0);
    let alpha2 = roughness.powi(4);
    let shininess = if alpha2 > 0.0 {
        (2.0 / alpha2 - 2.0).clamp(0.0, MAX_SHININESS)
    } else {
        MAX_SHININESS
    };
    // KHR_materials_emissive_strength scales the factor (glTF's factor stops at 1).
    let strength = m.emissive_strength().unwrap_or(1.0);
    if !(strength.is_finite() && strength >= 0.0) {
        return Err(src.err(
            &format!("{key}.extensions.KHR_materials_emissive_strength.emissiveStrength"),
            format!("must be finite and >= 0, got {strength}"),
        ));
    }
    let emission = DVec3::from_array(m.emissive_factor().map(f64::from)) * f64::from(strength);
    Ok(Material {
        name: m.name().map_or(key, String::from),
        ambient: base,
        diffuse: (1.0 - metallic) * base,
        specular: DVec3::splat(DIELECTRIC_F0) * (1.0 - metallic) + base * metallic,
        emission: emission.max(DVec3::ZERO),
        shininess: DVec3::splat(shininess),
        specular_weight: SpecularWeight::Schlick,
    })
}
