//! machband from Python: the `machband` extension module.
//!
//! Takes Python objects (paths, numpy arrays, keyword arguments); gives the library's
//! types behind three classes and its renders as numpy arrays:
//! - `scene.rs`: `Scene` (a `machband::Scene`: loaded, the default one, or made of numpy
//!   vertices and faces or of trimesh meshes, with a framing camera and the default
//!   lights), its camera, lights and materials as dicts;
//! - `keys.rs`: dicts of the scene format's keys to the library's camera, lights and
//!   materials through the library's own parser, and back;
//! - `render.rs`: `Renderer` (a `machband::Renderer` behind a try-lock, so a renderer
//!   used from two threads at once is a `RuntimeError`, never a wait or a crash) and
//!   `Prepared` (a `machband::Prepared` whose camera changes between views), the render
//!   into a new or the caller's (H, W, 4) array with the GIL released;
//! - `aovs.rs`: a render's AOVs (depth, normals, mesh and triangle ids) as new arrays
//!   beside the colour, and the dict `render` returns with them;
//! - here: the module, and the library's errors as Python exceptions (`SceneError`, a
//!   `ValueError`, for a scene or an argument the library refuses).

mod aovs;
mod keys;
mod render;
mod scene;

use pyo3::create_exception;
use pyo3::exceptions::{PyMemoryError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    machband,
    SceneError,
    PyValueError,
    "A scene, a mesh or a value the library refuses: the message is the library's, naming \
     the file, line and key or the index that is wrong; `key` is that key where the \
     library names one (else None)."
);

/// The library's error as a Python exception: a file that cannot be read as `OSError`,
/// memory that is not there as `MemoryError`, threads that cannot start as
/// `RuntimeError`, anything else (a bad scene, key, size or value) as `SceneError`, each
/// with the library's message.
pub(crate) fn to_py(py: Python<'_>, error: machband::Error) -> PyErr {
    use machband::Error;
    let message = error.to_string();
    let key = match &error {
        Error::Scene { key, .. } | Error::InvalidScene { key, .. } | Error::Size { key, .. } => {
            Some(key.clone())
        }
        _ => None,
    };
    match error {
        Error::Io { .. } => PyOSError::new_err(message),
        Error::OutOfMemory { .. } => PyMemoryError::new_err(message),
        Error::Threads { .. } => PyRuntimeError::new_err(message),
        _ => {
            let err = SceneError::new_err(message);
            // Setting an attribute on a fresh exception instance cannot fail but for
            // memory; the message is what matters then.
            let _ = err.value(py).setattr("key", key);
            err
        }
    }
}

/// machband, a CPU rasterizer for lit triangle meshes, from Python: load or build a
/// `Scene`, render it with a `Renderer` into a numpy array, or prepare it once
/// (`Renderer.prepare`) and render many views of it, moving the camera in between.
#[pymodule]
#[pyo3(name = "machband")]
fn machband_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scene::PyScene>()?;
    m.add_class::<render::PyRenderer>()?;
    m.add_class::<render::PyPrepared>()?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
