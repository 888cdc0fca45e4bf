//! Scenes built in code: the format's defaults as values ([`Scene::new`], [`Light::point`],
//! [`Light::directional`], [`Material::new`]), meshes from plain data
//! ([`Mesh::from_triangles`]: positions, triangles and a normal rule), and the camera and
//! lights of a mesh file rendered directly ([`Camera::framing`], [`Light::rig`]). What they make is
//! checked by [`Scene::validate`], with the keys and messages of the scene file's checks;
//! every renderer validates again before it draws.

use glam::DVec3;

use super::validate::{robust_normalize, validate_mesh};
use super::{Camera, Light, LightPosition, Material, Mesh, Projection, Scene};
use crate::Result;

/// The framing camera's vertical field of view (the format's default).
const FRAMING_FOVY_DEG: f64 = 45.0;

/// The framing camera's direction from the bounds' centre (front, right, above: glTF's
/// front faces +z, its up is +y).
const FRAMING_VIEW: DVec3 = DVec3::new(1.0, 1.0, 2.0);

/// A rig light: where it shines from in the camera's axes (right, up, backward), its
/// diffuse and its specular intensity.
struct RigLight {
    from: DVec3,
    diffuse: f64,
    specular: f64,
}

/// The default rig: a key light above right of the camera, a weaker fill from its left
/// without a highlight.
const RIG: [RigLight; 2] = [
    RigLight {
        from: DVec3::new(1.0, 1.5, 1.0),
        diffuse: 0.8,
        specular: 0.8,
    },
    RigLight {
        from: DVec3::new(-1.5, 0.25, 1.0),
        diffuse: 0.3,
        specular: 0.0,
    },
];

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

impl Camera {
    /// The camera a mesh file rendered directly gets where it has none (a glTF file
    /// without a camera, [`Scene::from_gltf`]): a 45-degree perspective view from the
    /// front, right and above (+z, +x, +y; up +y) whose vertical field of view holds the
    /// sphere of `radius` around `centre` (radius 1 where it is not positive), near and
    /// far planes around it. `(centre, radius)` is typically [`Scene::centre_and_radius`].
    pub fn framing((centre, radius): (DVec3, f64)) -> Camera {
        let r = if radius > 0.0 { radius } else { 1.0 };
        let d = r / (FRAMING_FOVY_DEG * 0.5).to_radians().sin();
        Camera {
            eye: centre + robust_normalize(FRAMING_VIEW) * d,
            target: centre,
            up: DVec3::Y,
            projection: Projection::Perspective {
                fovy_deg: FRAMING_FOVY_DEG,
            },
            near: (d - r) * 0.5,
            far: (d + r) * 2.0,
        }
    }
}

impl Light {
    /// The lights a mesh file rendered directly gets where it places none (as
    /// [`Camera::framing`]): two directional lights in `camera`'s axes, a key light above
    /// right of the camera (diffuse and specular 0.8) and a weaker fill from its left
    /// without a highlight (diffuse 0.3).
    pub fn rig(camera: &Camera) -> Vec<Light> {
        let back = robust_normalize(camera.eye - camera.target);
        let right = robust_normalize(camera.up.cross(back));
        let up = back.cross(right);
        RIG.iter()
            .map(|l| Light {
                diffuse: DVec3::splat(l.diffuse),
                specular: DVec3::splat(l.specular),
                ..Light::directional(right * l.from.x + up * l.from.y + back * l.from.z)
            })
            .collect()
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
                    mesh.normals =
                        super::geometry::average_normals(&mesh.positions, &mesh.triangles);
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
