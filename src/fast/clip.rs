//! Clip: triangles that cross the near or far plane are clipped in homogeneous clip space
//! (Sutherland-Hodgman against z >= -w and z <= w), with every attribute interpolated
//! linearly at the clip parameter; the polygon becomes a fan from its first vertex.
//! Triangles inside both planes never come here (the common case costs one test per
//! vertex). The screen sides are not clipped: setup rasterizes exactly anything within a
//! guard band of |x|, |y| <= [`GUARD_BAND`] w (window coordinates below about 2^39
//! pixels); only a triangle with a vertex beyond it is clipped against the band too.

use super::data::{ClipVertex, Clipper, FAR, GUARD, GUARD_BAND, NEAR};

/// In f64 with the f64 clip parameter: a parameter of 1 - 1e-9 (a far vertex clipped
/// just off its end) rounded to f32 would be 1 and give the outside vertex's attributes.
fn lerp3(a: [f32; 3], b: [f32; 3], t: f64) -> [f32; 3] {
    // (1 - t) a + t b rather than a + (b - a) t: an infinite colour (infinite attenuation,
    // `clamp = false`) stays infinite instead of becoming inf - inf = NaN.
    std::array::from_fn(|k| {
        let (a, b) = (f64::from(a[k]), f64::from(b[k]));
        if a == b || t == 0.0 {
            a as f32
        } else if t == 1.0 {
            b as f32
        } else {
            ((1.0 - t) * a + t * b) as f32
        }
    })
}

fn lerp(a: &ClipVertex, b: &ClipVertex, t: f64) -> ClipVertex {
    let mut clip = [0.0; 4];
    for (k, c) in clip.iter_mut().enumerate() {
        *c = a.clip[k] + (b.clip[k] - a.clip[k]) * t;
    }
    ClipVertex {
        clip,
        key: a.key + (b.key - a.key) * t,
        pos: lerp3(a.pos, b.pos, t),
        normal: lerp3(a.normal, b.normal, t),
        front: lerp3(a.front, b.front, t),
        back: lerp3(a.back, b.back, t),
    }
}

/// Clips one polygon against one plane, `dist(v) >= 0` inside. A new vertex is
/// interpolated from the inside end towards the outside end, then `on_plane` puts its
/// constrained coordinate exactly on the plane (precision where both ends are huge).
fn clip_plane(
    input: &[ClipVertex],
    out: &mut Vec<ClipVertex>,
    dist: impl Fn(&[f64; 4]) -> f64,
    on_plane: impl Fn(&mut [f64; 4]),
) {
    out.clear();
    for i in 0..input.len() {
        let a = &input[i];
        let b = &input[(i + 1) % input.len()];
        let (da, db) = (dist(&a.clip), dist(&b.clip));
        if da >= 0.0 {
            out.push(*a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let mut v = if da >= 0.0 {
                lerp(a, b, da / (da - db))
            } else {
                lerp(b, a, db / (db - da))
            };
            on_plane(&mut v.clip);
            out.push(v);
        }
    }
}

impl Clipper {
    /// Clips triangle `tri` against the planes its vertices' `outcode`s name (near and
    /// far, and with [`GUARD`] the guard band); returns the polygon (fan from its first
    /// vertex), empty when nothing is left.
    pub fn clip(&mut self, tri: [ClipVertex; 3], codes: u8) -> &[ClipVertex] {
        self.a.clear();
        self.a.extend_from_slice(&tri);
        let g = GUARD_BAND;
        if codes & NEAR != 0 {
            clip_plane(&self.a, &mut self.b, |c| c[2] + c[3], |c| c[2] = -c[3]);
            std::mem::swap(&mut self.a, &mut self.b);
        }
        if codes & FAR != 0 {
            clip_plane(&self.a, &mut self.b, |c| c[3] - c[2], |c| c[2] = c[3]);
            std::mem::swap(&mut self.a, &mut self.b);
        }
        if codes & GUARD != 0 {
            clip_plane(
                &self.a,
                &mut self.b,
                |c| g * c[3] - c[0],
                |c| c[0] = g * c[3],
            );
            clip_plane(
                &self.b,
                &mut self.a,
                |c| g * c[3] + c[0],
                |c| c[0] = -g * c[3],
            );
            clip_plane(
                &self.a,
                &mut self.b,
                |c| g * c[3] - c[1],
                |c| c[1] = g * c[3],
            );
            clip_plane(
                &self.b,
                &mut self.a,
                |c| g * c[3] + c[1],
                |c| c[1] = -g * c[3],
            );
        }
        if self.a.len() < 3 {
            self.a.clear();
        }
        &self.a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fast::data::outcode;

    fn v(z: f64, w: f64) -> ClipVertex {
        ClipVertex {
            clip: [0.0, 0.0, z, w],
            ..Default::default()
        }
    }

    impl Clipper {
        fn clip_all(&mut self, tri: [ClipVertex; 3]) -> &[ClipVertex] {
            self.clip(tri, NEAR | FAR)
        }
    }

    #[test]
    fn a_triangle_through_the_near_plane_becomes_a_quad_on_it() {
        let mut c = Clipper::default();
        let poly = c
            .clip_all([v(-3.0, 1.0), v(0.0, 1.0), v(0.5, 1.0)])
            .to_vec();
        assert_eq!(poly.len(), 4, "{poly:?}");
        for p in &poly {
            assert!(p.clip[2] >= -p.clip[3] - 1e-12, "{p:?}");
        }
        assert_eq!(poly.iter().filter(|p| p.clip[2] == -p.clip[3]).count(), 2);
    }

    #[test]
    fn inside_stays_outside_goes() {
        let mut c = Clipper::default();
        assert_eq!(c.clip_all([v(0.0, 1.0), v(0.1, 1.0), v(0.2, 1.0)]).len(), 3);
        assert!(
            c.clip_all([v(-2.0, 1.0), v(-3.0, 1.0), v(-4.0, 1.0)])
                .is_empty()
        );
        assert!(
            c.clip_all([v(2.0, 1.0), v(3.0, 1.0), v(4.0, 1.0)])
                .is_empty()
        );
        assert_eq!(outcode(&[0.0, 0.0, -2.0, 1.0]), 1);
        assert_eq!(outcode(&[0.0, 0.0, 2.0, 1.0]), 2);
        assert_eq!(outcode(&[0.0, 0.0, 1.0, 1.0]), 0);
    }
}
