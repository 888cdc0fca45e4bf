//! Clip: triangles that cross the near or far plane are clipped in homogeneous clip space
//! (Sutherland-Hodgman against z >= -w and z <= w), with every attribute interpolated
//! linearly at the clip parameter; the polygon becomes a fan from its first vertex.
//! Triangles inside both planes never come here (the common case costs one test per
//! vertex), and the screen sides are never clipped: the setup stage's guard band covers
//! them.

/// A vertex with everything the later stages interpolate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClipVertex {
    pub clip: [f64; 4],
    /// Orthographic depth key (z_eye), affine along an edge.
    pub key: f64,
    pub pos: [f32; 3],
    pub normal: [f32; 3],
    pub front: [f32; 3],
    pub back: [f32; 3],
}

/// Where a vertex lies against the near and far planes.
#[inline]
pub fn outcode(clip: &[f64; 4]) -> u8 {
    let (z, w) = (clip[2], clip[3]);
    u8::from(z < -w) | (u8::from(z > w) << 1)
}

/// In f64 with the f64 clip parameter: a parameter of 1 - 1e-9 (a far vertex clipped
/// just off its end) rounded to f32 would be 1 and give the outside vertex's attributes.
fn lerp3(a: [f32; 3], b: [f32; 3], t: f64) -> [f32; 3] {
    std::array::from_fn(|k| (f64::from(a[k]) + (f64::from(b[k]) - f64::from(a[k])) * t) as f32)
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

/// Clips one polygon against one plane, `dist(v) >= 0` inside.
fn clip_plane(input: &[ClipVertex], out: &mut Vec<ClipVertex>, dist: impl Fn(&[f64; 4]) -> f64) {
    out.clear();
    for i in 0..input.len() {
        let a = &input[i];
        let b = &input[(i + 1) % input.len()];
        let (da, db) = (dist(&a.clip), dist(&b.clip));
        if da >= 0.0 {
            out.push(*a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            out.push(lerp(a, b, da / (da - db)));
        }
    }
}

/// Scratch polygons, reused.
#[derive(Clone, Debug, Default)]
pub struct Clipper {
    a: Vec<ClipVertex>,
    b: Vec<ClipVertex>,
}

impl Clipper {
    /// Clips triangle `tri` against near and far; returns the polygon (fan from its
    /// first vertex), empty when nothing is left.
    pub fn clip(&mut self, tri: [ClipVertex; 3]) -> &[ClipVertex] {
        self.a.clear();
        self.a.extend_from_slice(&tri);
        clip_plane(&self.a, &mut self.b, |c| c[2] + c[3]);
        clip_plane(&self.b, &mut self.a, |c| c[3] - c[2]);
        if self.a.len() < 3 {
            self.a.clear();
        }
        &self.a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(z: f64, w: f64) -> ClipVertex {
        ClipVertex {
            clip: [0.0, 0.0, z, w],
            ..Default::default()
        }
    }

    #[test]
    fn a_triangle_through_the_near_plane_becomes_a_quad_on_it() {
        let mut c = Clipper::default();
        let poly = c.clip([v(-3.0, 1.0), v(0.0, 1.0), v(0.5, 1.0)]).to_vec();
        assert_eq!(poly.len(), 4, "{poly:?}");
        for p in &poly {
            assert!(p.clip[2] >= -p.clip[3] - 1e-12, "{p:?}");
        }
        assert_eq!(poly.iter().filter(|p| p.clip[2] == -p.clip[3]).count(), 2);
    }

    #[test]
    fn inside_stays_outside_goes() {
        let mut c = Clipper::default();
        assert_eq!(c.clip([v(0.0, 1.0), v(0.1, 1.0), v(0.2, 1.0)]).len(), 3);
        assert!(
            c.clip([v(-2.0, 1.0), v(-3.0, 1.0), v(-4.0, 1.0)])
                .is_empty()
        );
        assert!(c.clip([v(2.0, 1.0), v(3.0, 1.0), v(4.0, 1.0)]).is_empty());
        assert_eq!(outcode(&[0.0, 0.0, -2.0, 1.0]), 1);
        assert_eq!(outcode(&[0.0, 0.0, 2.0, 1.0]), 2);
        assert_eq!(outcode(&[0.0, 0.0, 1.0, 1.0]), 0);
    }
}
