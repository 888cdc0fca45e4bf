//! Shade: the per-tile shading of visible samples in full batches of 8.
//!
//! Takes a tile's visibility buffer (setup id per sample) and the setup chunks; gives
//! linear colours per 8-pixel group (1 sample: each distinct triangle's planes evaluated
//! once per group and merged by lane mask) or per (pixel, triangle) request (MSAA), lit by
//! the [`LightKernel`] the plan chose.

use super::data::{
    Interp, NONE, Request, SampleOffsets, SetupChunk, TILE, TileRect, Visibility, decode,
};
use super::kernel::features::needs_positions;
use super::kernel::{LightKernel, MatX8, MaterialF32};
use super::shadow::Shadows;
use super::simd::{V3, cast, f32x8, i32x8};

/// The shading mode as a const parameter of the tile shaders (`I`), so that each mode
/// compiles to its own loop.
pub const FLAT: u8 = 0;
pub const GOURAUD: u8 = 1;
pub const PHONG: u8 = 2;

const fn interp_of<const I: u8>() -> Interp {
    match I {
        FLAT => Interp::Flat,
        GOURAUD => Interp::Gouraud,
        _ => Interp::Phong,
    }
}

/// Frame-wide inputs of the tile shader.
pub struct ShadeParams<'a> {
    pub chunks: &'a [SetupChunk],
    pub interp: Interp,
    pub kernel: &'a LightKernel,
    pub materials: &'a [MaterialF32],
    pub clamp: bool,
    pub shadows: Option<&'a Shadows>,
    /// q = 1 everywhere (orthographic or `perspective_correct = false`): no divide.
    pub linear: bool,
    /// The frame's sample offsets.
    pub offsets: SampleOffsets,
}

/// Collects the visible (pixel, triangle) pairs of a tile.
pub fn requests(tile: &TileRect, vis: &Visibility, samples: usize, out: &mut Vec<Request>) {
    out.clear();
    let plane = TILE * TILE;
    for y in 0..tile.h as usize {
        for x in 0..tile.w as usize {
            let p = y * TILE + x;
            if samples == 1 {
                let id = vis.ids[p];
                if id != NONE {
                    out.push(Request {
                        pixel: p as u16,
                        sample: 0,
                        id,
                        weight: 1.0,
                    });
                }
                continue;
            }
            // Distinct ids among the pixel's samples, each with its share.
            let first = out.len();
            for s in 0..samples {
                let id = vis.ids[s * plane + p];
                if id == NONE {
                    continue;
                }
                match out[first..].iter_mut().find(|r| r.id == id) {
                    Some(r) => r.weight += 1.0,
                    None => out.push(Request {
                        pixel: p as u16,
                        sample: s as u8,
                        id,
                        weight: 1.0,
                    }),
                }
            }
            let k = 1.0 / samples as f32;
            for r in &mut out[first..] {
                r.weight *= k;
            }
        }
    }
}

/// Shades `reqs` in batches of 8 and hands each batch with its colours (lane i is
/// `batch[i]`; lanes past the batch's end are padding) to `emit`.
pub fn shade_requests<const F: u32, const I: u8>(
    tile: &TileRect,
    reqs: &[Request],
    p: &ShadeParams,
    mut emit: impl FnMut(&[Request], V3),
) {
    let interp = interp_of::<I>();
    let stride = interp.stride();
    let iota = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let planes = match interp {
        Interp::Flat => 1,
        Interp::Gouraud => 4,
        Interp::Phong => 8,
    };
    for batch in reqs.chunks(8) {
        let lanes = batch.len();
        let req = |l: usize| &batch[l.min(lanes - 1)];
        let get = |l: usize| {
            let (c, i) = decode(req(l).id);
            let ch = &p.chunks[c];
            (&ch.tris[i], &ch.planes[i * stride..(i + 1) * stride])
        };
        // One triangle on 8 consecutive pixels of a row (the common case inside a
        // triangle): planes are broadcast and x steps by one per lane.
        let first = batch[0];
        let uniform = lanes == 8
            && batch[7].id == first.id
            && batch[7].pixel == first.pixel + 7
            && (first.pixel as usize % TILE) + 7 < TILE
            && batch.iter().all(|r| r.id == first.id);
        let mut pl = [[f32x8::ZERO; 3]; 8];
        let (fx, fy, mats, flip);
        if uniform {
            let (t, pls) = get(0);
            let pix = first.pixel as i32;
            let (x, y) = (tile.x + pix % TILE as i32, tile.y + pix / TILE as i32);
            fx = f32x8::splat((x as f32 + 0.5) - t.rx) + iota;
            fy = f32x8::splat((y as f32 + 0.5) - t.ry);
            for k in 0..planes {
                pl[k] = pls[k].map(f32x8::splat);
            }
            mats = [t.material; 8];
            flip = t.flip.then(|| f32x8::splat(f32::from_bits(u32::MAX)));
        } else {
            let mut ax = [0f32; 8];
            let mut ay = [0f32; 8];
            let mut g = [[[0f32; 8]; 3]; 8];
            let mut m = [0u32; 8];
            let mut fl = [0f32; 8];
            let mut any_flip = false;
            for l in 0..8 {
                let (t, pls) = get(l);
                let pix = req(l).pixel as i32;
                let (x, y) = (tile.x + pix % TILE as i32, tile.y + pix / TILE as i32);
                ax[l] = (x as f32 + 0.5) - t.rx;
                ay[l] = (y as f32 + 0.5) - t.ry;
                for k in 0..planes {
                    for c in 0..3 {
                        g[k][c][l] = pls[k][c];
                    }
                }
                m[l] = t.material;
                if t.flip {
                    fl[l] = f32::from_bits(u32::MAX);
                    any_flip = true;
                }
            }
            fx = f32x8::new(ax);
            fy = f32x8::new(ay);
            for k in 0..planes {
                pl[k] = g[k].map(f32x8::new);
            }
            mats = m;
            flip = any_flip.then(|| f32x8::new(fl));
        }
        if interp == Interp::Flat {
            emit(
                batch,
                V3 {
                    x: pl[0][0],
                    y: pl[0][1],
                    z: pl[0][2],
                },
            );
            continue;
        }
        let (mut fx, mut fy) = (fx, fy);
        let mut q = pl[0][2] + pl[0][0] * fx + pl[0][1] * fy;
        let behind = q.simd_le(f32x8::ZERO);
        if behind.to_bitmask() != 0 {
            // The pixel centre, extrapolated outside a sliver, lies behind the eye
            // (1/w <= 0): shade at the triangle's first covered sample instead.
            let o: [(f32, f32); 8] =
                std::array::from_fn(|l| p.offsets.pixel(req(l).sample as usize));
            fx = behind.select(fx + f32x8::new(o.map(|v| v.0)), fx);
            fy = behind.select(fy + f32x8::new(o.map(|v| v.1)), fy);
            q = pl[0][2] + pl[0][0] * fx + pl[0][1] * fy;
        }
        let ev = |k: usize| pl[k][2] + pl[k][0] * fx + pl[k][1] * fy;
        let inv_q = if p.linear { f32x8::ONE } else { f32x8::ONE / q };
        if interp == Interp::Gouraud {
            let mut c = V3 {
                x: ev(1) * inv_q,
                y: ev(2) * inv_q,
                z: ev(3) * inv_q,
            };
            if p.clamp {
                // Extrapolation past the vertices must not leave the clamped range.
                c = c.max(f32x8::ZERO).min(f32x8::ONE);
            }
            emit(batch, c);
            continue;
        }
        let n = V3 {
            x: ev(1),
            y: ev(2),
            z: ev(3),
        };
        let pos = if needs_positions(F) {
            V3 {
                x: ev(4) * inv_q,
                y: ev(5) * inv_q,
                z: ev(6) * inv_q,
            }
        } else {
            V3::splat([0.0; 3])
        };
        let face = V3 {
            x: pl[7][0],
            y: pl[7][1],
            z: pl[7][2],
        };
        let m = MatX8::gather(p.materials, &mats);
        emit(
            batch,
            phong_finish::<F>(p, n, pos, flip, face, &m, (1u32 << lanes) - 1),
        );
    }
}

/// One sample per pixel: shades a tile straight from its visibility buffer, 8 pixels of
/// a row at a time. Within a group, each distinct triangle's planes are evaluated once for
/// all 8 lanes (broadcast, no gathers) and merged by lane mask; Phong then lights the
/// merged normals and positions in one kernel call. `emit(y, gx, covered, colour)` gets
/// every group (tile-relative row and first column); uncovered lanes hold no colour.
pub fn shade_groups<const F: u32, const I: u8>(
    tile: &TileRect,
    vis: &Visibility,
    p: &ShadeParams,
    mut emit: impl FnMut(usize, usize, f32x8, V3),
) {
    let interp = interp_of::<I>();
    let stride = interp.stride();
    let iota = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let none = i32x8::splat(NONE as i32);
    let zero = f32x8::ZERO;
    let (lo, hi) = vis.dirty_rows();
    for y in 0..tile.h as usize {
        if y < lo || y >= hi {
            // No triangle reached this row.
            for gx in (0..tile.w as usize).step_by(8) {
                emit(y, gx, zero, V3::splat([0.0; 3]));
            }
            continue;
        }
        let py = (tile.y as usize + y) as f32 + 0.5;
        for gx in (0..tile.w as usize).step_by(8) {
            let i = y * TILE + gx;
            let ids: i32x8 = cast(<[u32; 8]>::try_from(&vis.ids[i..i + 8]).unwrap_or([NONE; 8]));
            let covered = ids.simd_ne(none);
            let covered_f: f32x8 = cast(covered);
            if covered.to_bitmask() == 0 {
                emit(y, gx, covered_f, V3::splat([0.0; 3]));
                continue;
            }
            let idv = ids.to_array();
            let px = f32x8::splat((tile.x as usize + gx) as f32 + 0.5) + iota;
            let mut remaining = covered.to_bitmask();
            // Merged per-lane attributes.
            let mut a = [zero; 7];
            let mut mats = [0u32; 8];
            let mut flip = zero;
            let mut face = V3 {
                x: zero,
                y: zero,
                z: zero,
            };
            let mut uniform_material = true;
            let mut first_material = None;
            while remaining != 0 {
                let lane = remaining.trailing_zeros() as usize;
                let id = idv[lane];
                let m: f32x8 = cast(ids.simd_eq(i32x8::splat(id)));
                remaining &= !m.to_bitmask();
                let (c, k) = decode(id as u32);
                let chunk = &p.chunks[c];
                let t = &chunk.tris[k];
                let pl = &chunk.planes[k * stride..(k + 1) * stride];
                let fx = px - f32x8::splat(t.rx);
                let fy = f32x8::splat(py - t.ry);
                let ev = |k: usize| {
                    f32x8::splat(pl[k][2])
                        + f32x8::splat(pl[k][0]) * fx
                        + f32x8::splat(pl[k][1]) * fy
                };
                match interp {
                    Interp::Flat => {
                        for ch in 0..3 {
                            a[ch] = m.select(f32x8::splat(pl[0][ch]), a[ch]);
                        }
                    }
                    Interp::Gouraud => {
                        let inv_q = if p.linear {
                            f32x8::ONE
                        } else {
                            f32x8::ONE / ev(0)
                        };
                        for (ch, a) in a.iter_mut().enumerate().take(3) {
                            *a = m.select(ev(ch + 1) * inv_q, *a);
                        }
                    }
                    Interp::Phong => {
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
                        face = V3::select(m, V3::splat(pl[7]), face);
                        if t.flip {
                            flip = m.select(f32x8::splat(f32::from_bits(u32::MAX)), flip);
                        }
                        match first_material {
                            None => first_material = Some(t.material),
                            Some(fm) => uniform_material &= fm == t.material,
                        }
                        let bits = m.to_bitmask();
                        for (l, mat) in mats.iter_mut().enumerate() {
                            if bits & (1 << l) != 0 {
                                *mat = t.material;
                            }
                        }
                    }
                }
            }
            let colour = if interp != Interp::Phong {
                let c = V3 {
                    x: a[0],
                    y: a[1],
                    z: a[2],
                };
                if p.clamp && interp == Interp::Gouraud {
                    c.max(zero).min(f32x8::ONE)
                } else {
                    c
                }
            } else {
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
                let n = V3::select(covered_f, n, V3::splat([0.0, 0.0, 1.0]));
                let flip = (flip.to_bitmask() != 0).then_some(flip);
                let fm = first_material.unwrap_or(0);
                let mat = if uniform_material {
                    MatX8::splat(&p.materials[fm as usize])
                } else {
                    for (l, m) in mats.iter_mut().enumerate() {
                        if (covered.to_bitmask() >> l) & 1 == 0 {
                            *m = fm;
                        }
                    }
                    MatX8::gather(p.materials, &mats)
                };
                phong_finish::<F>(p, n, pos, flip, face, &mat, covered.to_bitmask())
            };
            emit(y, gx, covered_f, colour);
        }
    }
}

/// The Phong finish of 8 lanes: the interpolated normal `n` normalised and negated on the
/// `flip` lanes (back faces), the face normal `face` (already flipped) where `n` is zero,
/// lit at `pos` with materials `m` on lanes `mask`, clamped if the scene asks.
#[inline(always)]
fn phong_finish<const F: u32>(
    p: &ShadeParams,
    n: V3,
    pos: V3,
    flip: Option<f32x8>,
    face: V3,
    m: &MatX8,
    mask: u32,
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
    let mut c = p.kernel.shade_with::<F>(m, pos, n, p.shadows, mask);
    if p.clamp {
        c = c.max(f32x8::ZERO).min(f32x8::ONE);
    }
    c
}
