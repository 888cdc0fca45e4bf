//! The Wavefront OBJ reader: takes an OBJ file's path, gives its object-space
//! [`Geometry`] (positions, the per-corner normals where asked and present, triangles).
//!
//! Read: `v x y z` (an optional `w` or `r g b` after it is ignored), `vn x y z`, and `f`
//! with 3 or more corners `v`, `v/vt`, `v//vn`, `v/vt/vn` (negative = relative to the
//! elements defined so far; positive ones may point forward; `vt` is read as an index but
//! not used); a polygon becomes the fan `(c0, ci, ci+1)`; every other statement and
//! anything after `#` is ignored. Vertices are the file's `v` entries in file order (all
//! of them, used or not). Materials: `mtllib` names MTL files (paths relative to the
//! OBJ's folder, read by [`super::mtl`]) and `usemtl name` gives the faces after it that
//! material of those files (faces before the first `usemtl` get none: the mesh's own). A
//! file without faces gives an empty mesh. Errors name the file and line: bad or
//! non-finite numbers, index 0 or out of range, faces of fewer than 3 corners, an error
//! inside an MTL file (naming that file and its line); an unreadable OBJ file is
//! [`Error::Io`]. Small defects of real files, where the picture stays well defined, are
//! one warning line each (with a count) in [`Geometry::warnings`]: a zero-length normal
//! that "auto" would use (its vertices get the averaged normal of their faces), a
//! `usemtl` name that no `mtllib` file defines or a `usemtl` without any `mtllib` (its
//! faces get the mesh's material), an MTL file that cannot be read (its materials are
//! missing). [`crate::Scene::deny_warnings`] turns them back into errors.
//!
//! The reader is our own rather than `tobj`, which reads f32, renumbers vertices per
//! `g`/`o`/`usemtl` group (so "average" could not see across groups), turns `l` lines
//! into triangles and reports no line numbers; `tests/mesh.rs` checks the two agree on the
//! bunny.

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

use glam::DVec3;

use super::Material;
use super::geometry::{Geometry, MAX_ELEMENTS, NO_MATERIAL, average_normals, check_counts, unit};
use super::mtl::load_mtl;
use crate::{Error, Result};

/// One face corner: 0-based `v` and `vn` (range checked once the file is read).
#[derive(Clone, Copy)]
struct Corner {
    v: u64,
    vn: Option<u64>,
}

/// The statements of an OBJ file that matter, as read, before any index is checked.
#[derive(Default)]
struct Statements {
    positions: Vec<DVec3>,
    normals: Vec<DVec3>,
    /// The line of each normal (for the zero-length error).
    normal_lines: Vec<usize>,
    texcoords: u64,
    corners: Vec<Corner>,
    /// Per face: its first corner in `corners` and its line.
    faces: Vec<(usize, usize)>,
    /// `mtllib` file names and their lines, in file order.
    libraries: Vec<(String, usize)>,
    /// `usemtl` names (distinct, in order of first use) and the line of first use.
    material_names: Vec<(String, usize)>,
    /// Per face: its index into `material_names`, or [`NO_MATERIAL`].
    face_materials: Vec<u32>,
    /// The material of the faces being read.
    current_material: u32,
}

/// Names the file in errors.
struct Source<'a> {
    path: &'a Path,
}

impl Source<'_> {
    fn err(&self, line: usize, message: String) -> Error {
        Error::Mesh {
            file: self.path.to_path_buf(),
            line,
            message,
        }
    }
}

/// Reads an OBJ file (see the module's documentation for what is read). With
/// `corner_normals` and a normal on every face corner, vertices are the distinct (v, vn)
/// pairs in order of first use and carry the normalised `vn`; otherwise they are the `v`
/// entries and carry no normals. With `materials`, the `usemtl` materials are read from the
/// `mtllib` files (else those statements are ignored and no MTL file is opened).
pub(crate) fn load_obj(path: &Path, corner_normals: bool, materials: bool) -> Result<Geometry> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let src = Source { path };
    let mut obj = read_statements(&src, &bytes)?;
    let (materials, mut warnings) = if materials {
        obj.resolve_materials(&src)?
    } else {
        (Vec::new(), Vec::new())
    };
    obj.check_ranges(&src)?;
    check_counts(
        obj.positions.len() as u128,
        (obj.corners.len() - 2 * obj.faces.len()) as u128,
    )?;
    let with_normals =
        corner_normals && !obj.faces.is_empty() && obj.corners.iter().all(|c| c.vn.is_some());
    let mut g = if with_normals {
        obj.split_by_normals(&src)?
    } else {
        obj.by_position()
    };
    if materials.is_empty() {
        g.triangle_materials.clear();
    }
    g.materials = materials;
    warnings.append(&mut g.warnings);
    g.warnings = warnings;
    Ok(g)
}

/// The lines of the file, parsed into [`Statements`].
fn read_statements(src: &Source, bytes: &[u8]) -> Result<Statements> {
    let mut obj = Statements {
        current_material: NO_MATERIAL,
        ..Statements::default()
    };
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        let raw = match raw.iter().position(|&b| b == b'#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        let mut words = raw
            .split(|b| b.is_ascii_whitespace())
            .filter(|w| !w.is_empty());
        let Some(keyword) = words.next() else {
            continue;
        };
        if !matches!(keyword, b"v" | b"vn" | b"f" | b"vt" | b"mtllib" | b"usemtl") {
            continue;
        }
        let words = words
            .map(std::str::from_utf8)
            .collect::<std::result::Result<Vec<&str>, _>>()
            .map_err(|_| src.err(line, "not UTF-8 text".to_string()))?;
        match keyword {
            b"v" => {
                let xyz = read_xyz(&words, "v", &[3, 4, 6]).map_err(|m| src.err(line, m))?;
                obj.positions.push(xyz);
            }
            b"vn" => {
                let xyz = read_xyz(&words, "vn", &[3]).map_err(|m| src.err(line, m))?;
                obj.normals.push(xyz);
                obj.normal_lines.push(line);
            }
            b"vt" => obj.texcoords += 1,
            b"mtllib" => {
                if words.is_empty() {
                    return Err(src.err(line, "mtllib: expected a file name".to_string()));
                }
                // One or more names; a name with spaces cannot be told from two.
                obj.libraries
                    .extend(words.iter().map(|w| (w.to_string(), line)));
            }
            b"usemtl" => obj.use_material(&words.join(" "), line),
            _ => obj.read_face(&words, line).map_err(|m| src.err(line, m))?,
        }
    }
    Ok(obj)
}

/// The first three numbers of a `v` or `vn` statement of `allowed` value counts.
fn read_xyz(words: &[&str], name: &str, allowed: &[usize]) -> std::result::Result<DVec3, String> {
    if !allowed.contains(&words.len()) {
        let expected = if name == "v" {
            "x y z (optionally followed by w, or by r g b)"
        } else {
            "x y z"
        };
        return Err(format!(
            "{name}: expected {expected}, got {} values",
            words.len()
        ));
    }
    let mut xyz = [0.0; 3];
    for (k, w) in words.iter().enumerate() {
        let x: f64 = w
            .parse()
            .map_err(|_| format!("{name}: '{w}' is not a number"))?;
        if !x.is_finite() {
            return Err(format!("{name}: '{w}' is not finite"));
        }
        if k < 3 {
            xyz[k] = x;
        }
    }
    Ok(DVec3::from_array(xyz))
}

impl Statements {
    /// Appends the corners of the `f` statement on `line`.
    fn read_face(&mut self, words: &[&str], line: usize) -> std::result::Result<(), String> {
        if words.len() < 3 {
            return Err(format!(
                "f: a face needs at least 3 corners, got {}",
                words.len()
            ));
        }
        let start = self.corners.len();
        for w in words {
            let c = parse_corner(
                w,
                self.positions.len() as u64,
                self.texcoords,
                self.normals.len() as u64,
            )
            .map_err(|m| format!("f: corner '{w}': {m}"))?;
            self.corners.push(c);
        }
        self.faces.push((start, line));
        self.face_materials.push(self.current_material);
        Ok(())
    }

    /// `usemtl name` on `line`.
    fn use_material(&mut self, name: &str, line: usize) {
        let k = match self.material_names.iter().position(|(n, _)| n == name) {
            Some(k) => k,
            None => {
                self.material_names.push((name.to_string(), line));
                self.material_names.len() - 1
            }
        };
        self.current_material = k as u32;
    }

    /// The materials that `usemtl` names, in order of first use, from the `mtllib` files
    /// (the first file that defines a name wins); none without `usemtl`. A file that cannot
    /// be read, and a name that no file defines, is a warning: its faces are remapped to
    /// the mesh's own material ([`NO_MATERIAL`]), the others to their index in the list.
    fn resolve_materials(&mut self, src: &Source) -> Result<(Vec<Material>, Vec<String>)> {
        let mut warnings = Vec::new();
        if self.material_names.is_empty() {
            return Ok((Vec::new(), warnings));
        }
        let library = self.library(src, &mut warnings)?;
        let mut materials = Vec::new();
        let mut undefined = Vec::new();
        let index: Vec<u32> = (self.material_names.iter())
            .map(
                |(name, line)| match library.iter().find(|m| &m.name == name) {
                    Some(m) => {
                        materials.push(m.clone());
                        materials.len() as u32 - 1
                    }
                    None => {
                        undefined.push(format!("{name:?} (line {line})"));
                        NO_MATERIAL
                    }
                },
            )
            .collect();
        for m in &mut self.face_materials {
            if *m != NO_MATERIAL {
                *m = index[*m as usize];
            }
        }
        if !undefined.is_empty() {
            let faces = self.face_materials.iter().filter(|&&m| m == NO_MATERIAL);
            warnings.push(format!(
                "{}: usemtl: {} material name(s) that no mtllib file defines: {}; {}; their \
                 {} face(s) get the mesh's material",
                src.path.display(),
                undefined.len(),
                undefined.join(", "),
                self.known_materials(&library),
                faces.count(),
            ));
        }
        Ok((materials, warnings))
    }

    /// Every material of the `mtllib` files, in file order; a file that cannot be read is
    /// a warning (its materials are missing), an error inside one is an error.
    fn library(&self, src: &Source, warnings: &mut Vec<String>) -> Result<Vec<Material>> {
        let dir = src.path.parent().unwrap_or(Path::new("."));
        let mut library = Vec::new();
        for (name, line) in &self.libraries {
            let file = dir.join(name);
            match load_mtl(&file) {
                Ok(ms) => library.extend(ms),
                Err(Error::Io { source, .. }) => warnings.push(format!(
                    "{}:{line}: mtllib: cannot read {}: {source}; its materials are missing",
                    src.path.display(),
                    file.display()
                )),
                Err(e) => return Err(e),
            }
        }
        Ok(library)
    }

    /// What the `mtllib` files define, for the warning about an undefined name.
    fn known_materials(&self, library: &[Material]) -> String {
        if self.libraries.is_empty() {
            "the file has no mtllib".to_string()
        } else if library.is_empty() {
            "the mtllib files define none".to_string()
        } else {
            let names: Vec<&str> = library.iter().map(|m| m.name.as_str()).collect();
            format!("the mtllib files define: {}", names.join(", "))
        }
    }

    /// Per triangle (in fan order), its face's material.
    fn triangle_materials(&self) -> Vec<u32> {
        if self.material_names.is_empty() {
            return Vec::new();
        }
        self.face_ranges()
            .zip(&self.face_materials)
            .flat_map(|((range, _), &m)| std::iter::repeat_n(m, range.len() - 2))
            .collect()
    }

    /// Each face's range in `corners` and its line.
    fn face_ranges(&self) -> impl Iterator<Item = (Range<usize>, usize)> + '_ {
        self.faces.iter().enumerate().map(|(f, &(start, line))| {
            let end = self.faces.get(f + 1).map_or(self.corners.len(), |x| x.0);
            (start..end, line)
        })
    }

    /// Range checks (positive indices may point forward, so they wait for the whole file).
    fn check_ranges(&self, src: &Source) -> Result<()> {
        for (range, line) in self.face_ranges() {
            for c in &self.corners[range] {
                if c.v >= self.positions.len() as u64 {
                    return Err(src.err(
                        line,
                        format!(
                            "f: vertex index {} is out of range: the file has {} vertices (v)",
                            c.v + 1,
                            self.positions.len()
                        ),
                    ));
                }
                if let Some(vn) = c.vn.filter(|&vn| vn >= self.normals.len() as u64) {
                    return Err(src.err(
                        line,
                        format!(
                            "f: normal index {} is out of range: the file has {} normals (vn)",
                            vn + 1,
                            self.normals.len()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Vertices are the `v` entries; no normals.
    fn by_position(self) -> Geometry {
        let ids: Vec<u32> = self.corners.iter().map(|c| c.v as u32).collect();
        let mut triangles = Vec::new();
        for (range, _) in self.face_ranges() {
            fan(&ids[range], &mut triangles);
        }
        Geometry {
            triangle_materials: self.triangle_materials(),
            positions: self.positions,
            normals: None,
            triangles,
            materials: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// Vertices are the distinct (v, vn) pairs in order of first use, carrying the
    /// normalised `vn` (every corner has one).
    fn split_by_normals(&self, src: &Source) -> Result<Geometry> {
        let mut g = Geometry::default();
        let mut ids: HashMap<(u64, u64), u32> = HashMap::new();
        let mut vertex_normals = Vec::new();
        let mut corner_ids = Vec::with_capacity(self.corners.len());
        let mut zero = ZeroNormals::default();
        for (range, line) in self.face_ranges() {
            for c in &self.corners[range] {
                let vn = c.vn.unwrap_or(0);
                if ids.len() as u64 >= MAX_ELEMENTS {
                    check_counts(ids.len() as u128 + 1, 0)?;
                }
                let next = ids.len() as u32;
                let id = *ids.entry((c.v, vn)).or_insert(next);
                if id == next {
                    g.positions.push(self.positions[c.v as usize]);
                    let n = unit(self.normals[vn as usize]);
                    if n.is_none() {
                        zero.note(id, vn as usize, line);
                    }
                    vertex_normals.push(n.unwrap_or(DVec3::ZERO));
                }
                corner_ids.push(id);
            }
        }
        for (range, _) in self.face_ranges() {
            fan(&corner_ids[range], &mut g.triangles);
        }
        if let Some(warning) = zero.replace(&g, &mut vertex_normals, self, src) {
            g.warnings.push(warning);
        }
        g.normals = Some(vertex_normals);
        g.triangle_materials = self.triangle_materials();
        Ok(g)
    }
}

/// The vertices whose `vn` has zero length: they get the "average" rule's normal over
/// the faces that use them (one face: its face normal), with one warning line.
#[derive(Default)]
struct ZeroNormals {
    vertices: Vec<u32>,
    /// The distinct `vn` entries, and the first one's face line.
    normals: std::collections::BTreeSet<usize>,
    first_face_line: usize,
}

impl ZeroNormals {
    /// Vertex `id` uses zero-length normal `vn`, first on the face on `line`.
    fn note(&mut self, id: u32, vn: usize, line: usize) {
        if self.vertices.is_empty() {
            self.first_face_line = line;
        }
        self.vertices.push(id);
        self.normals.insert(vn);
    }

    /// Replaces the noted vertices' normals in `normals` (of `g`'s vertices) and says so.
    fn replace(
        &self,
        g: &Geometry,
        normals: &mut [DVec3],
        obj: &Statements,
        src: &Source,
    ) -> Option<String> {
        let first = *self.normals.first()?;
        let averaged = average_normals(&g.positions, &g.triangles);
        for &v in &self.vertices {
            normals[v as usize] = averaged[v as usize];
        }
        Some(format!(
            "{}:{}: vn: {} zero-length normal(s) used by faces (the first here, normal {}, \
             used by the face on line {}); their {} vertices get the averaged normal of \
             their faces",
            src.path.display(),
            obj.normal_lines[first],
            self.normals.len(),
            first + 1,
            self.first_face_line,
            self.vertices.len(),
        ))
    }
}

/// The fan `(c0, ci, ci+1)` of a polygon.
fn fan(ids: &[u32], out: &mut Vec<[u32; 3]>) {
    for w in ids[1..].windows(2) {
        out.push([ids[0], w[0], w[1]]);
    }
}

/// Parses `v`, `v/vt`, `v//vn` or `v/vt/vn` into 0-based indices, resolving negative ones
/// against the counts so far.
fn parse_corner(word: &str, nv: u64, nvt: u64, nvn: u64) -> std::result::Result<Corner, String> {
    let parts: Vec<&str> = word.split('/').collect();
    let index = |s: &str, what: &str, count: u64| -> std::result::Result<u64, String> {
        let k: i64 = s
            .parse()
            .map_err(|_| format!("{what} index '{s}' is not an integer"))?;
        match k {
            0 => Err(format!(
                "{what} index 0 is invalid (OBJ indices start at 1)"
            )),
            k if k > 0 => Ok(k as u64 - 1),
            k => count.checked_sub(k.unsigned_abs()).ok_or_else(|| {
                format!(
                    "relative {what} index {k} reaches before the first one ({count} defined \
                     before this line)"
                )
            }),
        }
    };
    let (v, vt, vn) = match parts.as_slice() {
        [v] => (*v, None, None),
        [v, vt] => (*v, Some(*vt), None),
        [v, vt, vn] => (*v, (!vt.is_empty()).then_some(*vt), Some(*vn)),
        _ => return Err("expected v, v/vt, v//vn or v/vt/vn".to_string()),
    };
    let v = index(v, "vertex", nv)?;
    if let Some(vt) = vt {
        index(vt, "texture coordinate", nvt)?;
    }
    let vn = vn.map(|s| index(s, "normal", nvn)).transpose()?;
    Ok(Corner { v, vn })
}
