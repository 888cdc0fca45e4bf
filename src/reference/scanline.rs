//! Exact scan conversion of one snapped triangle: takes three window positions in 1/256
//! pixel units (integers), gives for a sample row the half-open range of sample columns it
//! covers, with the top-left rule, in exact integer arithmetic.
//!
//! The window has row 0 at the top. A sample at (xc, yc) (in 1/256 pixel units; pixel
//! (x, y) with sample offset (cx, cy) sits at 256 x + cx, 256 y + cy) is covered when it lies
//! in each edge's y range `top_y <= yc < bottom_y` (horizontal edges have none) and, on that
//! row, `left_x <= xc < right_x`: left edges inclusive, right edges exclusive, bottom edges
//! exclusive, top edges (horizontal, triangle below) inclusive through the y ranges of the
//! other two edges. This is exactly the top-left rule of Direct3D and Vulkan on edge
//! functions (tests/reference.rs checks it against a brute-force edge-function oracle).
//!
//! For an edge from its top end (x0, y0) to its bottom end (x1, y1), dy = y1 - y0 > 0, the
//! sample column i (xc = 256 i + cx) lies on or right of the edge at row yc iff
//! `256 i dy >= (x1 - x0)(yc - y0) + (x0 - cx) dy =: N`, that is `i >= ceil(N / (256 dy))`;
//! and strictly left of it iff `i < ceil(N / (256 dy))`. So a left edge gives the first
//! covered column and a right edge the first uncovered one, with the same expression:
//! one exact ceiling division per edge per sample row (i128; the coordinates are below
//! 2^48 after the guard band, so the products are below 2^97).

/// A snapped window position, in 1/256 pixel units, row 0 at the top.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Snapped {
    /// x in 1/256 pixel.
    pub x: i64,
    /// y in 1/256 pixel (down).
    pub y: i64,
}

/// Window position of NDC (x, y) for a `width` x `height` window: x = (x + 1)/2 * width,
/// y = (1 - y)/2 * height, in f64.
pub fn ndc_to_window(x_ndc: f64, y_ndc: f64, width: u32, height: u32) -> (f64, f64) {
    (
        (x_ndc + 1.0) / 2.0 * f64::from(width),
        (1.0 - y_ndc) / 2.0 * f64::from(height),
    )
}

/// Snaps a window coordinate to 1/256 pixel: round(c * 256), ties to even.
pub fn snap(c: f64) -> i64 {
    (c * 256.0).round_ties_even() as i64
}

/// Twice the signed area in the window with row 0 at the top (y down):
/// (x1 - x0)(y2 - y0) - (x2 - x0)(y1 - y0). A triangle that winds counter-clockwise as
/// seen on the screen (y up) has a negative value here.
pub fn area2_y_down(v: &[Snapped; 3]) -> i128 {
    let (x0, y0) = (i128::from(v[0].x), i128::from(v[0].y));
    let (x1, y1) = (i128::from(v[1].x), i128::from(v[1].y));
    let (x2, y2) = (i128::from(v[2].x), i128::from(v[2].y));
    (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
}

/// ceil(n / d) for d > 0.
fn ceil_div(n: i128, d: i128) -> i128 {
    -((-n).div_euclid(d))
}

/// A non-horizontal edge, top end first.
#[derive(Clone, Copy, Debug)]
struct Edge {
    x0: i128,
    y0: i128,
    dx: i128,
    /// > 0
    dy: i128,
    /// The triangle lies to its right (a left edge: inclusive).
    left: bool,
}

impl Edge {
    fn active(&self, yc: i128) -> bool {
        self.y0 <= yc && yc < self.y0 + self.dy
    }

    /// The first sample column on or right of the edge at row `yc` for column offset `cx`.
    fn column(&self, yc: i128, cx: i128) -> i128 {
        let n = self.dx * (yc - self.y0) + (self.x0 - cx) * self.dy;
        ceil_div(n, 256 * self.dy)
    }
}

/// A triangle set up for scan conversion.
#[derive(Clone, Debug)]
pub struct ScanTriangle {
    edges: Vec<Edge>,
    /// Smallest vertex y (1/256 px).
    pub y_min: i64,
    /// Largest vertex y (1/256 px); rows with yc >= y_max are outside.
    pub y_max: i64,
}

impl ScanTriangle {
    /// Sets up a triangle of non-zero area (`area2_y_down(v) != 0`).
    pub fn new(v: &[Snapped; 3]) -> ScanTriangle {
        // With positive y-down area the interior lies to the right of edges that go up
        // (dy < 0): those are the left edges. A negative area mirrors that.
        let positive = area2_y_down(v) > 0;
        let mut edges = Vec::with_capacity(3);
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            if a.y == b.y {
                continue;
            }
            let going_up = b.y < a.y;
            let (top, bottom) = if going_up { (b, a) } else { (a, b) };
            edges.push(Edge {
                x0: i128::from(top.x),
                y0: i128::from(top.y),
                dx: i128::from(bottom.x) - i128::from(top.x),
                dy: i128::from(bottom.y) - i128::from(top.y),
                left: going_up == positive,
            });
        }
        ScanTriangle {
            edges,
            y_min: v.iter().map(|p| p.y).min().unwrap_or(0),
            y_max: v.iter().map(|p| p.y).max().unwrap_or(0),
        }
    }

    /// The covered sample columns `[start, end)` on sample row `yc` for samples at column
    /// offset `cx` (both in 1/256 px), unclamped; `None` when the row misses the triangle.
    pub fn span(&self, yc: i64, cx: i64) -> Option<(i128, i128)> {
        let (yc, cx) = (i128::from(yc), i128::from(cx));
        let mut start = None;
        let mut end = None;
        for e in self.edges.iter().filter(|e| e.active(yc)) {
            let column = e.column(yc, cx);
            if e.left {
                start = Some(column);
            } else {
                end = Some(column);
            }
        }
        match (start, end) {
            (Some(s), Some(e)) if s < e => Some((s, e)),
            _ => None,
        }
    }
}

/// The gradient of a value given at the three snapped vertices, per 1/256 pixel in x and y
/// (the plane through the three points).
pub fn gradient(v: &[Snapped; 3], f: [f64; 3]) -> (f64, f64) {
    let x1 = (v[1].x - v[0].x) as f64;
    let y1 = (v[1].y - v[0].y) as f64;
    let x2 = (v[2].x - v[0].x) as f64;
    let y2 = (v[2].y - v[0].y) as f64;
    let area = area2_y_down(v) as f64;
    let (f1, f2) = (f[1] - f[0], f[2] - f[0]);
    ((f1 * y2 - f2 * y1) / area, (f2 * x1 - f1 * x2) / area)
}
