//! The C API (cargo feature `capi`, off by default): `extern "C"` functions over the
//! Rust API for a program in C or any language with a C FFI. It takes a scene file's
//! path (or the built-in default scene), an output size, and a caller's pixel buffer
//! (width, height, row stride in bytes, RGBA8 or BGRA8 in the scene's encoding); it gives
//! status codes and, per thread, the message of the last failed call. The header is
//! `include/machband.h`, which documents every function; `tests/capi.rs` builds this as
//! a static library and runs the C program of `tests/capi/` against it.
//!
//! Handles: an `mb_scene` owns its scene and keeps it prepared for the fast renderer
//! (built once at load and after a size change, not per frame); an `mb_renderer` owns a
//! [`Renderer`] (its threads and frame buffers: a repeated frame allocates nothing).
//! Errors never cross the boundary as panics: every function returns an `MB_*` code, and
//! a panic (a bug) is caught at the boundary and returned as `MB_ERR_PANIC`. The one piece
//! of global state is the thread-local last-error message, like `errno`.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::ptr::NonNull;

use crate::scene::Scene;
use crate::{Dest, Error, PixelLayout, Prepared, Renderer};

/// Success.
pub const MB_OK: i32 = 0;
/// An argument is not usable: a null pointer, an unknown pixel format, a path that is not
/// a path.
pub const MB_ERR_ARGUMENT: i32 = 1;
/// The scene (its file, or a value in it) or a mesh file it names is not valid.
pub const MB_ERR_SCENE: i32 = 2;
/// A file could not be read.
pub const MB_ERR_IO: i32 = 3;
/// A size the renderer cannot take (width, height, samples, triangles).
pub const MB_ERR_SIZE: i32 = 4;
/// The memory a frame needs is not available.
pub const MB_ERR_MEMORY: i32 = 5;
/// The caller's pixel buffer does not fit the frame (too short, a bad stride, another
/// size than the scene's).
pub const MB_ERR_BUFFER: i32 = 6;
/// The renderer's threads could not be started.
pub const MB_ERR_THREADS: i32 = 7;
/// A bug in machband (a panic, caught at the boundary); the message says where.
pub const MB_ERR_PANIC: i32 = 8;
/// Any other failure; the message says what.
pub const MB_ERR_OTHER: i32 = 9;

/// Pixel format: bytes red, green, blue, alpha.
pub const MB_RGBA8: u32 = 0;
/// Pixel format: bytes blue, green, red, alpha (a little-endian `0xAARRGGBB`).
pub const MB_BGRA8: u32 = 1;

/// A scene and its preparation for the fast renderer (`mb_scene` in C): the prepared
/// scene owns the scene.
pub struct MbScene {
    prepared: Prepared,
}

impl MbScene {
    fn new(scene: Scene) -> Result<MbScene, Error> {
        Ok(MbScene {
            prepared: Prepared::new(scene)?,
        })
    }

    /// The scene the handle owns.
    fn scene(&self) -> &Scene {
        self.prepared.scene()
    }
}

/// A renderer with its threads and frame buffers (`mb_renderer` in C).
pub struct MbRenderer {
    renderer: Renderer,
}

thread_local! {
    /// The message of the last failed call on this thread (empty before any).
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// A failed call: its `MB_ERR_*` code and message.
struct Failure {
    code: i32,
    message: String,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Failure {
        let code = match &e {
            Error::Scene { .. }
            | Error::InvalidScene { .. }
            | Error::Mesh { .. }
            | Error::Strict { .. } => MB_ERR_SCENE,
            Error::Io { .. } => MB_ERR_IO,
            Error::Size { .. } => MB_ERR_SIZE,
            Error::OutOfMemory { .. } => MB_ERR_MEMORY,
            Error::Buffer(_) => MB_ERR_BUFFER,
            Error::Threads { .. } => MB_ERR_THREADS,
            _ => MB_ERR_OTHER,
        };
        Failure {
            code,
            message: e.to_string(),
        }
    }
}

/// An `MB_ERR_ARGUMENT` failure.
fn argument(message: &str) -> Failure {
    Failure {
        code: MB_ERR_ARGUMENT,
        message: message.to_string(),
    }
}

/// Runs the body of an exported function: its result becomes a status code, its error
/// (or a panic) the thread's last-error message.
fn status(body: impl FnOnce() -> Result<(), Failure>) -> i32 {
    let failure = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => return MB_OK,
        Ok(Err(f)) => f,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| String::from("no message"));
            Failure {
                code: MB_ERR_PANIC,
                message: format!("internal error in machband (please report it): {what}"),
            }
        }
    };
    // A message with a NUL byte (from a path) is cut there.
    let bytes: Vec<u8> = failure.message.bytes().take_while(|&b| b != 0).collect();
    let message = CString::new(bytes).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = message);
    failure.code
}

/// Stores a new scene handle in `*out`.
///
/// # Safety
/// `out` is null or points to writable storage for a pointer.
unsafe fn give_scene(out: *mut *mut MbScene, make: impl FnOnce() -> Result<Scene, Error>) -> i32 {
    status(|| {
        let out = NonNull::new(out).ok_or_else(|| argument("out is a null pointer"))?;
        let handle = Box::new(MbScene::new(make()?)?);
        // SAFETY: the caller's contract: `out` points to writable storage.
        unsafe { out.as_ptr().write(Box::into_raw(handle)) };
        Ok(())
    })
}

/// Loads the scene file at `path` (a NUL-terminated path) into a new handle in `*out`.
///
/// # Safety
/// `path` is null or a NUL-terminated string; `out` is null or points to writable
/// storage for a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_scene_load(path: *const c_char, out: *mut *mut MbScene) -> i32 {
    if path.is_null() {
        return status(|| Err(argument("path is a null pointer")));
    }
    // SAFETY: the caller's contract: a NUL-terminated string.
    let path = path_of(unsafe { CStr::from_ptr(path) });
    // SAFETY: the caller's contract for `out`.
    unsafe { give_scene(out, || Scene::load(&path)) }
}

/// The path a C string names (its bytes, on Unix).
#[cfg(unix)]
fn path_of(s: &CStr) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    PathBuf::from(std::ffi::OsStr::from_bytes(s.to_bytes()))
}

/// The path a C string names (UTF-8, a bad byte replaced).
#[cfg(not(unix))]
fn path_of(s: &CStr) -> PathBuf {
    PathBuf::from(s.to_string_lossy().into_owned())
}

/// The built-in default scene into a new handle in `*out`.
///
/// # Safety
/// `out` is null or points to writable storage for a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_scene_default(out: *mut *mut MbScene) -> i32 {
    // SAFETY: the caller's contract for `out`.
    unsafe { give_scene(out, Scene::default_scene) }
}

/// The scene's output size in pixels into `*width` and `*height`.
///
/// # Safety
/// `scene` is null or a live handle; `width` and `height` are null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_scene_size(
    scene: *const MbScene,
    width: *mut u32,
    height: *mut u32,
) -> i32 {
    status(|| {
        // SAFETY: the caller's contract: null or a live handle.
        let scene = unsafe { scene.as_ref() }.ok_or_else(|| argument("scene is null"))?;
        let (w, h) = (
            NonNull::new(width).ok_or_else(|| argument("width is null"))?,
            NonNull::new(height).ok_or_else(|| argument("height is null"))?,
        );
        let o = &scene.scene().output;
        // SAFETY: the caller's contract: writable.
        unsafe {
            w.as_ptr().write(o.width);
            h.as_ptr().write(o.height);
        }
        Ok(())
    })
}

/// Changes the scene's output size and prepares it again; on an error (a size the
/// renderer cannot take) the scene keeps its old size.
///
/// # Safety
/// `scene` is null or a live handle that no other thread uses during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_scene_set_size(scene: *mut MbScene, width: u32, height: u32) -> i32 {
    status(|| {
        // SAFETY: the caller's contract: null or a live handle, not shared meanwhile.
        let handle = unsafe { scene.as_mut() }.ok_or_else(|| argument("scene is null"))?;
        let mut resized = handle.scene().clone();
        resized.output.width = width;
        resized.output.height = height;
        *handle = MbScene::new(resized)?;
        Ok(())
    })
}

/// Frees a scene handle (null: nothing).
///
/// # Safety
/// `scene` is null or a live handle from `mb_scene_load` or `mb_scene_default`, not
/// used again.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_scene_free(scene: *mut MbScene) {
    if !scene.is_null() {
        // SAFETY: the caller's contract: a handle from Box::into_raw, freed once.
        let handle = unsafe { Box::from_raw(scene) };
        // A panic in a destructor would be a bug; it must not unwind into C.
        let _ = catch_unwind(AssertUnwindSafe(move || drop(handle)));
    }
}

/// A renderer on `threads` threads of its own (0: one per core) into `*out`.
///
/// # Safety
/// `out` is null or points to writable storage for a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_renderer_new(threads: u32, out: *mut *mut MbRenderer) -> i32 {
    status(|| {
        let out = NonNull::new(out).ok_or_else(|| argument("out is a null pointer"))?;
        let renderer = Renderer::new(threads as usize)?;
        let handle = Box::new(MbRenderer { renderer });
        // SAFETY: the caller's contract: `out` points to writable storage.
        unsafe { out.as_ptr().write(Box::into_raw(handle)) };
        Ok(())
    })
}

/// Frees a renderer handle and stops its threads (null: nothing).
///
/// # Safety
/// `renderer` is null or a live handle from `mb_renderer_new`, not used again.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn mb_renderer_free(renderer: *mut MbRenderer) {
    if !renderer.is_null() {
        // SAFETY: the caller's contract: a handle from Box::into_raw, freed once.
        let handle = unsafe { Box::from_raw(renderer) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(handle)));
    }
}

/// Renders one frame of `scene` into the caller's `len` bytes at `pixels`: `height` rows
/// of `width` pixels (the scene's size), `stride` bytes apart, in `format` (`MB_RGBA8` or
/// `MB_BGRA8`), encoded as the scene's `output.encoding`. Bytes between rows are left
/// alone; a refused buffer is not written.
///
/// # Safety
/// `renderer` and `scene` are null or live handles (a renderer used by one thread at a
/// time; a scene may be shared by renderers on several threads); `pixels` is null or
/// points to `len` writable bytes that nothing else touches during the call.
#[unsafe(no_mangle)]
#[allow(
    clippy::too_many_arguments,
    reason = "a C signature: the buffer's shape as plain numbers"
)]
pub unsafe extern "C" fn mb_render(
    renderer: *mut MbRenderer,
    scene: *const MbScene,
    pixels: *mut u8,
    len: usize,
    width: u32,
    height: u32,
    stride: usize,
    format: u32,
) -> i32 {
    status(|| {
        // SAFETY: the caller's contract: null or live handles, the renderer not shared.
        let r = unsafe { renderer.as_mut() }.ok_or_else(|| argument("renderer is null"))?;
        // SAFETY: as above.
        let s = unsafe { scene.as_ref() }.ok_or_else(|| argument("scene is null"))?;
        let pixels = NonNull::new(pixels).ok_or_else(|| argument("pixels is null"))?;
        let dest = match format {
            MB_RGBA8 => Dest::rgba8,
            MB_BGRA8 => Dest::bgra8,
            _ => {
                return Err(argument(&format!(
                    "pixel format {format} is unknown; use MB_RGBA8 ({MB_RGBA8}) or \
                     MB_BGRA8 ({MB_BGRA8})"
                )));
            }
        };
        // SAFETY: the caller's contract: `len` writable bytes, not aliased meanwhile.
        let bytes = unsafe { std::slice::from_raw_parts_mut(pixels.as_ptr(), len) };
        let layout = PixelLayout {
            width,
            height,
            stride,
        };
        let encoding = s.scene().output.encoding;
        r.renderer
            .render(&s.prepared, dest(bytes, layout, encoding))?;
        Ok(())
    })
}

/// The message of the last failed call on the calling thread, NUL-terminated UTF-8
/// ("" before any failure). Successful calls leave it as it is. The pointer stays valid
/// until the next failing call on this thread.
#[unsafe(no_mangle)]
pub extern "C" fn mb_last_error() -> *const c_char {
    LAST_ERROR
        .try_with(|e| e.borrow().as_ptr())
        .unwrap_or(c"".as_ptr())
}
