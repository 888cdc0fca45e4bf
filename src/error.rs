//! The library's one error type. Every variant names the place that was wrong (file, line,
//! key) and what was expected, so the CLI can print it as one line.

use std::path::PathBuf;

/// Everything that can go wrong in machband, as a value: the library never panics on
/// bad input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene file is malformed: a bad key, type, range, or a reference that does not resolve.
    #[error("{}:{line}:{column}: {key}: {message}", file.display())]
    Scene {
        file: PathBuf,
        /// 1-based line of the offending key or value (0 when unknown).
        line: usize,
        /// 1-based column (0 when unknown).
        column: usize,
        /// Dotted key path, e.g. `light[2].position` or `mesh[0].sphere.radius`.
        key: String,
        message: String,
    },
    /// A mesh file (OBJ, BPT) is malformed.
    #[error("{}:{line}: {message}", file.display())]
    Mesh {
        file: PathBuf,
        /// 1-based line, 0 when the loader cannot tell.
        line: usize,
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An image could not be encoded.
    #[error("{}: cannot encode image: {message}", file.display())]
    Encode { file: PathBuf, message: String },
    /// A request that the renderer cannot honour (size, option combination, region).
    #[error("{0}")]
    Invalid(String),
    /// The memory a frame needs is not there (a retry elsewhere, or by regions, may help).
    #[error("{0}")]
    OutOfMemory(String),
    /// The progress callback asked to stop ([`crate::progress`]); the target is partly drawn.
    #[error("cancelled after {done} of {total} {unit}")]
    Cancelled {
        done: usize,
        total: usize,
        unit: &'static str,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
