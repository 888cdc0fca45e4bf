//! Vertex stage: world-space vertices (structure of arrays, built once per scene as
//! [`Geometry`]) to clip space, window coordinates snapped to 1/256 pixel and the depth key,
//! 4 vertices per f64x4 instruction; for Gouraud, the lighting equation per vertex in
//! 8-wide f32 batches. Chunks of vertices run on the thread pool.
//!
//! The transform runs in f64 with the operation order of glam's `DMat4 * DVec4` and of
//! [`crate::scene::Camera::window`], so the snapped coordinates are bit-identical to the reference
//! renderer's: coverage can then be compared exactly.

use rayon::prelude::*;

use super::data::{
    ChunkMask, Geometry, Needed, VERTEX_CHUNK, VertexBuffers, VertexOut, outcode, to_fixed,
};
use super::frame::FrameContext;
use super::kernel::with_kernel;
use super::light::MatX8;
use super::simd::{V3, at_level, f32x8, f64x4};
use crate::scene::Shading;

/// Whether any of bits lo .. hi is set (hi - lo <= 8).
#[inline]
fn any_bits(mask: &ChunkMask, lo: usize, hi: usize) -> bool {
    (lo..hi).any(|i| mask[i / 64] >> (i % 64) & 1 != 0)
}

/// Runs the vertex stage over all vertices, or with `needed` only over those that
/// visible clusters use (the others keep stale values that no visible triangle reads).
pub fn run(geo: &Geometry, ctx: &FrameContext, needed: Option<Needed>, out: &mut VertexBuffers) {
    let n = geo.vertex_count;
    out.verts.resize(n, VertexOut::default());
    // Light per vertex: Gouraud.
    let lit = ctx.shading == Shading::Gouraud;
    out.front.resize(if lit { n } else { 0 }, [0.0; 4]);
    out.back
        .resize(if lit && ctx.two_sided { n } else { 0 }, [0.0; 4]);
    let (front, back) = (&mut out.front, &mut out.back);
    let job = |c: usize, v: &mut [VertexOut], f: &mut [[f32; 4]], b: &mut [[f32; 4]]| {
        at_level(
            #[inline(always)]
            || {
                let start = c * VERTEX_CHUNK;
                let mask = match needed {
                    Some(nd) => match nd.mask(c, start, v.len()) {
                        Some(m) => m,
                        None => return,
                    },
                    None => None,
                };
                let mask = mask.as_ref();
                match mask {
                    Some(m) => transform::<true>(geo, ctx, start, v, m),
                    None => transform::<false>(geo, ctx, start, v, &[0; VERTEX_CHUNK / 64]),
                }
                if lit {
                    with_kernel!(ctx.features, F => {
                        light::<F>(geo, ctx, start, f, false, mask);
                        if ctx.two_sided {
                            light::<F>(geo, ctx, start, b, true, mask);
                        }
                    })
                }
            },
        )
    };
    // The colour buffers are empty when unlit: chunk them as the vertices, or not at all.
    match (lit, ctx.two_sided) {
        (true, true) => out
            .verts
            .par_chunks_mut(VERTEX_CHUNK)
            .zip(front.par_chunks_mut(VERTEX_CHUNK))
            .zip(back.par_chunks_mut(VERTEX_CHUNK))
            .enumerate()
            .for_each(|(c, ((v, f), b))| job(c, v, f, b)),
        (true, false) => out
            .verts
            .par_chunks_mut(VERTEX_CHUNK)
            .zip(front.par_chunks_mut(VERTEX_CHUNK))
            .enumerate()
            .for_each(|(c, (v, f))| job(c, v, f, &mut [])),
        (false, _) => out
            .verts
            .par_chunks_mut(VERTEX_CHUNK)
            .enumerate()
            .for_each(|(c, v)| job(c, v, &mut [], &mut [])),
    }
}

/// Transforms vertices `start .. start + dst.len()`, four at a time (with `MASKED`, only
/// the groups of four that hold a vertex set in `mask`).
fn transform<const MASKED: bool>(
    geo: &Geometry,
    p: &FrameContext,
    start: usize,
    dst: &mut [VertexOut],
    mask: &ChunkMask,
) {
    at_level(
        #[inline(always)]
        || {
            let m = p.view_projection;
            let cols = [m.x_axis, m.y_axis, m.z_axis, m.w_axis];
            let row = |r: usize| -> [f64x4; 4] {
                let pick = |c: glam::DVec4| [c.x, c.y, c.z, c.w][r];
                [
                    f64x4::splat(pick(cols[0])),
                    f64x4::splat(pick(cols[1])),
                    f64x4::splat(pick(cols[2])),
                    f64x4::splat(pick(cols[3])),
                ]
            };
            let rows = [row(0), row(1), row(2), row(3)];
            let vz = p.view.row(2);
            let (w, h) = (
                f64x4::splat(f64::from(p.width)),
                f64x4::splat(f64::from(p.height)),
            );
            let (one, half, sub) = (f64x4::ONE, f64x4::splat(0.5), f64x4::splat(256.0));
            for (k, out) in dst.chunks_mut(4).enumerate() {
                if MASKED && (mask[k / 16] >> (k % 16 * 4)) & 0xf == 0 {
                    continue;
                }
                let i = start + k * 4;
                let x = f64x4::from_array(geo.px[i..i + 4].try_into().unwrap_or([0.0; 4]));
                let y = f64x4::from_array(geo.py[i..i + 4].try_into().unwrap_or([0.0; 4]));
                let z = f64x4::from_array(geo.pz[i..i + 4].try_into().unwrap_or([0.0; 4]));
                // glam's order: ((c0 * x + c1 * y) + c2 * z) + c3 * 1.
                let tr = |r: &[f64x4; 4]| ((r[0] * x + r[1] * y) + r[2] * z) + r[3];
                let (cx, cy, cz, cw) = (tr(&rows[0]), tr(&rows[1]), tr(&rows[2]), tr(&rows[3]));
                let wx = (cx / cw + one) * half * w;
                let wy = (one - cy / cw) * half * h;
                let (ux, uy) = (wx * sub, wy * sub);
                let (sx, sy) = (ux.round_ties_even(), uy.round_ties_even());
                let key = if p.orthographic {
                    ((f64x4::splat(vz.x) * x + f64x4::splat(vz.y) * y) + f64x4::splat(vz.z) * z)
                        + f64x4::splat(vz.w)
                } else {
                    one / cw
                };
                let (cx, cy, cz, cw) = (cx.to_array(), cy.to_array(), cz.to_array(), cw.to_array());
                let (sx, sy, key) = (sx.to_array(), sy.to_array(), key.to_array());
                let (ux, uy) = (ux.to_array(), uy.to_array());
                for (l, o) in out.iter_mut().enumerate() {
                    *o = VertexOut {
                        clip: [cx[l], cy[l], cz[l], cw[l]],
                        sx: sx[l],
                        sy: sy[l],
                        ix: to_fixed(sx[l]),
                        iy: to_fixed(sy[l]),
                        ux: ux[l],
                        uy: uy[l],
                        key: key[l],
                        code: outcode(&[cx[l], cy[l], cz[l], cw[l]]),
                    };
                }
            }
        },
    )
}

/// Lights vertices `start .. start + dst.len()` eight at a time, per mesh (one material
/// per batch); with `mask`, only the batches that hold a needed vertex (the batches stay
/// the same, so a lit vertex gets the same colour as without culling).
fn light<const F: u32>(
    geo: &Geometry,
    p: &FrameContext,
    start: usize,
    dst: &mut [[f32; 4]],
    back: bool,
    mask: Option<&ChunkMask>,
) {
    at_level(
        #[inline(always)]
        || {
            let end = start + dst.len();
            let mut i = start;
            while i < end {
                let mi = geo.meshes.partition_point(|m| m.end_vertex <= i);
                let mesh = &geo.meshes[mi];
                let stop = mesh.end_vertex.min(end);
                let mat = &MatX8::splat(
                    &p.materials[if back {
                        mesh.back_material
                    } else {
                        mesh.material
                    } as usize],
                );
                while i < stop {
                    if mask.is_some_and(|m| !any_bits(m, i - start, (i + 8).min(stop) - start)) {
                        i += 8;
                        continue;
                    }
                    let ld =
                        |v: &[f32]| f32x8::from_array(v[i..i + 8].try_into().unwrap_or([0.0; 8]));
                    let pos = V3 {
                        x: ld(&geo.wx),
                        y: ld(&geo.wy),
                        z: ld(&geo.wz),
                    };
                    let mut n = V3 {
                        x: ld(&geo.nx),
                        y: ld(&geo.ny),
                        z: ld(&geo.nz),
                    };
                    if back {
                        n = -n;
                    }
                    let active = (1u32 << (stop - i).min(8)) - 1;
                    let mut c =
                        super::light::shade::<F>(p.kernel, mat, pos, n, p.shadows, active, None);
                    if p.clamp {
                        c = c.at_least(f32x8::ZERO).at_most(f32x8::ONE);
                    }
                    let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
                    for l in 0..8.min(stop - i) {
                        dst[i - start + l] = [r[l], g[l], b[l], 1.0];
                    }
                    i += 8;
                }
                i = stop;
            }
        },
    )
}
