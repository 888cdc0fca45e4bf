//! World-space triangle meshes: the procedural sources of the format (sphere, plane, torus,
//! cube, teapot) and OBJ files, transformed (`T * Rz * Ry * Rx * S`, normals by the
//! inverse transpose), copied by `array`, with the "auto", "average" and "face" normal rules.

use std::path::PathBuf;

use glam::DVec3;

/// A triangle mesh in world space.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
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
    Sphere {
        radius: f64,
        segments: u32,
        rings: u32,
    },
    Plane {
        size: [f64; 2],
        subdivisions: [u32; 2],
    },
    Torus {
        major: f64,
        minor: f64,
        segments: u32,
        sides: u32,
    },
    Cube {
        size: f64,
    },
    Teapot {
        subdivisions: u32,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalRule {
    Auto,
    Average,
    Face,
}

/// A `[[mesh]]` table, parsed and checked, not yet built.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshDesc {
    pub source: MeshSource,
    pub normals: NormalRule,
    pub translate: DVec3,
    pub rotate_deg: DVec3,
    /// Per-axis scale factors, none zero.
    pub scale: DVec3,
    pub array_count: [u32; 3],
    pub array_spacing: DVec3,
    pub material: u32,
    pub back_material: u32,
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
pub fn build(desc: &MeshDesc) -> crate::Result<Mesh> {
    let _ = desc;
    todo!("mesh builder")
}
