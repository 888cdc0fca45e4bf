//! `machband.Scene`: a scene loaded from a file, the built-in default one, or one mesh
//! from numpy arrays (`Scene.from_mesh`), with its output size and samples settable.
//!
//! Takes paths and numpy arrays; gives a checked `machband::Scene`, or a `ValueError`
//! naming the argument and the index that is wrong (a `TypeError` for an array of a
//! dtype it does not take).

use std::path::PathBuf;

use glam::DVec3;
use machband::Scene;
use machband::scene::{Camera, Encoding, Light, Mesh, Normals, Shading};
use numpy::{PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::to_py;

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
    /// relative to the file), or a glTF 2.0 file (.gltf, .glb) rendered directly, with
    /// its camera and lights or a framing camera and the default lights. Raises
    /// SceneError naming the file, line and key that is wrong, OSError for a file that
    /// cannot be read.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyScene> {
        let loaded = py.detach(|| {
            if Scene::is_gltf_path(&path) {
                Scene::from_gltf(&path)
            } else {
                Scene::load(&path)
            }
        });
        Ok(PyScene {
            scene: loaded.map_err(|e| to_py(py, e))?,
        })
    }

    /// The built-in default scene: a teapot and five spheres on a ground plane under
    /// three lights with shadows, 1280 x 720, 4 samples per pixel (what `machband
    /// render` draws without a scene file).
    #[staticmethod]
    fn default(py: Python<'_>) -> PyResult<PyScene> {
        let scene = Scene::default_scene().map_err(|e| to_py(py, e))?;
        Ok(PyScene { scene })
    }

    /// One triangle mesh from numpy arrays, as a mesh file rendered directly is set up: a
    /// camera framing it (45-degree perspective from the front, right and above, +y up),
    /// two directional lights in the camera's axes, OpenGL's default material, Phong
    /// shading with a local viewer, sRGB output, 1920 x 1080 (set `width` and `height`),
    /// 1 sample per pixel.
    ///
    /// vertices: float32 or float64, shape (N, 3), finite. faces: int32, int64 or uint32,
    /// shape (M, 3), each index in 0..N, counter-clockwise seen from the front.
    /// normals: None (each vertex gets the normalised sum of its faces' normals), or
    /// float32 or float64 of shape (N, 3), one nonzero normal per vertex (normalised
    /// here). Any strides. Raises ValueError naming the argument and the index that is
    /// wrong, TypeError for another dtype or for something that is not a numpy array.
    #[staticmethod]
    #[pyo3(signature = (vertices, faces, normals = None))]
    fn from_mesh(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        normals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyScene> {
        let positions = points(vertices, "vertices", None)?;
        let triangles = triangles(faces, positions.len())?;
        let normals = match normals {
            None => Normals::Average,
            Some(n) => Normals::Given(unit_normals(n, positions.len())?),
        };
        let mesh = Mesh::from_triangles(positions, triangles, normals).map_err(|e| to_py(py, e))?;
        let mut scene = Scene::new();
        scene.output.encoding = Encoding::Srgb;
        scene.render.shading = Shading::Phong;
        scene.render.local_viewer = true;
        scene.meshes.push(mesh);
        scene.camera = Camera::framing(scene.centre_and_radius());
        scene.lights = Light::rig(&scene.camera);
        scene.validate().map_err(|e| to_py(py, e))?;
        Ok(PyScene { scene })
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
        let mode = Shading::ALL.into_iter().find(|m| m.name() == shading);
        self.scene.render.shading = mode.ok_or_else(|| {
            PyValueError::new_err(format!(
                "shading: {shading:?}; expected \"flat\", \"gouraud\" or \"phong\""
            ))
        })?;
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
