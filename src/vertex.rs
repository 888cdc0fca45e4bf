//! Vertex stage: world-space vertices (structure of arrays, built once per scene as
//! [`Geometry`]) to clip space, window coordinates snapped to 1/256 pixel and the depth key,
//! 4 vertices per f64x4 instruction; for Gouraud, the lighting equation per vertex in
//! 8-wide f32 batches. Chunks of vertices run on the thread pool.
//!
//! The transform runs in f64 with the operation order of glam's `DMat4 * DVec4` and of
//! [`Camera::window`], so the snapped coordinates are bit-identical to the reference
//! renderer's: coverage can then be compared exactly.

use glam::DMat4;
use rayon::prelude::*;

use crate::scene::Scene;
use crate::shade::{LightKernel, MatX8, MaterialF32};
use crate::shadow::Shadows;
use crate::simd::{V3, f32x8, f64x4};

/// Vertices per parallel job.
const CHUNK: usize = 4096;

/// One mesh's slice of the geometry.
#[derive(Clone, Copy, Debug)]
pub struct MeshRange {
    pub first_vertex: usize,
    pub end_vertex: usize,
    pub first_triangle: usize,
    pub end_triangle: usize,
    pub material: u32,
    pub back_material: u32,
}

/// The scene's geometry in the fast path's layout, built once per scene.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// World positions, f64 (exact transform), padded by 8 lanes.
    pub px: Vec<f64>,
    pub py: Vec<f64>,
    pub pz: Vec<f64>,
    /// World positions and unit normals, f32 (lighting), padded by 8 lanes.
    pub wx: Vec<f32>,
    pub wy: Vec<f32>,
    pub wz: Vec<f32>,
    pub nx: Vec<f32>,
    pub ny: Vec<f32>,
    pub nz: Vec<f32>,
    /// Triangles with global vertex indices, in submission order.
    pub triangles: Vec<[u32; 3]>,
    pub meshes: Vec<MeshRange>,
    pub vertex_count: usize,
}

impl Geometry {
    pub fn new(scene: &Scene) -> Geometry {
        let mut g = Geometry::default();
        for mesh in &scene.meshes {
            let base = g.px.len();
            let first_triangle = g.triangles.len();
            for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
                g.px.push(p.x);
                g.py.push(p.y);
                g.pz.push(p.z);
                g.wx.push(p.x as f32);
                g.wy.push(p.y as f32);
                g.wz.push(p.z as f32);
                g.nx.push(n.x as f32);
                g.ny.push(n.y as f32);
                g.nz.push(n.z as f32);
            }
            g.triangles
                .extend(mesh.triangles.iter().map(|t| t.map(|i| i + base as u32)));
            g.meshes.push(MeshRange {
                first_vertex: base,
                end_vertex: g.px.len(),
                first_triangle,
                end_triangle: g.triangles.len(),
                material: mesh.material,
                back_material: mesh.back_material,
            });
        }
        g.vertex_count = g.px.len();
        for v in [&mut g.px, &mut g.py, &mut g.pz] {
            v.resize(g.vertex_count + 8, 0.0);
        }
        for v in [
            &mut g.wx, &mut g.wy, &mut g.wz, &mut g.nx, &mut g.ny, &mut g.nz,
        ] {
            v.resize(g.vertex_count + 8, 0.0);
        }
        g
    }

    /// The mesh that owns global triangle `t`.
    pub fn mesh_of_triangle(&self, t: usize) -> &MeshRange {
        let i = self.meshes.partition_point(|m| m.end_triangle <= t);
        &self.meshes[i]
    }
}

/// A transformed vertex.
#[derive(Clone, Copy, Debug, Default)]
pub struct VertexOut {
    pub clip: [f64; 4],
    /// Window position snapped to 1/256 pixel, in 1/256 pixel units (integer-valued).
    pub sx: f64,
    pub sy: f64,
    /// `sx`, `sy` as integers (clamped to +-2^52; converted once per vertex, not per
    /// triangle).
    pub ix: i64,
    pub iy: i64,
    /// The window position before snapping, in 1/256 pixel units (the depth plane's,
    /// [`crate::scene::camera::key_plane`]).
    pub ux: f64,
    pub uy: f64,
    /// Depth key, larger is nearer: 1/w (perspective) or z_eye (orthographic).
    pub key: f64,
    /// [`crate::clip::outcode`] of `clip`.
    pub code: u8,
}

/// Per-frame vertex stage output, reused across frames.
#[derive(Clone, Debug, Default)]
pub struct VertexBuffers {
    pub verts: Vec<VertexOut>,
    /// Gouraud: lit (and, when clamping, clamped) colour per vertex, front and back.
    pub front: Vec<[f32; 4]>,
    pub back: Vec<[f32; 4]>,
}

/// What the vertex stage needs to know about the frame.
pub struct VertexParams<'a> {
    pub view_projection: DMat4,
    pub view: DMat4,
    pub width: u32,
    pub height: u32,
    pub orthographic: bool,
    /// Light per vertex (Gouraud).
    pub light: Option<&'a LightKernel>,
    pub two_sided: bool,
    pub clamp: bool,
    pub materials: &'a [MaterialF32],
    pub shadows: Option<&'a Shadows>,
    /// The lighting kernel's feature set ([`crate::shade::features`]).
    pub features: u32,
}

/// Runs the vertex stage over all vertices.
pub fn run(geo: &Geometry, params: &VertexParams, out: &mut VertexBuffers) {
    let n = geo.vertex_count;
    out.verts.resize(n, VertexOut::default());
    out.verts
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, dst)| transform(geo, params, c * CHUNK, dst));
    if let Some(kernel) = params.light {
        out.front.resize(n, [0.0; 4]);
        out.back
            .resize(if params.two_sided { n } else { 0 }, [0.0; 4]);
        let sides: &mut [[f32; 4]] = &mut out.back;
        if params.two_sided {
            out.front
                .par_chunks_mut(CHUNK)
                .zip(sides.par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(c, (f, b))| {
                    crate::with_kernel!(params.features, F => {
                        light::<F>(geo, params, kernel, c * CHUNK, f, false);
                        light::<F>(geo, params, kernel, c * CHUNK, b, true);
                    })
                });
        } else {
            out.front
                .par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(c, f)| {
                    crate::with_kernel!(params.features, F => light::<F>(geo, params, kernel, c * CHUNK, f, false))
                });
        }
    }
}

/// Transforms vertices `start .. start + dst.len()`, four at a time.
fn transform(geo: &Geometry, p: &VertexParams, start: usize, dst: &mut [VertexOut]) {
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
        let i = start + k * 4;
        let x = f64x4::new(geo.px[i..i + 4].try_into().unwrap_or([0.0; 4]));
        let y = f64x4::new(geo.py[i..i + 4].try_into().unwrap_or([0.0; 4]));
        let z = f64x4::new(geo.pz[i..i + 4].try_into().unwrap_or([0.0; 4]));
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
                ix: crate::setup::to_fixed(sx[l]),
                iy: crate::setup::to_fixed(sy[l]),
                ux: ux[l],
                uy: uy[l],
                key: key[l],
                code: crate::clip::outcode(&[cx[l], cy[l], cz[l], cw[l]]),
            };
        }
    }
}

/// Lights vertices `start .. start + dst.len()` eight at a time, per mesh (one material
/// per batch).
fn light<const F: u32>(
    geo: &Geometry,
    p: &VertexParams,
    kernel: &LightKernel,
    start: usize,
    dst: &mut [[f32; 4]],
    back: bool,
) {
    let end = start + dst.len();
    let mut i = start;
    while i < end {
        let mi = geo.meshes.partition_point(|m| m.end_vertex <= i);
        let mesh = &geo.meshes[mi];
        let stop = mesh.end_vertex.min(end);
        let mat = MatX8::splat(
            &p.materials[if back {
                mesh.back_material
            } else {
                mesh.material
            } as usize],
        );
        while i < stop {
            let ld = |v: &[f32]| f32x8::new(v[i..i + 8].try_into().unwrap_or([0.0; 8]));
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
            let mut c = kernel.shade_with::<F>(&mat, pos, n, p.shadows, active);
            if p.clamp {
                c = c.max(f32x8::ZERO).min(f32x8::ONE);
            }
            let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
            for l in 0..8.min(stop - i) {
                dst[i - start + l] = [r[l], g[l], b[l], 1.0];
            }
            i += 8;
        }
        i = stop;
    }
}
