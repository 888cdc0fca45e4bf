//! AOVs (arbitrary output values): per pixel of a shaded tile, what its visible surface
//! is, written by the tile job beside the colour (no second walk).
//!
//! Takes a tile's visibility buffer (setup id per sample), the setups, the scene's
//! geometry and the frame's transformed vertices ([`AovSource`]); gives, into the row's
//! [`AovRows`], each pixel's eye-space depth, world-space shading normal, mesh index and
//! triangle index (background: infinity, zero, `u32::MAX`).
//!
//! The rule, the same as the reference renderer's: a pixel shows the source triangle that
//! owns most of its samples, the uncovered samples counting as one more candidate (the
//! background); ties go to the candidate of the lowest first sample. Its depth and normal
//! are evaluated on that triangle at the pixel centre (extrapolated where the centre lies
//! outside it, as shading does), or at its first sample of the pixel where the centre's
//! eye ray meets its plane behind the eye. They come from the source triangle's clip
//! coordinates in f64 (the eye ray through the point in 2D homogeneous form, so clipped
//! triangles need no special case), not from the shading planes: the values of the
//! surface the lighting saw, to f32 rounding. Lane-free, compiled once.

use glam::DVec3;

use super::data::{AovRows, NONE, PLANE, SetupChunk, TILE, Visibility, decode};
use super::frame::{AovSource, FrameContext, TileJob};
use crate::scene::Shading;

/// What a pixel shows, once the rule has picked its triangle.
#[derive(Clone, Copy, Debug)]
struct Surface {
    depth: f32,
    normal: [f32; 3],
    mesh: u32,
    triangle: u32,
}

/// A source triangle as the AOVs need it, made once per run of pixels that show it.
struct Triangle {
    /// The setup it was made for (its key in the tile's cache).
    setup: u32,
    mesh: u32,
    local: u32,
    /// Per vertex: the cross products of the other two vertices' (x, y, w) clip
    /// coordinates (the adjugate's rows: barycentrics up to scale), the vertices' eye
    /// depths and clip w.
    adj: [DVec3; 3],
    depth: DVec3,
    w: DVec3,
    /// Vertex normals (f32 values in f64) and the face normal; turned for back faces.
    normals: [DVec3; 3],
    face: DVec3,
    flip: bool,
}

impl Triangle {
    fn new(ctx: &FrameContext, src: &AovSource, chunks: &[SetupChunk], setup: u32) -> Self {
        let (c, k) = decode(setup);
        let t = &chunks[c].tris[k];
        let g = src.geometry;
        let vs = g.triangles[t.id as usize].map(|v| v as usize);
        let hom = vs.map(|v| {
            let c = src.verts[v].clip;
            DVec3::new(c[0], c[1], c[3])
        });
        let depth = vs.map(|v| {
            let o = &src.verts[v];
            if ctx.orthographic { -o.key } else { o.clip[3] }
        });
        let f32v = |x: &[f32], y: &[f32], z: &[f32], v: usize| {
            DVec3::new(f64::from(x[v]), f64::from(y[v]), f64::from(z[v]))
        };
        let pos = vs.map(|v| f32v(&g.wx, &g.wy, &g.wz, v));
        let mesh = g
            .meshes
            .partition_point(|m| m.end_triangle <= t.id as usize);
        Triangle {
            setup,
            mesh: mesh as u32,
            local: t.id - g.meshes[mesh].first_triangle as u32,
            adj: [
                hom[1].cross(hom[2]),
                hom[2].cross(hom[0]),
                hom[0].cross(hom[1]),
            ],
            depth: DVec3::from(depth),
            w: DVec3::new(hom[0].z, hom[1].z, hom[2].z),
            normals: vs.map(|v| f32v(&g.nx, &g.ny, &g.nz, v)),
            face: crate::scene::mesh::face_normal(pos[0], pos[1], pos[2]),
            flip: t.flip,
        }
    }

    /// The perspective-correct barycentrics of the point of the triangle's plane seen at
    /// window position (x, y), and whether it lies in front of the eye.
    fn barycentrics(&self, ctx: &FrameContext, x: f64, y: f64) -> (DVec3, bool) {
        let p = DVec3::new(
            2.0 * x / f64::from(ctx.width) - 1.0,
            1.0 - 2.0 * y / f64::from(ctx.height),
            1.0,
        );
        let e = DVec3::new(self.adj[0].dot(p), self.adj[1].dot(p), self.adj[2].dot(p));
        let sum = e.x + e.y + e.z;
        let b = e / sum;
        let w = b.dot(self.w);
        (b, w > 0.0 && w.is_finite())
    }

    /// The triangle at pixel (x, y), whose first covered sample is `first`.
    fn surface(
        &self,
        ctx: &FrameContext,
        (x, y): (usize, usize),
        first: usize,
        normal: bool,
    ) -> Surface {
        let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
        let (mut b, front) = self.barycentrics(ctx, cx, cy);
        if !front {
            let (ox, oy) = ctx.offsets.pixel(first);
            b = self
                .barycentrics(ctx, cx + f64::from(ox), cy + f64::from(oy))
                .0;
        }
        let n = if !normal {
            DVec3::ZERO
        } else if ctx.shading == Shading::Flat {
            self.face
        } else {
            // Without perspective correction the shading interpolates in the window.
            let wb = if ctx.linear {
                b * self.w / b.dot(self.w)
            } else {
                b
            };
            let n = self.normals[0] * wb.x + self.normals[1] * wb.y + self.normals[2] * wb.z;
            let len = n.length();
            if len > 0.0 && len.is_finite() {
                n / len
            } else {
                self.face
            }
        };
        let n = if self.flip { -n } else { n };
        Surface {
            depth: b.dot(self.depth) as f32,
            normal: n.as_vec3().to_array(),
            mesh: self.mesh,
            triangle: self.local,
        }
    }
}

/// Tile pixel `i`'s (`y * TILE + x`) surface by the rule: the setup of the source triangle
/// that owns most samples, and its first sample; `None` for the background.
fn pick(vis: &Visibility, chunks: &[SetupChunk], samples: usize, i: usize) -> Option<(u32, usize)> {
    if samples == 1 {
        let setup = vis.ids[i];
        return (setup != NONE).then_some((setup, 0));
    }
    // Per candidate: (source id or NONE, a setup of it, first sample, count).
    let mut seen = [(NONE, NONE, 0usize, 0u32); 16];
    let mut n = 0;
    for s in 0..samples {
        let setup = vis.ids[s * PLANE + i];
        let src = if setup == NONE {
            NONE
        } else {
            let (c, k) = decode(setup);
            chunks[c].tris[k].id
        };
        match seen[..n].iter_mut().find(|e| e.0 == src) {
            Some(e) => e.3 += 1,
            None => {
                seen[n] = (src, setup, s, 1);
                n += 1;
            }
        }
    }
    // The most samples; among equals the first seen (the lowest first sample).
    let best = seen[..n]
        .iter()
        .fold(seen[0], |b, e| if e.3 > b.3 { *e } else { b });
    (best.0 != NONE).then_some((best.1, best.2))
}

/// Writes the AOVs of the tile pixels `xs` x `ys` of the tile at (`tx`, `ty`) (frame
/// pixels) from its visibility buffer `vis`; `at(x, y)` is a tile pixel's index in `rows`.
/// Out of line: inlined, it changed the code of the tile job around it (callgrind: +0.3%
/// on a frame without AOVs).
#[inline(never)]
pub fn write(
    job: &TileJob,
    src: &AovSource,
    (tx, ty): (usize, usize),
    (xs, ys): (std::ops::Range<usize>, std::ops::Range<usize>),
    vis: &Visibility,
    at: impl Fn(usize, usize) -> usize,
    rows: &mut AovRows,
) {
    let ctx = job.ctx;
    let normal = rows.normals.is_some();
    let mut last: Option<Triangle> = None;
    for y in ys {
        for x in xs.clone() {
            let surface = pick(vis, job.chunks, ctx.samples, y * TILE + x).map(|(setup, first)| {
                let tri = match last.take() {
                    Some(t) if t.setup == setup => t,
                    _ => Triangle::new(ctx, src, job.chunks, setup),
                };
                let s = tri.surface(ctx, (tx + x, ty + y), first, normal);
                last = Some(tri);
                s
            });
            put(rows, at(x, y), surface.as_ref());
        }
    }
}

/// Writes the background's AOVs at the pixels `xs` x `ys`, `at(x, y)` their indices.
/// Out of line, as [`write`].
#[inline(never)]
pub fn background(
    (xs, ys): (std::ops::Range<usize>, std::ops::Range<usize>),
    at: impl Fn(usize, usize) -> usize,
    rows: &mut AovRows,
) {
    for y in ys {
        for x in xs.clone() {
            put(rows, at(x, y), None);
        }
    }
}

/// Pixel `i`'s AOVs in `rows`: `surface`'s, or the background's.
#[inline]
fn put(rows: &mut AovRows, i: usize, surface: Option<&Surface>) {
    if let Some(d) = rows.depth.as_deref_mut() {
        d[i] = surface.map_or(f32::INFINITY, |s| s.depth);
    }
    if let Some(n) = rows.normals.as_deref_mut() {
        n[3 * i..3 * i + 3].copy_from_slice(&surface.map_or([0.0; 3], |s| s.normal));
    }
    if let Some(m) = rows.mesh_ids.as_deref_mut() {
        m[i] = surface.map_or(u32::MAX, |s| s.mesh);
    }
    if let Some(t) = rows.triangle_ids.as_deref_mut() {
        t[i] = surface.map_or(u32::MAX, |s| s.triangle);
    }
}
