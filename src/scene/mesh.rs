//! World-space triangle meshes: the procedural sources of the format (sphere, plane, torus,
//! cube, teapot) and OBJ files, transformed (`T * Rz * Ry * Rx * S`, normals by the
//! inverse transpose), copied by `array`, with the "auto", "average" and "face" normal rules.
//!
//! Each source gives object-space `Geometry` (`geometry.rs`): the procedural ones here,
//! OBJ files through `obj.rs`.

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use glam::{DMat3, DVec3};

pub use super::geometry::MAX_ELEMENTS;
use std::collections::HashMap;

use super::Material;
use super::geometry::{Geometry, NO_MATERIAL, average_normals, check_counts, unit};
use super::obj::load_obj;
use super::validate::{MAX_MAGNITUDE, within_magnitude};
use crate::{Error, Result};

/// A triangle mesh in world space.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// World-space vertex positions.
    pub positions: Vec<DVec3>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<DVec3>,
    /// Counter-clockwise from the front, indices into `positions`, in submission order.
    pub triangles: Vec<[u32; 3]>,
    /// Index into `Scene::materials`.
    pub material: u32,
    /// Index into `Scene::materials`, used for back faces when `two_sided`.
    pub back_material: u32,
}

/// Where a mesh's triangles come from.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    /// A Wavefront OBJ file (path already resolved against the scene's folder).
    Obj(PathBuf),
    /// A glTF 2.0 file, `.gltf` or `.glb` (path already resolved); read only with the
    /// `gltf` cargo feature.
    Gltf(PathBuf),
    /// A UV sphere.
    Sphere {
        /// Radius, > 0.
        radius: f64,
        /// Segments around, >= 3.
        segments: u32,
        /// Rings from pole to pole, >= 2.
        rings: u32,
    },
    /// A plane in x-z, centred at the origin, normal +y.
    Plane {
        /// Size along x and z.
        size: [f64; 2],
        /// Quads along x and z, >= 1.
        subdivisions: [u32; 2],
    },
    /// A torus around y.
    Torus {
        /// Radius of the ring.
        major: f64,
        /// Radius of the tube.
        minor: f64,
        /// Segments around the ring, >= 3.
        segments: u32,
        /// Sides around the tube, >= 3.
        sides: u32,
    },
    /// An axis-aligned cube centred at the origin.
    Cube {
        /// Edge length, > 0.
        size: f64,
    },
    /// Newell's teapot.
    Teapot {
        /// Subdivisions per patch side, >= 1.
        subdivisions: u32,
    },
}

/// The format's normal rules (`mesh.normals`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalRule {
    /// The file's normals where it has them, else `Average`.
    Auto,
    /// Per vertex, the normalised sum of its triangles' face normals.
    Average,
    /// Per triangle, its face normal (vertices split).
    Face,
}

/// A `[[mesh]]` table, parsed and checked, not yet built.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshDesc {
    /// Where the triangles come from.
    pub source: MeshSource,
    /// How the vertex normals are made.
    pub normals: NormalRule,
    /// Translation (applied last).
    pub translate: DVec3,
    /// Rotation in degrees about x, then y, then z.
    pub rotate_deg: DVec3,
    /// Per-axis scale factors, none zero.
    pub scale: DVec3,
    /// Copies along x, y and z (`array.count`).
    pub array_count: [u32; 3],
    /// Spacing of the copies (`array.spacing`).
    pub array_spacing: DVec3,
    /// Index into `Scene::materials`.
    pub material: u32,
    /// Index into `Scene::materials` for back faces.
    pub back_material: u32,
    /// Whether the source file's own materials (an OBJ's `usemtl`) replace `material` on
    /// the triangles they cover: true when the `[[mesh]]` names no `material`.
    pub file_materials: bool,
}

impl MeshDesc {
    /// The `[[mesh]]` of `source` with every other key at the format's default: normals
    /// `auto`, no transform, one copy, material 0 and the file's own materials.
    pub fn new(source: MeshSource) -> MeshDesc {
        MeshDesc {
            source,
            normals: NormalRule::Auto,
            translate: DVec3::ZERO,
            rotate_deg: DVec3::ZERO,
            scale: DVec3::ONE,
            array_count: [1, 1, 1],
            array_spacing: DVec3::ZERO,
            material: 0,
            back_material: 0,
            file_materials: true,
        }
    }
}

/// The face normal of the format: normalize((p1 - p0) x (p2 - p0)), (0, 0, 1) when degenerate.
pub fn face_normal(p0: DVec3, p1: DVec3, p2: DVec3) -> DVec3 {
    let c = (p1 - p0).cross(p2 - p0);
    let len = c.length();
    if len > 0.0 && len.is_finite() {
        c / len
    } else {
        DVec3::Z
    }
}

impl Mesh {
    /// The world-space face normal of triangle `t`.
    pub fn face_normal(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.triangles[t];
        face_normal(
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        )
    }
}

/// Builds the world-space mesh a `[[mesh]]` table describes (all its `array` copies).
///
/// Steps, as `docs/scene-format.md` (Geometry, Normals) has them:
/// 1. the object-space source: the procedural layouts of the format exactly, the teapot as
///    the teapot module (`src/scene/teapot.rs`) documents it, or the OBJ file (see below);
/// 2. vertex normals by the rule: "auto" keeps the source's normals (analytic; an OBJ's
///    when every face corner has one, with vertices split by (v, vn) pair in order of first
///    use), else averages; "average" by the format's rule (docs/scene-format.md), in object space;
/// 3. `p' = T * Rz * Ry * Rx * S * p`, `n' = normalize(M^-T n)`, each triangle reversed
///    where det(S) < 0;
/// 4. "face": each triangle gets three vertices of its own carrying its world-space face
///    normal ([`face_normal`]);
/// 5. the `array` copies at `translate + (i*dx, j*dy, k*dz)`, x fastest, then y, then z,
///    concatenated (indices offset).
///
/// OBJ: as `obj.rs` reads it.
///
/// The desc is checked again (sizes > 0 and finite, counts at their minimum, scale not
/// zero): a violation is [`Error::Invalid`], as is a mesh of more than [`MAX_ELEMENTS`]
/// vertices or triangles, or a position that the transform takes out of f64's range.
pub fn build(desc: &MeshDesc) -> Result<Mesh> {
    Ok(build_world(desc, false)?.mesh)
}

/// Where one `[[mesh]]` went in a built scene: its meshes (one per run of one file
/// material) and the index of its first file material.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshParts {
    /// Its range of `Scene::meshes`.
    pub meshes: std::ops::Range<usize>,
    /// The index its file materials start at in `Scene::materials`.
    pub first_material: u32,
}

/// What [`build_parts`] gives.
#[derive(Debug, Default)]
pub struct Parts {
    /// The meshes, in submission order.
    pub meshes: Vec<Mesh>,
    /// The file materials the meshes name from `first_material` on.
    pub materials: Vec<Material>,
    /// One line per kind of thing the source's reader skipped (a glTF's lines, skins,
    /// textures, ...), naming the file.
    pub warnings: Vec<String>,
}

/// The world-space mesh of a desc with what its source said besides.
struct World {
    mesh: Mesh,
    /// Per triangle of every copy, its file material, or empty.
    triangle_materials: Vec<u32>,
    materials: Vec<Material>,
    warnings: Vec<String>,
}

/// [`build`], with the source file's materials where `desc.file_materials` (else as
/// [`build`]): the mesh split into one mesh per run of consecutive triangles of one
/// material (submission order kept; each part holds only the vertices it uses), and the
/// file materials used, whose index `k` the parts name as `first_material + k`. A run of
/// triangles without a file material keeps `desc.material`; a run with one takes it on
/// both sides unless `desc.back_material` differs from `desc.material`.
pub fn build_parts(desc: &MeshDesc, first_material: u32) -> Result<Parts> {
    let World {
        mesh,
        triangle_materials,
        materials,
        warnings,
    } = build_world(desc, desc.file_materials)?;
    if !desc.file_materials || triangle_materials.is_empty() {
        return Ok(Parts {
            meshes: vec![mesh],
            materials: Vec::new(),
            warnings,
        });
    }
    let part_material = |k: u32| {
        if k == NO_MATERIAL {
            (desc.material, desc.back_material)
        } else if desc.back_material != desc.material {
            (first_material + k, desc.back_material)
        } else {
            (first_material + k, first_material + k)
        }
    };
    let mut parts = Vec::new();
    let mut start = 0;
    while start < mesh.triangles.len() {
        let k = triangle_materials[start];
        let end = triangle_materials[start..]
            .iter()
            .position(|&m| m != k)
            .map_or(mesh.triangles.len(), |n| start + n);
        let (material, back_material) = part_material(k);
        parts.push(sub_mesh(&mesh, start..end, material, back_material));
        start = end;
    }
    Ok(Parts {
        meshes: parts,
        materials,
        warnings,
    })
}

/// Triangles `range` of `mesh` with the vertices they use (in order of first use).
fn sub_mesh(mesh: &Mesh, range: std::ops::Range<usize>, material: u32, back_material: u32) -> Mesh {
    let mut ids: HashMap<u32, u32> = HashMap::new();
    let mut part = Mesh {
        material,
        back_material,
        ..Mesh::default()
    };
    for t in &mesh.triangles[range] {
        let t = t.map(|i| {
            *ids.entry(i).or_insert_with(|| {
                part.positions.push(mesh.positions[i as usize]);
                part.normals.push(mesh.normals[i as usize]);
                part.positions.len() as u32 - 1
            })
        });
        part.triangles.push(t);
    }
    part
}

/// The world-space mesh, its triangles' file materials (per triangle of every copy, or
/// empty) and the file's materials (read only `with_materials`).
fn build_world(desc: &MeshDesc, with_materials: bool) -> Result<World> {
    check_desc(desc)?;
    let copies = desc
        .array_count
        .iter()
        .map(|&c| c as u128)
        .product::<u128>();
    let face_rule = desc.normals == NormalRule::Face;
    if let Some((v, t)) = procedural_counts(&desc.source) {
        let v = if face_rule { 3 * t } else { v };
        check_counts(v * copies, t * copies)?;
    }
    let mut geometry = source_geometry(desc, with_materials)?;
    let file_materials = std::mem::take(&mut geometry.materials);
    let triangle_materials = std::mem::take(&mut geometry.triangle_materials);
    let per_copy_vertices = if face_rule {
        3 * geometry.triangles.len()
    } else {
        geometry.positions.len()
    };
    check_counts(
        per_copy_vertices as u128 * copies,
        geometry.triangles.len() as u128 * copies,
    )?;

    // Object-space normals by the rule ("face" is done in world space below).
    let object_normals = match desc.normals {
        NormalRule::Auto => match geometry.normals.take() {
            Some(n) => n,
            None => average_normals(&geometry.positions, &geometry.triangles),
        },
        NormalRule::Average => average_normals(&geometry.positions, &geometry.triangles),
        NormalRule::Face => Vec::new(),
    };

    // The transform, less the translation (added per copy).
    let rot = DMat3::from_rotation_z(desc.rotate_deg.z.to_radians())
        * DMat3::from_rotation_y(desc.rotate_deg.y.to_radians())
        * DMat3::from_rotation_x(desc.rotate_deg.x.to_radians());
    let s = desc.scale;
    let m = rot * DMat3::from_diagonal(s);
    // M^-T = R * S^-1 (R orthogonal); S^-1 scaled by the smallest |s| (a positive factor,
    // the direction is the same) keeps every entry in (0, 1].
    let smin = s.abs().min_element();
    let normal_matrix = rot * DMat3::from_diagonal(DVec3::splat(smin) / s);
    let mirrored = (s.x < 0.0) ^ (s.y < 0.0) ^ (s.z < 0.0);

    let mut positions: Vec<DVec3> = geometry.positions.iter().map(|&p| m * p).collect();
    let normals: Vec<DVec3> = object_normals
        .iter()
        .map(|&n| unit(normal_matrix * n).unwrap_or(DVec3::Z))
        .collect();
    let mut triangles = geometry.triangles;
    if mirrored {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    if face_rule {
        positions = triangles
            .iter()
            .flat_map(|t| t.map(|i| positions[i as usize]))
            .collect();
        triangles = (0..triangles.len() as u32)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect();
    }

    // The array copies, x fastest.
    let [cx, cy, cz] = desc.array_count;
    let total_v = positions.len() * copies as usize;
    let total_t = triangles.len() * copies as usize;
    let mut mesh = Mesh {
        material: desc.material,
        back_material: desc.back_material,
        ..Mesh::default()
    };
    reserve(&mut mesh.positions, total_v, "vertices")?;
    reserve(&mut mesh.normals, total_v, "normals")?;
    reserve(&mut mesh.triangles, total_t, "triangles")?;
    let d = desc.array_spacing;
    for k in 0..cz {
        for j in 0..cy {
            for i in 0..cx {
                let offset =
                    desc.translate + DVec3::new(i as f64 * d.x, j as f64 * d.y, k as f64 * d.z);
                let base = mesh.positions.len() as u32;
                mesh.positions.extend(positions.iter().map(|&p| p + offset));
                if face_rule {
                    let world = &mesh.positions[base as usize..];
                    for c in world.chunks_exact(3) {
                        let n = face_normal(c[0], c[1], c[2]);
                        mesh.normals.extend([n, n, n]);
                    }
                } else {
                    mesh.normals.extend_from_slice(&normals);
                }
                mesh.triangles
                    .extend(triangles.iter().map(|t| t.map(|x| x + base)));
            }
        }
    }
    if let Some(i) = mesh.positions.iter().position(|&p| !within_magnitude(p)) {
        let file = match &desc.source {
            MeshSource::Obj(f) | MeshSource::Gltf(f) => format!(" of {}", f.display()),
            _ => String::new(),
        };
        let p = mesh.positions[i];
        let why = if p.is_finite() {
            format!("beyond {MAX_MAGNITUDE:e}, the largest magnitude the format takes")
        } else {
            String::from("not finite")
        };
        return Err(Error::Invalid(format!(
            "mesh: vertex {i}{file} is {p} after the transform, {why} (scale the mesh's \
             coordinates, translate, scale or array spacing down)"
        )));
    }
    let triangle_materials = triangle_materials.repeat(copies as usize);
    Ok(World {
        mesh,
        triangle_materials,
        materials: file_materials,
        warnings: geometry.warnings,
    })
}

/// A glTF file's geometry ([`super::gltf`]), or an error where the feature is off.
#[cfg(feature = "gltf")]
fn gltf_geometry(path: &std::path::Path, normals: bool, materials: bool) -> Result<Geometry> {
    super::gltf::load_gltf(path, normals, materials)
}

/// A glTF file's geometry ([`super::gltf`]), or an error where the feature is off.
#[cfg(not(feature = "gltf"))]
fn gltf_geometry(path: &std::path::Path, _: bool, _: bool) -> Result<Geometry> {
    Err(Error::Invalid(format!(
        "{}: this machband was built without the `gltf` feature",
        path.display()
    )))
}

/// The object-space geometry of the desc's source, before the normal rule (an OBJ's
/// materials read only `with_materials`).
fn source_geometry(desc: &MeshDesc, with_materials: bool) -> Result<Geometry> {
    Ok(match &desc.source {
        MeshSource::Obj(path) => load_obj(path, desc.normals == NormalRule::Auto, with_materials)?,
        MeshSource::Gltf(path) => {
            gltf_geometry(path, desc.normals == NormalRule::Auto, with_materials)?
        }
        MeshSource::Sphere {
            radius,
            segments,
            rings,
        } => sphere(*radius, *segments, *rings)?,
        MeshSource::Plane { size, subdivisions } => plane(*size, *subdivisions)?,
        MeshSource::Torus {
            major,
            minor,
            segments,
            sides,
        } => torus(*major, *minor, *segments, *sides)?,
        MeshSource::Cube { size } => cube(*size)?,
        MeshSource::Teapot { subdivisions } => {
            let t = super::teapot::tessellate(*subdivisions)?;
            Geometry {
                positions: t.positions,
                normals: Some(t.normals),
                triangles: t.triangles,
                ..Geometry::default()
            }
        }
    })
}

fn invalid(key: &str, message: String) -> Error {
    Error::Invalid(format!("mesh.{key}: {message}"))
}

/// Checks what the parser checks too, so `build` never computes from an impossible desc.
fn check_desc(desc: &MeshDesc) -> Result<()> {
    let positive = |key: &str, x: f64| {
        if x > 0.0 && x.is_finite() {
            Ok(())
        } else {
            Err(invalid(key, format!("must be > 0 and finite, got {x}")))
        }
    };
    let at_least = |key: &str, x: u32, min: u32| {
        if x >= min {
            Ok(())
        } else {
            Err(invalid(key, format!("must be >= {min}, got {x}")))
        }
    };
    match &desc.source {
        MeshSource::Obj(_) | MeshSource::Gltf(_) => {}
        MeshSource::Sphere {
            radius,
            segments,
            rings,
        } => {
            positive("sphere.radius", *radius)?;
            at_least("sphere.segments", *segments, 3)?;
            at_least("sphere.rings", *rings, 2)?;
        }
        MeshSource::Plane { size, subdivisions } => {
            positive("plane.size[0]", size[0])?;
            positive("plane.size[1]", size[1])?;
            at_least("plane.subdivisions[0]", subdivisions[0], 1)?;
            at_least("plane.subdivisions[1]", subdivisions[1], 1)?;
        }
        MeshSource::Torus {
            major,
            minor,
            segments,
            sides,
        } => {
            positive("torus.major", *major)?;
            positive("torus.minor", *minor)?;
            at_least("torus.segments", *segments, 3)?;
            at_least("torus.sides", *sides, 3)?;
        }
        MeshSource::Cube { size } => positive("cube.size", *size)?,
        MeshSource::Teapot { subdivisions } => {
            at_least("teapot.subdivisions", *subdivisions, 1)?;
        }
    }
    let finite = |key: &str, v: DVec3| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(invalid(key, format!("must be finite, got {v}")))
        }
    };
    finite("translate", desc.translate)?;
    finite("rotate_deg", desc.rotate_deg)?;
    finite("scale", desc.scale)?;
    finite("array.spacing", desc.array_spacing)?;
    if desc.scale.to_array().contains(&0.0) {
        return Err(invalid(
            "scale",
            format!("a zero factor is not allowed, got {}", desc.scale),
        ));
    }
    for (axis, &c) in ["x", "y", "z"].iter().zip(&desc.array_count) {
        at_least(&format!("array.count ({axis})"), c, 1)?;
    }
    Ok(())
}

/// Vertices and triangles of one copy of a procedural source (`None` for OBJ).
fn procedural_counts(source: &MeshSource) -> Option<(u128, u128)> {
    let w = |x: u32| x as u128;
    Some(match *source {
        MeshSource::Obj(_) | MeshSource::Gltf(_) => return None,
        MeshSource::Sphere {
            segments, rings, ..
        } => (
            (w(rings) + 1) * (w(segments) + 1),
            w(segments) * (2 * w(rings) - 2),
        ),
        MeshSource::Plane { subdivisions, .. } => {
            let [nx, nz] = subdivisions.map(w);
            ((nx + 1) * (nz + 1), 2 * nx * nz)
        }
        MeshSource::Torus {
            segments, sides, ..
        } => (
            (w(segments) + 1) * (w(sides) + 1),
            2 * w(segments) * w(sides),
        ),
        MeshSource::Cube { .. } => (24, 12),
        MeshSource::Teapot { subdivisions } => {
            let n = w(subdivisions);
            (32 * (n + 1) * (n + 1), 64 * n * n)
        }
    })
}

fn reserve<T>(v: &mut Vec<T>, n: usize, what: &str) -> Result<()> {
    v.try_reserve_exact(n)
        .map_err(|e| Error::Invalid(format!("mesh: cannot allocate {n} {what}: {e}")))
}

/// Empty vectors with room for `v` vertices (positions and normals) and `t` triangles;
/// counts were checked against [`MAX_ELEMENTS`] before.
fn with_capacity(v: usize, t: usize) -> Result<(Geometry, Vec<DVec3>)> {
    let mut g = Geometry::default();
    let mut normals = Vec::new();
    reserve(&mut g.positions, v, "vertices")?;
    reserve(&mut normals, v, "normals")?;
    reserve(&mut g.triangles, t, "triangles")?;
    Ok((g, normals))
}

fn sphere(radius: f64, segments: u32, rings: u32) -> Result<Geometry> {
    let (s, r) = (segments as usize, rings as usize);
    let (mut g, mut normals) = with_capacity((r + 1) * (s + 1), s * (2 * r - 2))?;
    for i in 0..=rings {
        let theta = PI * i as f64 / rings as f64;
        for j in 0..=segments {
            let phi = TAU * j as f64 / segments as f64;
            let n = DVec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                theta.sin() * phi.cos(),
            );
            g.positions.push(radius * n);
            normals.push(n);
        }
    }
    let row = segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let a = i * row + j;
            let b = a + row;
            let c = b + 1;
            let d = a + 1;
            if i != rings - 1 {
                g.triangles.push([a, b, c]);
            }
            if i != 0 {
                g.triangles.push([a, c, d]);
            }
        }
    }
    g.normals = Some(normals);
    Ok(g)
}

fn plane(size: [f64; 2], subdivisions: [u32; 2]) -> Result<Geometry> {
    let [sx, sz] = size;
    let [nx, nz] = subdivisions;
    let (x, z) = (nx as usize, nz as usize);
    let (mut g, mut normals) = with_capacity((x + 1) * (z + 1), 2 * x * z)?;
    for iz in 0..=nz {
        for ix in 0..=nx {
            g.positions.push(DVec3::new(
                -sx / 2.0 + sx * ix as f64 / nx as f64,
                0.0,
                -sz / 2.0 + sz * iz as f64 / nz as f64,
            ));
        }
    }
    let row = nx + 1;
    for iz in 0..nz {
        for ix in 0..nx {
            let a = iz * row + ix;
            let b = a + row;
            let c = b + 1;
            let d = a + 1;
            g.triangles.push([a, b, c]);
            g.triangles.push([a, c, d]);
        }
    }
    normals.resize(g.positions.len(), DVec3::Y);
    g.normals = Some(normals);
    Ok(g)
}

fn torus(major: f64, minor: f64, segments: u32, sides: u32) -> Result<Geometry> {
    let (s, k) = (segments as usize, sides as usize);
    let (mut g, mut normals) = with_capacity((s + 1) * (k + 1), 2 * s * k)?;
    for j in 0..=segments {
        let phi = TAU * j as f64 / segments as f64;
        for k in 0..=sides {
            let theta = TAU * k as f64 / sides as f64;
            let (st, ct) = (theta.sin(), theta.cos());
            let (sp, cp) = (phi.sin(), phi.cos());
            normals.push(DVec3::new(ct * cp, st, ct * sp));
            g.positions.push(
                (major + minor * ct) * DVec3::new(cp, 0.0, sp) + DVec3::new(0.0, minor * st, 0.0),
            );
        }
    }
    let row = sides + 1;
    for j in 0..segments {
        for k in 0..sides {
            let a = j * row + k;
            let b = a + 1;
            let c = b + row;
            let d = a + row;
            g.triangles.push([a, b, c]);
            g.triangles.push([a, c, d]);
        }
    }
    g.normals = Some(normals);
    Ok(g)
}

fn cube(size: f64) -> Result<Geometry> {
    let faces = [
        (DVec3::X, DVec3::NEG_Z, DVec3::Y),
        (DVec3::NEG_X, DVec3::Z, DVec3::Y),
        (DVec3::Y, DVec3::X, DVec3::NEG_Z),
        (DVec3::NEG_Y, DVec3::X, DVec3::Z),
        (DVec3::Z, DVec3::X, DVec3::Y),
        (DVec3::NEG_Z, DVec3::NEG_X, DVec3::Y),
    ];
    let (mut g, mut normals) = with_capacity(24, 12)?;
    for (f, (n, u, v)) in faces.into_iter().enumerate() {
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            g.positions.push(size / 2.0 * (n + su * u + sv * v));
            normals.push(n);
        }
        let b = 4 * f as u32;
        g.triangles.push([b, b + 1, b + 2]);
        g.triangles.push([b, b + 2, b + 3]);
    }
    g.normals = Some(normals);
    Ok(g)
}
