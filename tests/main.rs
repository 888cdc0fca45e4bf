//! The integration tests, one harness binary (`cargo test --release --test main`): each
//! file of `tests/` is a module of it (`tests/loader.rs` is `loader`, `tests/stability.rs`
//! with its topics in `tests/stability/` is `stability`), and `tests/common/` is the kit
//! they share (`crate::common`). One binary links once instead of once per file.
//!
//! `tests/alloc.rs` is a binary of its own: its global allocator counts every allocation
//! of its process. A filter names a module path: `cargo test --release --test main --
//! stability::` runs the stability tests, `-- golden::` the golden images.

mod common;

mod animation;
mod aov;
mod buffers;
mod capi;
mod cli;
mod culling;
mod defects;
mod fast_vs_reference;
mod fuzz_regressions;
mod gltf;
mod gltf_errors;
mod gltf_scene;
mod golden;
mod hand_built;
mod kit;
mod layout;
mod loader;
mod mesh;
mod obj_materials;
mod orbit;
mod output;
mod plan;
mod progress;
mod reference;
mod regions;
mod report;
mod send_sync;
mod shadow_artefacts;
mod soft_shadows;
mod stability;
mod targets;
mod tiles;
