//! Raster: one tile's visibility. Each binned triangle (in submission order) is tested
//! against the tile's samples with its exact edge functions, 8 pixels per `i32x8`
//! instruction, stepping incrementally along rows; the depth key plane decides visibility
//! (strictly nearer wins, so the first submitted stays on ties). The result is a depth
//! and triangle-id buffer per sample: shading happens afterwards, on visible samples only.
//!
//! Per tile and edge, the edge is classified on the triangle's box within the tile: an
//! edge with every sample inside is replaced by the constant "inside" edge, a triangle with
//! an edge that excludes the whole box is skipped. A crossing edge's values within a
//! 64-pixel tile are then bounded by 64 (|ga| + |gb|) < 2^31, which is what makes i32
//! lanes exact (see [`super::data::SMALL_EXTENT`]).

use super::data::{BLOCKS, BigEdges, PLANE, TILE, TileRect, TriSetup, Visibility, uses_coarse};
use super::simd::{at_level, bit_lanes, cast, f32x8, f64x4, i32x8, i64x4, imask};

/// Where rasterized fragments go: 8 consecutive samples of a tile row at buffer index
/// `i` (multiple of 8), the lanes inside the triangle, their depth keys and the id.
pub trait Fragments {
    fn fragments(&mut self, i: usize, inside: f32x8, z: f32x8, id: i32x8);
    /// A triangle will draw into tile rows y0..=y1.
    #[inline(always)]
    fn touch_rows(&mut self, _y0: usize, _y1: usize) {}
    /// Whether the sink keeps a coarse depth bound (a depth test sink; not a counter).
    #[inline(always)]
    fn coarse(&self) -> bool {
        false
    }
    /// The coarse bound of 8x8 block `block` of sample plane `s` (see [`Visibility`]).
    #[inline(always)]
    fn block_floor(&self, _s: usize, _block: usize) -> f32 {
        f32::NEG_INFINITY
    }
    /// The blocks of sample plane `s` whose floor is above -inf.
    #[inline(always)]
    fn floored(&self, _s: usize) -> u64 {
        0
    }
    /// Triangles (encoded ids) below this one raise floors: a later one of the tile tests
    /// them.
    #[inline(always)]
    fn raise_before(&self) -> u32 {
        0
    }
    /// Every sample of the blocks of block row `by` whose columns are set in `cols` now
    /// holds a key of at least `z` (finite).
    #[inline(always)]
    fn raise_floors(&mut self, _s: usize, _by: usize, _cols: u8, _z: f32) {}
}

impl Fragments for Visibility {
    #[inline(always)]
    fn touch_rows(&mut self, y0: usize, y1: usize) {
        self.rows.0 = self.rows.0.min(y0 as u32);
        self.rows.1 = self.rows.1.max(y1 as u32 + 1);
    }

    #[inline(always)]
    fn coarse(&self) -> bool {
        self.coarse
    }

    #[inline(always)]
    fn block_floor(&self, s: usize, block: usize) -> f32 {
        self.floor[s * BLOCKS * BLOCKS + block]
    }

    #[inline(always)]
    fn floored(&self, s: usize) -> u64 {
        self.floored[s]
    }

    #[inline(always)]
    fn raise_before(&self) -> u32 {
        self.raise_before
    }

    #[inline(always)]
    fn raise_floors(&mut self, s: usize, by: usize, cols: u8, z: f32) {
        let at = s * BLOCKS * BLOCKS + by * BLOCKS;
        let slot: &mut [f32; 8] = (&mut self.floor[at..at + 8]).try_into().expect("8 blocks");
        let lanes: f32x8 = cast(bit_lanes(u32::from(cols)));
        *slot = f32x8::from_array(*slot)
            .max(lanes.select(f32x8::splat(z), f32x8::splat(f32::NEG_INFINITY)))
            .to_array();
        self.floored[s] |= u64::from(cols) << (8 * by);
    }

    /// The depth test: a lane wins where it is inside and strictly nearer.
    #[inline(always)]
    fn fragments(&mut self, i: usize, inside: f32x8, z: f32x8, id: i32x8) {
        let dslot: &mut [f32; 8] = (&mut self.depth[i..i + 8]).try_into().expect("8 lanes");
        let old = f32x8::from_array(*dslot);
        let win = inside & z.simd_gt(old);
        if win.any() {
            *dslot = win.select(z, old).to_array();
            let islot: &mut [u32; 8] = (&mut self.ids[i..i + 8]).try_into().expect("8 lanes");
            let oid: i32x8 = cast(*islot);
            *islot = cast(cast::<f32x8, i32x8>(win).select(id, oid));
        }
    }
}

/// A debug sink: how many triangles cover each sample (after culling, before any depth
/// test), same layout as [`Visibility`]. A watertight mesh covers each sample once.
#[derive(Clone, Debug, Default)]
pub struct CoverageCount {
    pub counts: Vec<u32>,
}

impl Fragments for CoverageCount {
    #[inline]
    fn fragments(&mut self, i: usize, inside: f32x8, _z: f32x8, _id: i32x8) {
        let bits = inside.to_bitmask();
        for (l, c) in self.counts[i..i + 8].iter_mut().enumerate() {
            *c += (bits >> l) & 1;
        }
    }
}

fn ceil_div_256(v: i64) -> i64 {
    v.div_euclid(256) + i64::from(v.rem_euclid(256) != 0)
}

fn ceil_div_256_wide(v: i128) -> i128 {
    v.div_euclid(256) + i128::from(v.rem_euclid(256) != 0)
}

const IOTA: [i32; 8] = [0, 1, 2, 3, 4, 5, 6, 7];

/// The depth keys `draw` computes for one triangle, sample plane and tile (the one place
/// their evaluation is written): the triangle's f64 key plane (`TriSetup::depth`, value at
/// the corner of pixel (x0, y0)) evaluated in f64 and rounded to f32 once per sample, so
/// that coplanar triangles (whose f64 planes agree to rounding) get equal keys. In this
/// operation order: `zs = corner + zdx fx0 + zdy fy0` at lane 0 of the first group of the
/// first row; per row `dy`, `zrow = zs + zdy dy`; per group `dgx` pixels right and lane
/// `l`, `f32((zrow + zdx dgx) + zdx l)`. [`DepthEval::bounds`] bounds these values, so a
/// change here must change it too.
#[derive(Clone, Copy, Debug)]
pub struct DepthEval {
    zdx: f64,
    zdy: f64,
    zs: f64,
    /// zdx * lane, lanes 0..3 and 4..7.
    zlane: [f64x4; 2],
}

impl DepthEval {
    /// For the first group starting at pixel column `x_start`, the first row `ry0`, the
    /// sample offset (ox, oy) in 1/256 pixel.
    #[inline(always)]
    pub fn new(t: &TriSetup, x_start: i32, ry0: i32, ox: i32, oy: i32) -> DepthEval {
        let [zdx, zdy, _] = t.depth;
        let dx = f64x4::splat(zdx);
        DepthEval {
            zdx,
            zdy,
            zs: Self::start(t, x_start, ry0, ox, oy),
            zlane: [
                f64x4::from_array([0.0, 1.0, 2.0, 3.0]) * dx,
                f64x4::from_array([4.0, 5.0, 6.0, 7.0]) * dx,
            ],
        }
    }

    /// `zs`: the key (before rounding) at lane 0 of the first group and row, for sample
    /// offset (ox, oy). The planes of a triangle's samples differ only in it.
    #[inline(always)]
    fn start(t: &TriSetup, x_start: i32, ry0: i32, ox: i32, oy: i32) -> f64 {
        let [zdx, zdy, corner] = t.depth;
        let fx = f64::from(x_start - t.x0) + f64::from(128 + ox) / 256.0;
        let fy = f64::from(ry0 - t.y0) + f64::from(128 + oy) / 256.0;
        corner + zdx * fx + zdy * fy
    }

    /// The key (before rounding) at lane 0 of row `ry0 + dy`.
    #[inline(always)]
    fn row(&self, dy: i32) -> f64 {
        self.row_from(self.zs, dy)
    }

    /// As [`DepthEval::row`] for the sample whose [`DepthEval::start`] is `zs`.
    #[inline(always)]
    fn row_from(&self, zs: f64, dy: i32) -> f64 {
        zs + self.zdy * f64::from(dy)
    }

    /// The keys of the group `dgx` pixels right of the first, on the row of `zrow`.
    #[inline(always)]
    fn lanes(&self, zrow: f64, dgx: i32) -> f32x8 {
        self.lanes_at(zrow, self.column(dgx))
    }

    /// `zdx dgx`: the part of a key [`DepthEval::lanes`] adds for the group `dgx` pixels
    /// right of the first (the same on every row).
    #[inline(always)]
    fn column(&self, dgx: i32) -> f64 {
        self.zdx * f64::from(dgx)
    }

    /// [`DepthEval::lanes`] with the group's [`DepthEval::column`] made beforehand.
    #[inline(always)]
    fn lanes_at(&self, zrow: f64, column: f64) -> f32x8 {
        let z = f64x4::splat(zrow + column);
        let (a, b) = (
            (z + self.zlane[0]).to_array(),
            (z + self.zlane[1]).to_array(),
        );
        f32x8::from_array([
            a[0] as f32,
            a[1] as f32,
            a[2] as f32,
            a[3] as f32,
            b[0] as f32,
            b[1] as f32,
            b[2] as f32,
            b[3] as f32,
        ])
    }

    /// Bounds (lo, hi) on every key [`DepthEval::lanes`] gives (the f32 keys themselves,
    /// after rounding) for rows `dy` in [dy0, dy1] and groups `dgx` in [g0, g1] (all 8
    /// lanes): the plane's extremes over that box, widened by [`DepthEval::error`].
    /// Non-finite planes give NaN or infinite bounds, which never skip anything.
    #[inline]
    pub fn bounds(&self, dy0: i32, dy1: i32, g0: i32, g1: i32) -> (f64, f64) {
        let err = self.error(dy1.max(-dy0), g1.max(-g0));
        let (ylo, yhi) = self.row_part(dy0, dy1);
        let (xlo0, xhi0) = self.column_part(g0);
        let (xlo1, xhi1) = self.column_part(g1);
        (ylo + xlo0.min(xlo1) - err, yhi + xhi0.max(xhi1) + err)
    }

    /// A bound on how far any f32 key of rows `dy` in [-dy_max, dy_max] and groups in
    /// [-g_max, g_max] can be from the sums of [`DepthEval::row_part`] and
    /// [`DepthEval::column_part`]: 2^-22 of the largest magnitude an intermediate can take
    /// (the final rounding to f32 errs by 2^-24 of the key; the f64 evaluation and the
    /// bounds round a dozen times by 2^-53 of it). Comparisons of these bounds with each
    /// other and with stored keys are therefore decided as the f32 depth test decides them.
    #[inline]
    fn error(&self, dy_max: i32, g_max: i32) -> f64 {
        let mag = self.zs.abs()
            + self.zdy.abs() * f64::from(dy_max)
            + self.zdx.abs() * (f64::from(g_max) + 15.0);
        mag * (1.0 / 4_194_304.0)
    }

    /// zs + zdy dy over dy in [dy0, dy1]: (least, greatest).
    #[inline]
    fn row_part(&self, dy0: i32, dy1: i32) -> (f64, f64) {
        let (a, b) = (self.zdy * f64::from(dy0), self.zdy * f64::from(dy1));
        (self.zs + a.min(b), self.zs + a.max(b))
    }

    /// zdx (dgx + l) over the 8 lanes l of group `dgx`: (least, greatest).
    #[inline]
    fn column_part(&self, dgx: i32) -> (f64, f64) {
        let a = self.zdx * f64::from(dgx);
        let b = a + 7.0 * self.zdx;
        (a.min(b), a.max(b))
    }
}

/// The range of the exact edge value `px a + py b - K` over the pixel box (K from the
/// edge's `base` and the sample offset): (value at (rx0, ry0), least, greatest).
#[inline(always)]
fn edge_range(a: i64, b: i64, base: i64, (ox, oy): (i32, i32), r: [i32; 4]) -> (i64, i64, i64) {
    let [rx0, rx1, ry0, ry1] = r;
    let kk = ceil_div_256(base - i64::from(ox) * a - i64::from(oy) * b);
    let e = i64::from(rx0) * a + i64::from(ry0) * b - kk;
    let dx = i64::from(rx1 - rx0) * a;
    let dy = i64::from(ry1 - ry0) * b;
    (e, e + dx.min(0) + dy.min(0), e + dx.max(0) + dy.max(0))
}

fn edge_range_wide(
    a: i128,
    b: i128,
    base: i128,
    (ox, oy): (i32, i32),
    r: [i32; 4],
) -> (i128, i128, i128) {
    let [rx0, rx1, ry0, ry1] = r;
    let kk = ceil_div_256_wide(base - i128::from(ox) * a - i128::from(oy) * b);
    let v = i128::from(rx0) * a + i128::from(ry0) * b - kk;
    let dx = i128::from(rx1 - rx0) * a;
    let dy = i128::from(ry1 - ry0) * b;
    (v, v + dx.min(0) + dy.min(0), v + dx.max(0) + dy.max(0))
}

/// Whether triangle `t` covers every sample of the tile (its box holds the tile and each
/// edge has every sample of it inside), by the same exact edge arithmetic as `draw`.
pub fn covers_tile(
    tile: &TileRect,
    t: &TriSetup,
    big: &[BigEdges],
    offsets: &[(i32, i32)],
) -> bool {
    let r = [tile.x, tile.x + tile.w - 1, tile.y, tile.y + tile.h - 1];
    if t.x0 > r[0] || t.x1 < r[1] || t.y0 > r[2] || t.y1 < r[3] {
        return false;
    }
    offsets.iter().all(|&o| {
        (0..3).all(|k| {
            if t.big == u32::MAX {
                edge_range(i64::from(t.ga[k]), i64::from(t.gb[k]), t.base[k], o, r).1 >= 0
            } else {
                let e = &big[t.big as usize];
                edge_range_wide(i128::from(e.ga[k]), i128::from(e.gb[k]), e.base[k], o, r).1 >= 0
            }
        })
    })
}

/// Bounds (lo, hi) on every depth key `draw` computes for `t` in the tile, over all
/// sample planes.
pub fn depth_bounds(tile: &TileRect, t: &TriSetup, offsets: &[(i32, i32)]) -> (f64, f64) {
    let rx0 = t.x0.max(tile.x);
    let rx1 = t.x1.min(tile.x + tile.w - 1);
    let ry0 = t.y0.max(tile.y);
    let ry1 = t.y1.min(tile.y + tile.h - 1);
    if rx0 > rx1 || ry0 > ry1 {
        return (f64::INFINITY, f64::NEG_INFINITY);
    }
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
    let mut out = (f64::INFINITY, f64::NEG_INFINITY);
    for &(ox, oy) in offsets {
        let ev = DepthEval::new(t, tile.x + gx0, ry0, ox, oy);
        let (lo, hi) = ev.bounds(0, ry1 - ry0, 0, (lx1 & !7) - gx0);
        // NaN stays NaN (min/max would drop it): such a bound must decide nothing.
        if lo.is_nan() || hi.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        out = (out.0.min(lo), out.1.max(hi));
    }
    out
}

/// Draws triangle `t` (encoded id `id`) into the tile's visibility buffer. `offsets` are
/// the sample offsets from the pixel centre in 1/256 pixel.
///
/// With a sink that keeps the coarse depth bound, a large triangle first looks, per band
/// of 8 rows, at each 8x8 block: where the block has a floor and none of the triangle's
/// keys there is above it, the block's groups are skipped (no sample there could pass the
/// strict depth test); where the triangle covers the whole block, it raises the block's
/// floor to its least key there.
///
/// Inlined into the tile loop: its one-sample path alone was, before the all-planes
/// paths grew it.
#[inline(always)]
pub fn draw(
    tile: &TileRect,
    t: &TriSetup,
    big: &[BigEdges],
    id: u32,
    offsets: &[(i32, i32)],
    vis: &mut impl Fragments,
) {
    let rx0 = t.x0.max(tile.x);
    let rx1 = t.x1.min(tile.x + tile.w - 1);
    let ry0 = t.y0.max(tile.y);
    let ry1 = t.y1.min(tile.y + tile.h - 1);
    if rx0 > rx1 || ry0 > ry1 {
        return;
    }
    vis.touch_rows((ry0 - tile.y) as usize, (ry1 - tile.y) as usize);
    if t.big != u32::MAX {
        draw_big(
            tile,
            t,
            &big[t.big as usize],
            id,
            offsets,
            (rx0, rx1, ry0, ry1),
            vis,
        );
        return;
    }
    let hiz = vis.coarse() && uses_coarse(rx1 - rx0 + 1, ry1 - ry0 + 1);
    // Raise floors only for a later triangle of the tile that tests them.
    let raise = id < vis.raise_before();
    let r = (rx0, rx1, ry0, ry1);
    let done = match (offsets.len(), hiz) {
        (4, false) => draw_samples::<4, false>(tile, t, id, offsets, r, raise, vis),
        (8, false) => draw_samples::<8, false>(tile, t, id, offsets, r, raise, vis),
        (16, false) => draw_samples::<16, false>(tile, t, id, offsets, r, raise, vis),
        (4, true) => draw_samples::<4, true>(tile, t, id, offsets, r, raise, vis),
        (8, true) => draw_samples::<8, true>(tile, t, id, offsets, r, raise, vis),
        (16, true) => draw_samples::<16, true>(tile, t, id, offsets, r, raise, vis),
        _ => false,
    };
    if done {
        return;
    }
    let idv = i32x8::splat(id as i32);
    for (s, &o) in offsets.iter().enumerate() {
        draw_plane(tile, t, s, o, r, (hiz, raise), idv, vis);
    }
}

/// The per-plane path of [`draw`]: small triangle `t`'s box `r` in sample plane `s`
/// (sample offset `(ox, oy)`), its groups' ids `idv`; with `hiz` the coarse test first
/// (raising floors with `raise`), and the groups of the blocks it finds hidden skipped.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn draw_plane(
    tile: &TileRect,
    t: &TriSetup,
    s: usize,
    (ox, oy): (i32, i32),
    r: (i32, i32, i32, i32),
    (hiz, raise): (bool, bool),
    idv: i32x8,
    vis: &mut impl Fragments,
) {
    let (rx0, rx1, ry0, ry1) = r;
    // Groups of 8 pixels aligned to 8 within the tile row (tile rows are TILE wide in
    // memory, so a group never straddles a row); lanes outside [rx0, rx1] are masked.
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
    let x_start = tile.x + gx0;
    let mut edges = PlaneEdges::INSIDE;
    if !edges.classify(t, (ox, oy), r, x_start, hiz) {
        return;
    }
    let zev = DepthEval::new(t, x_start, ry0, ox, oy);
    let rows = Rows {
        plane: s * PLANE,
        tile_y: tile.y,
        ry0,
        gx0,
        lx1,
        lo: i32x8::splat(lx0 - 1),
        hi: i32x8::splat(lx1 + 1),
        sx: edges.step_x.map(i32x8::splat),
        sy: edges.step_y.map(i32x8::splat),
        idv,
        zev: &zev,
    };
    let mut row = edges.ev;
    let hidden = if hiz && (raise || vis.floored(s) != 0) {
        let crossing = &edges.crossing[..edges.ncross];
        coarse_test(vis, s, &zev, crossing, tile, r, raise)
    } else {
        [0; BLOCKS]
    };
    if hidden == [0; BLOCKS] {
        rows.draw::<false>(vis, &mut row, ry0, ry1, 0);
    } else {
        rows.draw_bands(vis, &mut row, &hidden, ry1);
    }
}

/// A small triangle's edges in one sample plane, over its box in a tile, as the per-plane
/// path steps them.
struct PlaneEdges {
    /// Per edge, its values at the first group of the box's first row, per lane; the
    /// constant 0 (always inside) for an edge with every sample of the box inside.
    ev: [i32x8; 3],
    /// Per edge, its step from a group to the next one right (8 a) and from a row to the
    /// next one down (b); 0 for an edge that is always inside.
    step_x: [i32; 3],
    step_y: [i32; 3],
    /// The first `ncross` crossing edges, (value at (rx0, ry0), a, b), for the coarse
    /// test's block cover (listed only with `hiz`).
    crossing: [(i64, i64, i64); 3],
    ncross: usize,
}

impl PlaneEdges {
    /// Every edge the constant "inside" edge, no crossing edge listed.
    const INSIDE: PlaneEdges = PlaneEdges {
        ev: [i32x8::ZERO; 3],
        step_x: [0; 3],
        step_y: [0; 3],
        crossing: [(0, 0, 0); 3],
        ncross: 0,
    };

    /// Sets the crossing edges of triangle `t` for sample offset `(ox, oy)` over the box
    /// `r` whose first group starts at pixel column `x_start` (the others stay "inside");
    /// false where an edge excludes the whole box (the plane has nothing to draw).
    ///
    /// (Filled in place: built and returned by value, the edges were copied once more per
    /// triangle and tile, 60 instructions each; callgrind, stress.)
    #[inline(always)]
    fn classify(
        &mut self,
        t: &TriSetup,
        (ox, oy): (i32, i32),
        (rx0, rx1, ry0, ry1): (i32, i32, i32, i32),
        x_start: i32,
        hiz: bool,
    ) -> bool {
        let iota = i32x8::from_array(IOTA);
        for k in 0..3 {
            // As edge_range, written out: the hot path of every triangle.
            let (a, b) = (i64::from(t.ga[k]), i64::from(t.gb[k]));
            let kk = ceil_div_256(t.base[k] - i64::from(ox) * a - i64::from(oy) * b);
            let e = i64::from(rx0) * a + i64::from(ry0) * b - kk;
            let dx = i64::from(rx1 - rx0) * a;
            let dy = i64::from(ry1 - ry0) * b;
            if e + dx.max(0) + dy.max(0) < 0 {
                return false;
            }
            if e + dx.min(0) + dy.min(0) < 0 {
                // Crossing: every value within the tile fits i32 (see the module doc).
                let e_start = e - i64::from(rx0 - x_start) * a;
                self.ev[k] = i32x8::splat(e_start as i32) + iota * i32x8::splat(t.ga[k]);
                self.step_x[k] = 8 * t.ga[k];
                self.step_y[k] = t.gb[k];
                if hiz {
                    self.crossing[self.ncross] = (e, a, b);
                    self.ncross += 1;
                }
            }
        }
        true
    }
}

/// `draw` for `N` sample planes (several) in one pass over the rows: a
/// sample offset moves only an edge's constant term, so sample s's edge values are sample
/// 0's plus a constant per edge, and the edges, the row and group loops and the lane masks
/// are set up once for all planes. Per group, lanes inside no sample (by each edge's
/// largest constant) are skipped, and where the lanes inside every sample (by the least)
/// are those, every plane gets that mask without its own test. Each plane's masks and keys
/// are the ones the per-plane loop computes: an edge that loop replaces by "inside" is
/// inside over the box here too, and a plane it skips has an edge negative over the box.
/// With `HIZ` (a triangle that uses the coarse test), each plane the per-plane loop would
/// draw gets its coarse test as there (raising floors with `raise`), and skips the groups
/// of its hidden blocks (which could win no sample anyway). Returns false, drawing nothing
/// and testing nothing, where an edge value in the tile could leave i32.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn draw_samples<const N: usize, const HIZ: bool>(
    tile: &TileRect,
    t: &TriSetup,
    id: u32,
    offsets: &[(i32, i32)],
    r: (i32, i32, i32, i32),
    raise: bool,
    vis: &mut impl Fragments,
) -> bool {
    let (rx0, rx1, ry0, ry1) = r;
    let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
    let gx0 = lx0 & !7;
    let x_start = tile.x + gx0;
    let Ok(offsets) = <&[(i32, i32); N]>::try_from(offsets) else {
        return false;
    };
    let mut edges = SampleEdges::<N>::NONE;
    if !edges.classify(t, offsets, r, x_start) {
        return false;
    }
    if !edges.live.contains(&true) {
        return true;
    }
    // Per plane, the blocks (bit by * 8 + column) whose groups it skips.
    let hidden = if HIZ {
        edges.hidden_blocks(t, offsets, tile, r, x_start, raise, vis)
    } else {
        [0u64; N]
    };
    let iota = i32x8::from_array(IOTA);
    let mut steps = SampleLanes::<N>::INSIDE;
    steps.set(&edges, t);
    let SampleLanes {
        ev,
        sx,
        sy,
        d,
        dmin,
        dmax,
    } = steps;
    let ev0 = DepthEval::new(t, x_start, ry0, 0, 0);
    let zs = offsets.map(|(ox, oy)| DepthEval::start(t, x_start, ry0, ox, oy));
    let lo = i32x8::splat(lx0 - 1);
    let hi = i32x8::splat(lx1 + 1);
    let idv = i32x8::splat(id as i32);
    let inside = |e: [i32x8; 3], c: &[i32x8; 3]| (e[0] + c[0]) | (e[1] + c[1]) | (e[2] + c[2]);
    // Per group of the box's columns, as in the one-sample rows: its lanes inside the box
    // and its part of the depth keys, made once for the rows. (Written out in both: made by
    // one shared function, or macro, the same code gave stress's one-sample frames 3.5%
    // more instructions, by how LLVM then laid out the tile loop; callgrind.)
    let groups = ((lx1 - gx0) >> 3) as usize + 1;
    let mut columns = [(i32x8::ZERO, 0.0); BLOCKS];
    for (g, c) in columns[..groups].iter_mut().enumerate() {
        let dgx = 8 * g as i32;
        let lane_x = i32x8::splat(gx0 + dgx) + iota;
        *c = (lane_x.simd_gt(lo) & hi.simd_gt(lane_x), ev0.column(dgx));
    }
    let mut row = ev;
    for y in ry0..=ry1 {
        let zrow = zs.map(|z| ev0.row_from(z, y - ry0));
        let base = ((y - tile.y) as usize) * TILE;
        let mut e = row;
        for (g, &(lanes, column)) in columns[..groups].iter().enumerate() {
            let gx = gx0 + 8 * g as i32;
            let some = inside(e, &dmax).simd_ge(i32x8::ZERO) & lanes;
            if some.any() {
                let every = inside(e, &dmin).simd_ge(i32x8::ZERO) & lanes;
                let same = every.to_bitmask() == some.to_bitmask();
                let block = (((y - tile.y) >> 3) * 8 + (gx >> 3)) as u32;
                for s in 0..N {
                    if HIZ && hidden[s] >> block & 1 != 0 {
                        continue;
                    }
                    let m = if same {
                        some
                    } else {
                        inside(e, &d[s]).simd_ge(i32x8::ZERO) & lanes
                    };
                    if m.any() {
                        let z = ev0.lanes_at(zrow[s], column);
                        let at = s * PLANE + base + gx as usize;
                        vis.fragments(at, imask(m), z, idv);
                    }
                }
            }
            e = [e[0] + sx[0], e[1] + sx[1], e[2] + sx[2]];
        }
        row = [row[0] + sy[0], row[1] + sy[1], row[2] + sy[2]];
    }
    true
}

/// A small triangle's edges over its box in a tile, in each of `N` sample planes, as
/// [`draw_samples`] classifies them: from each sample's value at the box's first group
/// (column `x_start`, row ry0).
struct SampleEdges<const N: usize> {
    /// Per edge and sample, the value at (x_start, ry0).
    start: [[i64; N]; 3],
    /// Per edge, the least and greatest of those values over the samples.
    range: [(i64, i64); 3],
    /// Per edge, the value at (rx0, ry0) and the box's least value, each less the value at
    /// (x_start, ry0) of the sample.
    shift: [i64; 3],
    least: [i64; 3],
    /// Per edge, whether some sample's edge crosses the box.
    crossing: [bool; 3],
    /// Per sample, whether it has every edge reaching into the box.
    live: [bool; N],
}

impl<const N: usize> SampleEdges<N> {
    /// Nothing classified yet: every sample live, no edge crossing.
    const NONE: SampleEdges<N> = SampleEdges {
        start: [[0; N]; 3],
        range: [(0, 0); 3],
        shift: [0; 3],
        least: [0; 3],
        crossing: [false; 3],
        live: [true; N],
    };

    /// Classifies triangle `t`'s edges at sample offsets `offsets` over the box `r`, whose
    /// first group starts at pixel column `x_start`; false where an edge value in the tile
    /// could leave i32 (the planes are then drawn one by one).
    ///
    /// (Filled in place, as [`PlaneEdges::classify`].)
    #[inline(always)]
    fn classify(
        &mut self,
        t: &TriSetup,
        offsets: &[(i32, i32); N],
        (rx0, rx1, ry0, ry1): (i32, i32, i32, i32),
        x_start: i32,
    ) -> bool {
        for k in 0..3 {
            let (a, b) = (i64::from(t.ga[k]), i64::from(t.gb[k]));
            // As edge_range per sample, from the value at (x_start, ry0): the box's least
            // and greatest values are that plus `least`, `most`.
            let at_start = i64::from(x_start) * a + i64::from(ry0) * b;
            self.shift[k] = i64::from(rx0 - x_start) * a;
            let (dx, dy) = (i64::from(rx1 - rx0) * a, i64::from(ry1 - ry0) * b);
            let most = self.shift[k] + dx.max(0) + dy.max(0);
            self.least[k] = self.shift[k] + dx.min(0) + dy.min(0);
            let (mut lo, mut hi) = (i64::MAX, i64::MIN);
            for (s, &(ox, oy)) in offsets.iter().enumerate() {
                let v = at_start - ceil_div_256(t.base[k] - i64::from(ox) * a - i64::from(oy) * b);
                self.live[s] &= v + most >= 0;
                (lo, hi) = (lo.min(v), hi.max(v));
                self.start[k][s] = v;
            }
            self.crossing[k] = lo + self.least[k] < 0;
            // Every value the rows below take in the tile (72 pixels right of x_start at
            // most, 64 rows down) stays within i32.
            if lo.abs().max(hi.abs()) + 72 * (a.abs() + b.abs()) > i64::from(i32::MAX) {
                return false;
            }
            self.range[k] = (lo, hi);
        }
        true
    }

    /// Per plane, the blocks (bit by * 8 + column) whose groups it skips: for each live
    /// plane with floors (or raising them, `raise`), its coarse test as the per-plane path
    /// makes it, on the crossing edges that path lists.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn hidden_blocks(
        &self,
        t: &TriSetup,
        offsets: &[(i32, i32); N],
        tile: &TileRect,
        r: (i32, i32, i32, i32),
        x_start: i32,
        raise: bool,
        vis: &mut impl Fragments,
    ) -> [u64; N] {
        let mut hidden = [0u64; N];
        for (s, &(ox, oy)) in offsets.iter().enumerate() {
            if !self.live[s] || !(raise || vis.floored(s) != 0) {
                continue;
            }
            let mut cross = [(0i64, 0i64, 0i64); 3];
            let mut n = 0;
            for (k, st) in self.start.iter().enumerate() {
                if st[s] + self.least[k] < 0 {
                    let (a, b) = (i64::from(t.ga[k]), i64::from(t.gb[k]));
                    cross[n] = (st[s] + self.shift[k], a, b);
                    n += 1;
                }
            }
            let zev = DepthEval::new(t, x_start, r.2, ox, oy);
            let h = coarse_test(vis, s, &zev, &cross[..n], tile, r, raise);
            hidden[s] = u64::from_le_bytes(h);
        }
        hidden
    }
}

/// [`SampleEdges`] as the lanes of the rows of [`draw_samples`] step them: sample 0's
/// values per lane and each sample's constant from them.
struct SampleLanes<const N: usize> {
    /// Per edge, sample 0's values at the box's first group, per lane; the constant 0
    /// (always inside) for an edge with every sample inside the box.
    ev: [i32x8; 3],
    /// Per edge, its step from a group to the next one right and from a row to the next
    /// one down (0 for an edge that is always inside).
    sx: [i32x8; 3],
    sy: [i32x8; 3],
    /// Per sample and edge, its constant: its values less sample 0's.
    d: [[i32x8; 3]; N],
    /// Per edge, the least and greatest of those constants.
    dmin: [i32x8; 3],
    dmax: [i32x8; 3],
}

impl<const N: usize> SampleLanes<N> {
    /// Every edge the constant "inside" edge.
    const INSIDE: SampleLanes<N> = SampleLanes {
        ev: [i32x8::ZERO; 3],
        sx: [i32x8::ZERO; 3],
        sy: [i32x8::ZERO; 3],
        d: [[i32x8::ZERO; 3]; N],
        dmin: [i32x8::ZERO; 3],
        dmax: [i32x8::ZERO; 3],
    };

    /// Sets the lanes of `edges`' crossing edges of triangle `t` (the others stay
    /// "inside"). (Filled in place, as [`PlaneEdges::classify`].)
    #[inline(always)]
    fn set(&mut self, edges: &SampleEdges<N>, t: &TriSetup) {
        let iota = i32x8::from_array(IOTA);
        for k in 0..3 {
            if !edges.crossing[k] {
                continue;
            }
            let s0 = edges.start[k][0];
            self.ev[k] = i32x8::splat(s0 as i32) + iota * i32x8::splat(t.ga[k]);
            self.sx[k] = i32x8::splat(8 * t.ga[k]);
            self.sy[k] = i32x8::splat(t.gb[k]);
            for (ds, st) in self.d.iter_mut().zip(edges.start[k]) {
                ds[k] = i32x8::splat((st - s0) as i32);
            }
            let (lo, hi) = edges.range[k];
            self.dmin[k] = i32x8::splat((lo - s0) as i32);
            self.dmax[k] = i32x8::splat((hi - s0) as i32);
        }
    }
}

/// One triangle's rows in one sample plane of a tile, as [`draw_plane`] sets them up.
#[derive(Clone, Copy)]
struct Rows<'a> {
    plane: usize,
    tile_y: i32,
    ry0: i32,
    gx0: i32,
    lx1: i32,
    /// Lanes outside (lo, hi) are masked.
    lo: i32x8,
    hi: i32x8,
    sx: [i32x8; 3],
    sy: [i32x8; 3],
    idv: i32x8,
    zev: &'a DepthEval,
}

impl Rows<'_> {
    /// Rasterizes rows y0..=y1 (tile coordinates of the window), `row` the edge values at
    /// the first group of row y0 (left at those of row y1 + 1); with `MASKED`, skips the
    /// groups of the block columns set in `hidden`.
    #[inline(always)]
    fn draw<const MASKED: bool>(
        &self,
        vis: &mut impl Fragments,
        row: &mut [i32x8; 3],
        y0: i32,
        y1: i32,
        hidden: u32,
    ) {
        // Locals, so that they stay in registers across the fragment stores.
        let Rows {
            plane,
            tile_y,
            ry0,
            gx0,
            lx1,
            lo,
            hi,
            sx,
            sy,
            idv,
            zev,
        } = *self;
        let zev = *zev;
        let iota = i32x8::from_array(IOTA);
        // Per group of the box's columns, made once for its rows: the lanes inside the box
        // and the group's part of the depth keys.
        let groups = ((lx1 - gx0) >> 3) as usize + 1;
        let mut columns = [(i32x8::ZERO, 0.0); BLOCKS];
        for (g, c) in columns[..groups].iter_mut().enumerate() {
            let dgx = 8 * g as i32;
            let lane_x = i32x8::splat(gx0 + dgx) + iota;
            *c = (lane_x.simd_gt(lo) & hi.simd_gt(lane_x), zev.column(dgx));
        }
        for y in y0..=y1 {
            let zrow = zev.row(y - ry0);
            let base = plane + ((y - tile_y) as usize) * TILE;
            let mut e = *row;
            for (g, &(lanes, column)) in columns[..groups].iter().enumerate() {
                let gx = gx0 + 8 * g as i32;
                if !MASKED || hidden >> (gx >> 3) & 1 == 0 {
                    let inside = (e[0] | e[1] | e[2]).simd_ge(i32x8::ZERO) & lanes;
                    if inside.any() {
                        let z = zev.lanes_at(zrow, column);
                        vis.fragments(base + gx as usize, imask(inside), z, idv);
                    }
                }
                e = [e[0] + sx[0], e[1] + sx[1], e[2] + sx[2]];
            }
            *row = [row[0] + sy[0], row[1] + sy[1], row[2] + sy[2]];
        }
    }

    /// Rasterizes rows ry0..=ry1 band by band (a band: the rows of one row of 8x8 blocks),
    /// without the groups of the block columns a band's entry of `hidden` sets (a band
    /// hidden in every column of the box is only stepped over); `row` as in [`Rows::draw`].
    #[inline(always)]
    fn draw_bands(
        &self,
        vis: &mut impl Fragments,
        row: &mut [i32x8; 3],
        hidden: &[u8; BLOCKS],
        ry1: i32,
    ) {
        let Rows {
            tile_y,
            gx0,
            lx1,
            sy,
            ..
        } = *self;
        let all = (((2u32 << (lx1 >> 3)) - 1) & !((1u32 << (gx0 >> 3)) - 1)) as u8;
        let mut y = self.ry0;
        while y <= ry1 {
            let band_end = (((y - tile_y) | 7) + tile_y).min(ry1);
            let h = hidden[((y - tile_y) >> 3) as usize];
            if h == all {
                let n = i32x8::splat(band_end - y + 1);
                *row = [row[0] + sy[0] * n, row[1] + sy[1] * n, row[2] + sy[2] * n];
            } else {
                self.draw::<true>(vis, row, y, band_end, u32::from(h));
            }
            y = band_end + 1;
        }
    }
}

/// The coarse depth test of a triangle's box (rx0, rx1, ry0, ry1) in a tile, sample plane
/// `s`: per row of blocks, the block columns (bits) where the triangle is at or behind the
/// block's floor; and with `raise`, the floors of the blocks it covers whole (every pixel
/// inside its box and inside every crossing edge) raised to its least key there.
#[inline(never)]
fn coarse_test(
    vis: &mut impl Fragments,
    s: usize,
    zev: &DepthEval,
    crossing: &[(i64, i64, i64)],
    tile: &TileRect,
    (rx0, rx1, ry0, ry1): (i32, i32, i32, i32),
    raise: bool,
) -> [u8; BLOCKS] {
    at_level(
        #[inline(always)]
        || {
            let (lx0, lx1, ly0, ly1) = (rx0 - tile.x, rx1 - tile.x, ry0 - tile.y, ry1 - tile.y);
            let gx0 = lx0 & !7;
            let err = zev.error(ry1 - ry0, lx1 - gx0);
            // The rows of block row `by` that are in the box, as offsets from ry0.
            let band = |by: i32| ((by * 8).max(ly0) - ly0, (by * 8 + 7).min(ly1) - ly0);
            let mut hidden = [0u8; BLOCKS];
            // Blocks with a floor in the box: is the triangle behind it?
            let cols = ((2u64 << (lx1 >> 3)) - 1) & !((1u64 << (lx0 >> 3)) - 1);
            let rows = (0x0101_0101_0101_0101u64 << (8 * (ly0 >> 3)))
                & (u64::MAX >> (8 * (7 - (ly1 >> 3))));
            let mut cand = vis.floored(s) & (cols * rows);
            while cand != 0 {
                let b = cand.trailing_zeros() as i32;
                cand &= cand - 1;
                let (by, c) = (b >> 3, b & 7);
                let (dy0, dy1) = band(by);
                let zhi = zev.row_part(dy0, dy1).1 + zev.column_part(8 * c - gx0).1 + err;
                if zhi <= f64::from(vis.block_floor(s, b as usize)) {
                    hidden[by as usize] |= 1 << c;
                }
            }
            // Blocks it covers: rows of blocks wholly in the box, and in each the block columns
            // wholly in the box and inside every crossing edge (an interval per edge: its least
            // value over a block changes by 8 a from one block column to the next).
            let (c_lo, c_hi) = ((lx0 + 7) >> 3, ((lx1 + 1) >> 3) - 1);
            if !raise || c_lo > c_hi {
                return hidden;
            }
            for by in (ly0 + 7) >> 3..=((ly1 + 1) >> 3) - 1 {
                let (mut lo, mut hi) = (c_lo, c_hi);
                for &(e, a, b) in crossing {
                    let emin = e
                        + i64::from(tile.x + 8 * lo - rx0) * a
                        + i64::from(tile.y + 8 * by - ry0) * b
                        + (7 * a).min(0)
                        + (7 * b).min(0);
                    let step = 8 * a;
                    if step > 0 {
                        if emin < 0 {
                            lo += ((-emin + step - 1) / step).min(9) as i32;
                        }
                    } else if step < 0 {
                        let k = if emin < 0 { -1 } else { (emin / -step).min(9) };
                        hi = hi.min(lo + k as i32);
                    } else if emin < 0 {
                        hi = lo - 1;
                    }
                }
                if lo > hi {
                    continue;
                }
                let (dy0, dy1) = band(by);
                let zlo = zev.row_part(dy0, dy1).0
                    + zev
                        .column_part(8 * lo - gx0)
                        .0
                        .min(zev.column_part(8 * hi - gx0).0)
                    - err;
                if !zlo.is_finite() {
                    return hidden;
                }
                // Rounded down: the floor must not exceed any key.
                let mut z = zlo as f32;
                if f64::from(z) > zlo {
                    z = z.next_down();
                }
                let cols = (((2u32 << hi) - 1) & !((1u32 << lo) - 1)) as u8 & !hidden[by as usize];
                vis.raise_floors(s, by as usize, cols, z);
            }
            hidden
        },
    )
}

/// The path for triangles larger than [`super::data::SMALL_EXTENT`] (rare, but a clipped
/// wall seen from inside can cover the whole window): each edge is classified on the
/// triangle's box within the tile in i128; an edge that crosses the box then has values
/// below 64 (|ga| + |gb|) < 2^62 there, so the 8-pixel groups run on two i64x4 halves,
/// exactly, as the small path runs on one i32x8.
fn draw_big(
    tile: &TileRect,
    t: &TriSetup,
    e: &BigEdges,
    id: u32,
    offsets: &[(i32, i32)],
    (rx0, rx1, ry0, ry1): (i32, i32, i32, i32),
    vis: &mut impl Fragments,
) {
    at_level(
        #[inline(always)]
        || {
            let (lx0, lx1) = (rx0 - tile.x, rx1 - tile.x);
            let gx0 = lx0 & !7;
            let x_start = tile.x + gx0;
            let idv = i32x8::splat(id as i32);
            for (s, &(ox, oy)) in offsets.iter().enumerate() {
                let mut start = [(i64x4::ZERO, i64x4::ZERO); 3];
                let mut step_x = [0i64; 3];
                let mut step_y = [0i64; 3];
                let mut skip = false;
                for k in 0..3 {
                    let (a, b) = (i128::from(e.ga[k]), i128::from(e.gb[k]));
                    let (v, least, most) =
                        edge_range_wide(a, b, e.base[k], (ox, oy), [rx0, rx1, ry0, ry1]);
                    if most < 0 {
                        skip = true;
                        break;
                    }
                    if least < 0 {
                        let v0 = (v - i128::from(rx0 - x_start) * a) as i64;
                        let (a, b) = (e.ga[k], e.gb[k]);
                        start[k] = (
                            i64x4::from_array([v0, v0 + a, v0 + 2 * a, v0 + 3 * a]),
                            i64x4::from_array([v0 + 4 * a, v0 + 5 * a, v0 + 6 * a, v0 + 7 * a]),
                        );
                        step_x[k] = 8 * a;
                        step_y[k] = b;
                    }
                }
                if skip {
                    continue;
                }
                let plane = s * PLANE;
                let zev = DepthEval::new(t, x_start, ry0, ox, oy);
                let mut row = start;
                for y in ry0..=ry1 {
                    let zrow = zev.row(y - ry0);
                    let base = plane + ((y - tile.y) as usize) * TILE;
                    let mut ev = row;
                    let mut gx = gx0;
                    while gx <= lx1 {
                        let lo = ev[0].0 | ev[1].0 | ev[2].0;
                        let hi = ev[0].1 | ev[1].1 | ev[2].1;
                        // Sign bits of the OR: set where some edge is negative.
                        let outside = lo.to_bitmask() | (hi.to_bitmask() << 4);
                        let mut bits = !outside & 0xff;
                        let first = (lx0 - gx).max(0);
                        let last = (lx1 - gx).min(7);
                        bits &= (0xffu32 << first) & (0xffu32 >> (7 - last));
                        if bits != 0 {
                            let inside: f32x8 = cast(bit_lanes(bits));
                            let z = zev.lanes(zrow, gx - gx0);
                            vis.fragments(base + gx as usize, inside, z, idv);
                        }
                        for k in 0..3 {
                            let sx = i64x4::splat(step_x[k]);
                            ev[k] = (ev[k].0 + sx, ev[k].1 + sx);
                        }
                        gx += 8;
                    }
                    for k in 0..3 {
                        let sy = i64x4::splat(step_y[k]);
                        row[k] = (row[k].0 + sy, row[k].1 + sy);
                    }
                }
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::super::data::{NONE, SampleOffsets};
    use super::*;

    /// A small deterministic generator (no dependency for a test).
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> i64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (self.0 >> 33) as i64
        }
        fn range(&mut self, lo: i64, hi: i64) -> i64 {
            lo + self.next() % (hi - lo + 1)
        }
    }

    /// Triangles (three edges through a few pixels of a point, a depth plane), some with
    /// edges steep enough for `draw_samples` to give the tile back to the per-plane loop.
    fn triangles(tile: &TileRect, count: usize, seed: u64) -> Vec<TriSetup> {
        let mut g = Lcg(seed);
        (0..count)
            .map(|k| {
                let (cx, cy) = (
                    g.range(i64::from(tile.x) - 4, i64::from(tile.x + tile.w) + 4),
                    g.range(i64::from(tile.y) - 4, i64::from(tile.y + tile.h) + 4),
                );
                let big = if k % 7 == 0 { 1 << 24 } else { 1 << 12 };
                let mut t = TriSetup {
                    big: u32::MAX,
                    id: k as u32,
                    ..TriSetup::default()
                };
                for e in 0..3 {
                    let (a, b) = (g.range(-big, big), g.range(-big, big));
                    let off = g.range(-3 * 256, 3 * 256) * (a.abs() + b.abs() + 1);
                    t.ga[e] = a as i32;
                    t.gb[e] = b as i32;
                    t.base[e] = 256 * (cx * a + cy * b) + off;
                }
                // Some boxes large enough for the coarse depth test.
                let r = if k % 5 == 0 {
                    g.range(24, 40)
                } else {
                    g.range(1, 12)
                } as i32;
                t.x0 = (cx as i32 - r).max(0);
                t.y0 = (cy as i32 - r).max(0);
                t.x1 = cx as i32 + r;
                t.y1 = cy as i32 + r;
                t.depth = [
                    g.range(-1000, 1000) as f64 / 4096.0,
                    g.range(-1000, 1000) as f64 / 4096.0,
                    g.range(0, 1 << 20) as f64 / 1024.0,
                ];
                t
            })
            .collect()
    }

    /// Drawing every sample plane in one pass gives each plane the depth keys and ids of
    /// drawing that plane alone (the per-plane loop), triangle after triangle.
    #[test]
    fn all_planes_at_once_as_one_by_one() {
        for (samples, coarse) in [4u32, 8, 16]
            .into_iter()
            .flat_map(|n| [(n, false), (n, true)])
        {
            let offsets = SampleOffsets::new(samples);
            let offsets = offsets.subpixel();
            let n = offsets.len();
            for (seed, tile) in [(0, 0), (64, 0), (128, 192)].into_iter().enumerate() {
                let tile = TileRect {
                    x: tile.0,
                    y: tile.1,
                    w: TILE as i32,
                    h: TILE as i32,
                };
                let tris = triangles(&tile, 400, seed as u64 + u64::from(samples));
                let mut all = Visibility::default();
                all.clear(n);
                let mut one: Vec<Visibility> = (0..n).map(|_| Visibility::default()).collect();
                for v in &mut one {
                    v.clear(1);
                }
                // With the coarse test, the first half of the triangles raise floors.
                for v in std::iter::once(&mut all).chain(&mut one) {
                    v.coarse = coarse;
                    v.raise_before = tris.len() as u32 / 2;
                }
                for (id, t) in tris.iter().enumerate() {
                    draw(&tile, t, &[], id as u32, offsets, &mut all);
                    for (s, v) in one.iter_mut().enumerate() {
                        draw(&tile, t, &[], id as u32, &offsets[s..=s], v);
                    }
                }
                let mut drawn = 0;
                for (s, v) in one.iter().enumerate() {
                    let plane = s * PLANE..s * PLANE + TILE * TILE;
                    assert_eq!(
                        all.ids[plane.clone()],
                        v.ids[..TILE * TILE],
                        "{samples} samples, plane {s}"
                    );
                    let bits = |d: &[f32]| d.iter().map(|z| z.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&all.depth[plane]),
                        bits(&v.depth[..TILE * TILE]),
                        "{samples}, {s}"
                    );
                    // The same coarse floors as the per-plane loop raised.
                    let fl = s * BLOCKS * BLOCKS..(s + 1) * BLOCKS * BLOCKS;
                    assert_eq!(bits(&all.floor[fl]), bits(&v.floor), "{samples}, {s}");
                    assert_eq!(all.floored[s], v.floored[0], "{samples}, {s}");
                    drawn += v.ids.iter().filter(|&&i| i != NONE).count();
                }
                assert!(drawn > n * 200, "{samples} samples: only {drawn} drawn");
            }
        }
    }
}
