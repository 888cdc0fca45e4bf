//! The chunk job: one chunk of triangles (a run of [`CHUNK_TRIANGLES`] of submission
//! order) through the stages before the tiles, top to bottom: each triangle clipped where
//! it needs it (`super::clip`) and set up (`super::setup`), the chunk's flat colours lit
//! ([`setup::light_flat`]), then its setups binned (`super::binner`). Chunks run in
//! parallel.
//!
//! Takes the vertex stage's output, the geometry's triangles and the frame's
//! [`FrameContext`]; gives each chunk's [`SetupChunk`]: its setups, planes and tile lists.
//! The walk reads the vertex buffers in place: a triangle that needs no clipping is
//! dropped by its outcodes or [`classify`] before any attribute is read, and set up from
//! the mesh's buffers with nothing copied. Compiled once per SIMD level, like the stages
//! it drives.

use rayon::prelude::*;

use super::binner;
use super::data::{
    CHUNK_TRIANGLES, Class, ClipVertex, FAR, Geometry, MeshRange, NEAR, Needed, SetupChunk,
    VertexBuffers, VertexOut, to_fixed,
};
use super::frame::FrameContext;
use super::setup::{self, Attributes, SetupSink, classify, classify4, setup_classified};
use super::simd::{at_level, f64x4};
use crate::scene::Shading;

/// Runs the chunk job of every chunk into `chunks` (resized to the scene's chunk count);
/// with `visible`, only over the triangles of the clusters that culling keeps (the others
/// would all be dropped by setup, so the setups are the same).
pub fn run(
    geo: &Geometry,
    vb: &VertexBuffers,
    ctx: &FrameContext,
    visible: Option<Needed>,
    chunks: &mut Vec<SetupChunk>,
) {
    let n = geo.triangles.len().div_ceil(CHUNK_TRIANGLES);
    chunks.resize_with(n, SetupChunk::default);
    chunks
        .par_iter_mut()
        .enumerate()
        .for_each(|(c, chunk)| job(geo, vb, ctx, visible, c, chunk));
}

/// Chunk `c`: clip -> setup, light flat, bin.
fn job(
    geo: &Geometry,
    vb: &VertexBuffers,
    ctx: &FrameContext,
    visible: Option<Needed>,
    c: usize,
    chunk: &mut SetupChunk,
) {
    at_level(
        #[inline(always)]
        || {
            chunk.tris.clear();
            chunk.planes.clear();
            chunk.big.clear();
            let start = c * CHUNK_TRIANGLES;
            let end = (start + CHUNK_TRIANGLES).min(geo.triangles.len());
            // The runs of triangles to set up: the chunk, or its visible clusters (one call
            // site of set_up_range, so that it inlines as the loop did).
            let (mut k, kend) = match visible {
                Some(nd) => (
                    nd.clusters.chunk_first[c] as usize,
                    nd.clusters.chunk_first[c + 1] as usize,
                ),
                None => (0, 1),
            };
            while k < kend {
                let (t0, t1) = match visible {
                    Some(nd) => {
                        let cl = &nd.clusters.list[k];
                        k += 1;
                        if nd.visible[k - 1] == 0 {
                            continue;
                        }
                        (cl.first_triangle as usize, cl.end_triangle as usize)
                    }
                    None => {
                        k = kend;
                        (start, end)
                    }
                };
                set_up_range(geo, vb, ctx, chunk, t0, t1);
            }
            if ctx.shading == Shading::Flat {
                setup::light_flat(ctx, chunk);
            }
            binner::bin(ctx, chunk);
        },
    )
}

/// Clips where needed and sets up triangles `start .. end` (of one chunk) into `chunk`.
#[inline]
fn set_up_range(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &FrameContext,
    chunk: &mut SetupChunk,
    start: usize,
    end: usize,
) {
    at_level(
        #[inline(always)]
        || {
            let mut mesh = geo.mesh_of_triangle(start);
            let mut t = start;
            while t < end {
                if t >= mesh.end_triangle {
                    mesh = geo.mesh_of_triangle(t);
                }
                // Four triangles of one mesh at a time, classified in f64x4 lanes; a group where
                // one needs clipping goes one triangle at a time.
                if t + 4 <= end.min(mesh.end_triangle) {
                    if !set_up_four(geo, vb, p, chunk, t, mesh) {
                        for k in t..t + 4 {
                            set_up_one(geo, vb, p, chunk, k, mesh);
                        }
                    }
                    t += 4;
                } else {
                    set_up_one(geo, vb, p, chunk, t, mesh);
                    t += 1;
                }
            }
        },
    )
}

/// Sets up triangles `t .. t + 4` (of `mesh`, none needing clipping) with one [`classify4`];
/// returns false, having done nothing, where one of them needs clipping.
#[inline(always)]
fn set_up_four(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &FrameContext,
    chunk: &mut SetupChunk,
    t: usize,
    mesh: &MeshRange,
) -> bool {
    let tris: &[[u32; 3]; 4] = geo.triangles[t..t + 4].try_into().expect("4 triangles");
    let vert = |l: usize, k: usize| &vb.verts[tris[l][k] as usize];
    let v: [[&VertexOut; 3]; 4] = [
        [vert(0, 0), vert(0, 1), vert(0, 2)],
        [vert(1, 0), vert(1, 1), vert(1, 2)],
        [vert(2, 0), vert(2, 1), vert(2, 2)],
        [vert(3, 0), vert(3, 1), vert(3, 2)],
    ];
    // The lanes still in after the outcodes (as in `set_up_one`): all four where no vertex
    // has a bit set.
    let or = v
        .iter()
        .fold(0, |a, v| a | v[0].code | v[1].code | v[2].code);
    let mut live = if or == 0 { 0xf } else { 0 };
    for (l, v) in v.iter().enumerate().filter(|_| or != 0) {
        let codes = [v[0].code, v[1].code, v[2].code];
        if codes[0] & codes[1] & codes[2] & (NEAR | FAR) != 0 {
            continue;
        }
        if codes[0] | codes[1] | codes[2] != 0 {
            return false;
        }
        live |= 1 << l;
    }
    // All three vertices beyond one side plane (w > 0: no vertex beyond near or far)
    // puts the snapped positions at or beyond that edge of the window (the window
    // transform rounds monotonically and maps x = w, y = -w exactly onto the edge), where
    // no pixel centre lies within the box: `classify` drops the triangle anyway. Only
    // the multisample margin can keep such a box, so only then is `outside_xy` asked.
    if p.msaa() {
        for (l, v) in v.iter().enumerate() {
            if live >> l & 1 != 0 && outside_xy(v) {
                live &= !(1 << l);
            }
        }
    }
    // The snapped positions as f64 (integer-valued; `ix`, `iy` where `classify4` is sure).
    let mut xs = [f64x4::ZERO; 3];
    let mut ys = [f64x4::ZERO; 3];
    for k in 0..3 {
        xs[k] = f64x4::from_array([v[0][k].sx, v[1][k].sx, v[2][k].sx, v[3][k].sx]);
        ys[k] = f64x4::from_array([v[0][k].sy, v[1][k].sy, v[2][k].sy, v[3][k].sy]);
    }
    let c4 = classify4(p, xs, ys);
    // The lanes to set up, in order: those classify4 keeps, and those it leaves to
    // classify.
    let mut todo = live & (c4.keep | !c4.sure);
    while todo != 0 {
        let l = todo.trailing_zeros() as usize;
        todo &= todo - 1;
        let v = v[l];
        let class = if c4.sure >> l & 1 != 0 {
            c4.class(l)
        } else {
            match classify(p, [v[0].ix, v[1].ix, v[2].ix], [v[0].iy, v[1].iy, v[2].iy]) {
                Some(c) => c,
                None => continue,
            }
        };
        set_up_unclipped(geo, vb, p, chunk, (t + l, mesh), tris[l], v, class);
    }
    true
}

/// Sets up triangle `t` of `mesh` (vertices `v`, at `idx` in the mesh's buffers), which
/// needs no clipping and which `classify` keeps as `class`, straight from the vertex
/// stage's output and the mesh's buffers (nothing copied).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn set_up_unclipped(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &FrameContext,
    chunk: &mut SetupChunk,
    (t, mesh): (usize, &MeshRange),
    idx: [u32; 3],
    v: [&VertexOut; 3],
    class: Class,
) {
    let mut sink = SetupSink {
        tris: &mut chunk.tris,
        planes: &mut chunk.planes,
        big: &mut chunk.big,
    };
    let attrs = Source { geo, vb, idx };
    setup_classified(
        p,
        class,
        t as u32,
        mesh.material,
        mesh.back_material,
        v,
        &attrs,
        &mut sink,
    );
}

/// Clips where needed and sets up triangle `t` (of `mesh`) into `chunk`.
#[inline(always)]
fn set_up_one(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &FrameContext,
    chunk: &mut SetupChunk,
    t: usize,
    mesh: &MeshRange,
) {
    let idx = geo.triangles[t];
    let v = idx.map(|i| &vb.verts[i as usize]);
    let codes = [v[0].code, v[1].code, v[2].code];
    if codes[0] & codes[1] & codes[2] & (NEAR | FAR) != 0 {
        return;
    }
    let any = codes[0] | codes[1] | codes[2];
    // With no vertex beyond near or far, w > 0 everywhere and the side planes
    // reject exactly.
    if any & (NEAR | FAR) == 0 && outside_xy(&v) {
        return;
    }
    if any == 0 {
        // No clipping: classified before anything else is read.
        if let Some(class) = classify(p, [v[0].ix, v[1].ix, v[2].ix], [v[0].iy, v[1].iy, v[2].iy]) {
            set_up_unclipped(geo, vb, p, chunk, (t, mesh), idx, v, class);
        }
        return;
    }
    let mut sink = SetupSink {
        tris: &mut chunk.tris,
        planes: &mut chunk.planes,
        big: &mut chunk.big,
    };
    let cv = |k: usize| clip_vertex(geo, vb, idx[k] as usize, v[k]);
    let orig = [cv(0), cv(1), cv(2)];
    let poly = chunk.clipper.clip(orig, any);
    let count = poly.len().min(8);
    if count < 3 {
        return;
    }
    let fan: [VertexOut; 8] = std::array::from_fn(|k| {
        let pv = &poly[k.min(count - 1)];
        let (wx, wy) =
            crate::scene::Camera::window(glam::DVec4::from_array(pv.clip), p.width, p.height);
        let (sx, sy) = (
            crate::scene::Camera::snap(wx),
            crate::scene::Camera::snap(wy),
        );
        VertexOut {
            clip: pv.clip,
            sx,
            sy,
            ix: to_fixed(sx),
            iy: to_fixed(sy),
            ux: wx * 256.0,
            uy: wy * 256.0,
            key: if p.orthographic {
                pv.key
            } else {
                1.0 / pv.clip[3]
            },
            code: 0,
        }
    });
    for k in 1..count - 1 {
        let attrs = Piece {
            v: [&poly[0], &poly[k], &poly[k + 1]],
            orig: &orig,
        };
        setup::setup(
            p,
            t as u32,
            mesh.material,
            mesh.back_material,
            [&fan[0], &fan[k], &fan[k + 1]],
            &attrs,
            &mut sink,
        );
    }
}

/// The attributes of a triangle that needs no clipping: its vertices in the mesh's
/// buffers (`idx`) and the vertex stage's colours.
struct Source<'a> {
    geo: &'a Geometry,
    vb: &'a VertexBuffers,
    idx: [u32; 3],
}

impl Attributes for Source<'_> {
    #[inline(always)]
    fn colour(&self, k: usize, back: bool) -> [f32; 3] {
        let b = if back { &self.vb.back } else { &self.vb.front };
        b.get(self.idx[k] as usize)
            .map_or([0.0; 3], |c| [c[0], c[1], c[2]])
    }
    #[inline(always)]
    fn colour4(&self, k: usize, back: bool) -> [f32; 4] {
        let b = if back { &self.vb.back } else { &self.vb.front };
        b.get(self.idx[k] as usize).copied().unwrap_or([0.0; 4])
    }
    #[inline(always)]
    fn normal(&self, k: usize) -> [f32; 3] {
        let (g, i) = (self.geo, self.idx[k] as usize);
        [g.nx[i], g.ny[i], g.nz[i]]
    }
    #[inline(always)]
    fn position(&self, k: usize) -> [f32; 3] {
        let (g, i) = (self.geo, self.idx[k] as usize);
        [g.wx[i], g.wy[i], g.wz[i]]
    }
    #[inline(always)]
    fn source(&self) -> [[f32; 3]; 3] {
        [0, 1, 2].map(|k| self.position(k))
    }
}

/// The attributes of one triangle of a clipped polygon's fan: its three vertices, and the
/// source triangle it was clipped from.
struct Piece<'a> {
    v: [&'a ClipVertex; 3],
    orig: &'a [ClipVertex; 3],
}

impl Attributes for Piece<'_> {
    fn colour(&self, k: usize, back: bool) -> [f32; 3] {
        if back {
            self.v[k].back
        } else {
            self.v[k].front
        }
    }
    fn normal(&self, k: usize) -> [f32; 3] {
        self.v[k].normal
    }
    fn position(&self, k: usize) -> [f32; 3] {
        self.v[k].pos
    }
    fn source(&self) -> [[f32; 3]; 3] {
        self.orig.each_ref().map(|v| v.pos)
    }
}

/// All three vertices beyond one side plane (only valid when none needs clipping, so w > 0).
fn outside_xy(v: &[&VertexOut; 3]) -> bool {
    let all = |f: &dyn Fn(&[f64; 4]) -> bool| f(&v[0].clip) && f(&v[1].clip) && f(&v[2].clip);
    all(&|c| c[0] > c[3])
        || all(&|c| c[0] < -c[3])
        || all(&|c| c[1] > c[3])
        || all(&|c| c[1] < -c[3])
}

#[inline(always)]
fn clip_vertex(geo: &Geometry, vb: &VertexBuffers, i: usize, v: &VertexOut) -> ClipVertex {
    let col = |b: &Vec<[f32; 4]>| b.get(i).map_or([0.0; 3], |c| [c[0], c[1], c[2]]);
    ClipVertex {
        clip: v.clip,
        key: v.key,
        pos: [geo.wx[i], geo.wy[i], geo.wz[i]],
        normal: [geo.nx[i], geo.ny[i], geo.nz[i]],
        front: col(&vb.front),
        back: col(&vb.back),
    }
}
