//! Scenes built in code: the format's defaults as values ([`Scene::new`], [`Light::point`],
//! [`Light::directional`], [`Material::new`]) and meshes from plain data
//! ([`Mesh::from_triangles`]: positions, triangles and a normal rule). What they make is
//! checked by [`Scene::validate`], with the keys and messages of the scene file's checks;
//! every renderer validates again before it draws.

use glam::DVec3;

use super::validate::{robust_normalize, validate_mesh};
use super::{Light, LightPosition, Material, Mesh, Scene};
use crate::Result;

/// Where a mesh built in code gets its vertex normals.
#[derive(Clone, Debug, PartialEq)]
pub enum Normals {
    /// One unit normal per position, as given.
    Given(Vec<DVec3>),
    /// The format's "average" rule: per position, the normalised sum of the face normals
    /// of the triangles that use it.
    Average,
    /// The format's "face" rule: every triangle gets its own three vertices with its face
    /// normal (faceted).
    Face,
}

impl Scene {
    /// A scene with the format's default for every value (what a file of only
    /// `format = 1` gives): 1920 x 1080, black background, gouraud shading, the default
    /// camera at (0, 0, 5) looking at the origin, global ambient 0.2, no lights, the
    /// default material at index 0, no meshes. Change its fields, push lights, materials
    /// and meshes, then [`Scene::validate`] (the renderers do too).
    pub fn new() -> Scene {
        let desc = super::parse::parse_desc(
            "format = 1",
            std::path::Path::new("<defaults>"),
            std::path::Path::new("."),
        );
        desc.map(|d| d.scene)
            .unwrap_or_else(|e| unreachable!("the empty scene parses: {e}"))
    }

    /// Appends a material and returns its index (for [`Mesh::material`]).
    pub fn add_material(&mut self, material: Material) -> u32 {
        self.materials.push(material);
        self.materials.len() as u32 - 1
    }
}

impl Default for Scene {
    /// [`Scene::new`].
    fn default() -> Self {
        Scene::new()
    }
}

impl Light {
    /// A point light at `position` with the format's defaults: white diffuse and
    /// specular, no ambient, no attenuation, no spot.
    pub fn point(position: DVec3) -> Light {
        Light {
            position: LightPosition::Point(position),
            ambient: DVec3::ZERO,
            diffuse: DVec3::ONE,
            specular: DVec3::ONE,
            attenuation: DVec3::X,
            spot_direction: DVec3::NEG_Z,
            spot_exponent: 0.0,
            spot_cutoff_deg: 180.0,
            area: None,
        }
    }

    /// A directional light shining from `towards` (normalised here; a zero or
    /// non-finite vector is left as it is for [`Scene::validate`] to report), with the
    /// defaults of [`Light::point`].
    pub fn directional(towards: DVec3) -> Light {
        let d = if towards != DVec3::ZERO && towards.is_finite() {
            robust_normalize(towards)
        } else {
            towards
        };
        Light {
            position: LightPosition::Directional(d),
            ..Light::point(DVec3::ZERO)
        }
    }
}

impl Material {
    /// OpenGL's default material under `name`.
    pub fn new(name: impl Into<String>) -> Material {
        Material {
            name: name.into(),
            ..Material::default()
        }
    }
}

impl Mesh {
    /// A world-space mesh from plain data: `triangles` index `positions` counter-clockwise
    /// from the front; normals by `normals`. Material and back material are 0 (the
    /// default material; set [`Mesh::material`] and [`Mesh::back_material`] after). An
    /// index past the positions, a non-finite position, or given normals that are not one
    /// unit vector per position is an error naming `mesh.triangles[i]`,
    /// `mesh.positions[i]` or `mesh.normals[i]`.
    pub fn from_triangles(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        normals: Normals,
    ) -> Result<Mesh> {
        let check = |mesh: &Mesh| validate_mesh(&"mesh", mesh, usize::MAX);
        let mut mesh = Mesh {
            normals: Vec::new(),
            positions,
            triangles,
            material: 0,
            back_material: 0,
        };
        match normals {
            Normals::Given(n) => mesh.normals = n,
            Normals::Average | Normals::Face => {
                // The indices first: the rules read the positions they name.
                mesh.normals = vec![DVec3::Z; mesh.positions.len()];
                check(&mesh)?;
                if normals == Normals::Average {
                    mesh.normals = super::mesh::average_normals(&mesh.positions, &mesh.triangles);
                } else {
                    mesh = faceted(&mesh)?;
                }
            }
        }
        check(&mesh)?;
        Ok(mesh)
    }
}

/// `mesh` with three vertices of its own per triangle, each with the face normal.
fn faceted(mesh: &Mesh) -> Result<Mesh> {
    let n = mesh.triangles.len();
    if n >= (u32::MAX / 3) as usize {
        return Err(crate::Error::Size {
            key: String::from("mesh.triangles"),
            message: format!(
                "{n} triangles need {} vertices with Normals::Face; u32 indices allow at \
                 most {}: use Normals::Average or split the mesh",
                3 * n as u64,
                u32::MAX - 1
            ),
        });
    }
    let mut out = Mesh {
        positions: Vec::with_capacity(mesh.triangles.len() * 3),
        normals: Vec::with_capacity(mesh.triangles.len() * 3),
        triangles: Vec::with_capacity(mesh.triangles.len()),
        material: mesh.material,
        back_material: mesh.back_material,
    };
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let p = tri.map(|i| mesh.positions[i as usize]);
        let n = super::mesh::face_normal(p[0], p[1], p[2]);
        out.positions.extend(p);
        out.normals.extend([n; 3]);
        let base = 3 * t as u32;
        out.triangles.push([base, base + 1, base + 2]);
    }
    Ok(out)
}
