//! The lighting kernel's data: the lights and materials of a frame in f32, ready for the
//! 8-lane evaluation of [`super::light`], and the feature flags that specialise it.
//! Lane-free, so one copy serves every SIMD level.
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

use crate::lighting::{Jitter, LightSample, Lighting, SampleKind};
use crate::scene::{Material, SpecularModel, SpecularWeight};

pub fn f3(v: glam::DVec3) -> [f32; 3] {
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

/// A point light sample in f32.
#[derive(Clone, Copy, Debug)]
pub struct PointF32 {
    pub pos: [f32; 3],
    /// Zero where folded into the material base.
    pub ambient: [f32; 3],
    /// `ambient` is not zero (asked per group, decided once).
    pub has_ambient: bool,
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    /// `specular` is not zero (asked per group, decided once).
    pub has_specular: bool,
    /// None when [1, 0, 0] (no attenuation).
    pub att: Option<[f32; 3]>,
    /// (unit direction, exponent, cos cutoff)
    pub spot: Option<([f32; 3], f32, f32)>,
    /// Far light: normalise L through a vector scaled by its largest component (|L|^2
    /// would overflow f32 beyond about 1e19).
    pub exact: bool,
}

/// A sample of a jittered distributed light: the f32 light at its cell's centre (where
/// it is lit without pixels), and its cell.
#[derive(Clone, Copy, Debug)]
pub struct JitteredF32 {
    pub light: PointF32,
    pub jitter: Jitter,
}

/// A directional light sample in f32, with what depends only on it and the (infinite)
/// viewer hoisted out of the pixel loop. Its ambient term is always folded.
#[derive(Clone, Copy, Debug)]
pub struct DirF32 {
    /// Unit direction towards the light.
    pub dir: [f32; 3],
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    /// `specular` is not zero (asked per group, decided once).
    pub has_specular: bool,
    /// Blinn, infinite viewer: H = normalize(L + V), and whether L + V is nonzero.
    pub half: [f32; 3],
    pub half_ok: bool,
    /// Phong, infinite viewer: L.V (R.V = 2 (N.L) (N.V) - L.V).
    pub ldotv: f32,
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
    /// ([`super::light::MatX8`]'s fields of the same names, worked out once here, not per group).
    pub grey_shininess: bool,
    pub int_shininess: Option<u32>,
}

impl MaterialF32 {
    /// `ambient`: the global ambient plus [`folded_ambient`] of the lighting it is used
    /// with.
    pub fn new(m: &Material, ambient: glam::DVec3) -> MaterialF32 {
        let shininess = f3(m.shininess);
        MaterialF32 {
            ambient: f3(m.ambient),
            diffuse: f3(m.diffuse),
            specular: f3(m.specular),
            base: f3(m.emission + m.ambient * ambient),
            shininess,
            schlick: m.specular_weight == SpecularWeight::Schlick,
            grey_shininess: shininess[0] == shininess[1] && shininess[1] == shininess[2],
            int_shininess: integer_power(shininess),
        }
    }

    /// Whether the material has a specular term (Schlick weights one even at ks = 0).
    pub fn has_specular(&self) -> bool {
        self.specular != [0.0; 3] || self.schlick
    }
}

/// A shininess that [`super::light::powi`] takes: the same small integer in all three channels.
fn integer_power(n: [f32; 3]) -> Option<u32> {
    let e = n[0];
    (n[1] == e && n[2] == e && (0.0..=1024.0).contains(&e) && e.fract() == 0.0).then_some(e as u32)
}

/// The lighting environment in f32, ready for 8-lane evaluation.
#[derive(Clone, Debug, Default)]
pub struct LightKernel {
    pub dirs: Vec<DirF32>,
    /// Point lights without spot and attenuation (ambient folded).
    pub points: Vec<PointF32>,
    /// Point lights with a spot cone or attenuation.
    pub extras: Vec<PointF32>,
    /// Samples of jittered distributed lights.
    pub jittered: Vec<JitteredF32>,
    pub blinn: bool,
    pub local_viewer: bool,
    pub eye: [f32; 3],
    pub backward: [f32; 3],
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
        features::ALL
            | self.mode_flags()
            | if self.jittered.is_empty() {
                0
            } else {
                features::JITTER
            }
    }

    /// BLINN and LOCAL_VIEWER as the lighting has them.
    #[cfg(test)]
    pub fn mode_flags(&self) -> u32 {
        let (blinn, local) = (features::BLINN, features::LOCAL_VIEWER);
        (if self.blinn { blinn } else { 0 }) | (if self.local_viewer { local } else { 0 })
    }
}
