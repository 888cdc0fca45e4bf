//! The boxes change no answer: [`Occluders::blocked`] against the hit test on every
//! triangle, for rays a renderer casts (from points on the default scene's surfaces to
//! its lights, and in random directions) and for rays built to graze: through vertices,
//! along edges and box faces, nearly parallel to triangles.

use glam::DVec3;

use super::*;
use crate::scene::Scene;

/// A small deterministic generator (xorshift64*), numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn vec(&mut self) -> DVec3 {
        DVec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0
    }
}

fn shadowed_scene() -> Scene {
    let mut scene = Scene::default_scene().expect("default scene");
    scene.render.shadows = true;
    scene
}

/// A random point of a random triangle (barycentric), nudged off it along `jitter`.
fn surface_point(occ: &Occluders, rng: &mut Rng, jitter: f64) -> DVec3 {
    let t = occ.triangles[(rng.next() * occ.triangles.len() as f64) as usize];
    let (mut u, mut v) = (rng.next(), rng.next());
    if u + v > 1.0 {
        (u, v) = (1.0 - u, 1.0 - v);
    }
    t.p0 + u * t.e1 + v * t.e2 + jitter * rng.vec()
}

/// Compares the two answers on `rays` (origin, direction, t_max); returns how many were
/// blocked, after failing with the first ray where they differ.
fn agree(occ: &Occluders, rays: impl IntoIterator<Item = (DVec3, DVec3, f64)>) -> (usize, usize) {
    let (mut blocked, mut all) = (0, 0);
    for (o, d, t_max) in rays {
        let (fast, every) = (occ.blocked(o, d, t_max), occ.blocked_by_any(o, d, t_max));
        assert_eq!(
            fast, every,
            "ray {o} + t {d}, t < {t_max}: boxes {fast}, every triangle {every}"
        );
        blocked += usize::from(every);
        all += 1;
    }
    (blocked, all)
}

#[test]
fn the_boxes_change_no_shadow_ray_of_the_default_scene() {
    let scene = shadowed_scene();
    let occ = Occluders::new(&scene);
    let lighting = crate::lighting::Lighting::new(&scene);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut rays = Vec::new();
    for _ in 0..800 {
        let p = surface_point(&occ, &mut rng, 1e-4);
        for s in &lighting.samples {
            rays.push(match s.kind {
                SampleKind::Point(l) => (p, l - p, 1.0 - EPSILON),
                SampleKind::Directional(l) => (p, l * 40.0, f64::INFINITY),
            });
        }
        rays.push((p, rng.vec() * 20.0, 1.0 - EPSILON));
    }
    let (blocked, all) = agree(&occ, rays);
    eprintln!("{blocked} of {all} rays blocked");
    assert!(
        blocked > all / 20 && blocked < all - all / 20,
        "{blocked} of {all}: too one-sided a sample"
    );
}

#[test]
fn the_boxes_change_no_grazing_ray() {
    let scene = shadowed_scene();
    let occ = Occluders::new(&scene);
    let mut rng = Rng(0x0123_4567_89ab_cdef);
    let mut rays = Vec::new();
    for _ in 0..3000 {
        // From a random point towards a vertex, an edge point or a box corner of a
        // triangle, ending just before, at or just after it; and rays nearly in a
        // triangle's plane.
        let t = occ.triangles[(rng.next() * occ.triangles.len() as f64) as usize];
        let o = surface_point(&occ, &mut rng, 0.5);
        let k = rng.next();
        let target = match (rng.next() * 4.0) as u32 {
            0 => t.p0,
            1 => t.p0 + t.e1,
            2 => t.p0 + k * t.e1 + (1.0 - k) * t.e2,
            _ => t.p0 + k * t.e2,
        };
        let end = [1.0 - 1e-12, 1.0, 1.0 + 1e-12][(rng.next() * 3.0) as usize];
        rays.push((o, (target - o) * end, 1.0 - EPSILON));
        rays.push((o, (target - o) * 1e3, f64::INFINITY));
        let n = t.e1.cross(t.e2).normalize_or_zero();
        let along = (t.e1 + 1e-10 * rng.next() * n) * 10.0;
        rays.push((t.p0 - 0.5 * along + 1e-12 * n, along, f64::INFINITY));
    }
    let (blocked, all) = agree(&occ, rays);
    eprintln!("{blocked} of {all} grazing rays blocked");
    assert!(blocked > 0 && blocked < all, "{blocked} of {all}");
}

/// The comparison can fail: with boxes shrunk by a tenth of a pixel's worth of the
/// scene, rays through their triangles' edges get through where every triangle blocks.
#[test]
fn shrunk_boxes_are_caught() {
    let scene = shadowed_scene();
    let mut occ = Occluders::new(&scene);
    let shrink = 1e-3 * occ.radius + occ.pad;
    for b in &mut occ.blocks {
        b.lo += shrink;
        b.hi -= shrink;
    }
    let mut rng = Rng(7);
    let differ = (0..20000).any(|_| {
        let t = occ.triangles[(rng.next() * occ.triangles.len() as f64) as usize];
        let o = surface_point(&occ, &mut rng, 0.5);
        let d = (t.p0 - o) * 1e3;
        occ.blocked(o, d, f64::INFINITY) != occ.blocked_by_any(o, d, f64::INFINITY)
    });
    assert!(
        differ,
        "shrunk boxes changed no answer: the comparison has no power"
    );
}
