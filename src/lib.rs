//! machband: a CPU rasterizer for lit triangle meshes.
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

pub mod error;
pub mod output;
pub mod progress;
pub mod reference;
pub mod region;
pub mod scene;

mod encoding;
mod fast;
mod lighting;
mod memory;

pub use error::{Error, Result};
pub use fast::{CullStats, Culling, Pixel, Prepared, Renderer, StageTimes, Target};
pub use output::{Frame, Image, Rgba8Image};
pub use progress::Progress;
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
}
