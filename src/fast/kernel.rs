//! The lighting kernel: the lighting equation on 8 points at once (f32, structure of
//! arrays), used by the vertex stage (Gouraud), setup (flat) and shade (Phong).
//!
//! [`LightKernel`] is the SIMD twin of the scalar [`crate::lighting::Lighting`] (f64); tests
//! check them lane by lane. Lights are expanded (area lights into their point samples)
//! once per frame and sorted into four lists: directional lights, plain point lights
//! (no spot, no attenuation), the rest, and the samples of jittered distributed lights
//! (placed per pixel, by the scalar [`Jitter::point`], when the caller gives the pixels:
//! Phong; evaluated only by the kernels with [`features::JITTER`], which the plan picks
//! only for a frame that has them, so other frames run the code they ran without it); a
//! light's ambient term is folded into the material base wherever nothing scales it (no
//! spot, no attenuation).
//!
//! The kernel is generic over a set of feature flags ([`features`]): each combination the
//! scene plan ([`super::plan`]) can choose compiles to straight-line code without the
//! terms the scene does not have. [`features::GENERAL`] is the kernel without a plan:
//! every term of every light evaluated, with neutral values where the scene has none
//! (attenuation [1, 0, 0], a spot of exponent 0 that admits every direction, a specular
//! coefficient of 0); it gives the same bytes as every specialised kernel.

use super::shadow::Shadows;
use super::simd::{Bound, V3, cast, f32x8, i32x8, pow, rsqrt};
use crate::lighting::{Jitter, LightSample, Lighting, SampleKind};
use crate::scene::{Material, SpecularModel, SpecularWeight};
use std::ops::{Add, Mul, Sub};

fn f3(v: glam::DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// The feature flags of a lighting kernel. A kernel with a flag off has no code for it;
/// the plan only picks a kernel whose missing features the scene does not use.
pub mod features {
    /// Specular terms (some material and some light have one).
    pub const SPECULAR: u32 = 1;
    /// Blinn (N.H) instead of Phong (R.V); only with `SPECULAR`.
    pub const BLINN: u32 = 2;
    /// Local viewer; only with `SPECULAR` (V is used nowhere else).
    pub const LOCAL_VIEWER: u32 = 4;
    /// Plain point lights (no spot, no attenuation).
    pub const POINTS: u32 = 8;
    /// Point lights with a spot cone, attenuation or an ambient term that these scale.
    pub const EXTRAS: u32 = 16;
    /// Shadow rays.
    pub const SHADOWS: u32 = 32;
    /// No plan: every term of every light, neutral values where the scene has none.
    pub const GENERAL: u32 = 64;
    /// Samples of jittered distributed lights, placed per pixel; only with `ALL` (a
    /// kernel without it has no code for them, and the plan picks it only where the
    /// frame has none).
    pub const JITTER: u32 = 128;

    /// Directional lights, diffuse only.
    pub const DIRECTIONAL_DIFFUSE: u32 = 0;
    /// Any lights, diffuse only.
    pub const DIFFUSE: u32 = POINTS | EXTRAS;
    /// Any lights, specular in the scene's model and viewer, no shadows.
    pub const LIT: u32 = POINTS | EXTRAS | SPECULAR;
    /// Everything.
    pub const ALL: u32 = POINTS | EXTRAS | SPECULAR | SHADOWS | GENERAL;

    /// Whether a kernel reads the shading point's position (skipped otherwise: a
    /// directional-only, infinite-viewer scene without shadows never interpolates it).
    pub const fn needs_positions(f: u32) -> bool {
        f & (POINTS | EXTRAS | LOCAL_VIEWER | SHADOWS) != 0
    }

    /// A short name of a kernel, for `--explain`.
    pub fn name(f: u32) -> String {
        let tier = match f & !(BLINN | LOCAL_VIEWER | JITTER) {
            DIRECTIONAL_DIFFUSE => "directional-diffuse",
            DIFFUSE => "diffuse",
            LIT => "lit",
            ALL => "general",
            _ => "custom",
        };
        let mut s = tier.to_string();
        if f & SPECULAR != 0 {
            s += if f & BLINN != 0 { "+blinn" } else { "+phong" };
            s += if f & LOCAL_VIEWER != 0 {
                "+local-viewer"
            } else {
                "+infinite-viewer"
            };
        }
        if f & JITTER != 0 {
            s += "+jitter";
        }
        s
    }
}

/// Calls `$body` with `$F` bound to the const feature set `$flags` (one of the kernels
/// the plan chooses from; any other value runs the general kernel with the same model,
/// viewer and jitter). The match runs once per frame stage or tile, never per pixel.
macro_rules! with_kernel {
    ($flags:expr, $F:ident => $body:expr) => {{
        use $crate::fast::kernel::features as kf;
        match $flags {
            kf::DIRECTIONAL_DIFFUSE => {
                const $F: u32 = kf::DIRECTIONAL_DIFFUSE;
                $body
            }
            kf::DIFFUSE => {
                const $F: u32 = kf::DIFFUSE;
                $body
            }
            f if f == kf::LIT => {
                const $F: u32 = kf::LIT;
                $body
            }
            f if f == kf::LIT | kf::BLINN => {
                const $F: u32 = kf::LIT | kf::BLINN;
                $body
            }
            f if f == kf::LIT | kf::LOCAL_VIEWER => {
                const $F: u32 = kf::LIT | kf::LOCAL_VIEWER;
                $body
            }
            f if f == kf::LIT | kf::BLINN | kf::LOCAL_VIEWER => {
                const $F: u32 = kf::LIT | kf::BLINN | kf::LOCAL_VIEWER;
                $body
            }
            f => match f & (kf::BLINN | kf::LOCAL_VIEWER | kf::JITTER) {
                0 => {
                    const $F: u32 = kf::ALL;
                    $body
                }
                kf::BLINN => {
                    const $F: u32 = kf::ALL | kf::BLINN;
                    $body
                }
                kf::LOCAL_VIEWER => {
                    const $F: u32 = kf::ALL | kf::LOCAL_VIEWER;
                    $body
                }
                m if m == kf::BLINN | kf::LOCAL_VIEWER => {
                    const $F: u32 = kf::ALL | kf::BLINN | kf::LOCAL_VIEWER;
                    $body
                }
                kf::JITTER => {
                    const $F: u32 = kf::ALL | kf::JITTER;
                    $body
                }
                m if m == kf::JITTER | kf::BLINN => {
                    const $F: u32 = kf::ALL | kf::JITTER | kf::BLINN;
                    $body
                }
                m if m == kf::JITTER | kf::LOCAL_VIEWER => {
                    const $F: u32 = kf::ALL | kf::JITTER | kf::LOCAL_VIEWER;
                    $body
                }
                _ => {
                    const $F: u32 = kf::ALL | kf::JITTER | kf::BLINN | kf::LOCAL_VIEWER;
                    $body
                }
            },
        }
    }};
}
pub(crate) use with_kernel;

use features::*;

/// A point light sample in f32.
#[derive(Clone, Copy, Debug)]
struct PointF32 {
    pos: [f32; 3],
    /// Zero where folded into the material base.
    ambient: [f32; 3],
    /// `ambient` is not zero (asked per group, decided once).
    has_ambient: bool,
    diffuse: [f32; 3],
    specular: [f32; 3],
    /// `specular` is not zero (asked per group, decided once).
    has_specular: bool,
    /// None when [1, 0, 0] (no attenuation).
    att: Option<[f32; 3]>,
    /// (unit direction, exponent, cos cutoff)
    spot: Option<([f32; 3], f32, f32)>,
    /// Far light: normalise L through a vector scaled by its largest component (|L|^2
    /// would overflow f32 beyond about 1e19).
    exact: bool,
}

/// A sample of a jittered distributed light: the f32 light at its cell's centre (where
/// it is lit without pixels), and its cell.
#[derive(Clone, Copy, Debug)]
struct JitteredF32 {
    light: PointF32,
    jitter: Jitter,
}

impl JitteredF32 {
    /// The sample's points at the 8 pixels from `pixels` (x, y) along the row.
    #[inline(always)]
    fn points(&self, pixels: [u32; 2]) -> V3 {
        let p: [[f32; 3]; 8] = std::array::from_fn(|k| {
            f3(self
                .jitter
                .point([pixels[0].wrapping_add(k as u32), pixels[1]]))
        });
        V3 {
            x: f32x8::new(p.map(|q| q[0])),
            y: f32x8::new(p.map(|q| q[1])),
            z: f32x8::new(p.map(|q| q[2])),
        }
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

/// A directional light sample in f32, with what depends only on it and the (infinite)
/// viewer hoisted out of the pixel loop. Its ambient term is always folded.
#[derive(Clone, Copy, Debug)]
struct DirF32 {
    /// Unit direction towards the light.
    dir: [f32; 3],
    diffuse: [f32; 3],
    specular: [f32; 3],
    /// `specular` is not zero (asked per group, decided once).
    has_specular: bool,
    /// Blinn, infinite viewer: H = normalize(L + V), and whether L + V is nonzero.
    half: [f32; 3],
    half_ok: bool,
    /// Phong, infinite viewer: L.V (R.V = 2 (N.L) (N.V) - L.V).
    ldotv: f32,
}

/// Whether a light sample's ambient term can be folded into the material base: nothing
/// scales it per point (no spot cone, no attenuation).
pub fn folds_ambient(s: &LightSample) -> bool {
    s.spot.is_none() && s.attenuation == glam::DVec3::new(1.0, 0.0, 0.0)
}

/// The sum of the folded light ambient terms (see [`folds_ambient`]).
pub fn folded_ambient(lighting: &Lighting) -> glam::DVec3 {
    lighting
        .samples
        .iter()
        .filter(|s| folds_ambient(s))
        .map(|s| s.ambient)
        .sum()
}

/// Which of the kernel's lists a light sample goes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleClass {
    Directional,
    /// A point sample whose ambient folds into the materials (see [`folds_ambient`]).
    PlainPoint,
    OtherPoint,
    /// A sample of a jittered distributed light, placed per pixel.
    Jittered,
}

/// The one rule [`LightKernel::update`] and [`sample_counts`] split samples by.
pub fn sample_class(s: &LightSample) -> SampleClass {
    match s.kind {
        SampleKind::Directional(_) => SampleClass::Directional,
        SampleKind::Point(_) if s.jitter.is_some() => SampleClass::Jittered,
        SampleKind::Point(_) if folds_ambient(s) => SampleClass::PlainPoint,
        SampleKind::Point(_) => SampleClass::OtherPoint,
    }
}

/// The (directional, plain point, other point, jittered) light samples of `lighting`, as
/// [`LightKernel::update`] splits them, without allocating.
pub fn sample_counts(lighting: &Lighting) -> (usize, usize, usize, usize) {
    let mut counts = (0, 0, 0, 0);
    for s in &lighting.samples {
        match sample_class(s) {
            SampleClass::Directional => counts.0 += 1,
            SampleClass::PlainPoint => counts.1 += 1,
            SampleClass::OtherPoint => counts.2 += 1,
            SampleClass::Jittered => counts.3 += 1,
        }
    }
    counts
}

/// A material in f32, with its light-independent part folded.
#[derive(Clone, Copy, Debug)]
pub struct MaterialF32 {
    pub ambient: [f32; 3],
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    /// emission + ambient * (global ambient + the folded light ambients)
    pub base: [f32; 3],
    pub shininess: [f32; 3],
    pub schlick: bool,
    /// One shininess in all three channels, and that as a small integer if it is one
    /// ([`MatX8`]'s fields of the same names, worked out once here, not per group).
    pub grey_shininess: bool,
    pub int_shininess: Option<u32>,
    /// This material on all 8 lanes ([`MatX8::splat`]), built once, not per group.
    pub lanes: MatX8,
}

impl MaterialF32 {
    /// `ambient`: the global ambient plus [`folded_ambient`] of the lighting it is used
    /// with.
    pub fn new(m: &Material, ambient: glam::DVec3) -> MaterialF32 {
        let shininess = f3(m.shininess);
        let mut f = MaterialF32 {
            ambient: f3(m.ambient),
            diffuse: f3(m.diffuse),
            specular: f3(m.specular),
            base: f3(m.emission + m.ambient * ambient),
            shininess,
            schlick: m.specular_weight == SpecularWeight::Schlick,
            grey_shininess: shininess[0] == shininess[1] && shininess[1] == shininess[2],
            int_shininess: integer_power(shininess),
            lanes: MatX8::default(),
        };
        f.lanes = MatX8::splat(&f);
        f
    }

    /// Whether the material has a specular term (Schlick weights one even at ks = 0).
    pub fn has_specular(&self) -> bool {
        self.specular != [0.0; 3] || self.schlick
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
        MatX8 {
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
        }
    }

    /// Lane i takes `mats[ids[i]]`.
    pub fn gather(mats: &[MaterialF32], ids: &[u32; 8]) -> MatX8 {
        if ids.iter().all(|&i| i == ids[0]) {
            return mats[ids[0] as usize].lanes;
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
                x: f32x8::new(x),
                y: f32x8::new(y),
                z: f32x8::new(z),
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
            schlick: f32x8::new(schlick),
            grey_shininess: grey,
            int_shininess: None,
            any_specular,
        }
    }
}

/// A shininess that [`powi`] takes: the same small integer in all three channels.
fn integer_power(n: [f32; 3]) -> Option<u32> {
    let e = n[0];
    (n[1] == e && n[2] == e && (0.0..=1024.0).contains(&e) && e.fract() == 0.0).then_some(e as u32)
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

/// The lighting environment in f32, ready for 8-lane evaluation.
#[derive(Clone, Debug, Default)]
pub struct LightKernel {
    dirs: Vec<DirF32>,
    /// Point lights without spot and attenuation (ambient folded).
    points: Vec<PointF32>,
    /// Point lights with a spot cone or attenuation.
    extras: Vec<PointF32>,
    /// Samples of jittered distributed lights.
    jittered: Vec<JitteredF32>,
    blinn: bool,
    local_viewer: bool,
    eye: [f32; 3],
    backward: [f32; 3],
}

impl LightKernel {
    /// Refills from `lighting` (reusing the allocations).
    pub fn update(&mut self, lighting: &Lighting) {
        self.dirs.clear();
        self.points.clear();
        self.extras.clear();
        self.jittered.clear();
        let v = lighting.backward;
        for s in &lighting.samples {
            match s.kind {
                SampleKind::Directional(d) => {
                    let h = d + v;
                    let specular = f3(s.specular);
                    self.dirs.push(DirF32 {
                        dir: f3(d),
                        diffuse: f3(s.diffuse),
                        specular,
                        has_specular: specular != [0.0; 3],
                        half: f3(h.normalize_or_zero()),
                        half_ok: h.length_squared() > 0.0,
                        ldotv: d.dot(v) as f32,
                    });
                }
                SampleKind::Point(p) => {
                    let pos = f3(p);
                    let fold = folds_ambient(s);
                    // A jittered sample: far if any point of its light's rectangle may be.
                    let reach = s.jitter.map_or(p.abs(), |j| {
                        j.centre.abs() + 0.5 * (j.area.u.abs() + j.area.v.abs())
                    });
                    let ambient = if fold { [0.0; 3] } else { f3(s.ambient) };
                    let specular = f3(s.specular);
                    let light = PointF32 {
                        exact: reach.max_element() > 1e15,
                        pos,
                        ambient,
                        has_ambient: ambient != [0.0; 3],
                        diffuse: f3(s.diffuse),
                        specular,
                        has_specular: specular != [0.0; 3],
                        att: (s.attenuation != glam::DVec3::new(1.0, 0.0, 0.0))
                            .then(|| f3(s.attenuation)),
                        spot: s
                            .spot
                            .map(|sp| (f3(sp.direction), sp.exponent as f32, sp.cos_cutoff as f32)),
                    };
                    match (sample_class(s), s.jitter) {
                        (SampleClass::Jittered, Some(jitter)) => {
                            self.jittered.push(JitteredF32 { light, jitter })
                        }
                        (SampleClass::PlainPoint, _) => self.points.push(light),
                        _ => self.extras.push(light),
                    }
                }
            }
        }
        self.blinn = lighting.specular == SpecularModel::Blinn;
        self.local_viewer = lighting.local_viewer;
        self.eye = f3(lighting.eye);
        self.backward = f3(lighting.backward);
    }

    /// The general kernel's flags for this lighting's model and viewer.
    #[cfg(test)]
    pub fn general_flags(&self) -> u32 {
        ALL | self.mode_flags() | if self.jittered.is_empty() { 0 } else { JITTER }
    }

    /// BLINN and LOCAL_VIEWER as the lighting has them.
    #[cfg(test)]
    pub fn mode_flags(&self) -> u32 {
        (if self.blinn { BLINN } else { 0 }) | (if self.local_viewer { LOCAL_VIEWER } else { 0 })
    }

    /// The lit colour at 8 points `p` with unit normals `n` (unclamped), no shadows, by
    /// the general kernel, at the 8 pixels from `pixels` if given.
    #[cfg(test)]
    pub fn shade(&self, m: &MatX8, p: V3, n: V3, pixels: Option<[u32; 2]>) -> V3 {
        with_kernel!(self.general_flags(), F => self.shade_with::<F>(m, p, n, None, 0, pixels))
    }

    /// The lit colour at 8 points by kernel `F`; with `shadows` (and `F` has SHADOWS),
    /// each light sample's diffuse and specular terms are dropped on the lanes of
    /// `active` (a lane bit mask) where it is blocked. `p` is read only where
    /// [`needs_positions`]`(F)`. `pixels`: the frame pixel (x, y) of lane 0, the lanes
    /// along its row, where the points are pixels (Phong): jittered samples are placed
    /// per lane; without it they sit at their cells' centres.
    #[inline(always)]
    pub fn shade_with<const F: u32>(
        &self,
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
            let (to, ok) = V3::splat(self.eye).sub(p).normalize();
            V3::select(ok, to, V3::splat(self.backward))
        } else {
            V3::splat(self.backward)
        };
        // Phong with an infinite viewer: N.V once for all directional lights.
        let ndotv = if spec && F & (BLINN | LOCAL_VIEWER) == 0 {
            n.dot(v)
        } else {
            zero
        };
        let mut c = m.base;
        for l in &self.dirs {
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
            for l in &self.points {
                c = c.add(self.point_term::<F, _>(l, l.pos, m, p, n, v, shadows, active));
            }
        }
        if F & EXTRAS != 0 {
            for l in &self.extras {
                c = c.add(self.point_term::<F, _>(l, l.pos, m, p, n, v, shadows, active));
            }
        }
        debug_assert!(
            F & JITTER != 0 || self.jittered.is_empty(),
            "kernel {F} drops jitter"
        );
        if F & JITTER != 0 {
            for j in &self.jittered {
                let l = &j.light;
                c = c.add(match pixels {
                    Some(px) => {
                        self.point_term::<F, _>(l, j.points(px), m, p, n, v, shadows, active)
                    }
                    None => self.point_term::<F, _>(l, l.pos, m, p, n, v, shadows, active),
                });
            }
        }
        c
    }

    /// One point light's term, the light `at` its place (`l.pos`, or per lane).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn point_term<const F: u32, P: Place>(
        &self,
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
        let one = f32x8::ONE;
        // For the spot cone test: the unnormalised P -> light vector and its squared
        // length (point lights that are not far).
        let (mut to_light, mut d2) = (V3::splat([0.0; 3]), zero);
        // P -> light normalised through a vector scaled by its largest component, for
        // distances whose square overflows f32 (a far light, or a far point).
        let scaled = |to: V3| {
            let m = to.x.abs().max(to.y.abs()).max(to.z.abs());
            let away = m.simd_gt(zero);
            let u = to.scale(one / m);
            let len = u.length();
            (
                V3::select(away, u.scale(one / len), n),
                away.select(m * len, zero),
            )
        };
        let (ldir, dist) = if l.exact {
            scaled(at.v3().sub(p))
        } else {
            let to = at.v3().sub(p);
            (to_light, d2) = (to, to.dot(to));
            // A point at the light (d = 0: L = N, the distance 0) or within 1e-19 of it
            // (a subnormal square, which the reciprocal square root estimate takes as 0)
            // would meet 0 * infinity = NaN here (the distance d2 / sqrt(d2), the
            // direction): such batches, and squares that overflow, go through the
            // scaled vector.
            let normal = d2.is_finite() & d2.simd_ge(f32x8::splat(f32::MIN_POSITIVE));
            if normal.to_bitmask() == 0xff {
                // Every square here is normal (not 0): the point is away from the light.
                let r = rsqrt(d2);
                (to.scale(r), d2 * r)
            } else {
                scaled(to)
            }
        };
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
        if let Some((dir, exp, cos_cutoff)) = spot {
            let cos = -ldir.dot(V3::splat(dir));
            let c = f32x8::splat(cos_cutoff);
            let inside = if l.spot.is_some() && !l.exact {
                // -L.D >= cos(cutoff) without the rounding of normalising L (cutoff 0
                // must light the point exactly on the axis): (-to.D)^2 >= c^2 |to|^2.
                let t = -to_light.dot(V3::splat(dir));
                let exact = t.simd_ge(zero) & (t * t).simd_ge(c * c * d2);
                d2.simd_gt(zero).select(exact, cos.simd_ge(c))
            } else {
                cos.simd_ge(c)
            };
            let f = inside.select(pow(cos.at_least(zero), f32x8::splat(exp)), zero);
            term = term.scale(f);
        }
        let att = match l.att {
            Some(k) => Some(k),
            None if general => Some([1.0, 0.0, 0.0]),
            None => None,
        };
        if let Some(k) = att {
            let den = f32x8::splat(k[0]) + dist * (f32x8::splat(k[1]) + dist * f32x8::splat(k[2]));
            let att = one / den;
            if k[0] > 0.0 {
                // The denominator is at least kc: never 0.
                term = term.scale(att);
            } else {
                // The format: +infinity where the bracket is positive, 0 where it is 0.
                let inf = den.simd_le(zero);
                let fix = |t: f32x8| {
                    inf.select(
                        t.simd_gt(zero).select(f32x8::splat(f32::INFINITY), zero),
                        t * att,
                    )
                };
                term = V3 {
                    x: fix(term.x),
                    y: fix(term.y),
                    z: fix(term.z),
                };
            }
        }
        term
    }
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
    let keep: f32x8 = cast(i32x8::new(std::array::from_fn(|k| {
        if blocked >> k & 1 == 0 { -1 } else { 0 }
    })));
    V3::select(keep, direct, V3::splat([0.0; 3]))
}

/// Lanes (of `lanes`) where the light is blocked at `p`.
#[inline(never)]
fn occlusion<P: Place>(sh: &Shadows, point: bool, pos: P, p: V3, mut lanes: u32) -> u32 {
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
}

#[cfg(test)]
mod tests {
    //! The SIMD kernel against the scalar f64 lighting equation, lane by lane, over random
    //! points, normals and per-lane materials, for every feature of the format.
    use std::path::Path;

    use glam::DVec3;

    use super::*;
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
                    let v =
                        |f: &dyn Fn(usize) -> f64| f32x8::new(std::array::from_fn(|l| f(l) as f32));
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
                    let c = kernel.shade(&MatX8::gather(&mats, &ids), p, n, pixels);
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
