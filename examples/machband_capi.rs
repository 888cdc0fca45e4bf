//! The C API as a static library, for `tests/capi.rs`: `cargo test` builds it beside the
//! test binary from the same compiled crates (`target/<profile>/examples/
//! libmachband_capi.a`). Its functions are `machband::capi`'s (the `capi` feature, on by
//! default). To build the library for your program, `docs/c-api.md`'s `cargo rustc` line
//! compiles no dev-dependency.

pub use machband::capi::*;
