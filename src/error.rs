//! The library's one error type. Every variant names the place that was wrong (file, line,
//! key, index, buffer) and what to change, so the CLI can print it as one line and a
//! program embedding the library can match on what happened.

use std::path::PathBuf;

/// Everything that can go wrong in machband, as a value: the library never panics on
/// bad input. New variants may come in any release (`#[non_exhaustive]`): match the ones
/// you handle and keep a `_` arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene file is malformed: a bad key, type, range, or a reference that does not resolve.
    #[error("{}:{line}:{column}: {key}: {message}", file.display())]
    Scene {
        /// The scene file (or the name given to [`crate::Scene::from_str`]).
        file: PathBuf,
        /// 1-based line of the offending key or value (0 when unknown).
        line: usize,
        /// 1-based column (0 when unknown).
        column: usize,
        /// Dotted key path, e.g. `light[2].position` or `mesh[0].sphere.radius`.
        key: String,
        /// What was wrong and what is expected.
        message: String,
    },
    /// A scene built or changed in code is not valid (checked by [`crate::Scene::validate`]
    /// and by every renderer's entry point): a value out of range, not finite, or an index
    /// that points past its list.
    #[error("{key}: {message}")]
    InvalidScene {
        /// The scene-format key path or index of the bad value, e.g. `light[1].attenuation[2]`,
        /// `mesh[0].material` or `mesh[3].triangles[17]`.
        key: String,
        /// What was wrong and what is expected.
        message: String,
    },
    /// A size the renderers cannot take: the frame's width, height or samples, or the
    /// scene's triangle count.
    #[error("{key}: {message}")]
    Size {
        /// What was too large or too small, e.g. `output.width` or `triangles`.
        key: String,
        /// The value and the range to choose from.
        message: String,
    },
    /// The memory a frame needs is not available (checked before anything is allocated),
    /// or an allocation failed.
    #[error(
        "{}; render a smaller frame or fewer samples, or free memory",
        match available {
            Some(a) => format!("{what} needs {} MiB, but only {} MiB of memory are available",
                               bytes >> 20, a >> 20),
            None => format!("cannot allocate {} MiB for {what}", bytes >> 20),
        }
    )]
    OutOfMemory {
        /// The buffers that did not fit, e.g. `the frame and its coverage`.
        what: String,
        /// The bytes they need.
        bytes: u128,
        /// The bytes the system reported available, where that was the reason; `None`
        /// when the allocation itself failed.
        available: Option<u128>,
    },
    /// A caller's pixel buffer does not fit the frame: too short, or a row stride below
    /// the width or not a whole number of pixels.
    #[error("{0}")]
    Buffer(String),
    /// The renderer's thread pool could not be started.
    #[error("cannot start {threads} render threads: {message}; ask for fewer threads")]
    Threads {
        /// The threads asked for (0: one per core).
        threads: usize,
        /// Why the system refused.
        message: String,
    },
    /// A mesh file (OBJ, BPT) is malformed.
    #[error("{}:{line}: {message}", file.display())]
    Mesh {
        /// The mesh file.
        file: PathBuf,
        /// 1-based line, 0 when the loader cannot tell.
        line: usize,
        /// What was wrong and what is expected.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file that could not be read or written.
        file: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// An image could not be encoded.
    #[error("{}: cannot encode image: {message}", file.display())]
    Encode {
        /// The image file being written.
        file: PathBuf,
        /// Why it could not be encoded.
        message: String,
    },
    /// Any other request that cannot be honoured (a mesh description out of range, an
    /// option combination), with what to change.
    #[error("{0}")]
    Invalid(String),
    /// A scene that loaded with warnings, refused because the caller asked for none
    /// ([`crate::Scene::deny_warnings`], the command line's `--strict`): each warning as
    /// it was reported (naming the file and line).
    #[error("{} warning(s) refused as errors (strict): {}", warnings.len(), warnings.join("; "))]
    Strict {
        /// The scene's warnings, in the order they were reported.
        warnings: Vec<String>,
    },
    /// The progress callback asked to stop ([`crate::ProgressFn`]); the target is partly drawn.
    #[error("cancelled after {done} of {total} {unit}")]
    Cancelled {
        /// Units finished before the stop.
        done: usize,
        /// Units in the whole frame.
        total: usize,
        /// What was counted (`tile rows` or `triangles`).
        unit: &'static str,
    },
}

/// `Result` with machband's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
