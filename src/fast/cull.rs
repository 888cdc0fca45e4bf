//! Cluster culling: the scene's triangles, split once per scene into clusters of
//! consecutive triangles (submission order is kept), each with world-space bounds; per
//! frame a cluster wholly outside the view frustum, or (with `cull`) one whose every
//! triangle faces the culled way, is dropped before any per-triangle work: its triangles
//! are not set up and the vertices only it uses are neither transformed nor lit.
//!
//! Culling is exact: a cluster is dropped only where the chunk job would drop every one of
//! its triangles anyway (by outcodes or in setup), so images and coverage are the same
//! with culling off.
//! - Frustum: the cluster's box is beyond one clip plane (x, y = +-w, near, far) by a
//!   relative margin far above the rounding of the vertex stage, so the chunk job's own test
//!   on each computed vertex says the same.
//! - Facing: setup decides facing from the sign of the snapped screen-space area. A
//!   cluster is dropped only where the exact area of every triangle has the culled sign
//!   and a magnitude that the snap (at most half a unit of 1/256 pixel per coordinate) and
//!   the rounding of the transform cannot flip; see [`View::facing_culls`]. Only clusters
//!   wholly inside near, far and the guard band qualify (their triangles are never
//!   clipped).
//!
//! Why clusters and not a BVH (obvhs, as the shadows use): the chunk job walks triangles in
//! submission order (ties go to the first submitted), so what culling has to give it is a
//! verdict per run of consecutive triangles. A flat array of clusters, tested in parallel
//! in one linear pass, gives exactly that; at 128 triangles a cluster, the million-triangle
//! stress scene has about 10^4 of them and the whole test takes a fraction of a
//! millisecond, so a hierarchy over them would save little and cost a traversal order that
//! has to be undone.

use glam::{DMat3, DVec3, DVec4};
use rayon::prelude::*;

use super::data::{
    CHUNK_TRIANGLES, CLUSTER_TRIANGLES, Cluster, Clusters, CullStats, Geometry, VERTEX_CHUNK,
};
use crate::scene::{Camera, Cull};

/// A cluster closes early for a normal far from its mean (see [`SPLIT_COS`]) only once it
/// holds this many triangles: below that the test per cluster would cost more than the
/// triangles it may drop (a 64-segment sphere ring splits at 16 anyway).
const CLUSTER_MIN: usize = 16;

/// Clusters per group: a group's box is tested first, and only a group that straddles
/// the frustum has its clusters tested one by one.
pub const GROUP: usize = 32;

/// When facing culling can apply, a cluster also closes before a triangle whose normal is
/// further than this (cosine) from the cluster's mean normal, so that normal cones stay
/// narrow enough to be useful (a 64-segment sphere ring splits into 45-degree pieces).
const SPLIT_COS: f64 = 0.92; // about 23 degrees

/// Relative margin of the plane tests: far above the f64 rounding of the vertex transform
/// (a few ulp), far below anything a picture could show.
const PLANE_MARGIN: f64 = 1e-9;

/// Facing culling needs |x|, |y| <= this * w over the cluster, so that the f64 rounding of
/// the window mapping stays below 1/100 unit of 1/256 pixel.
const SCREEN_LIMIT: f64 = 1_048_576.0; // 2^20

/// Largest difference of two snapped coordinates from their exact values' difference
/// (units of 1/256 pixel): 2 x (1/2 snap + 1/100 rounding), with room to spare.
const SNAP_D: f64 = 1.05;

fn pos(geo: &Geometry, i: u32) -> DVec3 {
    let i = i as usize;
    DVec3::new(geo.px[i], geo.py[i], geo.pz[i])
}

/// A triangle's normal (not normalised), or `None` where its direction is not reliable
/// to well within a microradian (zero area, a sliver, non-finite).
fn reliable_normal(p: [DVec3; 3]) -> Option<DVec3> {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let n = e1.cross(e2);
    let len = n.length();
    (len.is_finite() && len > 1e-6 * e1.length() * e2.length()).then_some(n)
}

impl Clusters {
    /// Splits every mesh into clusters; with `cull` other than none also builds normal
    /// cones (and keeps them narrow).
    pub fn new(geo: &Geometry, cull: Cull) -> Clusters {
        let cones = cull != Cull::None;
        // Clusters never cross a chunk of triangles: build each chunk's in parallel.
        let per_chunk: Vec<Vec<Cluster>> = (0..geo.triangles.len().div_ceil(CHUNK_TRIANGLES))
            .into_par_iter()
            .map(|c| {
                let (start, end) = (
                    c * CHUNK_TRIANGLES,
                    ((c + 1) * CHUNK_TRIANGLES).min(geo.triangles.len()),
                );
                let mut out = Vec::new();
                let mut normals = Vec::with_capacity(CLUSTER_TRIANGLES);
                let first = geo.meshes.partition_point(|m| m.end_triangle <= start);
                for mesh in geo.meshes[first..]
                    .iter()
                    .take_while(|m| m.first_triangle < end)
                {
                    let (a, b) = (mesh.first_triangle.max(start), mesh.end_triangle.min(end));
                    split(geo, a, b, cones, &mut normals, &mut out);
                }
                out
            })
            .collect();
        let list: Vec<Cluster> = per_chunk.into_iter().flatten().collect();
        let chunks = geo.triangles.len().div_ceil(CHUNK_TRIANGLES);
        let mut chunk_first = Vec::with_capacity(chunks + 1);
        for c in 0..=chunks {
            chunk_first.push(
                list.partition_point(|k| (k.first_triangle as usize) < c * CHUNK_TRIANGLES) as u32,
            );
        }
        // Vertex chunks -> clusters (CSR, by counting).
        let vchunks = geo.vertex_count.div_ceil(VERTEX_CHUNK);
        let span = |k: &Cluster| {
            let a = k.first_vertex as usize / VERTEX_CHUNK;
            let b = (k.end_vertex as usize).saturating_sub(1) / VERTEX_CHUNK;
            (a, b.max(a))
        };
        let mut count = vec![0u32; vchunks + 1];
        for k in list.iter().filter(|k| k.end_vertex > k.first_vertex) {
            let (a, b) = span(k);
            for c in &mut count[a..=b.min(vchunks.saturating_sub(1))] {
                *c += 1;
            }
        }
        let mut vchunk_first = Vec::with_capacity(vchunks + 1);
        let mut acc = 0u32;
        for c in &count[..vchunks] {
            vchunk_first.push(acc);
            acc += c;
        }
        vchunk_first.push(acc);
        let mut fill = vchunk_first.clone();
        let mut vchunk_list = vec![0u32; acc as usize];
        for (i, k) in list.iter().enumerate() {
            if k.end_vertex > k.first_vertex {
                let (a, b) = span(k);
                for c in a..=b.min(vchunks.saturating_sub(1)) {
                    vchunk_list[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        let groups = list
            .chunks(GROUP)
            .map(|g| {
                let lo = g
                    .iter()
                    .fold(DVec3::INFINITY, |a, k| a.min(k.center - k.half));
                let hi = g
                    .iter()
                    .fold(DVec3::NEG_INFINITY, |a, k| a.max(k.center + k.half));
                let center = (lo + hi) * 0.5;
                (center, (hi - center).max(center - lo) * (1.0 + 1e-12))
            })
            .collect();
        Clusters {
            list,
            groups,
            chunk_first,
            vchunk_first,
            vchunk_list,
            cones,
        }
    }
}

/// Splits triangles `start .. end` (of one mesh, within one chunk of triangles) into clusters.
fn split(
    geo: &Geometry,
    start: usize,
    end: usize,
    cones: bool,
    normals: &mut Vec<DVec3>,
    out: &mut Vec<Cluster>,
) {
    let mut t = start;
    while t < end {
        let limit = end.min(t + CLUSTER_TRIANGLES);
        let first = t;
        let mut b = Bounds::default();
        let mut sum = DVec3::ZERO;
        normals.clear();
        while t < limit {
            let idx = geo.triangles[t];
            let p = idx.map(|i| pos(geo, i));
            let n = reliable_normal(p);
            if cones && let Some(n) = n {
                let u = n.normalize();
                if t - first >= CLUSTER_MIN
                    && sum != DVec3::ZERO
                    && u.dot(sum) < SPLIT_COS * sum.length()
                {
                    break;
                }
                sum += u;
                normals.push(u);
            }
            b.add(idx, p, n);
            t += 1;
        }
        out.push(b.cluster(first, t, cones.then_some((sum, &normals[..]))));
    }
}

/// The bounds of a cluster as its triangles are added.
struct Bounds {
    lo: DVec3,
    hi: DVec3,
    v0: u32,
    v1: u32,
    max_edge: f64,
    min_area2: f64,
}

impl Default for Bounds {
    fn default() -> Bounds {
        Bounds {
            lo: DVec3::INFINITY,
            hi: DVec3::NEG_INFINITY,
            v0: u32::MAX,
            v1: 0,
            max_edge: 0.0,
            min_area2: f64::INFINITY,
        }
    }
}

impl Bounds {
    /// Adds a triangle: its vertex indices, positions and (reliable) normal.
    fn add(&mut self, idx: [u32; 3], p: [DVec3; 3], n: Option<DVec3>) {
        for (&i, q) in idx.iter().zip(&p) {
            self.lo = self.lo.min(*q);
            self.hi = self.hi.max(*q);
            self.v0 = self.v0.min(i);
            self.v1 = self.v1.max(i + 1);
        }
        for k in 0..3 {
            self.max_edge = self.max_edge.max((p[(k + 1) % 3] - p[k]).length());
        }
        self.min_area2 = self.min_area2.min(n.map_or(0.0, |n| n.length()));
    }

    /// The cluster of triangles `start .. end`; `cone`: the sum of their unit normals and
    /// the normals (facing culling).
    fn cluster(&self, start: usize, end: usize, cone: Option<(DVec3, &[DVec3])>) -> Cluster {
        let (lo, hi) = (self.lo, self.hi);
        let center = (lo + hi) * 0.5;
        // Rounded outwards: the box [center - half, center + half] holds [lo, hi].
        let half = (hi - center).max(center - lo) * (1.0 + 1e-12);
        let (mut axis, mut cone_cos) = (DVec3::ZERO, -1.0f64);
        if let Some((sum, normals)) = cone.filter(|c| c.0 != DVec3::ZERO && self.min_area2 > 0.0) {
            axis = sum.normalize();
            cone_cos = normals.iter().fold(1.0f64, |c, n| c.min(n.dot(axis)));
            // Widen by a microradian for the rounding of the normals.
            cone_cos = (cone_cos.clamp(-1.0, 1.0).acos() + 1e-6).cos();
        }
        let ok = cone_cos > 0.0
            && self.min_area2.is_finite()
            && self.max_edge.is_finite()
            && axis.is_finite();
        Cluster {
            first_triangle: start as u32,
            end_triangle: end as u32,
            first_vertex: if self.v1 > self.v0 { self.v0 } else { 0 },
            end_vertex: self.v1,
            center,
            half,
            axis,
            cone_cos: if ok { cone_cos } else { -1.0 },
            cone_sin: if ok {
                (1.0 - cone_cos * cone_cos).max(0.0).sqrt()
            } else {
                1.0
            },
            min_area2: if ok {
                self.min_area2 * (1.0 - 1e-9)
            } else {
                0.0
            },
            max_edge: self.max_edge * (1.0 + 1e-9),
        }
    }
}

/// What a frame's culling needs from the camera.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// Rows of the view-projection matrix (x, y, z, w) as affine functions of world space.
    rows: [DVec4; 4],
    /// Inside where >= 0: w - x, w + x, w - y, w + y, w + z (near), w - z (far).
    planes: [DVec4; 6],
    width: f64,
    height: f64,
    facing: Option<Facing>,
}

#[derive(Clone, Copy, Debug)]
struct Facing {
    /// +1: front faces are culled, -1: back faces.
    sigma: f64,
    kind: Projection,
}

#[derive(Clone, Copy, Debug)]
enum Projection {
    /// The exact centre of projection of the f64 matrix and det of its (x, y, w) block:
    /// a triangle is front-facing where det (p0 - eye) . n > 0.
    Perspective { eye: DVec3, det: f64 },
    /// Front-facing where f . n > 0 (f = x row cross y row).
    Orthographic { f: DVec3 },
}

/// a > b, false where either is NaN (a test that must fail safe).
#[inline]
fn above(a: f64, b: f64) -> bool {
    a > b
}

/// Affine function `p` at the box (centre, half): (centre value, radius, magnitude).
#[inline]
fn eval(p: DVec4, c: DVec3, h: DVec3) -> (f64, f64, f64) {
    let n = p.truncate();
    let v = n.dot(c) + p.w;
    let r = n.abs().dot(h);
    let mag = n.abs().dot(c.abs()) + p.w.abs() + r;
    (v, r, mag)
}

impl View {
    pub fn new(camera: &Camera, width: u32, height: u32, cull: Cull) -> View {
        let m = camera.view_projection(width, height);
        let rows = [m.row(0), m.row(1), m.row(2), m.row(3)];
        let [x, y, z, w] = rows;
        let planes = [w - x, w + x, w - y, w + y, w + z, w - z];
        let sigma = match cull {
            Cull::Back => Some(-1.0),
            Cull::Front => Some(1.0),
            Cull::None => None,
        };
        let facing = sigma.and_then(|sigma| {
            let kind = if camera.is_orthographic() {
                Projection::Orthographic {
                    f: x.truncate().cross(y.truncate()),
                }
            } else {
                let r3 = DMat3::from_cols(x.truncate(), y.truncate(), w.truncate()).transpose();
                let det = r3.determinant();
                let eye = -(r3.inverse() * DVec3::new(x.w, y.w, w.w));
                if !(det.is_finite() && det != 0.0 && eye.is_finite()) {
                    return None;
                }
                Projection::Perspective { eye, det }
            };
            Some(Facing { sigma, kind })
        });
        View {
            rows,
            planes,
            width: f64::from(width),
            height: f64::from(height),
            facing,
        }
    }

    /// Whether the box (centre, half extents) is wholly beyond one plane of the view
    /// frustum.
    #[inline]
    pub fn outside(&self, center: DVec3, half: DVec3) -> bool {
        self.planes.iter().any(|&p| {
            let (v, r, mag) = eval(p, center, half);
            v + r < -PLANE_MARGIN * mag
        })
    }

    /// Whether the box is wholly inside every plane of the view frustum.
    #[inline]
    pub fn inside(&self, center: DVec3, half: DVec3) -> bool {
        self.planes.iter().all(|&p| {
            let (v, r, mag) = eval(p, center, half);
            v - r > PLANE_MARGIN * mag
        })
    }

    /// Whether every triangle of the cluster faces the culled way with an exact screen
    /// area that snapping cannot bring to zero or flip.
    ///
    /// The snapped doubled area A' of a triangle differs from the exact A by at most
    /// (|e1|_1 + |e2|_1) D + 2 D^2 (e: screen edges in 1/256 pixel, D: the largest error
    /// of a snapped coordinate difference). Perspective: A = -(128^2 W H) det (p0 - eye).N
    /// / (w0 w1 w2) with N = (p1 - p0) x (p2 - p0), so |A| >= 128^2 W H |det| min|N| m /
    /// w_max^3, m the least (p - eye).n over the cluster's box and normal cone;
    /// orthographic: A = -(128^2 W H) f.N. The screen edges are bounded from the longest
    /// world edge through the matrix rows.
    pub fn facing_culls(&self, k: &Cluster) -> bool {
        let Some(f) = self.facing else {
            return false;
        };
        if k.min_area2 <= 0.0 {
            return false;
        }
        let [x, y, _, w] = self.rows;
        let (c, h) = (k.center, k.half);
        // Never clipped: inside near, far (and the guard band, by SCREEN_LIMIT).
        for p in [self.planes[4], self.planes[5]] {
            let (v, r, mag) = eval(p, c, h);
            if v - r <= PLANE_MARGIN * mag {
                return false;
            }
        }
        let (wv, wr, _) = eval(w, c, h);
        let (w_min, w_max) = (wv - wr, wv + wr);
        let (xv, xr, _) = eval(x, c, h);
        let (yv, yr, _) = eval(y, c, h);
        let (x_max, y_max) = (xv.abs() + xr, yv.abs() + yr);
        if !(w_min > 0.0 && x_max <= SCREEN_LIMIT * w_min && y_max <= SCREEN_LIMIT * w_min) {
            return false;
        }
        let (nx, ny, nw) = (
            x.truncate().length(),
            y.truncate().length(),
            w.truncate().length(),
        );
        let l = k.max_edge;
        let scale = 128.0 * 128.0 * self.width * self.height;
        let (lhs, e1) = match f.kind {
            Projection::Perspective { eye, det } => {
                let v = c - eye;
                let d = v.length();
                let r = h.length();
                if !above(d, r * (1.0 + 1e-9)) {
                    return false;
                }
                let u = k.axis * (f.sigma * det.signum());
                let cos_g = (v.dot(u) / d).clamp(-1.0, 1.0);
                let sin_g = (1.0 - cos_g * cos_g).max(0.0).sqrt();
                let sin_b = r / d;
                let cos_b = (1.0 - sin_b * sin_b).max(0.0).sqrt();
                let cos_gb = cos_g * cos_b - sin_g * sin_b;
                let sin_gb = sin_g * cos_b + cos_g * sin_b;
                let cos_all = cos_gb * k.cone_cos - sin_gb * k.cone_sin;
                if !(cos_gb > 0.0 && cos_all > 0.0) {
                    return false;
                }
                // Room for the rounding of the centre of projection.
                let m = (d - r) * cos_all - 1e-9 * (eye.length() + d + r);
                if !above(m, 0.0) {
                    return false;
                }
                let lhs = scale * det.abs() * k.min_area2 * m / (w_max * w_max * w_max);
                let e1 = 128.0
                    * l
                    * (self.width * (nx + x_max * nw / w_min)
                        + self.height * (ny + y_max * nw / w_min))
                    / w_min;
                (lhs, e1)
            }
            Projection::Orthographic { f: fv } => {
                let fl = fv.length();
                if !above(fl, 0.0) {
                    return false;
                }
                let cos_g = (fv.dot(k.axis) * f.sigma / fl).clamp(-1.0, 1.0);
                let sin_g = (1.0 - cos_g * cos_g).max(0.0).sqrt();
                let cos_all = cos_g * k.cone_cos - sin_g * k.cone_sin;
                if !(cos_g > 0.0 && cos_all > 0.0) {
                    return false;
                }
                let lhs = scale * fl * k.min_area2 * cos_all;
                let e1 = 128.0 * l * (self.width * nx + self.height * ny);
                (lhs, e1)
            }
        };
        lhs * (1.0 - 1e-6) > 2.0 * e1 * SNAP_D + 2.0 * SNAP_D * SNAP_D
    }
}

/// Groups per parallel job of [`classify`].
const JOB: usize = 32;

/// Classifies every cluster for this frame: `vis[i]` becomes 1 where cluster `i` may
/// draw, 0 where culling drops it.
pub fn classify(clusters: &Clusters, view: &View, vis: &mut Vec<u8>) -> CullStats {
    let n = clusters.list.len();
    vis.resize(n, 1);
    let facing = view.facing.is_some() && clusters.cones;
    let (outside, facing) = vis
        .par_chunks_mut(GROUP * JOB)
        .zip(clusters.list.par_chunks(GROUP * JOB))
        .zip(clusters.groups.par_chunks(JOB))
        .map(|((vis, list), groups)| {
            let (mut o, mut f) = (0, 0);
            for ((vis, list), &(gc, gh)) in
                vis.chunks_mut(GROUP).zip(list.chunks(GROUP)).zip(groups)
            {
                if view.outside(gc, gh) {
                    vis.fill(0);
                    o += list.len();
                    continue;
                }
                let all_in = view.inside(gc, gh);
                for (v, k) in vis.iter_mut().zip(list) {
                    *v = if !all_in && view.outside(k.center, k.half) {
                        o += 1;
                        0
                    } else if facing && view.facing_culls(k) {
                        f += 1;
                        0
                    } else {
                        1
                    };
                }
            }
            (o, f)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    CullStats {
        clusters: n,
        outside,
        facing,
    }
}
