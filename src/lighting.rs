//! The lighting equation of the scene format, in scalar f64: the oracle that every faster
//! (SIMD, f32) evaluation in machband is tested against.
//!
//! ```text
//! c = m.emission + m.ambient * ambient
//!   + sum_l att_l * spot_l * ( m.ambient * l.ambient
//!                              + max(N.L, 0) * m.diffuse * l.diffuse
//!                              + f_l * W_l * l.specular * max(S_l, 0)^n )
//! ```
//!
//! A distributed (area) light is expanded once, in [`Lighting::new`], into its point
//! samples, each with the light's colours divided by the sample count, at its cell's
//! centre; a jittered one (`area.jitter`, Phong) moves each sample within its cell per
//! pixel ([`Jitter::point`], from [`jitter_offset`] and [`area_point`]: the one copy of the
//! hash and of the formula, which the fast renderer calls too). Clamping is the caller's
//! business (per vertex, per triangle or per sample, by shading mode), and so is two-sided
//! lighting (the caller passes -N and the back material).

use glam::DVec3;

use crate::scene::{
    Area, Light, LightPosition, Material, Scene, Shading, SpecularModel, SpecularWeight,
};

/// Where a light sample sits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleKind {
    /// A point source at this world position.
    Point(DVec3),
    /// A directional source; the unit vector points towards the light.
    Directional(DVec3),
}

/// A spot cone, precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Unit spot direction D.
    pub direction: DVec3,
    pub exponent: f64,
    /// cos(cutoff): a point is inside the cone when -L.D >= this (exact at 0 and 90 deg).
    pub cos_cutoff: f64,
}

/// One point or directional source: a scene light, or one sample of a distributed light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    pub kind: SampleKind,
    pub ambient: DVec3,
    pub diffuse: DVec3,
    pub specular: DVec3,
    /// [kc, kl, kq] (point sources only; [1, 0, 0] otherwise).
    pub attenuation: DVec3,
    pub spot: Option<Spot>,
    /// Index of the scene light this sample comes from.
    pub light: usize,
    /// A sample of a jittered distributed light: its cell, to place it per pixel (`kind`
    /// holds the cell's centre, where it is lit without a pixel).
    pub jitter: Option<Jitter>,
}

/// One cell of a jittered distributed light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jitter {
    /// The light's position (the rectangle's centre) and rectangle.
    pub centre: DVec3,
    pub area: Area,
    /// [a, b]: the cell's column (along u) and row (along v).
    pub cell: [u32; 2],
    /// Index of the scene light.
    pub light: u32,
}

impl Jitter {
    /// The sample's point at pixel (x, y) of the frame.
    pub fn point(&self, pixel: [u32; 2]) -> DVec3 {
        let offset = jitter_offset(pixel, self.light, self.cell);
        area_point(self.centre, &self.area, self.cell, offset)
    }
}

/// The point of cell (a, b) of a distributed light at `centre` at `offset` within the
/// cell (each in [0, 1); [0.5, 0.5] is the cell's centre, the fixed grid of the format):
/// centre + ((a + ou)/nu - 0.5) u + ((b + ov)/nv - 0.5) v.
pub fn area_point(centre: DVec3, area: &Area, cell: [u32; 2], offset: [f64; 2]) -> DVec3 {
    let [nu, nv] = area.samples.map(f64::from);
    let su = (f64::from(cell[0]) + offset[0]) / nu - 0.5;
    let sv = (f64::from(cell[1]) + offset[1]) / nv - 0.5;
    centre + su * area.u + sv * area.v
}

/// The place of cell (a, b) of scene light `light` within its cell at pixel (x, y): two
/// numbers in [0, 1), multiples of 2^-24, from a hash of the five integers (SplitMix64's
/// finaliser, chained), so the same on every run, thread count and tile split.
pub fn jitter_offset(pixel: [u32; 2], light: u32, cell: [u32; 2]) -> [f64; 2] {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    let pair = |a: u32, b: u32| u64::from(a) | u64::from(b) << 32;
    let h = mix(mix(mix(pair(pixel[0], pixel[1])) ^ u64::from(light)) ^ pair(cell[0], cell[1]));
    let unit = |bits: u64| (bits & 0xff_ffff) as f64 / f64::from(1u32 << 24);
    [unit(h >> 40), unit(h >> 16)]
}

/// The lighting environment of a scene, ready to evaluate.
#[derive(Clone, Debug)]
pub struct Lighting {
    pub ambient: DVec3,
    pub samples: Vec<LightSample>,
    pub specular: SpecularModel,
    pub local_viewer: bool,
    pub eye: DVec3,
    /// V for an infinite viewer: normalize(eye - target).
    pub backward: DVec3,
    /// Lighting is computed per pixel (Phong shading): only then do jittered area
    /// lights move their points per pixel.
    pub per_pixel: bool,
}

/// cos of an angle in degrees, exact at 0 and 90 so that the cone boundary tests of the
/// format (`angle <= cutoff`) hold exactly there.
pub fn cos_deg(deg: f64) -> f64 {
    if deg == 90.0 {
        0.0
    } else {
        deg.to_radians().cos()
    }
}

impl Lighting {
    /// The lighting of `scene`: its lights expanded into samples, its ambient, model,
    /// viewer and camera.
    pub fn new(scene: &Scene) -> Lighting {
        let mut lighting = Lighting {
            ambient: scene.ambient,
            samples: Vec::new(),
            specular: scene.render.specular,
            local_viewer: scene.render.local_viewer,
            eye: scene.camera.eye,
            backward: scene.camera.backward(),
            per_pixel: scene.render.shading == Shading::Phong,
        };
        lighting.set_lights(&scene.lights);
        lighting
    }

    /// Takes `lights` in place of the scene's (expanded into samples; the sample list's
    /// allocation is reused, so the same lights moved or recoloured allocate nothing).
    pub fn set_lights(&mut self, lights: &[Light]) {
        let per_pixel = self.per_pixel;
        let samples = &mut self.samples;
        samples.clear();
        for (index, l) in lights.iter().enumerate() {
            let spot = (l.spot_cutoff_deg != 180.0).then(|| Spot {
                direction: l.spot_direction,
                exponent: l.spot_exponent,
                cos_cutoff: cos_deg(l.spot_cutoff_deg),
            });
            match (l.position, l.area) {
                (LightPosition::Directional(d), _) => samples.push(LightSample {
                    kind: SampleKind::Directional(d),
                    ambient: l.ambient,
                    diffuse: l.diffuse,
                    specular: l.specular,
                    attenuation: DVec3::new(1.0, 0.0, 0.0),
                    spot: None,
                    light: index,
                    jitter: None,
                }),
                (LightPosition::Point(p), None) => samples.push(LightSample {
                    kind: SampleKind::Point(p),
                    ambient: l.ambient,
                    diffuse: l.diffuse,
                    specular: l.specular,
                    attenuation: l.attenuation,
                    spot,
                    light: index,
                    jitter: None,
                }),
                (LightPosition::Point(p), Some(area)) => {
                    let [nu, nv] = area.samples;
                    let k = 1.0 / f64::from(nu * nv);
                    // Jitter moves points per pixel: only where lighting is per pixel.
                    let jitter = area.jitter && per_pixel;
                    for b in 0..nv {
                        for a in 0..nu {
                            samples.push(LightSample {
                                kind: SampleKind::Point(area_point(p, &area, [a, b], [0.5; 2])),
                                ambient: l.ambient * k,
                                diffuse: l.diffuse * k,
                                specular: l.specular * k,
                                attenuation: l.attenuation,
                                spot,
                                light: index,
                                jitter: jitter.then_some(Jitter {
                                    centre: p,
                                    area,
                                    cell: [a, b],
                                    light: index as u32,
                                }),
                            });
                        }
                    }
                }
            }
        }
    }

    /// Takes the eye and the backward axis of `camera` (the only camera-dependent state).
    pub fn set_camera(&mut self, camera: &crate::scene::Camera) {
        self.eye = camera.eye;
        self.backward = camera.backward();
    }

    /// The view vector V at P: towards the eye (local viewer) or the camera's backward
    /// axis. At the eye itself (no direction), the backward axis.
    pub fn view_dir(&self, p: DVec3) -> DVec3 {
        if self.local_viewer {
            let v = self.eye - p;
            if v != DVec3::ZERO {
                return v.normalize();
            }
        }
        self.backward
    }

    /// The lit colour at P with unit normal N, without shadows.
    pub fn shade(&self, m: &Material, p: DVec3, n: DVec3) -> DVec3 {
        self.shade_with(m, p, n, |_, _| false)
    }

    /// The lit colour at P with unit normal N; `occluded(sample, P)` says whether a light
    /// sample is shadowed at P (then it adds only its ambient term). Jittered samples sit
    /// at their cells' centres.
    pub fn shade_with(
        &self,
        m: &Material,
        p: DVec3,
        n: DVec3,
        occluded: impl FnMut(&LightSample, DVec3) -> bool,
    ) -> DVec3 {
        self.shade_at(m, p, n, None, occluded)
    }

    /// [`Lighting::shade_with`] for `pixel` (x, y) of the frame, where jittered samples sit
    /// at their places for that pixel (`occluded` sees each sample where it sits).
    pub fn shade_at(
        &self,
        m: &Material,
        p: DVec3,
        n: DVec3,
        pixel: Option<[u32; 2]>,
        mut occluded: impl FnMut(&LightSample, DVec3) -> bool,
    ) -> DVec3 {
        let v = self.view_dir(p);
        let mut c = m.emission + m.ambient * self.ambient;
        for s in &self.samples {
            let placed;
            let s = match (s.jitter, pixel) {
                (Some(j), Some(px)) => {
                    placed = LightSample {
                        kind: SampleKind::Point(j.point(px)),
                        ..*s
                    };
                    &placed
                }
                _ => s,
            };
            let (l, d) = match s.kind {
                SampleKind::Directional(dir) => (dir, None),
                SampleKind::Point(lp) => {
                    let to = lp - p;
                    let d = to.length();
                    (if d == 0.0 { n } else { to / d }, Some(d))
                }
            };
            let spot = match s.spot {
                None => 1.0,
                Some(spot) => {
                    let cos = -l.dot(spot.direction);
                    if cos >= spot.cos_cutoff {
                        cos.max(0.0).powf(spot.exponent)
                    } else {
                        0.0
                    }
                }
            };
            let mut bracket = m.ambient * s.ambient;
            if !occluded(s, p) {
                let ndotl = n.dot(l);
                bracket += ndotl.max(0.0) * m.diffuse * s.diffuse;
                if ndotl > 0.0 {
                    // The format: where L + V = 0 the specular term is 0, in both models
                    // (for Blinn H is undefined there; for Phong R.V = 1 - 2(N.L)^2 would
                    // not be 0).
                    let h = l + v;
                    let sdot = (h != DVec3::ZERO).then(|| match self.specular {
                        SpecularModel::Blinn => n.dot(h.normalize()),
                        SpecularModel::Phong => (2.0 * ndotl * n - l).dot(v),
                    });
                    if let Some(sdot) = sdot {
                        let w = match m.specular_weight {
                            SpecularWeight::Constant => m.specular,
                            SpecularWeight::Schlick => {
                                m.specular + (1.0 - m.specular) * (1.0 - ndotl).powi(5)
                            }
                        };
                        let sp = DVec3::new(
                            sdot.max(0.0).powf(m.shininess.x),
                            sdot.max(0.0).powf(m.shininess.y),
                            sdot.max(0.0).powf(m.shininess.z),
                        );
                        bracket += w * s.specular * sp;
                    }
                }
            }
            let term = spot * bracket;
            let att = match d {
                None => 1.0,
                Some(d) => {
                    let k = s.attenuation;
                    1.0 / (k.x + k.y * d + k.z * d * d)
                }
            };
            c += if att.is_infinite() {
                // The format: +infinity where the bracket is positive, 0 where it is 0.
                DVec3::select(term.cmpgt(DVec3::ZERO), DVec3::INFINITY, DVec3::ZERO)
            } else {
                att * term
            };
        }
        c
    }
}

#[cfg(test)]
mod tests;
