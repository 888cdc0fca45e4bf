//! machband: a CPU rasterizer for lit triangle meshes.
//!
//! The crate has two renderers that share only the scene model ([`scene`]) and the scalar
//! lighting equation ([`lighting`]):
//! - the fast renderer ([`render`]): vertex -> clip -> setup -> binner -> raster -> shade ->
//!   framebuffer, in structure-of-arrays batches over 8-wide SIMD lanes, tiles on threads;
//! - the reference renderer ([`reference`]): the textbook scan-line form in f64, the oracle.
//!
//! Images leave through [`output`] (PNG, EXR).

pub mod bench;
pub mod binner;
pub mod clip;
pub mod cull;
pub mod error;
pub mod framebuffer;
pub mod lighting;
pub mod memory;
pub mod output;
pub mod plan;
pub mod progress;
pub mod raster;
pub mod reference;
pub mod render;
pub mod report;
pub mod scene;
pub mod setup;
pub mod shade;
pub mod shadow;
pub mod simd;
pub mod vertex;

pub use error::{Error, Result};
pub use output::{Frame, Image};
pub use progress::Progress;
pub use scene::Scene;
