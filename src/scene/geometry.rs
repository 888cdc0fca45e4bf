//! What every mesh source gives the builder ([`super::mesh`]): object-space
//! [`Geometry`] (positions, the source's own normals if any, triangles), and the checks
//! and helpers the sources share (the element limit, robust normalisation).

use glam::DVec3;

use super::Material;
use crate::{Error, Result};

/// In [`Geometry::triangle_materials`]: the triangle takes the mesh's own material.
pub(crate) const NO_MATERIAL: u32 = u32::MAX;

/// The most vertices, and the most triangles, one built mesh may hold: indices are `u32`
/// and `u32::MAX` is the renderers' "no triangle" id.
pub const MAX_ELEMENTS: u64 = u32::MAX as u64 - 1;

/// Object-space geometry of one copy, before the transform.
#[derive(Debug, Default)]
pub(crate) struct Geometry {
    pub positions: Vec<DVec3>,
    /// The source's own unit normals (analytic, or the OBJ's per-corner ones), if any.
    pub normals: Option<Vec<DVec3>>,
    pub triangles: Vec<[u32; 3]>,
    /// The source file's materials (an OBJ's `usemtl` ones), in order of first use.
    pub materials: Vec<Material>,
    /// Per triangle, its index into `materials` or [`NO_MATERIAL`]; empty where the file
    /// gives no materials.
    pub triangle_materials: Vec<u32>,
}

/// An error unless both counts fit [`MAX_ELEMENTS`].
pub(crate) fn check_counts(vertices: u128, triangles: u128) -> Result<()> {
    let max = MAX_ELEMENTS as u128;
    if vertices > max || triangles > max {
        return Err(Error::Invalid(format!(
            "mesh: {vertices} vertices and {triangles} triangles (with its array copies) are \
             more than the {max} that u32 indices allow; use fewer subdivisions or copies"
        )));
    }
    Ok(())
}

/// `v / |v|`, robust against overflow and underflow of `|v|`; `None` for a zero or
/// non-finite `v`.
pub(crate) fn unit(v: DVec3) -> Option<DVec3> {
    let m = v.abs().max_element();
    if !(m > 0.0 && m.is_finite()) {
        return None;
    }
    let w = v / m;
    Some(w / w.length())
}
