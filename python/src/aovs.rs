//! A render's AOVs (depth, normals, mesh and triangle ids) as numpy arrays.
//!
//! Takes `render`'s `depth`, `normals` and `ids` switches; gives new arrays of the
//! frame's size, their slices added to the colour's `Dest` (one render draws them all),
//! and after the render the dict `render` returns. The ids are rendered into uint32
//! arrays (the library's `u32::MAX` background) and returned as int32 views of the same
//! memory, where those bits read -1: no conversion pass, and the -1 numpy users expect.

use machband::Dest;
use numpy::ndarray::Dimension;
use numpy::{
    Element, PyArray, PyArray2, PyArray3, PyArrayMethods, PyReadwriteArray, PyReadwriteArray2,
    PyReadwriteArray3, dtype,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Which AOVs a render is asked for.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Wanted {
    pub depth: bool,
    pub normals: bool,
    /// Mesh and triangle ids.
    pub ids: bool,
}

impl Wanted {
    /// Whether any is asked for (the render then returns a dict).
    pub fn any(self) -> bool {
        self.depth || self.normals || self.ids
    }
}

/// The AOV arrays of one render, made afresh for it (each `None` where not asked).
pub(crate) struct Arrays<'py> {
    depth: Option<Bound<'py, PyArray2<f32>>>,
    normals: Option<Bound<'py, PyArray3<f32>>>,
    mesh: Option<Bound<'py, PyArray2<u32>>>,
    triangle: Option<Bound<'py, PyArray2<u32>>>,
}

impl<'py> Arrays<'py> {
    /// New arrays of a `(width, height)` frame for what `wanted` asks.
    pub fn new(py: Python<'py>, wanted: Wanted, (width, height): (u32, u32)) -> Arrays<'py> {
        let (h, w) = (height as usize, width as usize);
        let ids = || {
            wanted
                .ids
                .then(|| PyArray2::<u32>::zeros(py, [h, w], false))
        };
        Arrays {
            depth: wanted
                .depth
                .then(|| PyArray2::<f32>::zeros(py, [h, w], false)),
            normals: wanted
                .normals
                .then(|| PyArray3::<f32>::zeros(py, [h, w, 3], false)),
            mesh: ids(),
            triangle: ids(),
        }
    }

    /// The arrays borrowed for writing, for as long as the render runs.
    pub fn borrow(&self) -> PyResult<Borrowed<'py>> {
        Ok(Borrowed {
            depth: writable(&self.depth)?,
            normals: writable(&self.normals)?,
            mesh: writable(&self.mesh)?,
            triangle: writable(&self.triangle)?,
        })
    }

    /// The dict `render` returns: "color", then each AOV asked for ("depth", "normal",
    /// "mesh", "triangle"; the ids as int32 views).
    pub fn into_dict(
        self,
        py: Python<'py>,
        color: Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("color", color)?;
        if let Some(depth) = self.depth {
            d.set_item("depth", depth)?;
        }
        if let Some(normals) = self.normals {
            d.set_item("normal", normals)?;
        }
        let int32 = dtype::<i32>(py);
        for (key, ids) in [("mesh", self.mesh), ("triangle", self.triangle)] {
            if let Some(ids) = ids {
                d.set_item(key, ids.call_method1("view", (&int32,))?)?;
            }
        }
        Ok(d)
    }
}

/// The AOV arrays borrowed for writing while a render runs.
pub(crate) struct Borrowed<'py> {
    depth: Option<PyReadwriteArray2<'py, f32>>,
    normals: Option<PyReadwriteArray3<'py, f32>>,
    mesh: Option<PyReadwriteArray2<'py, u32>>,
    triangle: Option<PyReadwriteArray2<'py, u32>>,
}

impl Borrowed<'_> {
    /// `dest` also writing into each borrowed array (new arrays: C-contiguous).
    pub fn attach<'a>(&'a mut self, mut dest: Dest<'a>) -> PyResult<Dest<'a>> {
        if let Some(a) = self.depth.as_mut() {
            dest = dest.depth(a.as_slice_mut().map_err(not_contiguous)?);
        }
        if let Some(a) = self.normals.as_mut() {
            dest = dest.normals(a.as_slice_mut().map_err(not_contiguous)?);
        }
        if let Some(a) = self.mesh.as_mut() {
            dest = dest.mesh_ids(a.as_slice_mut().map_err(not_contiguous)?);
        }
        if let Some(a) = self.triangle.as_mut() {
            dest = dest.triangle_ids(a.as_slice_mut().map_err(not_contiguous)?);
        }
        Ok(dest)
    }
}

/// `array` (where there is one) borrowed for writing.
fn writable<'py, T: Element, D: Dimension>(
    array: &Option<Bound<'py, PyArray<T, D>>>,
) -> PyResult<Option<PyReadwriteArray<'py, T, D>>> {
    array
        .as_ref()
        .map(|a| a.try_readwrite().map_err(busy))
        .transpose()
}

/// A new array that cannot be borrowed (nothing else has seen it: not expected).
fn busy(e: numpy::BorrowError) -> PyErr {
    PyValueError::new_err(format!("an AOV array cannot be written ({e})"))
}

/// A new array that is not contiguous (numpy makes them C-contiguous: not expected).
fn not_contiguous(e: numpy::AsSliceError) -> PyErr {
    PyValueError::new_err(format!("an AOV array: {e}"))
}
