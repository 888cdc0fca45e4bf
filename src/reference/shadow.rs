//! Shadow rays by brute force: takes every triangle of the scene in world space, gives
//! whether a triangle lies between a point and a light sample (f64, Moller-Trumbore, every
//! triangle tested, no acceleration structure).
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
//! degenerate triangle never blocks.

use glam::DVec3;

use crate::lighting::{LightSample, SampleKind};
use crate::scene::{NEAR_BACK, Scene};

/// The relative epsilon along a shadow segment.
pub const EPSILON: f64 = 1e-9;

#[derive(Clone, Copy, Debug)]
struct Occluder {
    p0: DVec3,
    e1: DVec3,
    e2: DVec3,
}

/// All triangles of a scene, ready for shadow rays.
#[derive(Clone, Debug)]
pub struct Occluders {
    triangles: Vec<Occluder>,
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
        Occluders {
            triangles,
            centre,
            radius,
        }
    }

    /// Whether `sample` is shadowed at `p`.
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
        self.triangles.iter().any(|tri| {
            let pvec = d.cross(tri.e2);
            let det = tri.e1.dot(pvec);
            if det == 0.0 || !det.is_finite() {
                return false;
            }
            let inv = 1.0 / det;
            let tvec = o - tri.p0;
            let u = tvec.dot(pvec) * inv;
            if !(0.0..=1.0).contains(&u) {
                return false;
            }
            let qvec = tvec.cross(tri.e1);
            let v = d.dot(qvec) * inv;
            if v < 0.0 || u + v > 1.0 {
                return false;
            }
            let t = tri.e2.dot(qvec) * inv;
            let from_behind = || d.dot(tri.e1.cross(tri.e2)) > 0.0;
            t > EPSILON && t < t_max && !(t <= near && from_behind())
        })
    }
}
