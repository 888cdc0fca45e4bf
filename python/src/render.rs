//! `machband.Renderer` and `machband.Prepared`: renders into numpy arrays.
//!
//! Takes a `Scene` or a `Prepared` and, optionally, the caller's array; gives an
//! (H, W, 4) array, uint8 in the scene's encoding or linear float32, rendered with the
//! GIL released. A renderer sits behind a try-lock: a second thread that calls it while
//! it renders gets a `RuntimeError` at once. A prepared scene sits behind a read-write
//! lock: renders read it (several renderers may share it), its setters write it.
//!
//! Ctrl-C and progress: a render runs as a job in the renderer's own thread pool while
//! the calling thread waits for it with the GIL released, waking every
//! `SIGNAL_INTERVAL` to run Python's signal handlers (only the main thread can: a
//! worker's `check_signals` does nothing); an exception from a handler
//! (KeyboardInterrupt) stops the render at its next row of tiles and is raised. The
//! library's progress hook, called by the workers per row, takes the GIL to call the
//! caller's `progress` callable, whose exception stops the render the same way.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, RwLock, TryLockError};
use std::time::Duration;

use glam::DVec3;
use machband::scene::{Camera, Projection};
use machband::{Dest, Error, PixelLayout, Prepared, Progress, Renderer, Scene};
use numpy::{
    Element, PyArray3, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
    dtype,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::scene::PyScene;
use crate::{aovs, keys, to_py};

/// How often a waiting render runs Python's signal handlers (Ctrl-C's latency).
const SIGNAL_INTERVAL: Duration = Duration::from_millis(20);

/// The fast renderer: its own worker threads (threads=0: one per core) and the buffers
/// its frames reuse. `render` draws a Scene or a Prepared scene into an (H, W, 4) numpy
/// array; `prepare` makes a Prepared scene for many views. The GIL is released while it
/// renders, so other Python threads run meanwhile; one renderer renders one frame at a
/// time: a call from another thread while it renders raises RuntimeError (use one
/// renderer per thread). Ctrl-C stops a render (KeyboardInterrupt) within a row of
/// tiles.
#[pyclass(name = "Renderer", module = "machband", frozen)]
pub struct PyRenderer {
    renderer: Mutex<Renderer>,
    /// The renderer's threads (it runs on this pool): a render is a job in it.
    pool: Arc<rayon::ThreadPool>,
    /// What the renderer's progress hook reports to and stops at.
    watch: Arc<Watch>,
    threads: usize,
}

/// Between a render's progress hook (on the workers) and the call waiting for it: the
/// caller's progress callable, and the exception that stops the render.
#[derive(Default)]
struct Watch {
    /// Set once the render is to stop: the hook answers Break from then on.
    stop: AtomicBool,
    /// The first exception (the callable's, or a signal handler's), raised at the end.
    error: Mutex<Option<PyErr>>,
    /// The caller's callable and the last fraction it was given: locked (before the
    /// GIL is taken, never after) while it is called, so calls come one at a time with
    /// rising fractions.
    callback: Mutex<Option<(Py<PyAny>, f64)>>,
    /// Whether there is a callable (read without the lock).
    has_callback: AtomicBool,
}

impl Watch {
    /// Ready for a render reporting to `callback`.
    fn start(&self, callback: Option<Py<PyAny>>) {
        self.stop.store(false, Ordering::SeqCst);
        *lock(&self.error) = None;
        self.has_callback
            .store(callback.is_some(), Ordering::SeqCst);
        *lock(&self.callback) = callback.map(|c| (c, -1.0));
    }

    /// After the render: the exception that stopped it, and the callable dropped.
    fn finish(&self) -> Option<PyErr> {
        self.has_callback.store(false, Ordering::SeqCst);
        *lock(&self.callback) = None;
        lock(&self.error).take()
    }

    /// Stops the render with `error` (the first one is kept).
    fn fail(&self, error: PyErr) {
        lock(&self.error).get_or_insert(error);
        self.stop.store(true, Ordering::SeqCst);
    }

    /// The library's progress hook: Break once stopped; else the callable (if any) gets
    /// the fraction done where it is more than the last it got. A report that finds the
    /// callable busy on another worker is skipped, unless it is the last (done = total),
    /// so the callable ends at 1.0 and never holds up more than one worker.
    fn report(&self, p: Progress) -> ControlFlow<()> {
        if self.stop.load(Ordering::Relaxed) {
            return ControlFlow::Break(());
        }
        if !self.has_callback.load(Ordering::Relaxed) {
            return ControlFlow::Continue(());
        }
        let mut slot = if p.done >= p.total {
            lock(&self.callback)
        } else {
            match self.callback.try_lock() {
                Ok(guard) => guard,
                Err(TryLockError::Poisoned(poisoned)) => poisoned.into_inner(),
                Err(TryLockError::WouldBlock) => return ControlFlow::Continue(()),
            }
        };
        let Some((callback, last)) = slot.as_mut() else {
            return ControlFlow::Continue(());
        };
        let fraction = p.fraction();
        if fraction <= *last || self.stop.load(Ordering::Relaxed) {
            return ControlFlow::Continue(());
        }
        *last = fraction;
        let called = Python::attach(|py| callback.call1(py, (fraction,)).map(drop));
        drop(slot);
        match called {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.fail(e);
                ControlFlow::Break(())
            }
        }
    }
}

/// A mutex's contents, poisoned or not (nothing here is left half-done by a panic).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A scene prepared for many views (Renderer.prepare): built once into the fast
/// renderer's layout; `set_camera`, `set_lights` and `set_material` change it between
/// renders, recomputing only what depends on the change. Each render is the same bytes
/// as a render of the scene so changed, prepared afresh. Its output size, samples,
/// switches, meshes and number of materials are the scene's when prepared.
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
        let pool = py
            .detach(|| Renderer::start_pool(threads))
            .map_err(|e| to_py(py, e))?;
        let mut renderer = Renderer::on_pool(Arc::clone(&pool));
        let watch = Arc::new(Watch::default());
        let hook = Arc::clone(&watch);
        renderer.set_progress(Some(Box::new(move |p| hook.report(p))));
        Ok(PyRenderer {
            threads: renderer.threads(),
            renderer: Mutex::new(renderer),
            pool,
            watch,
        })
    }

    /// The worker threads frames run on.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// The library's wall time of the last frame's stages, in seconds, as a dict:
    /// vertex (culling and the vertex stage), setup_bin (clipping, setup and binning),
    /// raster_shade (rasterization, shading and the store into the array) and frame
    /// (their sum: the frame without the call's own work, such as making the array or
    /// preparing a Scene). Zeros before the first frame. RuntimeError while another
    /// thread renders with this renderer.
    #[getter]
    fn stage_times<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.lock()?.times;
        let d = PyDict::new(py);
        d.set_item("vertex", t.vertex.as_secs_f64())?;
        d.set_item("setup_bin", t.setup_bin.as_secs_f64())?;
        d.set_item("raster_shade", t.raster_shade.as_secs_f64())?;
        let frame = t.vertex + t.setup_bin + t.raster_shade;
        d.set_item("frame", frame.as_secs_f64())?;
        Ok(d)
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
    ///
    /// progress: None, or a callable that gets the fraction of the frame done (a float
    /// from 0.0, once the geometry is done, rising to 1.0 at the end), called from the
    /// render's worker threads with the GIL held, one call at a time, per row of 64-pixel
    /// tiles or less often. If it raises, the render stops within a row and its exception
    /// is raised here (`out` then holds a partly drawn frame). Ctrl-C (SIGINT) stops a
    /// render the same way, with or without a callable: KeyboardInterrupt (or what the
    /// SIGINT handler raises) within about 20 ms. The renderer renders as before after
    /// either.
    ///
    /// depth, normals, ids: with any of them true, the AOVs (arbitrary output values) of
    /// the same render (one pass, the colour unchanged by a byte) come back beside the
    /// colour in a dict, holding only what was asked: "color" (the array above), "depth"
    /// ((H, W) float32, the eye-space distance along the view axis, +inf for the
    /// background), "normal" ((H, W, 3) float32, the world-space unit shading normal,
    /// 0, 0, 0 for the background), and with ids=True "mesh" (the mesh's index in the
    /// scene) and "triangle" (the triangle's index within its mesh), (H, W) int32, -1 for
    /// the background (the library's u32::MAX background, the same bits viewed as
    /// int32). The AOV arrays are new for each call. With several samples a pixel's AOVs
    /// are those of the triangle that covers most of its samples (the background
    /// counting as one candidate), at the pixel centre.
    #[pyo3(signature = (scene, linear = false, out = None, *, progress = None,
                        depth = false, normals = false, ids = false))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        scene: &Bound<'py, PyAny>,
        linear: bool,
        out: Option<Bound<'py, PyAny>>,
        progress: Option<Py<PyAny>>,
        depth: bool,
        normals: bool,
        ids: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let wanted = aovs::Wanted {
            depth,
            normals,
            ids,
        };
        if let Some(p) = &progress
            && !p.bind(py).is_callable()
        {
            return Err(PyTypeError::new_err(
                "progress: expected a callable taking the fraction done (or None)",
            ));
        }
        if let Ok(prepared) = scene.cast::<PyPrepared>() {
            let prepared = prepared.get().read()?;
            let size = frame_size(prepared.scene());
            let out = output(py, size, linear, out)?;
            self.render_all(py, &prepared, linear, out, wanted, progress)
        } else if let Ok(scene) = scene.cast::<PyScene>() {
            let scene = scene.borrow().scene.clone();
            // Prepared first: a scene it refuses is a SceneError before `out` is looked at.
            let prepared = py
                .detach(|| Prepared::new(scene))
                .map_err(|e| to_py(py, e))?;
            let out = output(py, frame_size(prepared.scene()), linear, out)?;
            self.render_all(py, &prepared, linear, out, wanted, progress)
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
    /// Renders `prepared` into `out` and the AOV arrays `wanted` asks for (made here),
    /// and gives what `render` returns: `out`, or the dict of it and the AOVs.
    fn render_all<'py>(
        &self,
        py: Python<'py>,
        prepared: &Prepared,
        linear: bool,
        out: Bound<'py, PyAny>,
        wanted: aovs::Wanted,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let arrays = aovs::Arrays::new(py, wanted, frame_size(prepared.scene()));
        self.render_into(py, prepared, linear, &out, &arrays, progress)?;
        if wanted.any() {
            Ok(arrays.into_dict(py, out)?.into_any())
        } else {
            Ok(out)
        }
    }

    /// Renders `prepared` into `out` (an array `output` checked or made: uint8, or
    /// float32 where `linear`) and `aovs`, the GIL released, reporting to `progress`.
    fn render_into(
        &self,
        py: Python<'_>,
        prepared: &Prepared,
        linear: bool,
        out: &Bound<'_, PyAny>,
        aovs: &aovs::Arrays<'_>,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<()> {
        let mut renderer = self.lock()?;
        let renderer = &mut *renderer;
        let (width, height) = frame_size(prepared.scene());
        let mut aovs = aovs.borrow()?;
        self.watch.start(progress);
        let result = if linear {
            let array = out.cast::<PyArray3<f32>>()?;
            let mut pixels = array.try_readwrite().map_err(borrowed)?;
            let floats = pixels.as_slice_mut().map_err(not_contiguous)?;
            let layout = PixelLayout::packed(width, height, 16);
            let dest = aovs.attach(Dest::linear(floats, layout))?;
            self.watched(py, renderer, prepared, dest)
        } else {
            let array = out.cast::<PyArray3<u8>>()?;
            let mut pixels = array.try_readwrite().map_err(borrowed)?;
            let bytes = pixels.as_slice_mut().map_err(not_contiguous)?;
            let layout = PixelLayout::packed(width, height, 4);
            let encoding = prepared.scene().output.encoding;
            let dest = aovs.attach(Dest::rgba8(bytes, layout, encoding))?;
            self.watched(py, renderer, prepared, dest)
        };
        // The exception that stopped it comes first (the render's result is then
        // Cancelled, or Ok where it stopped after the last row).
        match (self.watch.finish(), result) {
            (Some(e), _) => Err(e),
            (None, result) => result.map_err(|e| to_py(py, e)),
        }
    }

    /// Renders `prepared` into `dest`, the GIL released. On Python's main thread, as a
    /// job in the pool while this thread runs Python's signal handlers every
    /// SIGNAL_INTERVAL until it is done (an exception from one stops the render:
    /// `Watch::fail`); the job and the wake-ups cost about 11 us a call on the 2-core
    /// machine. On another thread (where handlers never run) straight into the pool.
    fn watched(
        &self,
        py: Python<'_>,
        renderer: &mut Renderer,
        prepared: &Prepared,
        dest: Dest<'_>,
    ) -> machband::Result<()> {
        let watch = &*self.watch;
        if !on_main_thread(py) {
            return py.detach(|| renderer.render(prepared, dest));
        }
        py.detach(|| {
            let done = AtomicBool::new(false);
            let waiting = std::thread::current();
            let mut result = None;
            self.pool.in_place_scope(|s| {
                s.spawn(|_| {
                    result = Some(renderer.render(prepared, dest));
                    done.store(true, Ordering::Release);
                    waiting.unpark();
                });
                while !done.load(Ordering::Acquire) {
                    std::thread::park_timeout(SIGNAL_INTERVAL);
                    if !done.load(Ordering::Acquire)
                        && let Err(e) = Python::attach(|py| py.check_signals())
                    {
                        watch.fail(e);
                    }
                }
            });
            // The scope waited for the job, which set it.
            result.unwrap_or_else(|| Err(Error::Invalid("the render job did not run".into())))
        })
    }
}

/// Whether this is Python's main thread, the one that runs signal handlers (false where
/// that cannot be told: no watching then).
fn on_main_thread(py: Python<'_>) -> bool {
    let ident = |module: &str, f: &str| -> PyResult<u64> {
        let m = py.import(module)?;
        match f {
            "main" => m.call_method0("main_thread")?.getattr("ident")?.extract(),
            _ => m.call_method0(f)?.extract(),
        }
    };
    static MAIN: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    let main = *MAIN.get_or_init(|| ident("threading", "main").ok());
    main.is_some() && main == ident("_thread", "get_ident").ok()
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
    /// `fov` the vertical field of view in degrees (0 < fov < 180) of a perspective
    /// camera or `ortho_height` the view's height of an orthographic one (a prepared
    /// scene keeps its projection kind), `near` and `far` the clip planes. Each left out
    /// keeps its value. Raises SceneError for a camera the renderer refuses (the message
    /// names the key), and nothing changes then.
    #[pyo3(signature = (*, eye = None, target = None, up = None, fov = None,
                        ortho_height = None, near = None, far = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_camera(
        &self,
        py: Python<'_>,
        eye: Option<[f64; 3]>,
        target: Option<[f64; 3]>,
        up: Option<[f64; 3]>,
        fov: Option<f64>,
        ortho_height: Option<f64>,
        near: Option<f64>,
        far: Option<f64>,
    ) -> PyResult<()> {
        // Typed here, checked by the library (Prepared::set_camera: the rule of a
        // scene's camera); no dict and parse, a view's set-up stays a microsecond.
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
        camera.projection = match (fov, ortho_height) {
            (Some(_), Some(_)) => {
                let e = Error::InvalidScene {
                    key: "camera.ortho_height".into(),
                    message: "fov and ortho_height are both given; a camera is perspective \
                              (fov) or orthographic (ortho_height), not both"
                        .into(),
                };
                return Err(to_py(py, e));
            }
            (Some(fovy_deg), None) => Projection::Perspective { fovy_deg },
            (None, Some(height)) => Projection::Orthographic { height },
            (None, None) => camera.projection,
        };
        if let Some(near) = near {
            camera.near = near;
        }
        if let Some(far) = far {
            camera.far = far;
        }
        prepared.set_camera(camera).map_err(|e| to_py(py, e))
    }

    /// The camera the next render uses, as a dict: eye, target, up (3-tuples), fov (the
    /// vertical field of view in degrees; None for an orthographic camera),
    /// ortho_height (None for a perspective one), near and far.
    #[getter]
    fn camera<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let camera = *self.read()?.camera();
        keys::camera_dict(py, &camera)
    }

    /// Takes `lights` for the next renders, in place of the scene's: a list of dicts
    /// with the `[[light]]` keys (see Scene.lights; each key left out takes the format's
    /// default), as many as wanted. The render after it is the same bytes as the scene
    /// with these lights prepared afresh. Raises SceneError naming the key
    /// (`light[1].attenuation`) for a light the renderer refuses, and nothing changes.
    fn set_lights(&self, py: Python<'_>, lights: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut prepared = self.write()?;
        let lights = keys::lights(py, lights, &prepared.scene().output)?;
        prepared.set_lights(&lights).map_err(|e| to_py(py, e))
    }

    /// Takes `material` (a dict with the `[[material]]` keys, see Scene.materials; each
    /// key left out takes the format's default, a name left out keeps the material's)
    /// for material `index` (as the meshes use them, 0 the default material; a prepared
    /// scene keeps its number of materials) for the next renders: the same bytes as the
    /// scene with that material prepared afresh. Raises SceneError naming the key
    /// (`material[1].shininess`) for a material the renderer refuses, or an index past
    /// the materials, and nothing changes.
    fn set_material(
        &self,
        py: Python<'_>,
        index: usize,
        material: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mut prepared = self.write()?;
        let name = prepared
            .materials()
            .get(index)
            .map_or_else(|| format!("material{index}"), |m| m.name.clone());
        let output = &prepared.scene().output;
        let material = keys::material(py, material, index, &name, output)?;
        prepared
            .set_material(index, material)
            .map_err(|e| to_py(py, e))
    }

    /// The lights the next render uses, as a list of `[[light]]` dicts (see
    /// Scene.lights).
    #[getter]
    fn lights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        keys::dict_list(py, self.read()?.lights(), keys::light_dict)
    }

    /// The materials the next render uses, as a list of `[[material]]` dicts (see
    /// Scene.materials).
    #[getter]
    fn materials<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        keys::dict_list(py, self.read()?.materials(), keys::material_dict)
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
