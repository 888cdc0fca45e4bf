//! The lighting kernel's 8-lane evaluation: the lighting equation of a [`LightKernel`]
//! on 8 points at once (f32, structure of arrays), used by the vertex stage (Gouraud),
//! setup (flat) and shade (Phong). Compiled once per SIMD level (see `super::simd`).

use super::kernel::features::*;
use super::kernel::{JitteredF32, LightKernel, MaterialF32, PointF32, f3};
use super::shadow::Shadows;
use super::simd::{Bound, V3, at_level, cast, f32x8, i32x8, pow, rsqrt};
use std::ops::{Add, Mul, Sub};

/// A jittered sample's points at the 8 pixels from `pixels` (x, y) along the row.
#[inline(always)]
fn jittered_points(j: &JitteredF32, pixels: [u32; 2]) -> V3 {
    let p: [[f32; 3]; 8] = std::array::from_fn(|k| {
        f3(j.jitter
            .point([pixels[0].wrapping_add(k as u32), pixels[1]]))
    });
    V3 {
        x: f32x8::from_array(p.map(|q| q[0])),
        y: f32x8::from_array(p.map(|q| q[1])),
        z: f32x8::from_array(p.map(|q| q[2])),
    }
}

/// Where a point light sits (or, for a directional light, the direction towards it) for
/// 8 lanes: one place for all (`[f32; 3]`), or one per lane (`V3`: a jittered sample).
/// Generic rather than an enum so that a kernel without jitter is the code for one place.
trait Place: Copy {
    /// The place on every lane.
    fn v3(self) -> V3;
    /// Lane `k`'s place.
    fn lane(&self, k: usize) -> glam::Vec3A;
}

impl Place for [f32; 3] {
    #[inline(always)]
    fn v3(self) -> V3 {
        V3::splat(self)
    }

    #[inline(always)]
    fn lane(&self, _: usize) -> glam::Vec3A {
        glam::Vec3A::from_array(*self)
    }
}

impl Place for V3 {
    #[inline(always)]
    fn v3(self) -> V3 {
        self
    }

    #[inline(always)]
    fn lane(&self, k: usize) -> glam::Vec3A {
        glam::Vec3A::new(
            self.x.to_array()[k],
            self.y.to_array()[k],
            self.z.to_array()[k],
        )
    }
}

/// A material per lane.
#[derive(Clone, Copy, Debug, Default)]
pub struct MatX8 {
    pub ambient: V3,
    pub diffuse: V3,
    pub specular: V3,
    pub base: V3,
    pub shininess: V3,
    /// Lane mask: Schlick weight.
    pub schlick: f32x8,
    /// Every lane has one shininess in all three channels (one pow instead of three).
    pub grey_shininess: bool,
    /// Every lane has this one small integer shininess in all channels: the specular
    /// power is then a short chain of multiplications instead of exp2(n log2 x).
    pub int_shininess: Option<u32>,
    /// Some lane has a nonzero specular coefficient.
    pub any_specular: bool,
}

impl MatX8 {
    pub fn splat(m: &MaterialF32) -> MatX8 {
        at_level(
            #[inline(always)]
            || MatX8 {
                ambient: V3::splat(m.ambient),
                diffuse: V3::splat(m.diffuse),
                specular: V3::splat(m.specular),
                base: V3::splat(m.base),
                shininess: V3::splat(m.shininess),
                schlick: if m.schlick {
                    f32x8::splat(f32::from_bits(u32::MAX))
                } else {
                    f32x8::ZERO
                },
                grey_shininess: m.grey_shininess,
                int_shininess: m.int_shininess,
                any_specular: m.has_specular(),
            },
        )
    }

    /// Lane i takes `mats[ids[i]]`.
    pub fn gather(mats: &[MaterialF32], ids: &[u32; 8]) -> MatX8 {
        at_level(
            #[inline(always)]
            || {
                if ids.iter().all(|&i| i == ids[0]) {
                    return MatX8::splat(&mats[ids[0] as usize]);
                }
                let g = |f: &dyn Fn(&MaterialF32) -> [f32; 3]| -> V3 {
                    let mut x = [0f32; 8];
                    let mut y = [0f32; 8];
                    let mut z = [0f32; 8];
                    for l in 0..8 {
                        let v = f(&mats[ids[l] as usize]);
                        x[l] = v[0];
                        y[l] = v[1];
                        z[l] = v[2];
                    }
                    V3 {
                        x: f32x8::from_array(x),
                        y: f32x8::from_array(y),
                        z: f32x8::from_array(z),
                    }
                };
                let mut schlick = [0f32; 8];
                let mut grey = true;
                let mut any_specular = false;
                for l in 0..8 {
                    let m = &mats[ids[l] as usize];
                    if m.schlick {
                        schlick[l] = f32::from_bits(u32::MAX);
                    }
                    grey &= m.grey_shininess;
                    any_specular |= m.has_specular();
                }
                MatX8 {
                    ambient: g(&|m| m.ambient),
                    diffuse: g(&|m| m.diffuse),
                    specular: g(&|m| m.specular),
                    base: g(&|m| m.base),
                    shininess: g(&|m| m.shininess),
                    schlick: f32x8::from_array(schlick),
                    grey_shininess: grey,
                    int_shininess: None,
                    any_specular,
                }
            },
        )
    }
}

/// x^e by binary exponentiation (x >= 0; 0^0 = 1): at most 2 log2(e) multiplications,
/// exact to a few ulps, no branch per lane (the exponent is uniform over the batch).
#[inline(always)]
pub fn powi(x: f32x8, mut e: u32) -> f32x8 {
    let mut result = f32x8::ONE;
    let mut base = x;
    while e != 0 {
        if e & 1 != 0 {
            result *= base;
        }
        e >>= 1;
        if e != 0 {
            base *= base;
        }
    }
    result
}

/// The lit colour at 8 points `p` with unit normals `n` (unclamped), no shadows, by
/// the general kernel of `k`, at the 8 pixels from `pixels` if given.
#[cfg(test)]
pub fn shade_general(k: &LightKernel, m: &MatX8, p: V3, n: V3, pixels: Option<[u32; 2]>) -> V3 {
    at_level(
        #[inline(always)]
        || super::kernel::with_kernel!(k.general_flags(), F => shade::<F>(k, m, p, n, None, 0, pixels)),
    )
}

/// The lit colour at 8 points by kernel `F`; with `shadows` (and `F` has SHADOWS),
/// each light sample's diffuse and specular terms are dropped on the lanes of
/// `active` (a lane bit mask) where it is blocked. `p` is read only where
/// [`needs_positions`]`(F)`. `pixels`: the frame pixel (x, y) of lane 0, the lanes
/// along its row, where the points are pixels (Phong): jittered samples are placed
/// per lane; without it they sit at their cells' centres.
#[inline(always)]
pub fn shade<const F: u32>(
    k: &LightKernel,
    m: &MatX8,
    p: V3,
    n: V3,
    shadows: Option<&Shadows>,
    active: u32,
    pixels: Option<[u32; 2]>,
) -> V3 {
    let spec = F & SPECULAR != 0;
    let general = F & GENERAL != 0;
    let zero = f32x8::ZERO;
    let shadows = if F & SHADOWS != 0 { shadows } else { None };
    let v = if spec && F & LOCAL_VIEWER != 0 {
        let (to, ok) = V3::splat(k.eye).sub(p).normalize();
        V3::select(ok, to, V3::splat(k.backward))
    } else {
        V3::splat(k.backward)
    };
    // Phong with an infinite viewer: N.V once for all directional lights.
    let ndotv = if spec && F & (BLINN | LOCAL_VIEWER) == 0 {
        n.dot(v)
    } else {
        zero
    };
    let mut c = m.base;
    for l in &k.dirs {
        let ldir = V3::splat(l.dir);
        let ndotl = n.dot(ldir);
        let lit = ndotl.simd_gt(zero);
        let mut direct = m
            .diffuse
            .mul(V3::splat(l.diffuse))
            .scale(ndotl.at_least(zero));
        if spec && (general || (m.any_specular && l.has_specular)) && lit.to_bitmask() != 0 {
            let s = if F & BLINN != 0 {
                if F & LOCAL_VIEWER != 0 {
                    let (h, ok) = ldir.add(v).normalize();
                    ok.select(n.dot(h), zero)
                } else if l.half_ok {
                    n.dot(V3::splat(l.half))
                } else {
                    zero
                }
            } else if F & LOCAL_VIEWER != 0 {
                n.scale(ndotl + ndotl).sub(ldir).dot(v)
            } else {
                (ndotl + ndotl) * ndotv - f32x8::splat(l.ldotv)
            };
            direct = direct.add(specular::<F>(m, s, ndotl, l.specular, lit));
        }
        if let Some(sh) = shadows {
            direct = shadowed(direct, sh, false, l.dir, p, lit.to_bitmask() & active);
        }
        if general {
            // Neutral ambient (folded: 0), spot (admits everything) and attenuation.
            let term = m.ambient.mul(V3::splat([0.0; 3])).add(direct);
            let cos = -ldir.dot(V3::splat([0.0, 0.0, -1.0]));
            let f = cos
                .simd_ge(f32x8::splat(f32::NEG_INFINITY))
                .select(pow(cos.at_least(zero), zero), zero);
            let att = f32x8::ONE / (f32x8::ONE + zero * (zero + zero * zero));
            c = c.add(term.scale(f).scale(att));
        } else {
            c = c.add(direct);
        }
    }
    if F & (POINTS | EXTRAS) != 0 {
        for l in &k.points {
            c = c.add(point_term::<F, _>(l, l.pos, m, p, n, v, shadows, active));
        }
    }
    if F & EXTRAS != 0 {
        for l in &k.extras {
            c = c.add(point_term::<F, _>(l, l.pos, m, p, n, v, shadows, active));
        }
    }
    debug_assert!(
        F & JITTER != 0 || k.jittered.is_empty(),
        "kernel {F} drops jitter"
    );
    if F & JITTER != 0 {
        for j in &k.jittered {
            let l = &j.light;
            c = c.add(match pixels {
                Some(px) => {
                    point_term::<F, _>(l, jittered_points(j, px), m, p, n, v, shadows, active)
                }
                None => point_term::<F, _>(l, l.pos, m, p, n, v, shadows, active),
            });
        }
    }
    c
}

/// One point light's term, the light `at` its place (`l.pos`, or per lane).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn point_term<const F: u32, P: Place>(
    l: &PointF32,
    at: P,
    m: &MatX8,
    p: V3,
    n: V3,
    v: V3,
    shadows: Option<&Shadows>,
    active: u32,
) -> V3 {
    let spec = F & SPECULAR != 0;
    let general = F & GENERAL != 0;
    let zero = f32x8::ZERO;
    let to = at.v3().sub(p);
    let (ldir, dist, d2) = towards(l.exact, to, n);
    let ndotl = n.dot(ldir);
    let lit = ndotl.simd_gt(zero);
    let mut direct = m
        .diffuse
        .mul(V3::splat(l.diffuse))
        .scale(ndotl.at_least(zero));
    if spec && (general || (m.any_specular && l.has_specular)) && lit.to_bitmask() != 0 {
        let s = if F & BLINN != 0 {
            let (h, ok) = ldir.add(v).normalize();
            ok.select(n.dot(h), zero)
        } else {
            n.scale(ndotl + ndotl).sub(ldir).dot(v)
        };
        direct = direct.add(specular::<F>(m, s, ndotl, l.specular, lit));
    }
    if let Some(sh) = shadows {
        direct = shadowed(direct, sh, true, at, p, lit.to_bitmask() & active);
    }
    if !general && !l.has_ambient && l.spot.is_none() && l.att.is_none() {
        return direct;
    }
    let mut term = if !general && !l.has_ambient {
        direct
    } else {
        m.ambient.mul(V3::splat(l.ambient)).add(direct)
    };
    // The general kernel's neutral spot: exponent 0, admitting every direction.
    let spot = match l.spot {
        Some(s) => Some(s),
        None if general => Some(([0.0, 0.0, -1.0], 0.0, f32::NEG_INFINITY)),
        None => None,
    };
    if let Some(cone) = spot {
        term = term.scale(spot_factor(l, cone, ldir, to, d2));
    }
    let att = match l.att {
        Some(k) => Some(k),
        None if general => Some([1.0, 0.0, 0.0]),
        None => None,
    };
    match att {
        Some(k) => attenuated(term, k, dist),
        None => term,
    }
}

/// The unit vector along `to` (points -> light), the distance and, where the light is not
/// `exact`, the squared distance (0 where it is); `n` where `to` is zero.
#[inline(always)]
fn towards(exact: bool, to: V3, n: V3) -> (V3, f32x8, f32x8) {
    if exact {
        let (ldir, dist) = scaled(to, n);
        return (ldir, dist, f32x8::ZERO);
    }
    let d2 = to.dot(to);
    // A point at the light (d = 0: L = N, the distance 0) or within 1e-19 of it (a
    // subnormal square, which the reciprocal square root estimate takes as 0) would meet
    // 0 * infinity = NaN here (the distance d2 / sqrt(d2), the direction): such batches,
    // and squares that overflow, go through the scaled vector.
    let normal = d2.is_finite() & d2.simd_ge(f32x8::splat(f32::MIN_POSITIVE));
    let (ldir, dist) = if normal.to_bitmask() == 0xff {
        // Every square here is normal (not 0): the point is away from the light.
        let r = rsqrt(d2);
        (to.scale(r), d2 * r)
    } else {
        scaled(to, n)
    };
    (ldir, dist, d2)
}

/// The spot factor of light `l` with cone `(dir, exp, cos_cutoff)` at points whose unit
/// vector to the light is `ldir` (`to` unnormalised, of squared length `d2`, where `l` is
/// not exact): the cosine to the axis raised to `exp` inside the cone, 0 outside.
#[inline(always)]
fn spot_factor(
    l: &PointF32,
    (dir, exp, cos_cutoff): ([f32; 3], f32, f32),
    ldir: V3,
    to: V3,
    d2: f32x8,
) -> f32x8 {
    let zero = f32x8::ZERO;
    let cos = -ldir.dot(V3::splat(dir));
    let c = f32x8::splat(cos_cutoff);
    let inside = if l.spot.is_some() && !l.exact {
        // -L.D >= cos(cutoff) without the rounding of normalising L (cutoff 0 must light
        // the point exactly on the axis): (-to.D)^2 >= c^2 |to|^2.
        let t = -to.dot(V3::splat(dir));
        let exact = t.simd_ge(zero) & (t * t).simd_ge(c * c * d2);
        d2.simd_gt(zero).select(exact, cos.simd_ge(c))
    } else {
        cos.simd_ge(c)
    };
    inside.select(pow(cos.at_least(zero), f32x8::splat(exp)), zero)
}

/// `term` attenuated by 1 / (k0 + k1 d + k2 d^2) at distances `dist`.
#[inline(always)]
fn attenuated(term: V3, k: [f32; 3], dist: f32x8) -> V3 {
    let zero = f32x8::ZERO;
    let den = f32x8::splat(k[0]) + dist * (f32x8::splat(k[1]) + dist * f32x8::splat(k[2]));
    let att = f32x8::ONE / den;
    if k[0] > 0.0 {
        // The denominator is at least kc: never 0.
        return term.scale(att);
    }
    // The format: +infinity where the bracket is positive, 0 where it is 0.
    let inf = den.simd_le(zero);
    let fix = |t: f32x8| {
        inf.select(
            t.simd_gt(zero).select(f32x8::splat(f32::INFINITY), zero),
            t * att,
        )
    };
    V3 {
        x: fix(term.x),
        y: fix(term.y),
        z: fix(term.z),
    }
}

/// P -> light (`to`) normalised through a vector scaled by its largest component, and
/// the distance, for distances whose square overflows f32 (a far light, or a far point);
/// `n` where `to` is zero.
#[inline(always)]
fn scaled(to: V3, n: V3) -> (V3, f32x8) {
    let (zero, one) = (f32x8::ZERO, f32x8::ONE);
    let m = to.x.abs().max(to.y.abs()).max(to.z.abs());
    let away = m.simd_gt(zero);
    let u = to.scale(one / m);
    let len = u.length();
    (
        V3::select(away, u.scale(one / len), n),
        away.select(m * len, zero),
    )
}

/// The specular term W * l.specular * max(s, 0)^n on the `lit` lanes.
#[inline(always)]
fn specular<const F: u32>(m: &MatX8, s: f32x8, ndotl: f32x8, ls: [f32; 3], lit: f32x8) -> V3 {
    let zero = f32x8::ZERO;
    let s = s.at_least(zero);
    let sp = if let Some(e) = m.int_shininess {
        let k = powi(s, e);
        V3 { x: k, y: k, z: k }
    } else if m.grey_shininess {
        let k = pow(s, m.shininess.x);
        V3 { x: k, y: k, z: k }
    } else {
        V3 {
            x: pow(s, m.shininess.x),
            y: pow(s, m.shininess.y),
            z: pow(s, m.shininess.z),
        }
    };
    let w = if F & GENERAL == 0 && m.schlick.to_bitmask() == 0 {
        m.specular
    } else {
        let t = f32x8::ONE - ndotl.at_least(zero);
        let t2 = t * t;
        let k5 = t2 * t2 * t;
        V3::select(
            m.schlick,
            m.specular
                .add(V3::splat([1.0; 3]).sub(m.specular).scale(k5)),
            m.specular,
        )
    };
    let spec = w.mul(V3::splat(ls)).mul(sp);
    V3::select(lit, spec, V3::splat([0.0; 3]))
}

/// `direct` with the lanes of `lanes` where the light (a point at `pos`, or directional
/// towards `pos`) is blocked at `p` set to 0.
#[inline(always)]
fn shadowed<P: Place>(direct: V3, sh: &Shadows, point: bool, pos: P, p: V3, lanes: u32) -> V3 {
    let blocked = occlusion(sh, point, pos, p, lanes);
    if blocked == 0 {
        return direct;
    }
    let keep: f32x8 = cast(i32x8::from_array(std::array::from_fn(|k| {
        if blocked >> k & 1 == 0 { -1 } else { 0 }
    })));
    V3::select(keep, direct, V3::splat([0.0; 3]))
}

/// Lanes (of `lanes`) where the light is blocked at `p`.
#[inline(never)]
fn occlusion<P: Place>(sh: &Shadows, point: bool, pos: P, p: V3, mut lanes: u32) -> u32 {
    at_level(
        #[inline(always)]
        || {
            let (x, y, z) = (p.x.to_array(), p.y.to_array(), p.z.to_array());
            let mut blocked = 0;
            while lanes != 0 {
                let k = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let q = glam::Vec3A::new(x[k], y[k], z[k]);
                let lp = pos.lane(k);
                let b = if point {
                    sh.point_blocked(q, lp)
                } else {
                    sh.directional_blocked(q, lp)
                };
                if b {
                    blocked |= 1 << k;
                }
            }
            blocked
        },
    )
}

#[cfg(test)]
mod tests {
    //! The SIMD kernel against the scalar f64 lighting equation, lane by lane, over random
    //! points, normals and per-lane materials, for every feature of the format.
    use std::path::Path;

    use glam::DVec3;

    use super::super::kernel::folded_ambient;
    use super::*;
    use crate::lighting::Lighting;
    use crate::scene::parse::parse_desc;

    const SCENE: &str = r#"
format = 1
[render]
shading = "phong"
specular = "SPEC"
local_viewer = LOCAL
[camera]
eye = [1.0, 2.0, 6.0]
[ambient]
color = [0.1, 0.15, 0.2]
[[light]]
position = [2.0, 3.0, 4.0, 1.0]
ambient = [0.05, 0.02, 0.01]
diffuse = [0.9, 0.8, 0.7]
specular = [1.0, 0.9, 0.8]
attenuation = [0.5, 0.1, 0.02]
[[light]]
position = [-1.0, 0.5, 0.3, 0.0]
diffuse = [0.3, 0.3, 0.4]
specular = [0.5, 0.5, 0.5]
[[light]]
position = [0.0, 4.0, 0.0, 1.0]
diffuse = [0.7, 0.7, 0.7]
specular = [0.7, 0.6, 0.5]
spot_direction = [0.0, -1.0, 0.1]
spot_exponent = 8.0
spot_cutoff_deg = 50.0
[[light]]
position = [0.0, 2.0, 3.0, 1.0]
diffuse = [0.6, 0.5, 0.4]
specular = [0.6, 0.6, 0.6]
area = { u = [1.0, 0.0, 0.0], v = [0.0, 1.0, 0.0], samples = [3, 2] }
[[light]]
position = [-1.0, 3.0, 1.0, 1.0]
ambient = [0.04, 0.04, 0.04]
diffuse = [0.5, 0.6, 0.4]
specular = [0.8, 0.8, 0.8]
attenuation = [0.7, 0.1, 0.05]
area = { u = [1.5, 0.0, 0.0], v = [0.0, 0.3, 1.0], samples = [4, 4], jitter = true }
[[material]]
name = "plastic"
diffuse = [0.2, 0.4, 0.9]
specular = [1.0, 1.0, 1.0]
shininess = 25.0
[[material]]
name = "metal"
ambient = [0.3, 0.2, 0.1]
diffuse = [0.5, 0.4, 0.3]
specular = [0.6, 0.5, 0.4]
emission = [0.05, 0.0, 0.02]
shininess = [10.0, 40.0, 160.0]
specular_weight = "schlick"
[[material]]
name = "matte"
diffuse = [0.7, 0.7, 0.7]
"#;

    /// A small deterministic generator (xorshift), so failures reproduce.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.next()
        }
    }

    #[test]
    fn simd_kernel_matches_scalar_lighting_lane_by_lane() {
        let mut worst = 0f64;
        for spec in ["blinn", "phong"] {
            for local in ["true", "false"] {
                let text = SCENE.replace("SPEC", spec).replace("LOCAL", local);
                let desc = parse_desc(&text, Path::new("kernel.toml"), Path::new("."))
                    .expect("test scene parses");
                let scene = desc.scene;
                let lighting = Lighting::new(&scene);
                let mut kernel = LightKernel::default();
                kernel.update(&lighting);
                let ambient = scene.ambient + folded_ambient(&lighting);
                let mats: Vec<MaterialF32> = scene
                    .materials
                    .iter()
                    .map(|m| MaterialF32::new(m, ambient))
                    .collect();
                let mut rng = Rng(0x9e3779b97f4a7c15);
                for _ in 0..500 {
                    let mut ps = [DVec3::ZERO; 8];
                    let mut ns = [DVec3::ZERO; 8];
                    let mut ids = [0u32; 8];
                    for l in 0..8 {
                        ps[l] = DVec3::new(
                            rng.range(-2.0, 2.0),
                            rng.range(-1.0, 2.0),
                            rng.range(-2.0, 2.0),
                        );
                        ns[l] = DVec3::new(
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                        )
                        .normalize_or(DVec3::Y);
                        ids[l] = (rng.next() * mats.len() as f64) as u32 % mats.len() as u32;
                    }
                    // Every other batch is one material (the broadcast path, with the
                    // integer-power chain where the shininess allows it).
                    if rng.next() < 0.5 {
                        ids = [ids[0]; 8];
                    }
                    let v = |f: &dyn Fn(usize) -> f64| {
                        f32x8::from_array(std::array::from_fn(|l| f(l) as f32))
                    };
                    let p = V3 {
                        x: v(&|l| ps[l].x),
                        y: v(&|l| ps[l].y),
                        z: v(&|l| ps[l].z),
                    };
                    let n = V3 {
                        x: v(&|l| ns[l].x),
                        y: v(&|l| ns[l].y),
                        z: v(&|l| ns[l].z),
                    };
                    // Jittered samples per pixel, or at their cells' centres.
                    let (x0, y0) = ((rng.next() * 5000.0) as u32, (rng.next() * 5000.0) as u32);
                    let pixels = (rng.next() < 0.8).then_some([x0, y0]);
                    let c = shade_general(&kernel, &MatX8::gather(&mats, &ids), p, n, pixels);
                    let (r, g, b) = (c.x.to_array(), c.y.to_array(), c.z.to_array());
                    for l in 0..8 {
                        let m = &scene.materials[ids[l] as usize];
                        let at = pixels.map(|[x, y]| [x + l as u32, y]);
                        let want = lighting.shade_at(m, ps[l], ns[l], at, |_, _| false);
                        let got = DVec3::new(r[l].into(), g[l].into(), b[l].into());
                        let err = (got - want).abs().max_element();
                        worst = worst.max(err);
                        assert!(
                            err < 2e-4,
                            "{spec} local={local}: lane {l} p={} n={} material {}: simd {got} scalar {want} (err {err:e})",
                            ps[l],
                            ns[l],
                            ids[l]
                        );
                    }
                }
            }
        }
        eprintln!("worst |simd - scalar| = {worst:e}");
    }
}
