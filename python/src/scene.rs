//! `machband.Scene`: a scene loaded from a file, the built-in default one, or one mesh
//! from numpy arrays (`Scene.from_mesh`), with its output size and samples settable.
//!
//! Takes paths and numpy arrays; gives a checked `machband::Scene`, or a `ValueError`
//! naming the argument and the index that is wrong (a `TypeError` for an array of a
//! dtype it does not take).

use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DVec3};
use machband::Scene;
use machband::scene::{Camera, Encoding, Light, Material, Mesh, Normals, Shading};
use numpy::{PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyImportError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::{keys, to_py};

/// A scene: camera, lights, materials and triangle meshes, and the output (size,
/// samples). Made by `Scene.load(path)`, `Scene.default()` or `Scene.from_mesh(...)`;
/// `width`, `height`, `samples` and `shading` may be set before a render or a prepare (the
/// renderer checks them: 1 to 32768 pixels, 1, 4, 8 or 16 samples per pixel).
#[pyclass(name = "Scene", module = "machband")]
pub struct PyScene {
    pub(crate) scene: Scene,
}

#[pymethods]
impl PyScene {
    /// Loads a scene file: the TOML scene format (docs/scene-format.md; mesh paths
    /// relative to the file); a glTF 2.0 file (.gltf, .glb) rendered directly, with its
    /// camera and lights or a framing camera and the default lights; or a Wavefront OBJ
    /// file (.obj) rendered directly, as a `[[mesh]]` with `obj = path` and every
    /// default gives it (its faces triangulated, its normals where it has them, the
    /// materials of the MTL files it names by `mtllib`/`usemtl`: Ka, Kd, Ks, Ke, Ns;
    /// not textures) under from_mesh's set-up (framing camera, the default lights,
    /// Phong, sRGB, 1920 x 1080). Raises SceneError naming the file, line and key that
    /// is wrong, OSError for a file that cannot be read.
    ///
    /// A real file's small defects (a zero-length normal, a `usemtl` naming no defined
    /// material, a glTF feature skipped) are repaired, each kind one line in `warnings`;
    /// with strict=True they raise SceneError instead, naming each.
    #[staticmethod]
    #[pyo3(signature = (path, *, strict = false))]
    fn load(py: Python<'_>, path: PathBuf, strict: bool) -> PyResult<PyScene> {
        let scene = if is_obj_path(&path) {
            obj_scene(py, &path)?.scene
        } else {
            let loaded = py.detach(|| {
                if Scene::is_gltf_path(&path) {
                    Scene::from_gltf(&path)
                } else {
                    Scene::load(&path)
                }
            });
            loaded.map_err(|e| to_py(py, e))?
        };
        if strict {
            scene.deny_warnings().map_err(|e| to_py(py, e))?;
        }
        Ok(PyScene { scene })
    }

    /// What loading repaired or skipped, one line per kind (naming the file and line).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.scene.warnings.clone()
    }

    /// The built-in default scene: a teapot and five spheres on a ground plane under
    /// three lights with shadows, 1280 x 720, 4 samples per pixel (what `machband
    /// render` draws without a scene file).
    #[staticmethod]
    fn default(py: Python<'_>) -> PyResult<PyScene> {
        let scene = Scene::default_scene().map_err(|e| to_py(py, e))?;
        Ok(PyScene { scene })
    }

    /// One triangle mesh from numpy arrays, set up as a mesh file rendered directly: a
    /// camera framing it (45-degree perspective from the front, right and above, +y up),
    /// two directional lights in the camera's axes, OpenGL's default material, Phong
    /// shading with a local viewer, sRGB output, 1920 x 1080, 1 sample per pixel.
    ///
    /// vertices: float32 or float64, shape (N, 3), finite. faces: int32, int64 or uint32,
    /// shape (M, 3), each index in 0..N, counter-clockwise seen from the front.
    /// normals: None (each vertex gets the normalised sum of its faces' normals), or
    /// float32 or float64 of shape (N, 3), one nonzero normal per vertex (normalised
    /// here). Any strides. Raises ValueError naming the argument and the index that is
    /// wrong, TypeError for another dtype or for something that is not a numpy array.
    ///
    /// Keywords (each as the attribute of that name, set after): camera, a dict of
    /// `[camera]` keys put over the framing camera (see `Scene.camera`); lights, a list
    /// of `[[light]]` dicts in place of the two (the default ones follow the camera);
    /// material, a `[[material]]` dict for the mesh's material (index 0); shading,
    /// width, height, samples. A value the scene format refuses is a SceneError naming
    /// its key.
    #[staticmethod]
    #[pyo3(signature = (vertices, faces, normals = None, *, camera = None, lights = None,
                        material = None, shading = "phong", width = 1920, height = 1080,
                        samples = 1))]
    #[allow(clippy::too_many_arguments)]
    fn from_mesh(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        normals: Option<&Bound<'_, PyAny>>,
        camera: Option<&Bound<'_, PyAny>>,
        lights: Option<&Bound<'_, PyAny>>,
        material: Option<&Bound<'_, PyAny>>,
        shading: &str,
        width: u32,
        height: u32,
        samples: u32,
    ) -> PyResult<PyScene> {
        let mesh = numpy_mesh(py, vertices, faces, normals)?;
        let options = Options {
            camera,
            lights,
            material,
            shading,
            width,
            height,
            samples,
        };
        mesh_scene(py, vec![(mesh, None)], &options)
    }

    /// A trimesh.Trimesh, or every mesh that a trimesh.Scene's graph places (each with
    /// its world transform applied, as `Scene.dump()` does; a mirroring one reverses the
    /// winding), as one mesh each, set up as `from_mesh`
    /// sets one up (the same keywords; `material` is the default material, index 0).
    ///
    /// Carried over: the vertices and faces; the vertex normals trimesh holds already
    /// (loaded from a file or computed before), else each vertex gets the normalised sum
    /// of its faces' normals (from_mesh's rule); one colour per mesh where it has a
    /// simple one: the main_color of a textured visual's material, or colours set for
    /// the faces or the vertices that are all the same. That colour c (RGB / 255, taken
    /// as linear, as trimesh's glTF export writes it) is the mesh's material's ambient
    /// and diffuse, the rest OpenGL's default (no specular). Not carried over: textures
    /// and UVs, colours that vary over a mesh (the mesh gets the default material),
    /// alpha, and the scene's camera and lights (the framing camera and the default
    /// lights, or the keywords). Geometry that is not a Trimesh (paths, point clouds) is
    /// skipped. Raises ImportError where trimesh is not installed, TypeError for another
    /// object.
    #[staticmethod]
    #[pyo3(signature = (mesh, *, camera = None, lights = None, material = None,
                        shading = "phong", width = 1920, height = 1080, samples = 1))]
    #[allow(clippy::too_many_arguments)]
    fn from_trimesh(
        py: Python<'_>,
        mesh: &Bound<'_, PyAny>,
        camera: Option<&Bound<'_, PyAny>>,
        lights: Option<&Bound<'_, PyAny>>,
        material: Option<&Bound<'_, PyAny>>,
        shading: &str,
        width: u32,
        height: u32,
        samples: u32,
    ) -> PyResult<PyScene> {
        let meshes = trimesh_meshes(py, mesh)?;
        let options = Options {
            camera,
            lights,
            material,
            shading,
            width,
            height,
            samples,
        };
        mesh_scene(py, meshes, &options)
    }

    /// The camera, as a dict: eye, target, up (3-tuples), fov (the vertical field of
    /// view in degrees; None for an orthographic camera), ortho_height (None for a
    /// perspective one), near and far. Set it with a dict of any of those keys (the
    /// `[camera]` keys of the scene format; `fovy_deg` is `fov`): each key left out (or
    /// None) keeps its value; `fov` or `ortho_height` picks the projection. A value the
    /// format refuses is a SceneError naming the key (`camera.fov`), and nothing changes.
    #[getter]
    fn camera<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        keys::camera_dict(py, &self.scene.camera)
    }

    #[setter]
    fn set_camera(&mut self, py: Python<'_>, camera: &Bound<'_, PyAny>) -> PyResult<()> {
        self.scene.camera = keys::camera(py, camera, &self.scene.camera, &self.scene.output)?;
        Ok(())
    }

    /// The lights, as a list of dicts with the `[[light]]` keys of the scene format:
    /// position (x, y, z, w: w = 1 a point light at xyz, w = 0 a directional light,
    /// xyz pointing towards it), ambient, diffuse, specular (RGB), and for a point light
    /// attenuation (constant, linear, quadratic), spot_direction, spot_exponent,
    /// spot_cutoff_deg (180: not a spot) and area (a dict: u, v, samples, jitter). Set
    /// it with such a list: each key left out takes the format's default (a white
    /// directional light along +z for an empty dict). A value the format refuses is a
    /// SceneError naming the key (`light[1].attenuation`), and nothing changes.
    #[getter]
    fn lights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        keys::dict_list(py, &self.scene.lights, keys::light_dict)
    }

    #[setter]
    fn set_lights(&mut self, py: Python<'_>, lights: &Bound<'_, PyAny>) -> PyResult<()> {
        self.scene.lights = keys::lights(py, lights, &self.scene.output)?;
        Ok(())
    }

    /// The materials, as a list of dicts with the `[[material]]` keys of the scene
    /// format (name, ambient, diffuse, specular, emission, shininess, specular_weight),
    /// indexed as the meshes use them (index 0: the default material). Set it with such
    /// a list: each key left out takes the format's default; a dict without a name
    /// keeps the name of the material at its index. The meshes must still find their
    /// materials (checked at the render). A value the format refuses is a SceneError
    /// naming the key (`material[2].shininess`), and nothing changes.
    #[getter]
    fn materials<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        keys::dict_list(py, &self.scene.materials, keys::material_dict)
    }

    #[setter]
    fn set_materials(&mut self, py: Python<'_>, materials: &Bound<'_, PyAny>) -> PyResult<()> {
        let s = &self.scene;
        self.scene.materials = keys::materials(py, materials, &s.materials, &s.output)?;
        Ok(())
    }

    /// The global ambient light (`[ambient] color`, linear RGB), as a 3-tuple.
    #[getter]
    fn ambient(&self) -> [f64; 3] {
        self.scene.ambient.to_array()
    }

    #[setter]
    fn set_ambient(&mut self, py: Python<'_>, color: &Bound<'_, PyAny>) -> PyResult<()> {
        self.scene.ambient = keys::ambient(py, color, &self.scene.output)?;
        Ok(())
    }

    /// Image width in pixels (1 to 32768).
    #[getter]
    fn width(&self) -> u32 {
        self.scene.output.width
    }

    #[setter]
    fn set_width(&mut self, width: u32) {
        self.scene.output.width = width;
    }

    /// Image height in pixels (1 to 32768).
    #[getter]
    fn height(&self) -> u32 {
        self.scene.output.height
    }

    #[setter]
    fn set_height(&mut self, height: u32) {
        self.scene.output.height = height;
    }

    /// Samples per pixel: 1, 4, 8 or 16.
    #[getter]
    fn samples(&self) -> u32 {
        self.scene.output.samples
    }

    #[setter]
    fn set_samples(&mut self, samples: u32) {
        self.scene.output.samples = samples;
    }

    /// The shading mode: "flat" (once per triangle), "gouraud" (at the vertices,
    /// colours interpolated) or "phong" (at every pixel, normals interpolated).
    #[getter]
    fn shading(&self) -> &'static str {
        self.scene.render.shading.name()
    }

    #[setter]
    fn set_shading(&mut self, shading: &str) -> PyResult<()> {
        self.scene.render.shading = shading_mode(shading)?;
        Ok(())
    }

    /// The number of triangles over all meshes.
    #[getter]
    fn triangles(&self) -> usize {
        self.scene.triangle_count()
    }

    fn __repr__(&self) -> String {
        let o = &self.scene.output;
        format!(
            "machband.Scene({}x{}, {} samples, {} meshes, {} triangles, {} lights)",
            o.width,
            o.height,
            o.samples,
            self.scene.meshes.len(),
            self.scene.triangle_count(),
            self.scene.lights.len()
        )
    }
}

/// `array` (`name` in messages) as a numpy array of shape (rows, 3), its shape checked
/// (`rows`: any number where None).
fn shaped<'a, 'py>(
    array: &'a Bound<'py, PyAny>,
    name: &str,
    rows: Option<usize>,
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let untyped = array.cast::<PyUntypedArray>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name}: expected a numpy array, got {}",
            array
                .get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })?;
    let shape = untyped.shape();
    let wanted = match rows {
        Some(n) => format!("({n}, 3), one row per vertex"),
        None => String::from("(N, 3)"),
    };
    if shape.len() != 2 || shape[1] != 3 || rows.is_some_and(|n| n != shape[0]) {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape {wanted}, got {shape:?}"
        )));
    }
    Ok(untyped)
}

/// The keywords that set up a scene of meshes (from_mesh, from_trimesh).
struct Options<'a, 'py> {
    camera: Option<&'a Bound<'py, PyAny>>,
    lights: Option<&'a Bound<'py, PyAny>>,
    material: Option<&'a Bound<'py, PyAny>>,
    shading: &'a str,
    width: u32,
    height: u32,
    samples: u32,
}

/// A scene of `meshes` (each with its own material, or the default one) set up as a
/// mesh file rendered directly (see from_mesh), then `options` over it; checked.
fn mesh_scene(
    py: Python<'_>,
    meshes: Vec<(Mesh, Option<Material>)>,
    options: &Options<'_, '_>,
) -> PyResult<PyScene> {
    let mut scene = Scene::new();
    for (mut mesh, material) in meshes {
        if let Some(m) = material {
            mesh.material = scene.add_material(m);
            mesh.back_material = mesh.material;
        }
        scene.meshes.push(mesh);
    }
    file_defaults(&mut scene);
    apply(py, &mut scene, options)?;
    scene.validate().map_err(|e| to_py(py, e))?;
    Ok(PyScene { scene })
}

/// What a mesh file rendered directly gets (as a glTF file without camera or lights):
/// sRGB output, Phong shading with a local viewer, a camera framing the meshes, the
/// default rig of lights.
fn file_defaults(scene: &mut Scene) {
    scene.output.encoding = Encoding::Srgb;
    scene.render.shading = Shading::Phong;
    scene.render.local_viewer = true;
    scene.camera = Camera::framing(scene.centre_and_radius());
    scene.lights = Light::rig(&scene.camera);
}

/// `options` over `scene`: output size and samples first (the camera's checks use the
/// aspect), then the camera, the lights (the rig follows a camera given) and the
/// default material.
fn apply(py: Python<'_>, scene: &mut Scene, o: &Options<'_, '_>) -> PyResult<()> {
    scene.output.width = o.width;
    scene.output.height = o.height;
    scene.output.samples = o.samples;
    scene.render.shading = shading_mode(o.shading)?;
    if let Some(camera) = o.camera {
        scene.camera = keys::camera(py, camera, &scene.camera, &scene.output)?;
        scene.lights = Light::rig(&scene.camera);
    }
    if let Some(lights) = o.lights {
        scene.lights = keys::lights(py, lights, &scene.output)?;
    }
    if let Some(material) = o.material {
        let name = scene.materials[0].name.clone();
        scene.materials[0] = keys::material(py, material, 0, &name, &scene.output)?;
    }
    Ok(())
}

/// The shading mode of its name.
fn shading_mode(shading: &str) -> PyResult<Shading> {
    let mode = Shading::ALL.into_iter().find(|m| m.name() == shading);
    mode.ok_or_else(|| {
        PyValueError::new_err(format!(
            "shading: {shading:?}; expected \"flat\", \"gouraud\" or \"phong\""
        ))
    })
}

/// Whether `path` names an OBJ file by its extension (any case).
fn is_obj_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
}

/// An OBJ file rendered directly: the scene of a document with one `[[mesh]]` naming it
/// (the library's OBJ and MTL readers, the file's materials), set up as from_mesh.
fn obj_scene(py: Python<'_>, path: &Path) -> PyResult<PyScene> {
    let file = path.to_string_lossy().into_owned();
    let mut mesh = toml::Table::new();
    mesh.insert("obj".into(), toml::Value::String(file));
    let mut doc = toml::Table::new();
    doc.insert("format".into(), toml::Value::Integer(1));
    doc.insert(
        "mesh".into(),
        toml::Value::Array(vec![toml::Value::Table(mesh)]),
    );
    let text = toml::to_string(&doc).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut scene = py
        .detach(|| Scene::from_str(&text, path, Path::new(".")))
        .map_err(|e| to_py(py, e))?;
    file_defaults(&mut scene);
    scene.validate().map_err(|e| to_py(py, e))?;
    Ok(PyScene { scene })
}

/// One mesh from numpy arrays (see from_mesh).
fn numpy_mesh(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    normals: Option<&Bound<'_, PyAny>>,
) -> PyResult<Mesh> {
    placed_mesh(py, vertices, faces, normals, DMat4::IDENTITY)
}

/// One mesh from numpy arrays, placed by `transform` (positions `transform * p`,
/// normals by its inverse transpose; a mirroring transform reverses the winding, so
/// that front faces stay front faces, as a `[[mesh]]`'s transform does).
fn placed_mesh(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    normals: Option<&Bound<'_, PyAny>>,
    transform: DMat4,
) -> PyResult<Mesh> {
    let mut positions = points(vertices, "vertices", None)?;
    let mut triangles = triangles(faces, positions.len())?;
    let normals = match normals {
        None => Normals::Average,
        Some(n) => Normals::Given(unit_normals(n, positions.len())?),
    };
    if transform == DMat4::IDENTITY {
        return Mesh::from_triangles(positions, triangles, normals).map_err(|e| to_py(py, e));
    }
    for p in &mut positions {
        *p = transform.transform_point3(*p);
    }
    let linear = DMat3::from_mat4(transform);
    if linear.determinant() < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    let normals = match normals {
        Normals::Given(mut n) => {
            let to_world = linear.inverse().transpose();
            for v in &mut n {
                *v = (to_world * *v).normalize_or_zero();
            }
            Normals::Given(n)
        }
        other => other,
    };
    Mesh::from_triangles(positions, triangles, normals).map_err(|e| to_py(py, e))
}

/// The meshes of a trimesh.Trimesh or trimesh.Scene, each with its simple colour's
/// material (see from_trimesh).
fn trimesh_meshes(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
) -> PyResult<Vec<(Mesh, Option<Material>)>> {
    let trimesh = py.import("trimesh").map_err(|e| {
        PyImportError::new_err(format!(
            "Scene.from_trimesh needs the trimesh package (pip install trimesh): {e}"
        ))
    })?;
    let class = trimesh.getattr("Trimesh")?;
    let np = py.import("numpy")?;
    let parts: Vec<(Bound<'_, PyAny>, DMat4)> = if obj.is_instance(&class)? {
        vec![(obj.clone(), DMat4::IDENTITY)]
    } else if obj.is_instance(&trimesh.getattr("Scene")?)? {
        // The graph's geometry nodes, each a geometry and its world transform (what
        // `Scene.dump()` applies to copies; read in place here, without the copies).
        let graph = obj.getattr("graph")?;
        let geometry = obj.getattr("geometry")?;
        let mut parts = Vec::new();
        for node in graph.getattr("nodes_geometry")?.try_iter()? {
            let placed = graph.get_item(node?)?;
            let mesh = geometry.get_item(placed.get_item(1)?)?;
            if mesh.is_instance(&class)? {
                let rows: [[f64; 4]; 4] = np
                    .call_method1("asarray", (placed.get_item(0)?, "float64"))?
                    .call_method0("tolist")?
                    .extract()?;
                parts.push((mesh, DMat4::from_cols_array_2d(&rows).transpose()));
            }
        }
        parts
    } else {
        return Err(PyTypeError::new_err(format!(
            "from_trimesh takes a trimesh.Trimesh or a trimesh.Scene, not {}",
            keys::type_name(obj)
        )));
    };
    parts
        .iter()
        .enumerate()
        .map(|(i, (m, transform))| {
            let vertices = np.call_method1("asarray", (m.getattr("vertices")?,))?;
            let faces = np.call_method1("asarray", (m.getattr("faces")?,))?;
            // Normals trimesh holds already (its cache, where a file's or an earlier
            // computation put them); asking for `vertex_normals` would compute its own.
            let held = m.getattr("_cache")?.contains("vertex_normals")?;
            let normals = if held {
                Some(np.call_method1("asarray", (m.getattr("vertex_normals")?,))?)
            } else {
                None
            };
            let mesh = placed_mesh(py, &vertices, &faces, normals.as_ref(), *transform)?;
            let material = trimesh_colour(&np, m)?.map(|c| Material {
                ambient: c,
                diffuse: c,
                ..Material::new(format!("trimesh{i}"))
            });
            Ok((mesh, material))
        })
        .collect()
}

/// A trimesh mesh's one colour (RGB / 255), where it has a simple one: its textured
/// visual's material's main_color, or face or vertex colours that are set and all the
/// same; None otherwise.
fn trimesh_colour(np: &Bound<'_, PyModule>, mesh: &Bound<'_, PyAny>) -> PyResult<Option<DVec3>> {
    let visual = mesh.getattr("visual")?;
    let kind = visual.getattr("kind")?;
    let rgba: Option<Bound<'_, PyAny>> = match kind.extract::<Option<String>>()?.as_deref() {
        Some("texture") => Some(visual.getattr("material")?.getattr("main_color")?),
        Some(kind @ ("face" | "vertex")) => {
            let colours =
                np.call_method1("asarray", (visual.getattr(format!("{kind}_colors"))?,))?;
            let first = colours.get_item(0)?;
            let equal = colours.call_method1("__eq__", (&first,))?;
            let same: bool = np.call_method1("all", (equal,))?.extract()?;
            same.then_some(first)
        }
        _ => None,
    };
    let Some(rgba) = rgba else {
        return Ok(None);
    };
    let rgba: Vec<f64> = np
        .call_method1("asarray", (rgba,))?
        .call_method1("astype", ("float64",))?
        .call_method0("tolist")?
        .extract()?;
    Ok(match rgba.as_slice() {
        [r, g, b, ..] => Some(DVec3::new(*r, *g, *b) / 255.0),
        _ => None,
    })
}

/// A TypeError for `name`'s dtype, saying the ones accepted.
fn wrong_dtype(name: &str, array: &Bound<'_, PyUntypedArray>, accepted: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "{name}: dtype {} is not accepted; use {accepted}",
        array.dtype()
    ))
}

/// The rows of `array` (float32 or float64, shape (rows, 3)) as points, each finite.
fn points(array: &Bound<'_, PyAny>, name: &str, rows: Option<usize>) -> PyResult<Vec<DVec3>> {
    let untyped = shaped(array, name, rows)?;
    let rows: Vec<DVec3> = if let Ok(a) = untyped.cast::<PyArray2<f64>>() {
        let view = a.readonly();
        let v = view.as_array();
        v.rows()
            .into_iter()
            .map(|r| DVec3::new(r[0], r[1], r[2]))
            .collect()
    } else if let Ok(a) = untyped.cast::<PyArray2<f32>>() {
        let view = a.readonly();
        let v = view.as_array();
        v.rows()
            .into_iter()
            .map(|r| DVec3::new(r[0].into(), r[1].into(), r[2].into()))
            .collect()
    } else {
        return Err(wrong_dtype(name, untyped, "float32 or float64"));
    };
    if let Some(i) = rows.iter().position(|p| !p.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}] = {} is not finite",
            rows[i]
        )));
    }
    Ok(rows)
}

/// `normals` (as `points`, one row per vertex of `vertices` of them) normalised, each
/// nonzero.
fn unit_normals(normals: &Bound<'_, PyAny>, vertices: usize) -> PyResult<Vec<DVec3>> {
    let mut n = points(normals, "normals", Some(vertices))?;
    for (i, v) in n.iter_mut().enumerate() {
        let length = v.length();
        if !(length > 0.0 && length.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "normals[{i}] = {v} has no direction; give a nonzero normal per vertex"
            )));
        }
        *v /= length;
    }
    Ok(n)
}

/// The rows of `faces` (int32, int64 or uint32, shape (M, 3)) as triangles, each index
/// below `vertices`.
fn triangles(faces: &Bound<'_, PyAny>, vertices: usize) -> PyResult<Vec<[u32; 3]>> {
    let untyped = shaped(faces, "faces", None)?;
    if let Ok(a) = untyped.cast::<PyArray2<i32>>() {
        indices(a.readonly().as_array().rows(), vertices)
    } else if let Ok(a) = untyped.cast::<PyArray2<i64>>() {
        indices(a.readonly().as_array().rows(), vertices)
    } else if let Ok(a) = untyped.cast::<PyArray2<u32>>() {
        indices(a.readonly().as_array().rows(), vertices)
    } else {
        Err(wrong_dtype("faces", untyped, "int32, int64 or uint32"))
    }
}

/// Each row of three indices as a triangle, or a ValueError naming the first index that
/// is not in 0..vertices.
fn indices<'a, T>(
    rows: impl IntoIterator<Item = numpy::ndarray::ArrayView1<'a, T>>,
    vertices: usize,
) -> PyResult<Vec<[u32; 3]>>
where
    T: Copy + TryInto<u32> + std::fmt::Display + 'a,
{
    let mut out = Vec::new();
    for (t, row) in rows.into_iter().enumerate() {
        let mut tri = [0u32; 3];
        for (j, slot) in tri.iter_mut().enumerate() {
            let value = row[j];
            match value.try_into() {
                Ok(i) if (i as usize) < vertices => *slot = i,
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "faces[{t}, {j}] = {value} is not a vertex index: there are \
                         {vertices} vertices (0 to {})",
                        vertices as i64 - 1
                    )));
                }
            }
        }
        out.push(tri);
    }
    Ok(out)
}
