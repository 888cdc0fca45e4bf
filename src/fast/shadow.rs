//! Shadow rays for the fast renderer: every scene triangle in a compressed wide BVH
//! (obvhs), built once per scene, traversed with `ray_traverse_miss` (stops at the first
//! blocker). The rule is the format's: a point source (or a sample of a distributed one)
//! is shadowed at P when a triangle lies strictly between P and the light; a directional
//! source when a triangle lies anywhere along +L from P.
//!
//! A triangle met from behind (its geometric normal along the ray) within [`NEAR_BACK`]
//! times the scene's radius of the shading point does not block: that is the format's
//! rule for the facets beside a shading point on a tessellated surface (a pixel centre
//! extrapolated past its triangle's edge lies under the neighbouring facet of a convex
//! surface, and would see it from behind).
//!
//! In f32 a shading point sits up to ~1e-7 of the scene's size off its own triangle, so
//! hits closer than [`T_EPSILON`] of the segment (point lights) or [`RAY_EPSILON`] of the
//! scene's size (directional lights) are ignored; the f64 reference renderer uses 1e-9.
//! The two can disagree only for points within that distance of a shadow's edge or of a
//! touching occluder.

use glam::{DVec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;

use super::data::Geometry;
use crate::scene::{NEAR_BACK, centre_and_radius_of};

/// Ignored fraction of a point-light segment at each end.
pub const T_EPSILON: f32 = 1e-4;
/// Ignored start of a directional ray, relative to the scene's bounding radius.
pub const RAY_EPSILON: f32 = 1e-5;

/// The largest coordinate of a triangle the BVH holds: its squares and sums over a
/// million nodes stay far inside f32 (1e15^2 = 1e30 < 3.4e38).
const MAX_COORDINATE: f32 = 1e15;

/// The scene's triangles and their BVH.
pub struct Shadows {
    bvh: CwBvh,
    triangles: Vec<Triangle>,
    centre: Vec3A,
    radius: f32,
}

impl std::fmt::Debug for Shadows {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Shadows({} triangles)", self.triangles.len())
    }
}

impl Shadows {
    /// Builds the BVH of every triangle of `geometry` (a scene's, or a prepared scene's
    /// after its meshes moved), with the scene's centre and radius
    /// ([`crate::scene::Scene::centre_and_radius`], of the same vertices).
    pub fn new(geometry: &Geometry) -> Shadows {
        let g = geometry;
        let at = |i: u32| {
            let i = i as usize;
            DVec3::new(g.px[i], g.py[i], g.pz[i])
        };
        let mut triangles = Vec::with_capacity(g.triangles.len());
        for t in &g.triangles {
            let [a, b, c] = t.map(at);
            let v = |p: DVec3| Vec3A::new(p.x as f32, p.y as f32, p.z as f32);
            let t = Triangle {
                v0: v(a),
                v1: v(b),
                v2: v(c),
            };
            // Beyond MAX_COORDINATE the BVH builder's f32 surface areas overflow to
            // infinity and it panics: such a triangle casts no shadow here (the
            // reference renderer's f64 rays see it).
            if [t.v0, t.v1, t.v2]
                .iter()
                .all(|p| p.abs().max_element() <= MAX_COORDINATE)
            {
                triangles.push(t);
            }
        }
        let (centre, radius) = centre_and_radius_of(g.triangles.iter().flatten().map(|&i| at(i)));
        let mut build_time = std::time::Duration::ZERO;
        let bvh = build_cwbvh_from_tris(&triangles, BvhBuildParams::fast_build(), &mut build_time);
        Shadows {
            bvh,
            triangles,
            centre: Vec3A::new(centre.x as f32, centre.y as f32, centre.z as f32),
            radius: radius as f32,
        }
    }

    /// Whether no triangle blocks `ray` (see [`hit`]; `near` as there).
    fn miss(&self, ray: Ray, near: f32) -> bool {
        if self.triangles.is_empty() {
            return true;
        }
        self.bvh.ray_traverse_miss(ray, |r, id| {
            hit(
                &self.triangles[self.bvh.primitive_indices[id] as usize],
                r,
                near,
            )
        })
    }

    /// The ray parameter below which a back-facing hit is ignored, for a ray direction of
    /// length `len`.
    fn near(&self, len: f32) -> f32 {
        NEAR_BACK as f32 * self.radius / len
    }

    /// Whether the point light at `light` is blocked at `p`.
    pub fn point_blocked(&self, p: Vec3A, light: Vec3A) -> bool {
        let d = light - p;
        let near = self.near(d.length());
        !self.miss(Ray::new(p, d, T_EPSILON, 1.0 - T_EPSILON), near)
    }

    /// Whether the directional light towards unit `l` is blocked at `p`.
    pub fn directional_blocked(&self, p: Vec3A, l: Vec3A) -> bool {
        let reach = 2.0 * ((p - self.centre).length() + self.radius) + 1.0;
        let eps = RAY_EPSILON * self.radius.max(f32::MIN_POSITIVE);
        !self.miss(Ray::new(p, l, eps, reach), self.near(1.0))
    }
}

/// The ray parameter of `ray`'s blocking hit on `tri`, or infinity: a hit counts unless it
/// meets the triangle from behind (the ray along its geometric normal
/// (v1 - v0) x (v2 - v0)) below the parameter `near`.
fn hit(tri: &Triangle, ray: &Ray, near: f32) -> f32 {
    let t = tri.intersect(ray);
    let from_behind = || (tri.v1 - tri.v0).cross(tri.v2 - tri.v0).dot(ray.direction) > 0.0;
    if t <= near && from_behind() {
        f32::INFINITY
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::{Lighting, SampleKind};
    use crate::scene::parse::parse_scene;

    /// The BVH answer equals a brute-force loop over every triangle, on random rays.
    #[test]
    fn bvh_shadow_test_equals_brute_force() {
        let text = r#"
format = 1
[[light]]
position = [0.5, 4.0, 1.0, 1.0]
[[light]]
position = [0.3, 1.0, 0.2, 0.0]
[[mesh]]
sphere = { radius = 0.5, segments = 16, rings = 8 }
translate = [0.0, 1.0, 0.0]
[[mesh]]
torus = { major = 0.8, minor = 0.2, segments = 16, sides = 8 }
translate = [0.6, 0.5, -0.3]
[[mesh]]
plane = { size = [4.0, 4.0], subdivisions = [4, 4] }
"#;
        let scene = parse_scene(
            text,
            std::path::Path::new("shadow.toml"),
            std::path::Path::new("."),
        )
        .expect("scene");
        let shadows = Shadows::new(&crate::fast::data::Geometry::new(&scene));
        let lighting = Lighting::new(&scene);
        let brute = |ray: Ray, near: f32| {
            shadows
                .triangles
                .iter()
                .any(|t| hit(t, &ray, near) < ray.tmax)
        };
        let mut state = 12345u32;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32
        };
        let mut blocked = 0;
        for _ in 0..4000 {
            let p = Vec3A::new(rnd() * 4.0 - 2.0, rnd() * 1.5, rnd() * 4.0 - 2.0);
            for s in &lighting.samples {
                let (bvh, bf) = match s.kind {
                    SampleKind::Point(l) => {
                        let l = Vec3A::new(l.x as f32, l.y as f32, l.z as f32);
                        (
                            shadows.point_blocked(p, l),
                            brute(
                                Ray::new(p, l - p, T_EPSILON, 1.0 - T_EPSILON),
                                shadows.near((l - p).length()),
                            ),
                        )
                    }
                    SampleKind::Directional(l) => {
                        let l = Vec3A::new(l.x as f32, l.y as f32, l.z as f32);
                        let reach = 2.0 * ((p - shadows.centre).length() + shadows.radius) + 1.0;
                        let eps = RAY_EPSILON * shadows.radius;
                        (
                            shadows.directional_blocked(p, l),
                            brute(Ray::new(p, l, eps, reach), shadows.near(1.0)),
                        )
                    }
                };
                assert_eq!(bvh, bf, "p = {p}, light {:?}", s.kind);
                blocked += usize::from(bvh);
            }
        }
        assert!(blocked > 100, "the test needs occluded rays too: {blocked}");
    }
}
