//! `machband.Renderer` and `machband.Prepared`: renders into numpy arrays.
//!
//! Takes a `Scene` or a `Prepared` and, optionally, the caller's array; gives an
//! (H, W, 4) array, uint8 in the scene's encoding or linear float32, rendered with the
//! GIL released. A renderer sits behind a try-lock: a second thread that calls it while
//! it renders gets a `RuntimeError` at once. A prepared scene sits behind a read-write
//! lock: renders read it (several renderers may share it), `set_camera` writes it.

use std::sync::{Mutex, MutexGuard, RwLock, TryLockError};

use glam::DVec3;
use machband::scene::{Camera, Projection};
use machband::{Dest, PixelLayout, Prepared, Renderer, Scene};
use numpy::{
    Element, PyArray3, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
    dtype,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::scene::PyScene;
use crate::to_py;

/// The fast renderer: its own worker threads (threads=0: one per core) and the buffers
/// its frames reuse. `render` draws a Scene or a Prepared scene into an (H, W, 4) numpy
/// array; `prepare` makes a Prepared scene for many views. The GIL is released while it
/// renders, so other Python threads run meanwhile; one renderer renders one frame at a
/// time: a call from another thread while it renders raises RuntimeError (use one
/// renderer per thread).
#[pyclass(name = "Renderer", module = "machband", frozen)]
pub struct PyRenderer {
    renderer: Mutex<Renderer>,
    threads: usize,
}

/// A scene prepared for many views (Renderer.prepare): built once into the fast
/// renderer's layout; `set_camera` moves the camera between renders, recomputing only
/// what depends on it. Each render is the same bytes as a render of the scene with that
/// camera prepared afresh. Its output size and samples are the scene's when prepared.
#[pyclass(name = "Prepared", module = "machband", frozen)]
pub struct PyPrepared {
    prepared: RwLock<Prepared>,
}

/// The RuntimeError of a renderer that another thread is rendering with.
fn renderer_busy() -> PyErr {
    PyRuntimeError::new_err(
        "this Renderer is rendering on another thread; a Renderer renders one frame at a \
         time: use one Renderer per thread",
    )
}

/// The RuntimeError of a prepared scene that another thread is rendering (for a change)
/// or changing (for a render).
fn prepared_busy() -> PyErr {
    PyRuntimeError::new_err(
        "this Prepared is being rendered or changed on another thread; change its camera \
         between renders, or prepare a scene per thread",
    )
}

impl PyRenderer {
    /// The renderer, or a RuntimeError if another thread is rendering with it. A render
    /// that panicked leaves nothing half-done that the next frame reads (every frame
    /// resets its buffers), so a poisoned lock is taken as it is.
    fn lock(&self) -> PyResult<MutexGuard<'_, Renderer>> {
        match self.renderer.try_lock() {
            Ok(guard) => Ok(guard),
            Err(TryLockError::Poisoned(poisoned)) => Ok(poisoned.into_inner()),
            Err(TryLockError::WouldBlock) => Err(renderer_busy()),
        }
    }
}

#[pymethods]
impl PyRenderer {
    /// A renderer on `threads` worker threads of its own (0: one per core).
    #[new]
    #[pyo3(signature = (threads = 0))]
    fn new(py: Python<'_>, threads: usize) -> PyResult<PyRenderer> {
        let renderer = py
            .detach(|| Renderer::new(threads))
            .map_err(|e| to_py(py, e))?;
        Ok(PyRenderer {
            threads: renderer.threads(),
            renderer: Mutex::new(renderer),
        })
    }

    /// The worker threads frames run on.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// The scene prepared for many views (see Prepared); the scene is copied, so later
    /// changes to it do not reach the Prepared. Raises SceneError for a scene the
    /// renderer refuses.
    fn prepare(&self, py: Python<'_>, scene: PyRef<'_, PyScene>) -> PyResult<PyPrepared> {
        let scene = scene.scene.clone();
        let prepared = py
            .detach(|| Prepared::new(scene))
            .map_err(|e| to_py(py, e))?;
        Ok(PyPrepared {
            prepared: RwLock::new(prepared),
        })
    }

    /// Renders `scene` (a Scene, prepared afresh for this call, or a Prepared) and
    /// returns its pixels as an (H, W, 4) array, row 0 at the top: uint8 RGBA in the
    /// scene's encoding (what a PNG of it holds), or with linear=True float32 linear RGBA
    /// (alpha 1). With `out`, writes into that array instead, without a copy, and
    /// returns it: it must be a C-contiguous, writeable numpy array of that shape and
    /// dtype (else ValueError naming what does not fit). Raises SceneError for a scene
    /// the renderer refuses, RuntimeError if another thread is rendering with this
    /// renderer.
    #[pyo3(signature = (scene, linear = false, out = None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        scene: &Bound<'py, PyAny>,
        linear: bool,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Ok(prepared) = scene.cast::<PyPrepared>() {
            let prepared = prepared.get().read()?;
            let size = frame_size(prepared.scene());
            let out = output(py, size, linear, out)?;
            self.render_into(py, &prepared, linear, &out)?;
            Ok(out)
        } else if let Ok(scene) = scene.cast::<PyScene>() {
            let scene = scene.borrow().scene.clone();
            // Prepared first: a scene it refuses is a SceneError before `out` is looked at.
            let prepared = py
                .detach(|| Prepared::new(scene))
                .map_err(|e| to_py(py, e))?;
            let out = output(py, frame_size(prepared.scene()), linear, out)?;
            self.render_into(py, &prepared, linear, &out)?;
            Ok(out)
        } else {
            Err(PyTypeError::new_err(format!(
                "render takes a machband.Scene or a machband.Prepared, not {}",
                scene
                    .get_type()
                    .name()
                    .map_or_else(|_| "?".into(), |n| n.to_string())
            )))
        }
    }

    fn __repr__(&self) -> String {
        format!("machband.Renderer(threads={})", self.threads)
    }
}

impl PyRenderer {
    /// Renders `prepared` into `out` (an array `output` checked or made: uint8, or
    /// float32 where `linear`), the GIL released.
    fn render_into(
        &self,
        py: Python<'_>,
        prepared: &Prepared,
        linear: bool,
        out: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mut renderer = self.lock()?;
        let renderer = &mut *renderer;
        let (width, height) = frame_size(prepared.scene());
        let result = if linear {
            let array = out.cast::<PyArray3<f32>>()?;
            let mut pixels = array.try_readwrite().map_err(borrowed)?;
            let floats = pixels.as_slice_mut().map_err(not_contiguous)?;
            let layout = PixelLayout::packed(width, height, 16);
            py.detach(|| renderer.render(prepared, Dest::linear(floats, layout)))
        } else {
            let array = out.cast::<PyArray3<u8>>()?;
            let mut pixels = array.try_readwrite().map_err(borrowed)?;
            let bytes = pixels.as_slice_mut().map_err(not_contiguous)?;
            let layout = PixelLayout::packed(width, height, 4);
            let encoding = prepared.scene().output.encoding;
            py.detach(|| renderer.render(prepared, Dest::rgba8(bytes, layout, encoding)))
        };
        result.map_err(|e| to_py(py, e))
    }
}

/// The frame's width and height.
fn frame_size(scene: &Scene) -> (u32, u32) {
    (scene.output.width, scene.output.height)
}

fn borrowed(e: numpy::BorrowError) -> PyErr {
    PyValueError::new_err(format!(
        "out: the array cannot be written ({e}); pass a writeable array that no other \
         code is borrowing"
    ))
}

fn not_contiguous(e: numpy::AsSliceError) -> PyErr {
    PyValueError::new_err(format!("out: {e}; pass a C-contiguous array"))
}

/// The array a frame of `(width, height)` goes into: `out` checked (a numpy array of
/// shape (height, width, 4), uint8 or float32 where `linear`, C-contiguous and
/// writeable), or a new one.
fn output<'py>(
    py: Python<'py>,
    (width, height): (u32, u32),
    linear: bool,
    out: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = [height as usize, width as usize, 4];
    let Some(out) = out else {
        return Ok(if linear {
            PyArray3::<f32>::zeros(py, shape, false).into_any()
        } else {
            PyArray3::<u8>::zeros(py, shape, false).into_any()
        });
    };
    let array = out.cast::<PyUntypedArray>().map_err(|_| {
        PyValueError::new_err("out: expected a numpy array (numpy.ndarray)".to_string())
    })?;
    let (wanted, ok) = if linear {
        ("float32", is::<f32>(py, array))
    } else {
        ("uint8", is::<u8>(py, array))
    };
    if !ok {
        return Err(PyValueError::new_err(format!(
            "out: dtype {} but the render writes {wanted}{}",
            array.dtype(),
            if linear { " (linear=True)" } else { "" }
        )));
    }
    if array.shape() != shape {
        return Err(PyValueError::new_err(format!(
            "out: shape {:?} but the frame is {shape:?} (height, width, 4)",
            array.shape()
        )));
    }
    if !array.is_c_contiguous() {
        return Err(PyValueError::new_err(
            "out: the array is not C-contiguous (a view with strides, or Fortran order); \
             pass numpy.empty((height, width, 4), dtype) or numpy.ascontiguousarray(...)",
        ));
    }
    Ok(out)
}

/// Whether `array`'s dtype is `T`'s.
fn is<T: Element>(py: Python<'_>, array: &Bound<'_, PyUntypedArray>) -> bool {
    array.dtype().is_equiv_to(&dtype::<T>(py))
}

impl PyPrepared {
    /// The prepared scene for a change, or a RuntimeError while a render reads it.
    fn write(&self) -> PyResult<std::sync::RwLockWriteGuard<'_, Prepared>> {
        match self.prepared.try_write() {
            Ok(guard) => Ok(guard),
            Err(TryLockError::Poisoned(poisoned)) => Ok(poisoned.into_inner()),
            Err(TryLockError::WouldBlock) => Err(prepared_busy()),
        }
    }

    /// The prepared scene for a render (several may read it at once), or a RuntimeError
    /// while `set_camera` changes it.
    fn read(&self) -> PyResult<std::sync::RwLockReadGuard<'_, Prepared>> {
        match self.prepared.try_read() {
            Ok(guard) => Ok(guard),
            Err(TryLockError::Poisoned(poisoned)) => Ok(poisoned.into_inner()),
            Err(TryLockError::WouldBlock) => Err(prepared_busy()),
        }
    }
}

#[pymethods]
impl PyPrepared {
    /// Moves the camera for the next renders: `eye` (where it is), `target` (the point
    /// it looks at), `up` (the up direction, not along the view) as 3 numbers each,
    /// `fov` the vertical field of view in degrees (0 < fov < 180, a perspective
    /// camera). Each left out keeps its value. Raises SceneError for a camera the
    /// renderer refuses (the message names the key), and nothing changes then.
    #[pyo3(signature = (*, eye = None, target = None, up = None, fov = None))]
    fn set_camera(
        &self,
        py: Python<'_>,
        eye: Option<[f64; 3]>,
        target: Option<[f64; 3]>,
        up: Option<[f64; 3]>,
        fov: Option<f64>,
    ) -> PyResult<()> {
        let mut prepared = self.write()?;
        let mut camera: Camera = *prepared.camera();
        if let Some(eye) = eye {
            camera.eye = DVec3::from_array(eye);
        }
        if let Some(target) = target {
            camera.target = DVec3::from_array(target);
        }
        if let Some(up) = up {
            camera.up = DVec3::from_array(up);
        }
        if let Some(fovy_deg) = fov {
            camera.projection = Projection::Perspective { fovy_deg };
        }
        prepared.set_camera(camera).map_err(|e| to_py(py, e))
    }

    /// The camera the next render uses, as a dict: eye, target, up (3-tuples), fov (the
    /// vertical field of view in degrees; None for an orthographic camera),
    /// ortho_height (None for a perspective one), near and far.
    #[getter]
    fn camera<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let camera = *self.read()?.camera();
        let d = PyDict::new(py);
        d.set_item("eye", camera.eye.to_array())?;
        d.set_item("target", camera.target.to_array())?;
        d.set_item("up", camera.up.to_array())?;
        let (fov, ortho_height) = match camera.projection {
            Projection::Perspective { fovy_deg } => (Some(fovy_deg), None),
            Projection::Orthographic { height } => (None, Some(height)),
        };
        d.set_item("fov", fov)?;
        d.set_item("ortho_height", ortho_height)?;
        d.set_item("near", camera.near)?;
        d.set_item("far", camera.far)?;
        Ok(d)
    }

    /// Image width in pixels (the scene's when prepared).
    #[getter]
    fn width(&self) -> PyResult<u32> {
        Ok(self.read()?.scene().output.width)
    }

    /// Image height in pixels (the scene's when prepared).
    #[getter]
    fn height(&self) -> PyResult<u32> {
        Ok(self.read()?.scene().output.height)
    }

    /// Samples per pixel (the scene's when prepared).
    #[getter]
    fn samples(&self) -> PyResult<u32> {
        Ok(self.read()?.scene().output.samples)
    }

    fn __repr__(&self) -> PyResult<String> {
        let prepared = self.read()?;
        let o = &prepared.scene().output;
        Ok(format!(
            "machband.Prepared({}x{}, {} samples, {} triangles)",
            o.width,
            o.height,
            o.samples,
            prepared.scene().triangle_count()
        ))
    }
}
