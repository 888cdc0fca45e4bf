//! Shadow rays: takes every triangle of the scene in world space, gives whether a triangle
//! lies between a point and a light sample (f64, Moller-Trumbore on every triangle the ray
//! can meet). The answer is the brute-force one over all triangles: bounding boxes of runs
//! of consecutive triangles, padded far beyond any rounding of the hit test, only skip
//! triangles the ray cannot hit (see [`Occluders::occluded`] for why that is exact).
//!
//! - A point source (or a sample of a distributed one) at S: the segment P + t (S - P) is
//!   blocked by a hit with `EPSILON < t < 1 - EPSILON`.
//! - A directional source along unit L: the ray P + t R L, with R = 2 (|P - c| + r) + 1
//!   longer than any distance to the scene (c, r: centre and half-diagonal of the scene's
//!   bounding box), is blocked by a hit with `t > EPSILON`.
//!
//! A hit on a triangle met from behind (d . ((p1 - p0) x (p2 - p0)) > 0) at a distance
//! from P of at most `NEAR_BACK * r` does not block (the format's rule for the facets
//! beside a shading point: a pixel centre extrapolated past its triangle's edge lies
//! under the neighbouring facet of a convex surface).
//!
//! `EPSILON` (1e-9) is relative to the segment's length; it keeps a point from shadowing
//! itself on its own triangle (whose hit lies at t ~ 1e-16 / cos(angle)) and from being
//! shadowed by a light that sits on a surface. A hit on a triangle's edge or vertex counts
//! (u, v >= 0, u + v <= 1), so rays through shared edges are not let through; a
//! degenerate triangle never blocks, nor does a ray within `PARALLEL` of the triangle's
//! plane (a grazing ray whose hit test is rounding noise).

use std::cmp::Ordering;

use glam::DVec3;

use crate::lighting::{LightSample, SampleKind};
use crate::scene::{NEAR_BACK, Scene};

/// The relative epsilon along a shadow segment.
pub const EPSILON: f64 = 1e-9;

/// A ray meets a triangle only where |d . n| exceeds this fraction of |d| |e1| |e2| (the
/// sine of the angle between the ray and the plane, times the triangle's shape): below
/// it the determinant is within a few million roundings of zero and the computed
/// barycentrics say nothing about where the ray passes.
const PARALLEL: f64 = 1e-9;

/// Triangles per bounding box, and boxes per group box.
const BLOCK: usize = 16;
const GROUP: usize = 16;

/// Bounding boxes are padded by this fraction of the scene's size (its radius plus the
/// largest coordinate of its centre): at least ten times the distance by which a ray the
/// hit test accepts (away from `PARALLEL`) can pass outside the triangle.
const PAD: f64 = 1e-6;

#[derive(Clone, Copy, Debug)]
struct Occluder {
    p0: DVec3,
    e1: DVec3,
    e2: DVec3,
}

impl Occluder {
    /// Whether o + t d meets the triangle for EPSILON < t < t_max, but for back-facing
    /// hits at t <= near.
    fn hit(&self, o: DVec3, d: DVec3, t_max: f64, near: f64) -> bool {
        let pvec = d.cross(self.e2);
        let det = self.e1.dot(pvec);
        let scale = d.length() * self.e1.length() * self.e2.length();
        // Not strictly beyond the bound (a NaN compares as neither) or not finite: no hit.
        let beyond = det.abs().partial_cmp(&(PARALLEL * scale)) == Some(Ordering::Greater);
        if !beyond || !det.is_finite() {
            return false;
        }
        let inv = 1.0 / det;
        let tvec = o - self.p0;
        let u = tvec.dot(pvec) * inv;
        if !(0.0..=1.0).contains(&u) {
            return false;
        }
        let qvec = tvec.cross(self.e1);
        let v = d.dot(qvec) * inv;
        if v < 0.0 || u + v > 1.0 {
            return false;
        }
        let t = self.e2.dot(qvec) * inv;
        let from_behind = || d.dot(self.e1.cross(self.e2)) > 0.0;
        t > EPSILON && t < t_max && !(t <= near && from_behind())
    }
}

/// An axis-aligned box, padded.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    lo: DVec3,
    hi: DVec3,
}

impl Bounds {
    /// The box around `triangles`, grown by `pad` on every side.
    fn of(triangles: &[Occluder], pad: f64) -> Bounds {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for t in triangles {
            for p in [t.p0, t.p0 + t.e1, t.p0 + t.e2] {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        Bounds {
            lo: lo - pad,
            hi: hi + pad,
        }
    }

    /// Whether o + t d meets the box for some t in [t0, t1] (slab test). Any doubt (a
    /// non-finite bound or direction) answers yes: the triangles are then tested.
    fn meets(&self, o: DVec3, d: DVec3, (mut t0, mut t1): (f64, f64)) -> bool {
        if !(self.lo.is_finite() && self.hi.is_finite() && d.is_finite()) {
            return true;
        }
        for a in 0..3 {
            let (lo, hi, oa, da) = (self.lo[a], self.hi[a], o[a], d[a]);
            if da == 0.0 {
                if oa < lo || oa > hi {
                    return false;
                }
                continue;
            }
            let (ta, tb) = ((lo - oa) / da, (hi - oa) / da);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
            if t0 > t1 {
                return false;
            }
        }
        true
    }
}

/// All triangles of a scene, ready for shadow rays.
#[derive(Clone, Debug)]
pub struct Occluders {
    triangles: Vec<Occluder>,
    /// The box of each run of `BLOCK` triangles, and of each run of `GROUP` boxes.
    blocks: Vec<Bounds>,
    groups: Vec<Bounds>,
    pad: f64,
    centre: DVec3,
    radius: f64,
}

impl Occluders {
    /// Collects every triangle of the scene as an occluder.
    pub fn new(scene: &Scene) -> Occluders {
        let mut triangles = Vec::with_capacity(scene.triangle_count());
        for mesh in &scene.meshes {
            for t in &mesh.triangles {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                triangles.push(Occluder {
                    p0: a,
                    e1: b - a,
                    e2: c - a,
                });
            }
        }
        let (centre, radius) = scene.centre_and_radius();
        let pad = PAD * (radius + centre.abs().max_element());
        let blocks: Vec<Bounds> = triangles
            .chunks(BLOCK)
            .map(|c| Bounds::of(c, pad))
            .collect();
        let groups = blocks
            .chunks(GROUP)
            .map(|c| Bounds {
                lo: c.iter().fold(DVec3::INFINITY, |lo, b| lo.min(b.lo)),
                hi: c.iter().fold(DVec3::NEG_INFINITY, |hi, b| hi.max(b.hi)),
            })
            .collect();
        Occluders {
            triangles,
            blocks,
            groups,
            pad,
            centre,
            radius,
        }
    }

    /// Whether `sample` is shadowed at `p`.
    ///
    /// Exactly the answer of the hit test on every triangle: a box is skipped only where
    /// the ray, extended by the padding at both ends, misses it. A hit the test accepts
    /// (away from `PARALLEL`) lies within rounding (about 1e-7 of the scene's size) of a
    /// point of the triangle on the ray, so that point of the ray lies inside the
    /// triangle's box grown by `PAD` of the scene's size, at a t inside the extended range.
    pub fn occluded(&self, sample: &LightSample, p: DVec3) -> bool {
        match sample.kind {
            SampleKind::Point(s) => self.blocked(p, s - p, 1.0 - EPSILON),
            SampleKind::Directional(l) => {
                let reach = 2.0 * ((p - self.centre).length() + self.radius) + 1.0;
                self.blocked(p, l * reach, f64::INFINITY)
            }
        }
    }

    /// Whether some triangle meets o + t d for EPSILON < t < t_max, but for back-facing
    /// hits within `NEAR_BACK * r` of o.
    fn blocked(&self, o: DVec3, d: DVec3, t_max: f64) -> bool {
        let near = NEAR_BACK * self.radius / d.length();
        let slack = self.pad / d.length();
        let range = (-slack, t_max + slack);
        self.groups.iter().enumerate().any(|(g, group)| {
            group.meets(o, d, range)
                && (g * GROUP..((g + 1) * GROUP).min(self.blocks.len())).any(|b| {
                    let tris =
                        &self.triangles[b * BLOCK..((b + 1) * BLOCK).min(self.triangles.len())];
                    self.blocks[b].meets(o, d, range)
                        && tris.iter().any(|t| t.hit(o, d, t_max, near))
                })
        })
    }

    /// [`Occluders::blocked`] testing every triangle, no boxes (what the tests compare
    /// it with).
    #[cfg(test)]
    fn blocked_by_any(&self, o: DVec3, d: DVec3, t_max: f64) -> bool {
        let near = NEAR_BACK * self.radius / d.length();
        self.triangles.iter().any(|t| t.hit(o, d, t_max, near))
    }
}

#[cfg(test)]
mod tests;
