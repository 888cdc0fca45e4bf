//! Binning: triangles, in fixed chunks of submission order, are clipped where needed, set
//! up and appended to per-chunk, per-tile lists. Chunks run in parallel; a tile later walks
//! chunk 0's list, then chunk 1's, ..., so the merged order is the submission order
//! whatever the thread count (the chunking depends only on the scene).

use rayon::prelude::*;

use super::data::{
    CHUNK_TRIANGLES, Class, ClipVertex, FAR, Geometry, MeshRange, NEAR, Needed, SetupChunk,
    VertexBuffers, VertexOut, to_fixed, uses_coarse,
};
use super::frame::BinParams;
use super::kernel::{LightKernel, MaterialF32, with_kernel};
use super::light::{self, MatX8};
use super::setup::{Attributes, SetupSink, classify, classify4, setup, setup_classified};
use super::shadow::Shadows;
use super::simd::{V3, at_level, f32x8, f64x4};

/// Sets up and bins every triangle into `chunks` (resized to the scene's chunk count);
/// with `visible`, only the triangles of the clusters that culling keeps (the others would
/// all be dropped here, so the setups are the same).
pub fn run(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &BinParams,
    visible: Option<Needed>,
    chunks: &mut Vec<SetupChunk>,
) {
    let n = geo.triangles.len().div_ceil(CHUNK_TRIANGLES);
    chunks.resize_with(n, SetupChunk::default);
    chunks.par_iter_mut().enumerate().for_each(|(c, chunk)| {
        at_level(
            #[inline(always)]
            || {
                chunk.tris.clear();
                chunk.planes.clear();
                chunk.big.clear();
                chunk.large.clear();
                chunk.coarse.clear();
                chunk.bins.resize_with(p.tiles, Vec::new);
                for b in &mut chunk.bins {
                    b.clear();
                }
                let start = c * CHUNK_TRIANGLES;
                let end = (start + CHUNK_TRIANGLES).min(geo.triangles.len());
                // The runs of triangles to bin: the chunk, or its visible clusters (one call site
                // of bin_range, so that it inlines as the loop did).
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
                    bin_range(geo, vb, p, chunk, t0, t1);
                }
                if let Some((kernel, clamp)) = p.flat {
                    with_kernel!(p.features, F => light_flat::<F>(chunk, kernel, p.materials, clamp, p.shadows));
                }
            },
        )
    });
}

/// Clips, sets up and bins triangles `start .. end` (of one chunk) into `chunk`.
#[inline]
fn bin_range(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &BinParams,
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
                    if !bin_group(geo, vb, p, chunk, t, mesh) {
                        for k in t..t + 4 {
                            bin_one(geo, vb, p, chunk, k, mesh);
                        }
                    }
                    t += 4;
                } else {
                    bin_one(geo, vb, p, chunk, t, mesh);
                    t += 1;
                }
            }
        },
    )
}

/// Bins triangles `t .. t + 4` (of `mesh`, none needing clipping) with one [`classify4`];
/// returns false, having done nothing, where one of them needs clipping.
#[inline(always)]
fn bin_group(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &BinParams,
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
    // The lanes still in after the outcodes (as in `bin_one`): all four where no vertex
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
    if p.setup.msaa {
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
    let c4 = classify4(&p.setup, xs, ys);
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
            match classify(
                &p.setup,
                [v[0].ix, v[1].ix, v[2].ix],
                [v[0].iy, v[1].iy, v[2].iy],
            ) {
                Some(c) => c,
                None => continue,
            }
        };
        bin_unclipped(geo, vb, p, chunk, (t + l, mesh), tris[l], v, class);
    }
    true
}

/// Sets up triangle `t` of `mesh` (vertices `v`, at `idx` in the mesh's buffers), which
/// needs no clipping and which `classify` keeps as `class`, straight from the vertex
/// stage's output and the mesh's buffers (nothing copied), and bins it.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn bin_unclipped(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &BinParams,
    chunk: &mut SetupChunk,
    (t, mesh): (usize, &MeshRange),
    idx: [u32; 3],
    v: [&VertexOut; 3],
    class: Class,
) {
    let from = chunk.tris.len();
    let mut sink = SetupSink {
        tris: &mut chunk.tris,
        planes: &mut chunk.planes,
        big: &mut chunk.big,
    };
    let attrs = Source { geo, vb, idx };
    setup_classified(
        &p.setup,
        class,
        t as u32,
        mesh.material,
        mesh.back_material,
        v,
        &attrs,
        &mut sink,
    );
    let [x0, y0, x1, y1] = class.bounds;
    bin_box(chunk, from, Box4 { x0, y0, x1, y1 }, p);
}

/// Clips, sets up and bins triangle `t` (of `mesh`) into `chunk`.
#[inline(always)]
fn bin_one(
    geo: &Geometry,
    vb: &VertexBuffers,
    p: &BinParams,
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
        if let Some(class) = classify(
            &p.setup,
            [v[0].ix, v[1].ix, v[2].ix],
            [v[0].iy, v[1].iy, v[2].iy],
        ) {
            bin_unclipped(geo, vb, p, chunk, (t, mesh), idx, v, class);
        }
        return;
    }
    let from = chunk.tris.len();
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
        setup(
            &p.setup,
            t as u32,
            mesh.material,
            mesh.back_material,
            [&fan[0], &fan[k], &fan[k + 1]],
            &attrs,
            &mut sink,
        );
    }
    if chunk.tris.len() > from {
        bin(chunk, from, p);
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

/// A setup's pixel box.
#[derive(Clone, Copy)]
struct Box4 {
    x0: i32,
    y0: i32,
    x1: i32,
    y1: i32,
}

/// Appends setups `from ..` to the lists of the tiles their pixel boxes touch, and notes
/// their large boxes ([`bin_box`]).
#[inline(always)]
fn bin(chunk: &mut SetupChunk, from: usize, p: &BinParams) {
    for i in from..chunk.tris.len() {
        let t = &chunk.tris[i];
        let b = Box4 {
            x0: t.x0,
            y0: t.y0,
            x1: t.x1,
            y1: t.y1,
        };
        bin_box(chunk, i, b, p);
    }
}

/// Appends setup `i`, whose pixel box is `t`, to the lists of the tiles the box touches;
/// records the tiles where it uses the coarse depth test and the tiles its box holds whole.
#[inline(always)]
fn bin_box(chunk: &mut SetupChunk, i: usize, t: Box4, p: &BinParams) {
    let s = p.tile_shift;
    // Most triangles of a dense mesh lie in one tile: one list, no loops.
    let (tx0, ty0) = (t.x0 >> s, t.y0 >> s);
    if tx0 == t.x1 >> s && ty0 == t.y1 >> s {
        chunk.bins[(ty0 * p.tiles_x + tx0) as usize].push(i as u32);
    } else {
        for ty in (t.y0 >> s)..=(t.y1 >> s) {
            for tx in (t.x0 >> s)..=(t.x1 >> s) {
                chunk.bins[(ty * p.tiles_x + tx) as usize].push(i as u32);
            }
        }
    }
    if uses_coarse(t.x1 - t.x0 + 1, t.y1 - t.y0 + 1) {
        note_large(chunk, i, t, p);
    }
}

/// [`bin_box`]'s large boxes: the tiles where the box's part uses the coarse depth test,
/// and the tiles it holds whole.
#[inline(never)]
fn note_large(chunk: &mut SetupChunk, i: usize, t: Box4, p: &BinParams) {
    at_level(
        #[inline(always)]
        || {
            let shift = p.tile_shift;
            let tile = 1i32 << shift;
            let (w, h) = (p.width as i32, p.height as i32);
            // The tiles where the box's part uses the coarse depth test.
            for ty in (t.y0 >> shift)..=(t.y1 >> shift) {
                let bh = t.y1.min((ty << shift) + tile - 1) - t.y0.max(ty << shift) + 1;
                for tx in (t.x0 >> shift)..=(t.x1 >> shift) {
                    let bw = t.x1.min((tx << shift) + tile - 1) - t.x0.max(tx << shift) + 1;
                    if uses_coarse(bw, bh) {
                        chunk.coarse.push(((ty * p.tiles_x + tx) as u32, i as u32));
                    }
                }
            }
            if (t.x1 - t.x0 + 1 < tile && t.x1 < w - 1) || (t.y1 - t.y0 + 1 < tile && t.y1 < h - 1)
            {
                return;
            }
            // Tiles [a, b] along an axis whose span [a 64, min(a 64 + 63, size - 1)] lies in
            // [lo, hi].
            let span = |lo: i32, hi: i32, size: i32| {
                let a = (lo + tile - 1) >> shift;
                let b = if hi >= size - 1 {
                    (size - 1) >> shift
                } else {
                    ((hi + 1) >> shift) - 1
                };
                (a, b)
            };
            let (tx0, tx1) = span(t.x0, t.x1, w);
            let (ty0, ty1) = span(t.y0, t.y1, h);
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    chunk.large.push(((ty * p.tiles_x + tx) as u32, i as u32));
                }
            }
        },
    )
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

/// Flat: replaces each setup's [centroid, face normal] by [colour, -], 8 triangles per batch.
fn light_flat<const F: u32>(
    chunk: &mut SetupChunk,
    kernel: &LightKernel,
    materials: &[MaterialF32],
    clamp: bool,
    shadows: Option<&Shadows>,
) {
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
                let m = MatX8::gather(materials, &ids);
                let mut c = light::shade::<F>(
                    kernel,
                    &m,
                    v3(p),
                    v3(nn),
                    shadows,
                    (1u32 << lanes) - 1,
                    None,
                );
                if clamp {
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
