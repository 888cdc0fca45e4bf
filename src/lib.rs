//! machband: a CPU rasterizer for lit triangle meshes.
//!
//! Load a scene (or build one in code), render it, save it:
//!
//! ```
//! use machband::{Dest, PixelLayout, Prepared, Renderer, Scene};
//!
//! # fn main() -> machband::Result<()> {
//! let mut scene = Scene::default_scene()?; // or Scene::load(path)?
//! scene.output.width = 160;
//! scene.output.height = 90;
//! let mut renderer = Renderer::new(0)?; // 0: a thread per core
//! let image = renderer.render_rgba8(&scene)?;
//! # let dir = std::env::temp_dir().join(format!("machband-doc-{}", std::process::id()));
//! # std::fs::create_dir_all(&dir).unwrap();
//! image.write_png(&dir.join("default.png"))?;
//!
//! // Frames of a moving camera into your own buffer (here BGRA for a window surface),
//! // the scene prepared once (it moves into the prepared scene), nothing allocated per
//! // frame:
//! let encoding = scene.output.encoding;
//! let mut prepared = Prepared::new(scene)?;
//! let layout = PixelLayout::packed(160, 90, 4);
//! let mut pixels = vec![0u8; layout.stride * 90];
//! for k in 0..3 {
//!     let mut camera = *prepared.camera();
//!     camera.eye.x += 0.5 * k as f64;
//!     prepared.set_camera(camera)?;
//!     renderer.render(&prepared, Dest::bgra8(&mut pixels, layout, encoding))?;
//! }
//! # Ok(())
//! # }
//! ```
//!
//! [`Renderer::render`] is the one render call: a prepared scene into a [`Dest`], which
//! says the pixels (a caller's 8-bit RGBA or BGRA buffer with a stride and encoding, a
//! linear f32 buffer, or an owned image), the region of the frame (whole by default) and
//! optional per-sample coverage. [`Renderer::render_rgba8`] and [`Renderer::render_frame`]
//! render a [`Scene`] in one call.
//!
//! Every entry point checks the scene first ([`Scene::validate`]) and returns an
//! [`Error`] a caller can match (bad scene value with its key, size, memory, buffer, I/O
//! with the path, cancelled); nothing in the public API panics on bad input.
//!
//! Threads: `Scene` and `Prepared` are `Send + Sync`, so one prepared scene may be shared
//! by renderers on several threads; a `Renderer` is `Send` (it holds the frame's buffers:
//! one per thread that renders). A renderer runs on its own threads
//! ([`Renderer::new`]), on a rayon pool you own ([`Renderer::on_pool`]) or on the current
//! one ([`Renderer::on_current_pool`]). The bytes do not depend on which.
//!
//! The crate has two renderers over one scene model ([`scene`]) and one scalar lighting
//! equation:
//! - the fast renderer ([`Renderer`]): cull -> vertex -> clip -> setup -> binner ->
//!   raster -> shade -> framebuffer, in structure-of-arrays batches over 8-wide SIMD
//!   lanes, tiles on threads;
//! - the reference renderer ([`reference`](mod@reference)): the textbook scan-line form in f64, the
//!   oracle the fast renderer is tested against.
//!
//! Images leave through [`output`] (PNG, EXR).
//!
//! From C: the `capi` feature (off by default) adds `extern "C"` functions to load a
//! scene, render it into a caller's RGBA8 or BGRA8 buffer and read the last error; the
//! header is `include/machband.h` and `docs/c-api.md` says how to build and link it.

#![warn(missing_docs)]

#[cfg(feature = "capi")]
pub mod capi;
pub mod output;
pub mod reference;
pub mod scene;

mod error;
mod progress;
mod region;

mod encoding;
mod fast;
#[allow(
    missing_docs,
    reason = "internal: public only through the #[doc(hidden)] internals module"
)]
mod lighting;
#[allow(
    missing_docs,
    reason = "internal: public only through the #[doc(hidden)] internals module"
)]
mod memory;

pub use error::{Error, Result};
pub use fast::{
    CullStats, Culling, Dest, Pixel, PixelLayout, Prepared, Renderer, SimdLevel, StageTimes,
};
pub use output::{Frame, Image, Rgba8Image};
pub use progress::{Progress, ProgressFn};
pub use region::Region;
pub use scene::Scene;

/// Internals for the project's own tests, benches and command line: the plan, the SIMD
/// lighting kernel's feature sets, the scalar lighting equation, frame-sized memory.
/// Not part of the public API: anything here may change in any release.
#[doc(hidden)]
pub mod internals {
    pub use crate::fast::internals::*;
    /// The scalar f64 lighting equation, the oracle of every faster evaluation.
    pub mod lighting {
        pub use crate::lighting::*;
    }
    /// Frame-sized memory: fallible reservations checked against what is available.
    pub mod memory {
        pub use crate::memory::*;
    }
    /// The scene parser: TOML text to a scene description and a scene.
    pub mod parse {
        pub use crate::scene::parse::*;
    }
    /// Mesh descriptions and their building (procedural sources, files, normal rules).
    pub mod mesh {
        pub use crate::scene::mesh::*;
    }
    /// Newell's teapot: its Bezier patches and their tessellation.
    pub mod teapot {
        pub use crate::scene::teapot::*;
    }
    /// The animation tracks of an animated scene.
    pub mod anim {
        pub use crate::scene::anim::*;
    }
    /// The camera's window mapping: the depth-key plane.
    pub mod camera {
        pub use crate::scene::camera::*;
    }
}
