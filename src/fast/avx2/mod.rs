//! The tile stages again at the AVX2/FMA level, for a build without those features (a
//! plain x86-64 build: what a program depending on machband gets without this
//! repository's `.cargo/config.toml`), run where the CPU has them.
//!
//! `wide` picks its lanes when it is compiled, so a baseline build's `f32x8` is two SSE2
//! halves, whatever the CPU. Here the same source files as the base level's stages that
//! use lanes (simd, light, vertex, setup, chunk, framebuffer, raster, shade, tile) are
//! compiled a second time over
//! [`lanes`], machband's own 256-bit types with `wide`'s lanes and bits; the lane-free
//! modules they import (data, frame, kernel, shadow, the binner and the AOVs) are the base level's,
//! so the frame's data passes between levels as it is. [`vertex::run`], [`chunk::run`] and
//! [`tile::run`] are the level's entries: their bodies (per chunk, per row of tiles), and those of the
//! stage functions not inlined into them, run inside `lanes::at_level`, a
//! `#[target_feature(enable = "avx2,fma")]` function into which the lane methods
//! (`#[inline(always)]`) inline as single instructions.
//!
//! The frame picks the level once ([`available`]); the bytes are the same at every level
//! (`fast::tests::same_bytes_at_every_simd_level`).

// The base level alone uses some items of these files (the coverage counts, the BGRA
// swap); and including each a second
// time is the point (clippy's `duplicate_mod`).
#![allow(dead_code, clippy::duplicate_mod)]

use super::{aov, binner, data, frame, kernel, shadow};

mod lanes;

#[path = "../simd.rs"]
mod simd;

#[path = "../light.rs"]
mod light;

#[path = "../framebuffer.rs"]
mod framebuffer;
/// This level's pixel trait (its own copy of the base level's, implemented for the same
/// pixel kinds): what the driver's generic row job needs of a pixel to run this level's
/// tile stage on it.
pub(super) use framebuffer::Pixel;

#[path = "../vertex.rs"]
pub mod vertex;

#[path = "../setup.rs"]
mod setup;

#[path = "../chunk.rs"]
pub mod chunk;

#[path = "../raster.rs"]
mod raster;

#[path = "../shade.rs"]
mod shade;

#[path = "../tile.rs"]
pub mod tile;

/// Whether this CPU runs this level: it has AVX2 and FMA (checked once by `std`, cached).
pub fn available() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}
