//! The camera: view as gluLookAt, projection as gluPerspective or a symmetric glOrtho,
//! and the window mapping of the format (row 0 at the top).

use glam::{DMat4, DVec3, DVec4};

/// The guard band half-width in NDC units, one for both renderers' clippers (the same
/// triangles are clipped to it at the same planes, so their coverage stays identical): after clipping, |x/w| and |y/w| are at most
/// about `GUARD_BAND`, so window coordinates stay within (G + 1)/2 * 32768 < 2^39 pixels
/// and the snapped coordinates (x 256) within 2^47: exact in f64 and i64, and edge
/// products exact in i128. Only triangles with a vertex beyond it are clipped to it; that
/// moves their edges by the rounding of the new vertices (1/512 pixel where they are made,
/// more than 2^37 pixels from the window). The crossing of an edge between two vertices
/// of huge clip coordinates (c) carries their rounding, about c * 1e-16, so an edge that
/// passes through the window from two such vertices is only as exact as the transform
/// that made them.
pub(crate) const GUARD_BAND: f64 = 16_777_216.0; // 2^24

/// The projection (`camera.fovy_deg` or `camera.ortho_height`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Vertical field of view in degrees, 0 < fovy < 180.
    Perspective {
        /// The vertical field of view in degrees, 0 < fovy_deg < 180.
        fovy_deg: f64,
    },
    /// Height of the orthographic view volume; its width is height * aspect.
    Orthographic {
        /// The height of the view volume in world units, > 0.
        height: f64,
    },
}

/// The camera: gluLookAt and gluPerspective or glOrtho.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: DVec3,
    /// The point it looks at.
    pub target: DVec3,
    /// The up direction (not along the view).
    pub up: DVec3,
    /// Perspective or orthographic.
    pub projection: Projection,
    /// The near plane's distance (> 0 for perspective).
    pub near: f64,
    /// The far plane's distance (> near).
    pub far: f64,
}

impl Camera {
    /// The camera's backward axis, normalize(eye - target): V for an infinite viewer.
    pub fn backward(&self) -> DVec3 {
        (self.eye - self.target).normalize()
    }

    /// World to eye space, as gluLookAt.
    pub fn view(&self) -> DMat4 {
        let f = (self.target - self.eye).normalize();
        let s = f.cross(self.up).normalize();
        let u = s.cross(f);
        DMat4::from_cols(
            DVec4::new(s.x, u.x, -f.x, 0.0),
            DVec4::new(s.y, u.y, -f.y, 0.0),
            DVec4::new(s.z, u.z, -f.z, 0.0),
            DVec4::new(-s.dot(self.eye), -u.dot(self.eye), f.dot(self.eye), 1.0),
        )
    }

    /// Eye to clip space, as gluPerspective or glOrtho(-w/2, w/2, -h/2, h/2, near, far).
    pub fn projection(&self, aspect: f64) -> DMat4 {
        let (n, f) = (self.near, self.far);
        match self.projection {
            Projection::Perspective { fovy_deg } => {
                let t = 1.0 / (fovy_deg.to_radians() * 0.5).tan();
                DMat4::from_cols(
                    DVec4::new(t / aspect, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, t, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, (f + n) / (n - f), -1.0),
                    DVec4::new(0.0, 0.0, 2.0 * f * n / (n - f), 0.0),
                )
            }
            Projection::Orthographic { height } => {
                let (w, h) = (height * aspect, height);
                DMat4::from_cols(
                    DVec4::new(2.0 / w, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, 2.0 / h, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, -2.0 / (f - n), 0.0),
                    DVec4::new(0.0, 0.0, -(f + n) / (f - n), 1.0),
                )
            }
        }
    }

    /// World to clip space for a window of `width` x `height` pixels.
    pub fn view_projection(&self, width: u32, height: u32) -> DMat4 {
        self.projection(f64::from(width) / f64::from(height)) * self.view()
    }

    /// Clip space to window coordinates of the format: x = (x/w + 1)/2 * width,
    /// y = (1 - y/w)/2 * height, row 0 at the top. Both renderers snap these values, so
    /// this is the one formula (and operation order) for it.
    pub fn window(clip: DVec4, width: u32, height: u32) -> (f64, f64) {
        (
            (clip.x / clip.w + 1.0) * 0.5 * f64::from(width),
            (1.0 - clip.y / clip.w) * 0.5 * f64::from(height),
        )
    }

    /// A window coordinate snapped to 1/256 pixel (8 sub-pixel bits), round to nearest,
    /// ties to even, as an integer-valued f64 in 1/256 pixel units.
    pub fn snap(v: f64) -> f64 {
        (v * 256.0).round_ties_even()
    }

    /// Whether the projection is orthographic.
    pub fn is_orthographic(&self) -> bool {
        matches!(self.projection, Projection::Orthographic { .. })
    }
}

/// The depth key plane of a triangle (both renderers): `[d/dx, d/dy, k]` per 1/256 pixel,
/// `k` the key at the point `at`, from the snapped positions `s` (integer-valued), the
/// unsnapped window positions `u` (all in 1/256 pixel units) and the vertex keys.
///
/// The plane goes through the unsnapped positions: it is the triangle's own plane of
/// depth, so two triangles of one world plane get the same plane (to f64 rounding) however
/// they are cut, and coplanar surfaces tie exactly once rounded to f32 (a plane through
/// the snapped positions tilts by up to 1/512 pixel of depth gradient, different for
/// every triangle). Where snapping changed the triangle's area by more than half (a sliver
/// thinner than about 1/128 pixel) or its sign, the unsnapped plane would extrapolate far
/// outside the vertex keys at samples of the snapped triangle: the plane goes through the
/// snapped positions instead.
///
/// The differences are taken from the first vertex: callers put first the vertex nearest
/// the samples drawn (for a triangle clipped to the guard band, 2^29 pixels out, the
/// gradient's products from a far vertex cancel even in f64).
#[inline]
pub fn key_plane(
    s: [(f64, f64); 3],
    u: [(f64, f64); 3],
    keys: [f64; 3],
    at: (f64, f64),
) -> [f64; 3] {
    let d = |p: [(f64, f64); 3]| {
        [
            (p[1].0 - p[0].0, p[1].1 - p[0].1),
            (p[2].0 - p[0].0, p[2].1 - p[0].1),
        ]
    };
    let (du, ds) = (d(u), d(s));
    let det_u = du[0].0 * du[1].1 - du[1].0 * du[0].1;
    let det_s = ds[0].0 * ds[1].1 - ds[1].0 * ds[0].1;
    // The unsnapped plane where snapping kept the area within a factor 2 (a NaN fails).
    let unsnapped = det_u * det_s > 0.0 && det_u.abs() >= 0.5 * det_s.abs();
    let ([(x1, y1), (x2, y2)], det, p0) = if unsnapped {
        (du, det_u, u[0])
    } else {
        (ds, det_s, s[0])
    };
    let (f1, f2) = (keys[1] - keys[0], keys[2] - keys[0]);
    let inv = 1.0 / det;
    let gx = (f1 * y2 - f2 * y1) * inv;
    let gy = (f2 * x1 - f1 * x2) * inv;
    [gx, gy, keys[0] + gx * (at.0 - p0.0) + gy * (at.1 - p0.1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(projection: Projection) -> Camera {
        Camera {
            eye: DVec3::new(1.0, 2.0, 5.0),
            target: DVec3::new(0.0, 0.5, 0.0),
            up: DVec3::Y,
            projection,
            near: 0.5,
            far: 50.0,
        }
    }

    #[test]
    fn target_projects_to_the_window_centre_and_near_far_to_minus_one_one() {
        for p in [
            Projection::Perspective { fovy_deg: 60.0 },
            Projection::Orthographic { height: 3.0 },
        ] {
            let c = cam(p);
            let vp = c.view_projection(640, 480);
            let t = vp * c.target.extend(1.0);
            assert!(
                (t.x / t.w).abs() < 1e-12 && (t.y / t.w).abs() < 1e-12,
                "{p:?}: {t}"
            );
            let dir = (c.target - c.eye).normalize();
            let near = vp * (c.eye + dir * c.near).extend(1.0);
            let far = vp * (c.eye + dir * c.far).extend(1.0);
            assert!((near.z / near.w + 1.0).abs() < 1e-12, "{p:?}: near {near}");
            assert!((far.z / far.w - 1.0).abs() < 1e-9, "{p:?}: far {far}");
        }
    }

    #[test]
    fn perspective_w_is_eye_distance_along_the_view_axis() {
        let c = cam(Projection::Perspective { fovy_deg: 45.0 });
        let vp = c.view_projection(100, 100);
        let dir = (c.target - c.eye).normalize();
        let p = c.eye + dir * 7.0;
        let clip = vp * p.extend(1.0);
        assert!((clip.w - 7.0).abs() < 1e-12);
        // The top of the view at distance d is d * tan(fovy / 2) above the axis.
        let up = c.view().inverse().transform_vector3(DVec3::Y);
        let top = p + up * 7.0 * (22.5f64).to_radians().tan();
        let clip = vp * top.extend(1.0);
        assert!((clip.y / clip.w - 1.0).abs() < 1e-12, "{}", clip.y / clip.w);
    }

    /// The key at window point (x, y) (pixels) of the world plane through `tri`, found
    /// without `key_plane` or the vertex keys: the eye ray through the point meets the
    /// plane at distance t along the view axis; the key is 1/t (perspective: w = t) or -t
    /// (orthographic: z_eye = -t).
    fn ray_key(c: &Camera, w: u32, h: u32, tri: [DVec3; 3], x: f64, y: f64) -> f64 {
        let aspect = f64::from(w) / f64::from(h);
        let (xn, yn) = (2.0 * x / f64::from(w) - 1.0, 1.0 - 2.0 * y / f64::from(h));
        let f = (c.target - c.eye).normalize();
        let right = f.cross(c.up).normalize();
        let up = right.cross(f);
        let (origin, dir) = match c.projection {
            Projection::Perspective { fovy_deg } => {
                let t = (fovy_deg.to_radians() * 0.5).tan();
                (c.eye, f + right * (xn * aspect * t) + up * (yn * t))
            }
            Projection::Orthographic { height } => (
                c.eye + right * (xn * aspect * height * 0.5) + up * (yn * height * 0.5),
                f,
            ),
        };
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        let t = n.dot(tri[0] - origin) / n.dot(dir);
        if c.is_orthographic() { -t } else { 1.0 / t }
    }

    /// `key_plane` (shared by both renderers, so a bug in it would pass every comparison
    /// of the two) against the ray-plane intersection above, at points inside random
    /// triangles in both projections.
    #[test]
    fn key_plane_matches_the_eye_ray_through_the_triangle_plane() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (w, h) = (1280, 720);
        let mut worst = 0f64;
        for p in [
            Projection::Perspective { fovy_deg: 50.0 },
            Projection::Orthographic { height: 4.0 },
        ] {
            let c = cam(p);
            let vp = c.view_projection(w, h);
            let view = c.view();
            let mut tested = 0;
            while tested < 2000 {
                let tri: [DVec3; 3] = std::array::from_fn(|_| {
                    DVec3::new(next() * 4.0 - 2.0, next() * 3.0 - 1.0, next() * 4.0 - 2.0)
                });
                let clip = tri.map(|v| vp * v.extend(1.0));
                let win = clip.map(|q| Camera::window(q, w, h));
                let u = win.map(|(x, y)| (x * 256.0, y * 256.0));
                let s = win.map(|(x, y)| (Camera::snap(x), Camera::snap(y)));
                let area = ((u[1].0 - u[0].0) * (u[2].1 - u[0].1)
                    - (u[2].0 - u[0].0) * (u[1].1 - u[0].1))
                    .abs()
                    / 65536.0;
                if clip.iter().any(|q| q.w < c.near) || area < 4.0 {
                    continue;
                }
                let keys: [f64; 3] = std::array::from_fn(|k| {
                    if c.is_orthographic() {
                        view.transform_point3(tri[k]).z
                    } else {
                        1.0 / clip[k].w
                    }
                });
                let (b0, b1) = (next(), next());
                let (b0, b1) = if b0 + b1 > 1.0 {
                    (1.0 - b0, 1.0 - b1)
                } else {
                    (b0, b1)
                };
                let (x, y) = (
                    win[0].0 + b0 * (win[1].0 - win[0].0) + b1 * (win[2].0 - win[0].0),
                    win[0].1 + b0 * (win[1].1 - win[0].1) + b1 * (win[2].1 - win[0].1),
                );
                let got = key_plane(s, u, keys, (x * 256.0, y * 256.0))[2];
                let want = ray_key(&c, w, h, tri, x, y);
                let err = (got - want).abs() / want.abs().max(1e-3);
                worst = worst.max(err);
                assert!(
                    err < 1e-10,
                    "{p:?} triangle {tri:?} at ({x}, {y}): key_plane {got}, ray {want} (relative {err:e})"
                );
                tested += 1;
            }
        }
        eprintln!("key_plane against the eye ray: worst relative error {worst:e}");
    }
}
