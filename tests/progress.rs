//! Progress reports and cancellation (`machband::progress`): the fast renderer reports
//! every row of tiles once and ends at the total, the reference renderer counts triangles;
//! a callback changes no byte of the image; a cancel stops the frame with
//! `Error::Cancelled` and leaves the renderer usable.

use std::ops::ControlFlow;
use std::sync::{Arc, Mutex};

use machband::Renderer;
use machband::{Error, Progress, Scene};

/// The default scene at 200 x 300 (5 rows of 64-pixel tiles), `samples` per pixel.
fn scene(samples: u32) -> Scene {
    let mut s = Scene::default_scene().expect("default scene");
    s.output.width = 200;
    s.output.height = 300;
    s.output.samples = samples;
    s
}

/// Every report of one frame, in the order they arrived.
type Log = Arc<Mutex<Vec<Progress>>>;

fn logging(log: &Log, cancel_at: Option<usize>) -> Box<machband::ProgressFn> {
    let log = Arc::clone(log);
    Box::new(move |p| {
        log.lock().expect("log").push(p);
        if cancel_at.is_some_and(|d| p.done >= d) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
}

#[test]
fn fast_renderer_reports_each_row_of_tiles_once_and_the_image_is_unchanged() {
    for samples in [1, 4] {
        let s = scene(samples);
        let plain = Renderer::new(2)
            .expect("pool")
            .render_frame(&s)
            .expect("render");
        for threads in [1, 3] {
            let log = Log::default();
            let mut r = Renderer::new(threads).expect("pool");
            r.set_progress(Some(logging(&log, None)));
            let frame = r.render_frame(&s).expect("render with progress");
            let reports = log.lock().expect("log").clone();
            let done: Vec<usize> = reports.iter().map(|p| p.done).collect();
            let mut sorted = done.clone();
            sorted.sort_unstable();
            assert_eq!(
                sorted,
                (0..=5).collect::<Vec<_>>(),
                "{threads} threads, {samples} samples: reports {done:?}"
            );
            assert_eq!(done[0], 0, "the first report comes before the tiles");
            assert!(
                reports
                    .iter()
                    .all(|p| p.total == 5 && p.unit == "tile rows"),
                "{reports:?}"
            );
            assert!(
                reports.windows(2).all(|w| w[0].elapsed <= w[1].elapsed) || threads > 1,
                "one thread reports in order: {reports:?}"
            );
            let last = reports.iter().max_by_key(|p| p.done).expect("a report");
            assert_eq!(
                (last.fraction(), last.remaining()),
                (1.0, Some(std::time::Duration::ZERO))
            );
            assert!(
                frame.image.pixels == plain.image.pixels && frame.coverage == plain.coverage,
                "{threads} threads, {samples} samples: a progress callback changed the frame"
            );
        }
    }
}

#[test]
fn cancelling_stops_the_frame_and_the_renderer_renders_the_next_one_whole() {
    let s = scene(1);
    let plain = Renderer::new(2)
        .expect("pool")
        .render_frame(&s)
        .expect("render");
    for (cancel_at, threads) in [(0, 1), (0, 2), (2, 1)] {
        let log = Log::default();
        let mut r = Renderer::new(threads).expect("pool");
        r.set_progress(Some(logging(&log, Some(cancel_at))));
        match r.render_frame(&s) {
            Err(Error::Cancelled { done, total, unit }) => {
                assert_eq!((total, unit), (5, "tile rows"));
                // One thread finishes no row after the one that cancelled; with more,
                // rows already started may finish.
                if threads == 1 {
                    assert_eq!(done, cancel_at, "rows done at the cancel");
                } else {
                    assert!(done >= cancel_at && done < 5, "{done} rows done");
                }
                let text = Error::Cancelled { done, total, unit }.to_string();
                assert!(
                    text.contains("cancelled") && text.contains("tile rows"),
                    "{text}"
                );
            }
            other => panic!(
                "cancel at {cancel_at}, {threads} threads: expected Cancelled, got {:?}",
                other.map(|_| ())
            ),
        }
        if threads == 1 {
            let reports = log.lock().expect("log").len();
            assert_eq!(reports, cancel_at + 1, "reports after the cancel");
        }
        r.set_progress(None);
        let again = r.render_frame(&s).expect("render after a cancel");
        assert!(
            again.image.pixels == plain.image.pixels && again.coverage == plain.coverage,
            "the frame after a cancel differs from a fresh renderer's"
        );
    }
}

#[test]
fn reference_renderer_reports_triangles_and_cancels() {
    let mut s = scene(1);
    s.output.width = 64;
    s.output.height = 48;
    let total = s.triangle_count();
    let log = Log::default();
    let f = logging(&log, None);
    let frame = machband::reference::render_with_progress(&s, &*f).expect("render");
    let plain = machband::reference::render(&s).expect("render");
    assert!(
        frame.image.pixels == plain.image.pixels,
        "a callback changed the image"
    );
    let done: Vec<usize> = log.lock().expect("log").iter().map(|p| p.done).collect();
    let expected: Vec<usize> = std::iter::once(0)
        .chain((256..total).step_by(256))
        .chain(std::iter::once(total))
        .collect();
    assert_eq!(done, expected, "{total} triangles");

    let log = Log::default();
    let f = logging(&log, Some(512));
    match machband::reference::render_with_progress(&s, &*f) {
        Err(Error::Cancelled {
            done,
            total: t,
            unit,
        }) => {
            assert_eq!((done, t, unit), (512, total, "triangles"));
        }
        other => panic!("expected Cancelled, got {:?}", other.map(|_| ())),
    }
}
