//! The camera: view as gluLookAt, projection as gluPerspective or a symmetric glOrtho,
//! and the window mapping of the format (row 0 at the top).

use glam::{DMat4, DVec3, DVec4};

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
}
