//! Progress on stderr for `machband render --progress`: on a terminal one line per stage
//! rewritten in place; into a file or pipe (with `always`) lines a farm manager parses,
//! `Progress: 42% (...)`, one each time the run's whole percentage grows.
//!
//! The run's percentage counts every frame of the run alike; within a frame the render is
//! its first 90% and writing the file the last 10% (an estimate: writing a large EXR takes
//! a few seconds, the render usually far longer); a frame rendered in bands as its file is
//! written is one stage, the whole of the frame's part.

use std::io::Write;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use machband::Progress;

/// The share of a frame's part of the run that its render takes (the rest: the write).
const RENDER_SHARE: f64 = 0.9;

/// The stage of a frame a printer reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The render into memory, the frame's first 90%.
    Render,
    /// Writing the rendered image, the last 10%.
    Write,
    /// Bands rendered as the file is written: the whole frame.
    RenderAndWrite,
}

/// Which frame of a run a stage belongs to.
#[derive(Clone, Copy, Debug)]
pub struct FrameOf {
    /// The frame's number (the scene's, as in the file name).
    pub number: u64,
    /// Its place in the run, from 0, of `count`.
    pub index: usize,
    pub count: usize,
}

/// The progress of one run: the percentage printed last, shared by its stages' printers.
pub struct RunProgress {
    tty: bool,
    always: bool,
    shown: Arc<AtomicI64>,
}

impl RunProgress {
    /// With `always` unset (a terminal, mode auto) nothing is printed in a stage's first
    /// half second, so short renders stay quiet.
    pub fn new(tty: bool, always: bool) -> RunProgress {
        RunProgress {
            tty,
            always,
            shown: Arc::new(AtomicI64::new(-1)),
        }
    }

    /// A printer for `stage` of `frame`.
    pub fn printer(&self, stage: Stage, frame: FrameOf) -> ProgressPrinter {
        let part = 1.0 / frame.count as f64;
        let start = frame.index as f64 * part;
        let (span, label) = match stage {
            Stage::Render => ((start, start + part * RENDER_SHARE), "render"),
            Stage::Write => ((start + part * RENDER_SHARE, start + part), "write"),
            Stage::RenderAndWrite => ((start, start + part), "render and write"),
        };
        ProgressPrinter {
            label,
            frame,
            span,
            tty: self.tty,
            always: self.always,
            state: Mutex::new(None),
            shown: Arc::clone(&self.shown),
        }
    }
}

/// Prints one stage's reports (from whichever render thread sends them): on a terminal at
/// most 10 times a second and the last; elsewhere each time the run's whole percentage
/// grows; never a report older than one printed.
pub struct ProgressPrinter {
    /// What is reported: "render", "write", "render and write".
    label: &'static str,
    frame: FrameOf,
    /// The run's fraction at this stage's start and end.
    span: (f64, f64),
    tty: bool,
    always: bool,
    /// (when the last line was printed, the `done` it showed).
    state: Mutex<Option<(Instant, usize)>>,
    /// The run's percentage printed last (-1: none yet).
    shown: Arc<AtomicI64>,
}

impl ProgressPrinter {
    pub fn report(&self, p: Progress) -> ControlFlow<()> {
        let Ok(mut state) = self.state.lock() else {
            return ControlFlow::Continue(());
        };
        let now = Instant::now();
        let last = p.done == p.total;
        let percent =
            ((self.span.0 + (self.span.1 - self.span.0) * p.fraction()) * 100.0).floor() as i64;
        let due = match *state {
            Some((_, shown)) if p.done <= shown => false,
            _ if !self.tty => percent > self.shown.load(Ordering::Relaxed),
            Some((at, _)) => last || now - at >= Duration::from_millis(100),
            None => self.always || p.elapsed >= Duration::from_millis(500),
        };
        if !due {
            return ControlFlow::Continue(());
        }
        *state = Some((now, p.done));
        self.shown.fetch_max(percent, Ordering::Relaxed);
        let mut what = format!("{} {:.0}%", self.label, 100.0 * p.fraction());
        if !p.unit.is_empty() {
            what += &format!(", {} of {} {}", p.done, p.total, p.unit);
        }
        what += &format!(", {}", crate::seconds(p.elapsed));
        if let Some(left) = p.remaining().filter(|_| !last) {
            what += &format!(", about {} left", crate::seconds(left));
        }
        let f = self.frame;
        let frame = if f.count > 1 {
            format!("frame {}, {} of {}: ", f.number, f.index + 1, f.count)
        } else {
            String::new()
        };
        let mut err = std::io::stderr().lock();
        let _ = if self.tty {
            write!(err, "\r\x1b[K{frame}{what}{}", if last { "\n" } else { "" })
        } else {
            writeln!(err, "Progress: {percent}% ({frame}{what})")
        };
        ControlFlow::Continue(())
    }
}
