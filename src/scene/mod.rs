//! The scene model: what a scene file (`docs/scene-format.md`) says, resolved into world
//! space and checked. Both renderers take a [`Scene`] and nothing else.
//!
//! A scene comes from a file ([`Scene::load`]: the TOML format, or a glTF or OBJ file
//! rendered directly), from [`Scene::default_scene`], or from code ([`Scene::new`],
//! [`Light::point`], [`Material::new`], [`Mesh::from_triangles`]); [`Animated`] gives the
//! scene of each frame of an animated scene file. [`Scene::validate`] checks one built or
//! changed in code (every renderer calls it first).
//!
//! Inside (private): `parse` reads the TOML text (every key, default and range of the
//! format, errors naming file, line and key); `mesh` builds world-space triangle meshes
//! from the procedural sources, OBJ files (read by `obj`, its materials by `mtl`) and glTF
//! files (read by `gltf`), each giving the object-space geometry of `geometry`, with
//! transforms, `array` copies and the three normal rules; `teapot` tessellates Newell's
//! Bezier patches; `camera` holds the view and projection (gluLookAt, gluPerspective,
//! glOrtho); `build` makes scenes in code; `validate` holds the checks of ranges, indices
//! and counts that the parser and [`Scene::validate`] share; `anim` the animation tracks;
//! `gltf_scene` reads a glTF file as a whole scene, with its camera and lights.

pub(crate) mod anim;
mod build;
pub(crate) mod camera;
mod geometry;
#[cfg(feature = "gltf")]
mod gltf;
#[cfg(feature = "gltf")]
mod gltf_accessor;
#[cfg(feature = "gltf")]
mod gltf_scene;
pub(crate) mod mesh;
mod mtl;
mod obj;
pub(crate) mod parse;
pub(crate) mod teapot;
pub(crate) mod validate;
pub use validate::MAX_MAGNITUDE;

use std::path::Path;

use glam::DVec3;

pub use anim::Animated;
pub use build::Normals;
pub use camera::{Camera, Projection};
pub use mesh::Mesh;

use crate::Result;

/// Shadows: a triangle met from behind by a shadow ray within this fraction of the
/// scene's radius ([`Scene::centre_and_radius`]) of the shading point does not block
/// (`docs/scene-format.md`, Lighting: the facets beside a shading point).
pub const NEAR_BACK: f64 = 1e-3;

/// The largest output width and height (the format's limit).
pub const MAX_SIDE: u32 = 32768;

/// The built-in default scene (also `assets/scenes/default.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../assets/scenes/default.toml");

/// A loaded scene: options, camera, lights, materials, and world-space meshes in
/// submission order.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Size, background, encoding, samples (`[output]`).
    pub output: Output,
    /// Shading, culling, shadows and the other switches (`[render]`).
    pub render: RenderOptions,
    /// The camera (`[camera]`).
    pub camera: Camera,
    /// Global ambient intensity `I_a` (`[ambient] color`).
    pub ambient: DVec3,
    /// Lights in file order.
    pub lights: Vec<Light>,
    /// Materials; index 0 is the default material (OpenGL's), file materials follow in
    /// file order.
    pub materials: Vec<Material>,
    /// Meshes in file order; `array` copies of one `[[mesh]]` are concatenated into one
    /// [`Mesh`] in their submission order (x fastest, then y, then z).
    pub meshes: Vec<Mesh>,
    /// What the mesh readers skipped, one line per kind and file (a glTF file's lines,
    /// skins, textures, ...), for the user; the picture is what the format says without
    /// them.
    pub warnings: Vec<String>,
}

/// How linear colour becomes bytes (`output.encoding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// byte = round(clamp(c, 0, 1) * 255)
    Direct,
    /// the sRGB transfer curve, then as `Direct`
    Srgb,
}

/// `[output]`: the image's size, background, encoding and samples per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Pixels per row, 1 ..= 32768.
    pub width: u32,
    /// Rows, 1 ..= 32768.
    pub height: u32,
    /// Linear RGB of pixels no triangle covers.
    pub background: DVec3,
    /// How the 8-bit outputs encode linear colour.
    pub encoding: Encoding,
    /// 1, 4, 8 or 16.
    pub samples: u32,
}

/// The shading mode: where the lighting equation is evaluated. Its discriminant is the
/// one code of the mode where a `u8` must stand for it (the fast renderer's shaders take
/// it as a const parameter, so that each mode compiles to its own loop).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Shading {
    /// Once per triangle, at its centroid with its face normal.
    Flat = 0,
    /// At the vertices (averaged normals), colours interpolated.
    Gouraud = 1,
    /// At every pixel, with the interpolated normal.
    Phong = 2,
}

impl Shading {
    /// Every mode, in the order of the format's documentation.
    pub const ALL: [Shading; 3] = [Shading::Flat, Shading::Gouraud, Shading::Phong];

    /// The mode of a code (`mode as u8`); codes past Phong's give Phong.
    pub(crate) const fn from_code(code: u8) -> Shading {
        match code {
            0 => Shading::Flat,
            1 => Shading::Gouraud,
            _ => Shading::Phong,
        }
    }

    /// The mode's name in the scene format (`render.shading`) and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Shading::Flat => "flat",
            Shading::Gouraud => "gouraud",
            Shading::Phong => "phong",
        }
    }
}

/// The specular term's S (`render.specular`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpecularModel {
    /// S = N.H, H = normalize(L + V)
    Blinn,
    /// S = R.V, R = 2(N.L)N - L
    Phong,
}

/// Which faces are dropped (`render.cull`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cull {
    /// Back faces (clockwise on the screen).
    Back,
    /// Front faces (counter-clockwise on the screen).
    Front,
    /// No face.
    None,
}

/// `[render]`: the switches of the pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Where the lighting is evaluated.
    pub shading: Shading,
    /// Blinn (N.H) or Phong (R.V).
    pub specular: SpecularModel,
    /// V towards the eye (true) or the camera's backward axis.
    pub local_viewer: bool,
    /// Back faces lit with -N and the back material.
    pub two_sided: bool,
    /// Faces dropped before rasterization.
    pub cull: Cull,
    /// Attributes interpolated perspective-correctly.
    pub perspective_correct: bool,
    /// Shadow rays to every light.
    pub shadows: bool,
    /// Lit colours clamped to [0, 1].
    pub clamp: bool,
}

/// Where a light is (`light.position`, its w).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightPosition {
    /// w = 1: a point source at this world position.
    Point(DVec3),
    /// w = 0: a directional source; the unit vector points towards the light.
    Directional(DVec3),
}

/// A distributed (area) source: `samples[0] * samples[1]` point sources on a rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Area {
    /// One side of the rectangle (world units).
    pub u: DVec3,
    /// The other side.
    pub v: DVec3,
    /// [nu, nv], each >= 1.
    pub samples: [u32; 2],
    /// `jitter = true`: per pixel (Phong), each sample point lies at a hashed place in
    /// its cell instead of the cell's centre (`crate::lighting::jitter_offset`).
    pub jitter: bool,
}

/// A `[[light]]`: a point, spot, directional or distributed source.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// A point (w = 1) or a direction (w = 0).
    pub position: LightPosition,
    /// Ambient intensity.
    pub ambient: DVec3,
    /// Diffuse intensity.
    pub diffuse: DVec3,
    /// Specular intensity.
    pub specular: DVec3,
    /// [kc, kl, kq]; [1, 0, 0] for directional lights.
    pub attenuation: DVec3,
    /// Unit vector (normalised on load).
    pub spot_direction: DVec3,
    /// The spot's falloff exponent, 0 ..= 10000.
    pub spot_exponent: f64,
    /// 180 means "not a spot light"; else 0 ..= 90.
    pub spot_cutoff_deg: f64,
    /// A distributed source's rectangle and sample counts; `None` for one point.
    pub area: Option<Area>,
}

/// The weight W of the specular term (`material.specular_weight`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpecularWeight {
    /// W = the material's specular colour.
    Constant,
    /// Schlick's Fresnel approximation with F0 = the specular colour.
    Schlick,
}

/// A `[[material]]`: the coefficients of the lighting equation.
///
/// `clone_from` keeps the target's name buffer, so taking a scene's materials into a
/// prepared scene each frame ([`crate::Prepared::update`]) allocates nothing.
#[derive(Debug, PartialEq)]
pub struct Material {
    /// The name meshes refer to it by (unique in a file).
    pub name: String,
    /// Ambient reflectance.
    pub ambient: DVec3,
    /// Diffuse reflectance.
    pub diffuse: DVec3,
    /// Specular reflectance.
    pub specular: DVec3,
    /// Emitted colour.
    pub emission: DVec3,
    /// Per channel n_s (a scalar in the file is copied to all three).
    pub shininess: DVec3,
    /// Constant or Schlick.
    pub specular_weight: SpecularWeight,
}

impl Clone for Material {
    fn clone(&self) -> Self {
        Material {
            name: self.name.clone(),
            ..*self
        }
    }

    fn clone_from(&mut self, source: &Self) {
        let mut name = std::mem::take(&mut self.name);
        name.clone_from(&source.name);
        *self = Material { name, ..*source };
    }
}

impl Default for Material {
    /// OpenGL's default material, the format's defaults.
    fn default() -> Self {
        Material {
            name: String::from("default"),
            ambient: DVec3::splat(0.2),
            diffuse: DVec3::splat(0.8),
            specular: DVec3::ZERO,
            emission: DVec3::ZERO,
            shininess: DVec3::ZERO,
            specular_weight: SpecularWeight::Constant,
        }
    }
}

impl Scene {
    /// Loads a scene file; mesh paths resolve against the file's folder.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|source| crate::Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        parse::parse_scene(&text, path, dir)
    }

    /// Parses scene text. `file` names the text in errors; `dir` is where relative mesh
    /// paths resolve.
    pub fn from_str(text: &str, file: &Path, dir: &Path) -> Result<Scene> {
        parse::parse_scene(text, file, dir)
    }

    /// A glTF 2.0 file (`.gltf` with its buffers, or `.glb`) as a whole scene: its
    /// meshes, its first camera in node order and its `KHR_lights_punctual` lights, or a
    /// camera framing the meshes and a default rig of lights where it places none
    /// (`docs/scene-format.md`, glTF files rendered directly). Without the `gltf` cargo
    /// feature, an error.
    pub fn from_gltf(path: &Path) -> Result<Scene> {
        #[cfg(feature = "gltf")]
        return gltf_scene::load(path);
        #[cfg(not(feature = "gltf"))]
        Err(crate::Error::Invalid(format!(
            "{}: this machband was built without the `gltf` feature",
            path.display()
        )))
    }

    /// Whether `path` names a glTF file by its extension (`.gltf` or `.glb`, any case),
    /// for [`Scene::from_gltf`].
    pub fn is_gltf_path(path: &Path) -> bool {
        path.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
    }

    /// An error listing [`Scene::warnings`] where there are any ([`crate::Error::Strict`]):
    /// for a pipeline that wants a real file's small defects (a zero-length normal, an
    /// undefined `usemtl`, a skipped glTF feature) refused rather than repaired.
    pub fn deny_warnings(&self) -> Result<()> {
        if self.warnings.is_empty() {
            return Ok(());
        }
        Err(crate::Error::Strict {
            warnings: self.warnings.clone(),
        })
    }

    /// The built-in default scene (its teapot and meshes need no files).
    pub fn default_scene() -> Result<Scene> {
        parse::parse_scene(
            DEFAULT_SCENE,
            Path::new("<built-in default scene>"),
            Path::new("."),
        )
    }

    /// The centre and half-diagonal of the axis-aligned box around every triangle's
    /// vertices (the shadow rule's c and r); (0, 0, 0) and 0 without triangles.
    pub fn centre_and_radius(&self) -> (DVec3, f64) {
        centre_and_radius_of(self.meshes.iter().flat_map(|mesh| {
            mesh.triangles
                .iter()
                .flatten()
                .map(|&i| mesh.positions[i as usize])
        }))
    }

    /// Total triangle count over all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles.len()).sum()
    }
}

/// The centre and half-diagonal of the axis-aligned box around `points` ((0, 0, 0) and 0
/// for none): [`Scene::centre_and_radius`] of the triangles' vertices, wherever they are
/// kept.
pub fn centre_and_radius_of(points: impl IntoIterator<Item = DVec3>) -> (DVec3, f64) {
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if lo.x > hi.x {
        (DVec3::ZERO, 0.0)
    } else {
        ((lo + hi) * 0.5, (hi - lo).length() * 0.5)
    }
}

/// Direct3D / Vulkan standard sample positions, in 1/16 pixel from the pixel centre
/// (x right, y down).
pub const SAMPLES_4: [(i32, i32); 4] = [(-2, -6), (6, -2), (-6, 2), (2, 6)];
/// The 8-sample pattern (Direct3D / Vulkan standard).
pub const SAMPLES_8: [(i32, i32); 8] = [
    (1, -3),
    (-1, 3),
    (5, 1),
    (-3, -5),
    (-5, 5),
    (-7, -1),
    (3, 7),
    (7, -7),
];
/// The 16-sample pattern (Direct3D / Vulkan standard).
pub const SAMPLES_16: [(i32, i32); 16] = [
    (1, 1),
    (-1, -3),
    (-3, 2),
    (4, -1),
    (-5, -2),
    (2, 5),
    (5, 3),
    (3, -5),
    (-2, 6),
    (0, -7),
    (-4, -6),
    (-6, 4),
    (-8, 0),
    (7, -4),
    (6, 7),
    (-7, -8),
];

/// The sample offsets for `samples` per pixel (1, 4, 8, 16), in 1/16 pixel from the centre.
pub fn sample_offsets(samples: u32) -> Option<&'static [(i32, i32)]> {
    match samples {
        1 => Some(&[(0, 0)]),
        4 => Some(&SAMPLES_4),
        8 => Some(&SAMPLES_8),
        16 => Some(&SAMPLES_16),
        _ => None,
    }
}

/// Loading an animated scene (here, beside [`Scene::load`], so that the animation model
/// does not refer to the parser, which refers to it).
impl Animated {
    /// Loads a scene file with its animation (a file without `[animation]`: one frame).
    pub fn load(path: &Path) -> Result<Animated> {
        let text = std::fs::read_to_string(path).map_err(|source| crate::Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Animated::from_str(&text, path, dir)
    }

    /// [`Animated::load`] of scene text (`file` names it in errors, `dir` resolves paths).
    pub fn from_str(text: &str, file: &Path, dir: &Path) -> Result<Animated> {
        let desc = parse::parse_desc(text, file, dir)?;
        let mut scene = desc.scene;
        let parts = parse::build_meshes(&mut scene, &desc.meshes)?;
        Ok(Animated {
            scene,
            meshes: desc.meshes,
            parts,
            animation: desc.animation,
        })
    }

    /// A still of `scene`: one frame, nothing animated (e.g. [`Scene::from_gltf`]'s).
    pub fn still(scene: Scene) -> Animated {
        Animated {
            scene,
            meshes: Vec::new(),
            parts: Vec::new(),
            animation: anim::Animation::default(),
        }
    }

    /// The built-in default scene, a still.
    pub fn default_scene() -> Result<Animated> {
        Animated::from_str(
            DEFAULT_SCENE,
            Path::new("<built-in default scene>"),
            Path::new("."),
        )
    }
}
