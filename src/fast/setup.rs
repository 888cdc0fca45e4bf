//! Setup: a snapped triangle becomes exact fixed-point edge functions (top-left rule),
//! a pixel bounding box, f32 plane equations for the attributes, relative to the corner
//! of the pixel box so they keep their precision anywhere on a large window and for
//! vertices far outside it, and
//! the f64 depth key plane through the unsnapped positions
//! ([`crate::scene::camera::key_plane`]), relative to the corner of the pixel box.
//!
//! Edge functions. For an edge a -> b of a triangle with positive area (row 0 at the top),
//! E(P) = (Xb - Xa)(Py - Ya) - (Yb - Ya)(Px - Xa) in 1/256 pixel units, inside where
//! E >= t (t = 0 on a top or left edge, 1 otherwise). At the sample of pixel (px, py)
//! with offset o from the centre this is exactly
//! `px * ga + py * gb >= K`, `K = ceil((t - E(centre of pixel 0,0) - o.x ga - o.y gb) / 256)`
//! with ga = Ya - Yb, gb = Xb - Xa: one integer compare, no rounding anywhere.
//!
//! Takes a triangle's three snapped vertices and its attributes ([`Attributes`]: read in
//! place, or a clipped piece's); gives its [`TriSetup`] and planes ([`setup`], or
//! [`classify`] first and then [`setup_classified`]), or drops it. Flat shading's last
//! step, once a chunk is set up: [`light_flat`] lights each setup at its centroid.

use super::data::{BigEdges, Class, SMALL_EXTENT, SetupChunk, TriSetup, VertexOut};
use super::frame::FrameContext;
use super::kernel::with_kernel;
use super::light::{self, MatX8};
use super::simd::{V3, at_level, cast, f32x8, f64x4};
use crate::scene::{Cull, Shading};

/// Where setup reads the attributes of a triangle's three vertices (`k` = 0, 1, 2 in the
/// order of the vertices given to [`setup`]): the source mesh's buffers for a triangle
/// that needs no clipping (nothing copied), the clipped polygon's vertices otherwise.
/// Each mode reads only what its planes need.
pub trait Attributes {
    /// Gouraud: the lit colour of vertex `k`, of the back face when `back`.
    fn colour(&self, k: usize, back: bool) -> [f32; 3];
    /// [`Attributes::colour`] and one more lane, whatever it holds (setup sets it to 1):
    /// one 16-byte load where the colours are stored with a fourth channel.
    #[inline(always)]
    fn colour4(&self, k: usize, back: bool) -> [f32; 4] {
        let c = self.colour(k, back);
        [c[0], c[1], c[2], 1.0]
    }
    /// Phong: the (interpolated) normal and world position of vertex `k`.
    fn normal(&self, k: usize) -> [f32; 3];
    fn position(&self, k: usize) -> [f32; 3];
    /// Flat and Phong: the world positions of the source triangle's vertices (its
    /// centroid, its face normal), in submission order.
    fn source(&self) -> [[f32; 3]; 3];
}

/// What setup appends to.
pub struct SetupSink<'a> {
    pub tris: &'a mut Vec<TriSetup>,
    pub planes: &'a mut Vec<[f32; 3]>,
    pub big: &'a mut Vec<BigEdges>,
}

/// Pixel range whose samples can lie in [lo, hi] (1/256 units), inclusive.
#[inline(always)]
fn pixel_range(lo: i64, hi: i64, margin: i64, size: i32) -> (i32, i32) {
    // Pixel p samples at 256 p + 128 + o, |o| <= margin: the first p with a sample at or
    // right of lo, the last with one at or left of hi.
    // (`>> 8` is `div_euclid(256)`: the floor, also below 0.)
    let a = ((lo - 128 - margin + 255) >> 8).max(0);
    let b = ((hi - 128 + margin) >> 8).min(i64::from(size - 1));
    // Both are now within [-2^44, 2^44] or clamped to the window: i32 after clamping.
    (a.min(i64::from(i32::MAX)) as i32, b.max(-1) as i32)
}

/// A colour plane. A lit colour can be infinite (infinite attenuation with
/// `clamp = false`); a plane through it would be inf - inf = NaN everywhere, while the
/// interpolated colour is that infinity wherever the vertex has weight, so such a channel
/// becomes the constant infinity (0 when +inf and -inf meet).
/// (`plane` is the plane through `f`, used where all three are finite.)
fn colour_plane(f: [f64; 3], plane: [f32; 3]) -> [f32; 3] {
    if f.iter().all(|v| v.is_finite()) {
        return plane;
    }
    let s = f.iter().filter(|v| !v.is_finite()).sum::<f64>();
    [0.0, 0.0, if s.is_nan() { 0.0 } else { s as f32 }]
}

/// Four planes, one per lane: the plane through (0,0,f0), (x1,y1,f1), (x2,y2,f2) as
/// (d/dx, d/dy, value at `at`), in f64 and rounded to f32 once. (Separate multiplies and
/// adds, never fused: the same bits at every SIMD level, and as one plane at a time.)
#[inline(always)]
fn plane4(
    x1: f64,
    y1: f64,
    x2: f64,
    y2: f64,
    inv_det: f64,
    at: (f64, f64),
    f: [f64x4; 3],
) -> [[f32; 3]; 4] {
    let s = f64x4::splat;
    let (d1, d2) = (f[1] - f[0], f[2] - f[0]);
    let gx = (d1 * s(y2) - d2 * s(y1)) * s(inv_det);
    let gy = (d2 * s(x1) - d1 * s(x2)) * s(inv_det);
    let c = f[0] + gx * s(at.0) + gy * s(at.1);
    let (gx, gy, c) = (gx.to_array(), gy.to_array(), c.to_array());
    std::array::from_fn(|l| [gx[l] as f32, gy[l] as f32, c[l] as f32])
}

/// Facing, pixel box and size class of a triangle from its snapped positions, or `None`
/// when setup drops it: beyond +-2^52 units, zero area, culled, or no sample in the
/// window. The chunk job asks this before it reads a triangle's attributes; [`setup`] asks
/// it for a clipped triangle's pieces.
#[inline(always)]
pub fn classify(p: &FrameContext, xs: [i64; 3], ys: [i64; 3]) -> Option<Class> {
    let (x_lo, x_hi) = (xs[0].min(xs[1]).min(xs[2]), xs[0].max(xs[1]).max(xs[2]));
    let (y_lo, y_hi) = (ys[0].min(ys[1]).min(ys[2]), ys[0].max(ys[1]).max(ys[2]));
    // Within 2^52 (as the reference renderer clamps) every difference and edge step
    // stays exact in i64. (The largest |coordinate| is that of a box corner.)
    let m = x_lo
        .unsigned_abs()
        .max(x_hi.unsigned_abs())
        .max(y_lo.unsigned_abs())
        .max(y_hi.unsigned_abs());
    if m >= 1u64 << 52 {
        return None;
    }
    // Signed doubled area, row 0 at the top; negative = counter-clockwise on screen =
    // front-facing. Below 2^30 (every triangle that needs no clipping on a window of
    // up to 2^15 pixels) each product is below 2^62 and the area exact in i64.
    let sign = if m < 1 << 30 {
        ((xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0])).signum()
    } else {
        let area = i128::from(xs[1] - xs[0]) * i128::from(ys[2] - ys[0])
            - i128::from(ys[1] - ys[0]) * i128::from(xs[2] - xs[0]);
        area.signum() as i64
    };
    let front = sign < 0;
    if sign == 0 || (front && p.cull == Cull::Front) || (!front && p.cull == Cull::Back) {
        return None;
    }
    let margin = if p.msaa() { 128 } else { 0 };
    let (px0, px1) = pixel_range(x_lo, x_hi, margin, p.width as i32);
    let (py0, py1) = pixel_range(y_lo, y_hi, margin, p.height as i32);
    (px0 <= px1 && py0 <= py1).then_some(Class {
        front,
        bounds: [px0, py0, px1, py1],
        small: x_hi - x_lo <= SMALL_EXTENT && y_hi - y_lo <= SMALL_EXTENT,
    })
}

/// [`classify`] of four triangles at once, one per lane (the chunk job's first look at a
/// group of triangles that need no clipping).
#[derive(Clone, Copy, Debug)]
pub struct Class4 {
    /// Bit l: lane l's coordinates all lie within +-2^25 units, where the f64 lanes are
    /// exact (differences within 2^26, the area's products within 2^52) and the other
    /// fields hold [`classify`]'s answer. The other lanes are for [`classify`].
    pub sure: u32,
    /// Bit l: [`classify`] keeps lane l (`Some`); then its class is [`Class4::class`].
    pub keep: u32,
    front: u32,
    small: u32,
    /// The pixel boxes [x0, y0, x1, y1], each lane's low 32 bits.
    bounds: [[i64; 4]; 4],
}

impl Class4 {
    /// Lane `l`'s class (meaningful where `keep` has bit l).
    #[inline(always)]
    pub fn class(&self, l: usize) -> Class {
        Class {
            front: self.front >> l & 1 != 0,
            bounds: [
                self.bounds[0][l] as i32,
                self.bounds[1][l] as i32,
                self.bounds[2][l] as i32,
                self.bounds[3][l] as i32,
            ],
            small: self.small >> l & 1 != 0,
        }
    }
}

/// 1.5 2^52: see [`Class4::bounds`].
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// [`classify`] of four triangles, one per lane, from the same integer coordinates (as
/// f64, exact), every step in f64 lanes; exact in the lanes of [`Class4::sure`].
#[inline(always)]
pub fn classify4(p: &FrameContext, xs: [f64x4; 3], ys: [f64x4; 3]) -> Class4 {
    let s = f64x4::splat;
    let (x_lo, x_hi) = (xs[0].min(xs[1]).min(xs[2]), xs[0].max(xs[1]).max(xs[2]));
    let (y_lo, y_hi) = (ys[0].min(ys[1]).min(ys[2]), ys[0].max(ys[1]).max(ys[2]));
    let m = x_lo.abs().max(x_hi.abs()).max(y_lo.abs()).max(y_hi.abs());
    let sure = m.simd_le(s(f64::from(1u32 << 25))).to_bitmask();
    // Exact where `sure`: each product within 2^52, their difference within 2^53.
    let area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0]);
    let front = area.simd_lt(f64x4::ZERO).to_bitmask();
    let back = area.simd_gt(f64x4::ZERO).to_bitmask();
    let facing =
        if p.cull == Cull::Front { 0 } else { front } | if p.cull == Cull::Back { 0 } else { back };
    // `pixel_range`: the floors of (lo + 127 - margin) / 256 and (hi - 128 + margin) / 256
    // (exact: integers below 2^26, a power-of-two scaling), clamped to the window.
    let margin = if p.msaa() { 128.0 } else { 0.0 };
    let k = s(1.0 / 256.0);
    let first = |lo: f64x4| ((lo + s(127.0 - margin)) * k).floor().max(f64x4::ZERO);
    let last = |hi: f64x4, size: i32| {
        ((hi + s(margin - 128.0)) * k)
            .floor()
            .min(s(f64::from(size) - 1.0))
    };
    let (px0, px1) = (first(x_lo), last(x_hi, p.width as i32));
    let (py0, py1) = (first(y_lo), last(y_hi, p.height as i32));
    let inside = (px0.simd_le(px1) & py0.simd_le(py1)).to_bitmask();
    let ext = s(SMALL_EXTENT as f64);
    let small = ((x_hi - x_lo).simd_le(ext) & (y_hi - y_lo).simd_le(ext)).to_bitmask();
    Class4 {
        sure,
        keep: sure & facing & inside,
        front,
        small,
        // (An integer-valued f64 within 2^31 plus 1.5 2^52 holds the integer's two's
        // complement in its low 32 bits.)
        bounds: [
            cast::<f64x4, [i64; 4]>(px0 + s(MAGIC)),
            cast::<f64x4, [i64; 4]>(py0 + s(MAGIC)),
            cast::<f64x4, [i64; 4]>(px1 + s(MAGIC)),
            cast::<f64x4, [i64; 4]>(py1 + s(MAGIC)),
        ],
    }
}

/// Sets up one triangle (vertices in submission order); appends it, or drops it (culled,
/// zero area, off screen). Returns whether it was kept.
pub fn setup<A: Attributes>(
    p: &FrameContext,
    id: u32,
    material: u32,
    back_material: u32,
    vs: [&VertexOut; 3],
    attrs: &A,
    out: &mut SetupSink,
) -> bool {
    at_level(
        #[inline(always)]
        || {
            let xs = [vs[0].ix, vs[1].ix, vs[2].ix];
            let ys = [vs[0].iy, vs[1].iy, vs[2].iy];
            let Some(class) = classify(p, xs, ys) else {
                return false;
            };
            setup_classified(p, class, id, material, back_material, vs, attrs, out);
            true
        },
    )
}

/// The edge function of a -> b: (ga, gb, t - E(centre of pixel 0, 0)), in i128 (exact
/// for any coordinates within 2^52).
#[inline(always)]
fn edge_wide(xa: i64, ya: i64, xb: i64, yb: i64) -> (i64, i64, i128) {
    let (ga, gb) = (ya - yb, xb - xa);
    let top_left = ga > 0 || (ga == 0 && gb > 0);
    // E at the centre of pixel (0, 0): (Xb - Xa)(128 - Ya) - (Yb - Ya)(128 - Xa).
    let e00 = i128::from(gb) * i128::from(128 - ya) + i128::from(ga) * i128::from(128 - xa);
    (ga, gb, i128::from(!top_left) - e00)
}

/// [`setup`] of a triangle that [`classify`] kept, with what it returned (the chunk
/// job classifies before it reads the attributes, and does not ask twice).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn setup_classified<A: Attributes>(
    p: &FrameContext,
    class: Class,
    id: u32,
    material: u32,
    back_material: u32,
    vs: [&VertexOut; 3],
    attrs: &A,
    out: &mut SetupSink,
) {
    let Class {
        front,
        bounds: [px0, py0, px1, py1],
        small,
    } = class;
    let flip = p.two_sided && !front;
    let mut t = TriSetup {
        x0: px0,
        y0: py0,
        x1: px1,
        y1: py1,
        big: u32::MAX,
        id,
        material: if flip { back_material } else { material },
        flip,
        rx: px0 as f32,
        ry: py0 as f32,
        ..TriSetup::default()
    };
    // Positive orientation for the edge functions: vertices 0, 2, 1 of a front face;
    // edge k runs from e[k] to e[k + 1].
    let (e1, e2) = if front {
        (vs[2], vs[1])
    } else {
        (vs[1], vs[2])
    };
    let (ex, ey) = ([vs[0].ix, e1.ix, e2.ix], [vs[0].iy, e1.iy, e2.iy]);
    if small {
        // Exact in i64: a small triangle with a pixel box in the window (at most 2^23
        // units a side) has every coordinate within 2^25 and every step within 2^23.
        for k in 0..3 {
            let (a, b) = (k, (k + 1) % 3);
            let (ga, gb) = (ey[a] - ey[b], ex[b] - ex[a]);
            // ga > 0 or (ga = 0 and gb > 0), in one compare: |ga|, |gb| <= 2^23, so
            // ga 2^24 + gb has the sign of ga where ga != 0, and is gb where ga = 0.
            let top_left = (ga << 24) + gb > 0;
            let e00 = gb * (128 - ey[a]) + ga * (128 - ex[a]);
            t.ga[k] = ga as i32;
            t.gb[k] = gb as i32;
            t.base[k] = i64::from(!top_left) - e00;
        }
    } else {
        let mut big = BigEdges::default();
        for k in 0..3 {
            let (a, b) = (k, (k + 1) % 3);
            (big.ga[k], big.gb[k], big.base[k]) = edge_wide(ex[a], ey[a], ex[b], ey[b]);
        }
        t.big = out.big.len() as u32;
        out.big.push(big);
    }
    if small {
        // (Within SMALL_EXTENT any vertex will do as the planes' origin: the first.)
        planes(p, &mut t, vs, [0, 1, 2], attrs, out);
    } else {
        // Attribute planes, evaluated (in f32) relative to the corner of the pixel box:
        // inside the window, however far the vertices are. A clipped triangle's vertices
        // can lie 2^29 pixels out on the guard band, where an f32 plane from one of them
        // has no digits left for the visible pixels, and where even the f64 gradient
        // cancels (products of 5e8-pixel differences and 1e7 values) unless its
        // differences are taken from the vertex nearest the box: that vertex is the
        // planes' origin `o`.
        let corner = (f64::from(px0) * 256.0, f64::from(py0) * 256.0);
        let far = |v: &VertexOut| (v.sx - corner.0).abs().max((v.sy - corner.1).abs());
        let o = (0..3)
            .min_by(|&a, &b| far(vs[a]).total_cmp(&far(vs[b])))
            .unwrap_or(0);
        planes_from(p, &mut t, vs, o, attrs, out);
    }
    out.tris.push(t);
}

/// [`planes`] with vertex `o` as the origin (a copy apart from the small triangles'
/// `planes` with the first vertex: rare).
#[inline(never)]
fn planes_from<A: Attributes>(
    p: &FrameContext,
    t: &mut TriSetup,
    vs: [&VertexOut; 3],
    o: usize,
    attrs: &A,
    out: &mut SetupSink,
) {
    at_level(
        #[inline(always)]
        || planes(p, t, vs, [o, (o + 1) % 3, (o + 2) % 3], attrs, out),
    )
}

/// The depth key plane into `t` and the attribute planes into `out`, relative to the
/// top-left corner of `t`'s pixel box, with vertex `r[0]` as the origin (the vertices in
/// the order `r`).
#[inline(always)]
fn planes<A: Attributes>(
    p: &FrameContext,
    t: &mut TriSetup,
    vs: [&VertexOut; 3],
    r: [usize; 3],
    attrs: &A,
    out: &mut SetupSink,
) {
    let corner = (f64::from(t.x0) * 256.0, f64::from(t.y0) * 256.0);
    let rv = r.map(|k| vs[k]);
    let (dx1, dy1) = ((rv[1].sx - rv[0].sx) / 256.0, (rv[1].sy - rv[0].sy) / 256.0);
    let (dx2, dy2) = ((rv[2].sx - rv[0].sx) / 256.0, (rv[2].sy - rv[0].sy) / 256.0);
    let inv_det = 1.0 / (dx1 * dy2 - dx2 * dy1);
    let at = ((corner.0 - rv[0].sx) / 256.0, (corner.1 - rv[0].sy) / 256.0);
    // (Rotated into the origin's order.)
    // (Written out, not by closures or `map` over lanes: those need not inline, and the
    // AVX2 level would then call its intrinsics out of line.)
    let rot = |f: [f64x4; 3]| [f[r[0]], f[r[1]], f[r[2]]];
    // The value at the top-left corner of the pixel box (the raster evaluates near it),
    // gradients per pixel (an exact power-of-two scaling of the per-unit ones).
    let [gx, gy, corner] = crate::scene::camera::key_plane(
        rv.map(|v| (v.sx, v.sy)),
        rv.map(|v| (v.ux, v.uy)),
        rv.map(|v| v.key),
        corner,
    );
    t.depth = [gx * 256.0, gy * 256.0, corner];
    let q = vs.map(|v| if p.linear { 1.0 } else { v.key });
    match p.shading {
        Shading::Flat => {
            let [a, b, c] = attrs.source();
            let centroid = [
                (f64::from(a[0]) + f64::from(b[0]) + f64::from(c[0])) / 3.0,
                (f64::from(a[1]) + f64::from(b[1]) + f64::from(c[1])) / 3.0,
                (f64::from(a[2]) + f64::from(b[2]) + f64::from(c[2])) / 3.0,
            ];
            out.planes.push(centroid.map(|v| v as f32));
            out.planes.push(face_normal([a, b, c], t.flip));
        }
        Shading::Gouraud => {
            // colour / w and q (q = 1 x q exactly), four planes in the lanes r, g, b, q
            // (stored q, r, g, b).
            let last = f64x4::from_array([0.0, 0.0, 0.0, 1.0]).simd_gt(f64x4::ZERO);
            let f = [
                colour_q(attrs.colour4(0, t.flip), q[0], last),
                colour_q(attrs.colour4(1, t.flip), q[1], last),
                colour_q(attrs.colour4(2, t.flip), q[2], last),
            ];
            let planes = plane4(dx1, dy1, dx2, dy2, inv_det, at, rot(f));
            if (f[0].is_finite() & f[1].is_finite() & f[2].is_finite()).all() {
                out.planes
                    .extend_from_slice(&[planes[3], planes[0], planes[1], planes[2]]);
            } else {
                let f = f.map(|v| v.to_array());
                out.planes.push(planes[3]);
                for ch in 0..3 {
                    out.planes
                        .push(colour_plane([f[0][ch], f[1][ch], f[2][ch]], planes[ch]));
                }
            }
        }
        Shading::Phong => {
            // q, normal / w, then position / w: the same values as one plane at a time.
            let n = [
                vec_q(1.0, attrs.normal(0), q[0]),
                vec_q(1.0, attrs.normal(1), q[1]),
                vec_q(1.0, attrs.normal(2), q[2]),
            ];
            let pp = [
                vec_q(0.0, attrs.position(0), q[0]),
                vec_q(0.0, attrs.position(1), q[1]),
                vec_q(0.0, attrs.position(2), q[2]),
            ];
            let n = plane4(dx1, dy1, dx2, dy2, inv_det, at, rot(n));
            let pp = plane4(dx1, dy1, dx2, dy2, inv_det, at, rot(pp));
            out.planes.extend_from_slice(&n);
            out.planes.extend_from_slice(&pp[1..]);
            out.planes.push(face_normal(attrs.source(), t.flip));
        }
    }
}

/// A vertex's colour (r, g, b, and 1 in the `last` lane) times `q`, as f64 lanes.
#[inline(always)]
fn colour_q(c: [f32; 4], q: f64, last: f64x4) -> f64x4 {
    let c = f64x4::from_array([c[0].into(), c[1].into(), c[2].into(), c[3].into()]);
    last.bitselect(f64x4::ONE, c) * f64x4::splat(q)
}

/// (w, v) times `q`, as f64 lanes.
#[inline(always)]
fn vec_q(w: f64, v: [f32; 3], q: f64) -> f64x4 {
    f64x4::from_array([w, v[0].into(), v[1].into(), v[2].into()]) * f64x4::splat(q)
}

/// The world-space face normal of the format of the source triangle (from its f32 world
/// positions, evaluated in f64), negated for a flipped back face.
fn face_normal(vs: [[f32; 3]; 3], flip: bool) -> [f32; 3] {
    let p = |v: [f32; 3]| glam::DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
    let n = crate::scene::mesh::face_normal(p(vs[0]), p(vs[1]), p(vs[2]));
    let n = if flip { -n } else { n };
    [n.x as f32, n.y as f32, n.z as f32]
}

/// Flat shading, setup's last step for a chunk: each setup's planes [centroid, face
/// normal] become [colour, -], the triangle lit at its centroid, 8 triangles at a time.
pub fn light_flat(ctx: &FrameContext, chunk: &mut SetupChunk) {
    with_kernel!(ctx.features, F => light_flat_with::<F>(ctx, chunk))
}

/// [`light_flat`] with the lighting kernel of feature set `F`.
fn light_flat_with<const F: u32>(ctx: &FrameContext, chunk: &mut SetupChunk) {
    at_level(
        #[inline(always)]
        || {
            let n = chunk.tris.len();
            let mut i = 0;
            while i < n {
                let lanes = (n - i).min(8);
                let mut ids = [0u32; 8];
                let mut p = [[0f32; 8]; 3];
                let mut nn = [[0f32; 8]; 3];
                for l in 0..8 {
                    let k = i + l.min(lanes - 1);
                    ids[l] = chunk.tris[k].material;
                    for ch in 0..3 {
                        p[ch][l] = chunk.planes[2 * k][ch];
                        nn[ch][l] = chunk.planes[2 * k + 1][ch];
                    }
                }
                let v3 = |a: [[f32; 8]; 3]| V3 {
                    x: f32x8::from_array(a[0]),
                    y: f32x8::from_array(a[1]),
                    z: f32x8::from_array(a[2]),
                };
                let m = MatX8::gather(ctx.materials, &ids);
                let active = (1u32 << lanes) - 1;
                let mut c =
                    light::shade::<F>(ctx.kernel, &m, v3(p), v3(nn), ctx.shadows, active, None);
                if ctx.clamp {
                    c = c.at_least(f32x8::ZERO).at_most(f32x8::ONE);
                }
                let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
                for l in 0..lanes {
                    chunk.planes[2 * (i + l)] = [r[l], g[l], b[l]];
                }
                i += 8;
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fast::kernel::LightKernel;
    use crate::scene::Scene;

    /// A frame's context of `width` x `height` pixels, `samples` per pixel, culling `cull`.
    fn context(
        kernel: &LightKernel,
        width: u32,
        height: u32,
        cull: Cull,
        samples: u32,
    ) -> FrameContext<'_> {
        let mut s = Scene::new();
        (s.output.width, s.output.height, s.output.samples) = (width, height, samples);
        s.render.cull = cull;
        FrameContext::new(&s, &s.camera, kernel, &[], None, 0, false)
    }

    /// `classify4` gives `classify`'s answer in every lane it is sure of, and is sure of
    /// every lane within 2^25 units: small and large, degenerate and slivers, off the
    /// window on each side, each cull mode, with and without the multisample margin.
    #[test]
    fn classify4_agrees_with_classify() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = |scale: i64| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((s >> 11) as i64 % (2 * scale + 1)) - scale
        };
        let mut kept = 0;
        let kernel = LightKernel::default();
        for (case, &(cull, samples)) in [
            (Cull::Back, 1),
            (Cull::Front, 4),
            (Cull::None, 1),
            (Cull::Back, 4),
        ]
        .iter()
        .enumerate()
        {
            let p = context(
                &kernel,
                1920 + case as u32,
                1080 - case as u32,
                cull,
                samples,
            );
            for n in 0..40_000 {
                let mut tri = [[0i64; 3]; 2];
                // Around the window, across its edges, then far out to 2^25 and past it.
                let reach = [1 << 19, 1 << 25, (1 << 25) + 2][n % 3];
                for k in 0..3 {
                    let size = [2000 * 256, 1100 * 256][k % 2];
                    let (cx, cy) = (next(size) + size / 2, next(size) + size / 2);
                    let spread = [64, 4096, 1 << 20, reach][n % 4];
                    tri[0][k] = (cx + next(spread)).clamp(-reach, reach);
                    tri[1][k] = (cy + next(spread)).clamp(-reach, reach);
                }
                if n % 7 == 0 {
                    // Zero area: the third vertex on the line through the first two.
                    tri[0][2] = 2 * tri[0][1] - tri[0][0];
                    tri[1][2] = 2 * tri[1][1] - tri[1][0];
                }
                let lanes = [tri; 4];
                let v = |c: usize, k: usize| {
                    f64x4::from_array([0, 1, 2, 3].map(|l| {
                        // The lanes: the triangle, mirrored, and two shifted copies.
                        let t = lanes[l];
                        let off = [0, 0, 256 * 7 + 3, -256 * 9][l];
                        let x = if l == 1 { t[c][(3 - k) % 3] } else { t[c][k] };
                        (x + off) as f64
                    }))
                };
                let xs = [v(0, 0), v(0, 1), v(0, 2)];
                let ys = [v(1, 0), v(1, 1), v(1, 2)];
                let c4 = classify4(&p, xs, ys);
                for l in 0..4 {
                    let lane = |a: [f64x4; 3]| a.map(|v| v.to_array()[l] as i64);
                    let (lx, ly) = (lane(xs), lane(ys));
                    let m = lx.iter().chain(&ly).map(|c| c.unsigned_abs()).max();
                    let sure = c4.sure >> l & 1 != 0;
                    assert_eq!(sure, m <= Some(1 << 25), "{lx:?} {ly:?}");
                    if sure {
                        let want = classify(&p, lx, ly);
                        let got = (c4.keep >> l & 1 != 0).then(|| c4.class(l));
                        assert_eq!(got, want, "{lx:?} {ly:?} case {case}");
                        kept += usize::from(want.is_some());
                    }
                }
            }
        }
        // Both answers came up often.
        assert!(kept > 50_000 && kept < 500_000, "{kept}");
    }

    /// `classify` takes the doubled area in i64 below 2^30 and in i128 above: its facing
    /// and pixel box equal the all-i128 computation's, also where the products come near
    /// 2^62 and the area is small beside them (a product that overflowed would flip or
    /// zero the sign).
    #[test]
    fn classify_agrees_with_the_i128_area() {
        let kernel = LightKernel::default();
        let p = context(&kernel, 32768, 32768, Cull::None, 1);
        let expect = |xs: [i64; 3], ys: [i64; 3]| {
            let area = i128::from(xs[1] - xs[0]) * i128::from(ys[2] - ys[0])
                - i128::from(ys[1] - ys[0]) * i128::from(xs[2] - xs[0]);
            let (px0, px1) = pixel_range(*xs.iter().min()?, *xs.iter().max()?, 0, 32768);
            let (py0, py1) = pixel_range(*ys.iter().min()?, *ys.iter().max()?, 0, 32768);
            (area != 0 && px0 <= px1 && py0 <= py1).then_some((area < 0, [px0, py0, px1, py1]))
        };
        let m = (1i64 << 30) - 1;
        let mut cases = vec![
            ([-m, m, -m], [-m, -m, m]),
            ([-m, m, m - 1], [-m, m, m]),
            ([-m, m, m], [-m, m, m - 1]),
            ([-m, m, 0], [-m, m, 0]),
            ([-m - 1, m + 1, m], [-m - 1, m + 1, m + 2]),
        ];
        // A fixed pseudo-random walk around the threshold (and well past it).
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |scale: i64| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((s >> 11) as i64 % (2 * scale + 1)) - scale
        };
        for k in 0..20_000 {
            // Below the threshold, where i64 products would overflow, and far past it.
            let scale = [m, (1 << 31) - 1, 1 << 40][k % 3];
            let a = [next(scale), next(scale)];
            // Near-degenerate: the third vertex close to the line through the first two.
            let b = [next(scale), next(scale)];
            let c = [(a[0] + b[0]) / 2 + next(3), (a[1] + b[1]) / 2 + next(3)];
            cases.push(([a[0], b[0], c[0]], [a[1], b[1], c[1]]));
        }
        for (xs, ys) in cases {
            let got = classify(&p, xs, ys).map(|c| (c.front, c.bounds));
            assert_eq!(got, expect(xs, ys), "{xs:?} {ys:?}");
        }
    }
}
