//! Progress of a frame, reported to a callback the caller supplies (no global state), and
//! the caller's answer: go on, or cancel the frame.
//!
//! The fast renderer counts rows of 64-pixel tiles (the raster, shade and resolve stage,
//! the bulk of a large frame: one call with `done = 0` once the geometry is binned, then
//! one per finished row, from the worker that finished it); the reference renderer counts
//! triangles drawn. Calls may come from several threads at once and in any order of
//! `done`; the callback throttles its own output. Returning [`ControlFlow::Break`] cancels:
//! rows not yet started are skipped and the render returns [`crate::Error::Cancelled`],
//! leaving the target partly drawn. A callback changes nothing in the image.

use std::ops::ControlFlow;
use std::time::Duration;

/// How far a frame has got.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Units finished, of `total`.
    pub done: usize,
    /// Units in the whole frame.
    pub total: usize,
    /// What is counted: "tile rows" (fast renderer) or "triangles" (reference renderer).
    pub unit: &'static str,
    /// Since the frame started (including the geometry stages before the first report).
    pub elapsed: Duration,
}

impl Progress {
    /// `done / total`, in [0, 1] (1 for an empty frame).
    pub fn fraction(&self) -> f64 {
        if self.total == 0 {
            1.0
        } else {
            self.done as f64 / self.total as f64
        }
    }

    /// The time left if the rest goes at the pace so far; `None` before anything is done.
    pub fn remaining(&self) -> Option<Duration> {
        let f = self.fraction();
        (f > 0.0).then(|| self.elapsed.mul_f64((1.0 - f) / f))
    }
}

/// A progress callback: called with each report, answers whether to go on.
pub type ProgressFn = dyn Fn(Progress) -> ControlFlow<()> + Send + Sync;
