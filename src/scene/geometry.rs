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
    /// One line per kind of thing the source skipped (a glTF's lines, skins, ...),
    /// naming the file, for the user.
    pub warnings: Vec<String>,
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

/// The unit face normal, or `None` for a degenerate triangle (the same test as
/// [`super::mesh::face_normal`]).
fn try_face_normal(p0: DVec3, p1: DVec3, p2: DVec3) -> Option<DVec3> {
    let c = (p1 - p0).cross(p2 - p0);
    let len = c.length();
    (len > 0.0 && len.is_finite()).then(|| c / len)
}

/// The "average" rule, per vertex index: the normalised sum of the unit normals of the
/// non-degenerate triangles using the vertex; where that sum is zero (shorter than 1e-12
/// per contributing triangle, i.e. zero up to rounding), the first such triangle's normal;
/// a vertex of no such triangle gets (0, 0, 1).
pub(crate) fn average_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut sum = vec![DVec3::ZERO; positions.len()];
    let mut first: Vec<Option<DVec3>> = vec![None; positions.len()];
    let mut count = vec![0u32; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let Some(n) = try_face_normal(positions[a], positions[b], positions[c]) else {
            continue;
        };
        // A non-degenerate triangle has three distinct indices.
        for i in [a, b, c] {
            sum[i] += n;
            count[i] += 1;
            first[i].get_or_insert(n);
        }
    }
    sum.iter()
        .zip(&first)
        .zip(&count)
        .map(|((&s, &f), &k)| match f {
            None => DVec3::Z,
            Some(f) if s.length() <= 1e-12 * k as f64 => f,
            Some(f) => unit(s).unwrap_or(f),
        })
        .collect()
}
