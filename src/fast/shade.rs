//! Shade: the per-tile shading of visible samples, 8 pixels of a row at a time.
//!
//! Takes a tile's visibility buffer (setup id per sample), the setup chunks and the
//! frame's context; gives linear colours per 8-pixel group, lit by the frame's kernel. Within a
//! group, each distinct triangle's planes are evaluated once for all 8 lanes (broadcast,
//! no gathers) at the pixel centres and merged by lane mask. With several samples per
//! pixel a group whose sample planes all hold the same ids is shaded as one sample; an
//! edge group is split into layers (layer j holds each pixel's j-th distinct triangle, in
//! the order of their first samples), each layer shaded as above and the layers summed
//! with their shares of the pixel's samples, then the uncovered share of the background.
//! With one sample, a run of groups along a row that are wholly one triangle's (Gouraud,
//! or flat in a tile of few triangles) looks the triangle up and sets its planes up once.
use super::data::{
    NONE, PLANE, SetupChunk, TILE, TileRect, TriSetup, Visibility, decode, plane_stride,
};
use super::frame::FrameContext;
use super::kernel::MaterialF32;
use super::kernel::features::needs_positions;
use super::light::{self, MatX8};
use super::simd::{V3, at_level, cast, f32x8, i32x8};
use crate::scene::Shading;

/// Where the shading stage puts a tile's colours (the tile store's side of the seam).
pub trait Groups {
    /// The group of 8 pixels from tile pixel (gx, y): `c` on the `covered` lanes; the
    /// others hold no colour (the background). Every group of the tile comes once.
    fn group(&mut self, y: usize, gx: usize, covered: f32x8, c: V3);
    /// Flat shading: the group from tile pixel (gx, y) whose lane l shows triangle
    /// `ids[l]` ([`NONE`]: none, the background) in the colour `colour(id)` gives. A
    /// triangle has one colour, so the sink may make its pixel once and reuse it for the
    /// rest of the tile.
    fn flat(&mut self, y: usize, gx: usize, ids: [u32; 8], colour: impl Fn(u32) -> [f32; 3]);
    /// Flat shading: the groups from tile pixel (gx0, y) up to column gx1, every lane of
    /// them triangle `id`'s, as [`Groups::flat`] would get them one by one.
    fn flat_run(&mut self, y: usize, gx: (usize, usize), id: u32, colour: impl Fn(u32) -> [f32; 3]);
}

/// Flat shading hands groups to [`Groups::flat`] (each triangle's pixel made once) in a
/// tile with at most this many triangles: in a tile of more, most triangles cover a group
/// or two, and making their pixels one by one costs more than encoding each group's lanes
/// (callgrind, 1 thread: sphere and bunny 9-10% fewer instructions, stress no fewer).
const FLAT_REUSE_TRIANGLES: usize = 64;

/// One sample per pixel: shades a tile of `triangles` binned triangles straight from its
/// visibility buffer, 8 pixels of a row at a time. `out.group(y, gx, covered, colour)` (or
/// `out.flat`) gets every group (tile-relative row and first column); uncovered lanes hold
/// no colour.
pub fn shade_groups<const F: u32, const I: u8>(
    tile: &TileRect,
    vis: &Visibility,
    triangles: usize,
    p: &FrameContext,
    chunks: &[SetupChunk],
    out: &mut impl Groups,
) {
    at_level(
        #[inline(always)]
        || {
            let few = triangles <= FLAT_REUSE_TRIANGLES;
            let (lo, hi) = vis.dirty_rows();
            let mut mat = OneMaterial::default();
            for y in 0..tile.h as usize {
                if y < lo || y >= hi {
                    // No triangle reached this row.
                    for gx in (0..tile.w as usize).step_by(8) {
                        out.group(y, gx, f32x8::ZERO, V3::splat([0.0; 3]));
                    }
                    continue;
                }
                // The row's pixel centres, and its row of the frame (where jitter is hashed).
                let py = (tile.y as usize + y) as f32 + 0.5;
                let row = (tile.y as usize + y) as u32;
                let w = tile.w as usize;
                let mut gx = 0;
                while gx < w {
                    let ids = group_ids(vis, 0, y * TILE + gx);
                    let covered = ids.simd_ne(i32x8::splat(NONE as i32));
                    if covered.to_bitmask() == 0 {
                        out.group(y, gx, cast(covered), V3::splat([0.0; 3]));
                        gx += 8;
                        continue;
                    }
                    let id = ids.to_array()[0];
                    let uniform = I != Shading::Phong as u8
                        && (I == Shading::Gouraud as u8 || few)
                        && ids.simd_eq(i32x8::splat(id)).all();
                    if uniform {
                        let end = uniform_run(vis, y, gx + 8, w, id);
                        if I == Shading::Flat as u8 {
                            out.flat_run(y, (gx, end), id as u32, flat_colour(chunks));
                        } else {
                            gouraud_run(tile, py, y, (gx, end), id as u32, p, chunks, out);
                        }
                        gx = end;
                        continue;
                    }
                    if I == Shading::Flat as u8 && few {
                        out.flat(y, gx, cast(ids), flat_colour(chunks));
                        gx += 8;
                        continue;
                    }
                    let (covered, c) =
                        shade_lanes::<F, I>(tile, py, row, gx, ids, NO_OFFSET, p, chunks, &mut mat);
                    out.group(y, gx, covered, c);
                    gx += 8;
                }
            }
        },
    )
}

/// Several samples per pixel: shades a tile of `triangles` binned triangles from its
/// visibility planes (one per sample) and resolves each pixel to the mean of its samples
/// (the background for the uncovered ones). `out.group(y, gx, covered, colour)` (or `out.flat`)
/// gets every group; lanes with no covered sample hold no colour (the background).
pub fn shade_samples<const F: u32, const I: u8>(
    tile: &TileRect,
    vis: &Visibility,
    triangles: usize,
    p: &FrameContext,
    chunks: &[SetupChunk],
    out: &mut impl Groups,
) {
    at_level(
        #[inline(always)]
        || {
            let (samples, background) = (p.samples, p.background);
            let few = triangles <= FLAT_REUSE_TRIANGLES;
            let (lo, hi) = vis.dirty_rows();
            let share = f32x8::splat(1.0 / samples as f32);
            let bg = V3::splat(background);
            let first = p.offsets.pixel(0);
            let first = (f32x8::splat(first.0), f32x8::splat(first.1));
            let first = Some(|| first);
            let mut layer = [Layer::default(); 16];
            let mut mat = OneMaterial::default();
            for y in 0..tile.h as usize {
                if y < lo || y >= hi {
                    for gx in (0..tile.w as usize).step_by(8) {
                        out.group(y, gx, f32x8::ZERO, V3::splat([0.0; 3]));
                    }
                    continue;
                }
                // The row's pixel centres, and its row of the frame (where jitter is hashed).
                let py = (tile.y as usize + y) as f32 + 0.5;
                let row = (tile.y as usize + y) as u32;
                for gx in (0..tile.w as usize).step_by(8) {
                    let i = y * TILE + gx;
                    let ids = group_ids(vis, 0, i);
                    if (1..samples).all(|s| group_ids(vis, s, i) == ids) {
                        // Every pixel wholly one triangle's or wholly background.
                        if I == Shading::Flat as u8 && few {
                            out.flat(y, gx, cast(ids), flat_colour(chunks));
                            continue;
                        }
                        let (covered, c) =
                            shade_lanes::<F, I>(tile, py, row, gx, ids, first, p, chunks, &mut mat);
                        out.group(y, gx, covered, c);
                        continue;
                    }
                    let n = layers(vis, samples, i, &mut layer);
                    let mut c = V3::splat([0.0; 3]);
                    let mut covered = f32x8::ZERO;
                    for l in &layer[..n] {
                        // Looked up only where a centre is behind the eye (rare).
                        let at = Some(|| {
                            let o = l.first.to_array().map(|s| p.offsets.pixel(s as usize));
                            (
                                f32x8::from_array(o.map(|o| o.0)),
                                f32x8::from_array(o.map(|o| o.1)),
                            )
                        });
                        let (has, col) =
                            shade_lanes::<F, I>(tile, py, row, gx, l.ids, at, p, chunks, &mut mat);
                        let w = l.count.round_float() * share;
                        let whole = w.simd_eq(f32x8::ONE);
                        c = V3::select(has, V3::select(whole, col, c + col.scale(w)), c);
                        covered = has.select(covered + w, covered);
                    }
                    let part = covered.simd_lt(f32x8::ONE) & covered.simd_gt(f32x8::ZERO);
                    if part.any() {
                        c = V3::select(part, c + bg.scale(f32x8::ONE - covered), c);
                    }
                    out.group(y, gx, covered.simd_gt(f32x8::ZERO), c);
                }
            }
        },
    )
}

/// The last material a tile's groups were wholly of, on all lanes: most groups of a tile
/// are of one material, whose lanes are then made once, not per group.
#[derive(Default)]
struct OneMaterial {
    /// Its index plus one (0: none yet).
    key: u32,
    lanes: MatX8,
}

impl OneMaterial {
    /// Material `m` of `materials` on all lanes.
    #[inline(always)]
    fn lanes(&mut self, materials: &[MaterialF32], m: u32) -> &MatX8 {
        if self.key != m + 1 {
            *self = OneMaterial {
                key: m + 1,
                lanes: MatX8::splat(&materials[m as usize]),
            };
        }
        &self.lanes
    }
}

/// A lit flat triangle's colour by id: its first attribute plane (see [`plane_stride`]).
#[inline(always)]
fn flat_colour(chunks: &[SetupChunk]) -> impl Fn(u32) -> [f32; 3] + '_ {
    let stride = plane_stride(Shading::Flat);
    move |id| {
        let (c, k) = decode(id);
        chunks[c].planes[k * stride]
    }
}

/// Triangle `id`'s setup and its `stride` attribute planes.
#[inline(always)]
fn triangle(chunks: &[SetupChunk], id: u32, stride: usize) -> (&TriSetup, &[[f32; 3]]) {
    let (c, k) = decode(id);
    let chunk = &chunks[c];
    (&chunk.tris[k], &chunk.planes[k * stride..(k + 1) * stride])
}

/// No sample to move a centre behind the eye to (one sample per pixel).
const NO_OFFSET: Option<fn() -> (f32x8, f32x8)> = None;

/// The ids of sample plane `s` at the 8 pixels from tile index `i`.
#[inline(always)]
fn group_ids(vis: &Visibility, s: usize, i: usize) -> i32x8 {
    let i = s * PLANE + i;
    cast(<[u32; 8]>::try_from(&vis.ids[i..i + 8]).unwrap_or([NONE; 8]))
}

/// One layer of an edge group: per lane, the pixel's j-th distinct triangle in the order
/// of their first samples (`NONE` past its last), how many of the pixel's samples it owns,
/// and the first of them.
#[derive(Clone, Copy, Default)]
struct Layer {
    ids: i32x8,
    count: i32x8,
    first: i32x8,
}

/// Splits the group at tile index `i` of `samples` planes into `out`'s first layers;
/// returns how many.
#[inline(always)]
fn layers(vis: &Visibility, samples: usize, i: usize, out: &mut [Layer; 16]) -> usize {
    let none = i32x8::splat(NONE as i32);
    let mut left = [none; 16];
    for (s, l) in left.iter_mut().enumerate().take(samples) {
        *l = group_ids(vis, s, i);
    }
    let mut n = 0;
    while n < out.len() {
        // Each lane's first sample still left, and its triangle.
        let (mut ids, mut first) = (none, i32x8::ZERO);
        for (s, &l) in left.iter().enumerate().take(samples) {
            let take = ids.simd_eq(none) & l.simd_ne(none);
            ids = take.select(l, ids);
            first = take.select(i32x8::splat(s as i32), first);
        }
        let real = ids.simd_ne(none);
        if real.to_bitmask() == 0 {
            break;
        }
        let mut count = i32x8::ZERO;
        for l in left.iter_mut().take(samples) {
            let m = l.simd_eq(ids) & real;
            count -= m;
            *l = m.select(none, *l);
        }
        out[n] = Layer { ids, count, first };
        n += 1;
    }
    n
}

/// Shades the 8 pixels from column `gx` of the tile row whose centres are at `py` (row
/// `row` of the frame), whose triangles are `ids`
/// (`NONE`: none), at the pixel centres; returns the covered lanes and their colours. With
/// `at`, a lane whose centre lies behind the eye (1/w <= 0: extrapolated outside a
/// sliver) is shaded at the offset `at()` gives from its centre instead (a sample it
/// covers; called only then).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn shade_lanes<const F: u32, const I: u8>(
    tile: &TileRect,
    py: f32,
    row: u32,
    gx: usize,
    ids: i32x8,
    at: Option<impl Fn() -> (f32x8, f32x8)>,
    p: &FrameContext,
    chunks: &[SetupChunk],
    one: &mut OneMaterial,
) -> (f32x8, V3) {
    let interp = Shading::from_code(I);
    let stride = plane_stride(interp);
    let iota = f32x8::from_array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let zero = f32x8::ZERO;
    let covered = ids.simd_ne(i32x8::splat(NONE as i32));
    let covered_f: f32x8 = cast(covered);
    if covered.to_bitmask() == 0 {
        return (covered_f, V3::splat([0.0; 3]));
    }
    let idv = ids.to_array();
    let x0 = tile.x as usize + gx;
    let px = f32x8::splat(x0 as f32 + 0.5) + iota;
    let mut remaining = covered.to_bitmask();
    // Merged per-lane attributes.
    let mut a = [zero; 7];
    let mut phong = PhongLanes::NONE;
    while remaining != 0 {
        let lane = remaining.trailing_zeros() as usize;
        let id = idv[lane];
        let m: f32x8 = cast(ids.simd_eq(i32x8::splat(id)));
        remaining &= !m.to_bitmask();
        let (t, pl) = triangle(chunks, id as u32, stride);
        let mut fx = px - f32x8::splat(t.rx);
        let mut fy = f32x8::splat(py - t.ry);
        let plane = |k: usize, fx: f32x8, fy: f32x8| Plane::new(pl[k], fy).at(fx);
        if let Some(at) = &at
            && interp != Shading::Flat
            && !p.linear
        {
            let behind = m & plane(0, fx, fy).simd_le(zero);
            if behind.any() {
                let (ox, oy) = at();
                fx = behind.select(fx + ox, fx);
                fy = behind.select(fy + oy, fy);
            }
        }
        let ev = |k: usize| plane(k, fx, fy);
        match interp {
            Shading::Flat => {
                for ch in 0..3 {
                    a[ch] = m.select(f32x8::splat(pl[0][ch]), a[ch]);
                }
            }
            Shading::Gouraud => {
                let c = gouraud_colour(p.linear, ev);
                for (a, c) in a.iter_mut().zip(c) {
                    *a = m.select(c, *a);
                }
            }
            Shading::Phong => {
                for (ch, a) in a.iter_mut().enumerate().take(3) {
                    *a = m.select(ev(ch + 1), *a);
                }
                if needs_positions(F) {
                    let inv_q = if p.linear {
                        f32x8::ONE
                    } else {
                        f32x8::ONE / ev(0)
                    };
                    for ch in 0..3 {
                        a[ch + 3] = m.select(ev(ch + 4) * inv_q, a[ch + 3]);
                    }
                }
                phong.add(m, t, pl[7]);
            }
        }
    }
    let colour = if interp != Shading::Phong {
        let c = V3 {
            x: a[0],
            y: a[1],
            z: a[2],
        };
        if interp == Shading::Gouraud {
            gouraud_clamp(p.clamp, c)
        } else {
            c
        }
    } else {
        phong.finish::<F>(&a, covered, p, one, [x0 as u32, row])
    };
    (covered_f, colour)
}

/// The Phong state of a group beside its merged normals and positions, merged lane by
/// lane over its triangles by [`shade_lanes`].
struct PhongLanes {
    /// Each lane's material, where the group has more than one.
    mats: i32x8,
    /// The lanes of back faces (all bits set).
    flip: f32x8,
    /// Each lane's face normal (flipped on back faces).
    face: V3,
    /// The first triangle's material, and whether every triangle has it.
    first_material: Option<u32>,
    uniform_material: bool,
}

impl PhongLanes {
    /// No triangle merged yet.
    const NONE: PhongLanes = PhongLanes {
        mats: i32x8::ZERO,
        flip: f32x8::ZERO,
        face: V3 {
            x: f32x8::ZERO,
            y: f32x8::ZERO,
            z: f32x8::ZERO,
        },
        first_material: None,
        uniform_material: true,
    };

    /// Merges triangle `t` (face normal `face`) on the lanes of `m`.
    #[inline(always)]
    fn add(&mut self, m: f32x8, t: &TriSetup, face: [f32; 3]) {
        self.face = V3::select(m, V3::splat(face), self.face);
        if t.flip {
            self.flip = m.select(f32x8::splat(f32::from_bits(u32::MAX)), self.flip);
        }
        match self.first_material {
            None => self.first_material = Some(t.material),
            Some(fm) => self.uniform_material &= fm == t.material,
        }
        let mat = i32x8::splat(t.material as i32);
        self.mats = cast::<f32x8, i32x8>(m).select(mat, self.mats);
    }

    /// The `covered` lanes lit from their merged normals `a[0..3]` and positions `a[3..6]`
    /// (frame pixels from `pixels`), with the tile's last uniform material `one` where the
    /// group has one material.
    #[inline(always)]
    fn finish<const F: u32>(
        &self,
        a: &[f32x8; 7],
        covered: i32x8,
        p: &FrameContext,
        one: &mut OneMaterial,
        pixels: [u32; 2],
    ) -> V3 {
        let n = V3 {
            x: a[0],
            y: a[1],
            z: a[2],
        };
        let pos = V3 {
            x: a[3],
            y: a[4],
            z: a[5],
        };
        // Background lanes get a harmless normal (unit, not flipped).
        let n = V3::select(cast(covered), n, V3::splat([0.0, 0.0, 1.0]));
        let flip = (self.flip.to_bitmask() != 0).then_some(self.flip);
        let fm = self.first_material.unwrap_or(0);
        let gathered;
        let mat = if self.uniform_material {
            one.lanes(p.materials, fm)
        } else {
            let mats = covered.select(self.mats, i32x8::splat(fm as i32));
            gathered = MatX8::gather(p.materials, &cast(mats));
            &gathered
        };
        let mask = covered.to_bitmask();
        phong_finish::<F>(p, n, pos, flip, self.face, mat, mask, pixels)
    }
}

/// An attribute plane on a row of pixels: `c + a fx + b fy` at offsets (fx, fy) from the
/// triangle's reference point, with `b fy` made once for the row (or per lane, where a
/// lane's centre moved).
#[derive(Clone, Copy)]
struct Plane {
    a: f32x8,
    b_fy: f32x8,
    c: f32x8,
}

impl Plane {
    #[inline(always)]
    fn new(plane: [f32; 3], fy: f32x8) -> Plane {
        Plane {
            a: f32x8::splat(plane[0]),
            b_fy: f32x8::splat(plane[1]) * fy,
            c: f32x8::splat(plane[2]),
        }
    }

    /// The plane's values at the lanes' x offsets `fx`.
    #[inline(always)]
    fn at(&self, fx: f32x8) -> f32x8 {
        self.c + self.a * fx + self.b_fy
    }
}

/// A Gouraud triangle's colour from its planes `ev(k)` (q = 1/w, then the colour over w),
/// before the clamp.
#[inline(always)]
fn gouraud_colour(linear: bool, ev: impl Fn(usize) -> f32x8) -> [f32x8; 3] {
    let inv_q = if linear {
        f32x8::ONE
    } else {
        f32x8::ONE / ev(0)
    };
    [ev(1) * inv_q, ev(2) * inv_q, ev(3) * inv_q]
}

/// A Gouraud colour clamped to [0, 1] where the scene asks.
#[inline(always)]
fn gouraud_clamp(clamp: bool, c: V3) -> V3 {
    if clamp {
        c.at_least(f32x8::ZERO).at_most(f32x8::ONE)
    } else {
        c
    }
}

/// The end (a group column, at most `w`) of the run of groups from column `gx` on tile row
/// `y` that are wholly triangle `id`'s.
#[inline(always)]
fn uniform_run(vis: &Visibility, y: usize, mut gx: usize, w: usize, id: i32) -> usize {
    while gx < w
        && group_ids(vis, 0, y * TILE + gx)
            .simd_eq(i32x8::splat(id))
            .all()
    {
        gx += 8;
    }
    gx
}

/// Gouraud shading of the groups `gx0..gx1` of tile row `y` (pixel centres at `py`), every
/// lane of them triangle `id`'s: its planes are looked up and set up for the row once, and
/// each group's lanes are what [`shade_lanes`] gives them.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gouraud_run(
    tile: &TileRect,
    py: f32,
    y: usize,
    (gx0, gx1): (usize, usize),
    id: u32,
    p: &FrameContext,
    chunks: &[SetupChunk],
    out: &mut impl Groups,
) {
    let (t, pl) = triangle(chunks, id, plane_stride(Shading::Gouraud));
    let fy = f32x8::splat(py - t.ry);
    let planes = [
        Plane::new(pl[0], fy),
        Plane::new(pl[1], fy),
        Plane::new(pl[2], fy),
        Plane::new(pl[3], fy),
    ];
    let iota = f32x8::from_array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let all: f32x8 = cast(i32x8::splat(-1));
    let mut gx = gx0;
    while gx < gx1 {
        let px = f32x8::splat((tile.x as usize + gx) as f32 + 0.5) + iota;
        let fx = px - f32x8::splat(t.rx);
        let [x, y_, z] = gouraud_colour(p.linear, |k| planes[k].at(fx));
        let colour = gouraud_clamp(p.clamp, V3 { x, y: y_, z });
        out.group(y, gx, all, colour);
        gx += 8;
    }
}

/// The Phong finish of 8 lanes: the interpolated normal `n` normalised and negated on the
/// `flip` lanes (back faces), the face normal `face` (already flipped) where `n` is zero,
/// lit at `pos` with materials `m` on lanes `mask` (the 8 frame pixels from `pixels`),
/// clamped if the scene asks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn phong_finish<const F: u32>(
    p: &FrameContext,
    n: V3,
    pos: V3,
    flip: Option<f32x8>,
    face: V3,
    m: &MatX8,
    mask: u32,
    pixels: [u32; 2],
) -> V3 {
    let len = n.length();
    let zero = len.simd_eq(f32x8::ZERO);
    let mut n = n.scale(f32x8::ONE / len);
    if let Some(flip) = flip {
        n = V3::select(flip, -n, n);
    }
    if zero.any() {
        n = V3::select(zero, face, n);
    }
    let mut c = light::shade::<F>(p.kernel, m, pos, n, p.shadows, mask, Some(pixels));
    if p.clamp {
        c = c.at_least(f32x8::ZERO).at_most(f32x8::ONE);
    }
    c
}
