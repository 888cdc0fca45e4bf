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
//! samples, each with the light's colours divided by the sample count. Clamping is the
//! caller's business (per vertex, per triangle or per sample, by shading mode), and so is
//! two-sided lighting (the caller passes -N and the back material).

use glam::DVec3;

use crate::scene::{Light, LightPosition, Material, Scene, SpecularModel, SpecularWeight};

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
        };
        lighting.set_lights(&scene.lights);
        lighting
    }

    /// Takes `lights` in place of the scene's (expanded into samples; the sample list's
    /// allocation is reused, so the same lights moved or recoloured allocate nothing).
    pub fn set_lights(&mut self, lights: &[Light]) {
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
                }),
                (LightPosition::Point(p), None) => samples.push(LightSample {
                    kind: SampleKind::Point(p),
                    ambient: l.ambient,
                    diffuse: l.diffuse,
                    specular: l.specular,
                    attenuation: l.attenuation,
                    spot,
                    light: index,
                }),
                (LightPosition::Point(p), Some(area)) => {
                    let [nu, nv] = area.samples;
                    let k = 1.0 / f64::from(nu * nv);
                    for b in 0..nv {
                        for a in 0..nu {
                            let su = (f64::from(a) + 0.5) / f64::from(nu) - 0.5;
                            let sv = (f64::from(b) + 0.5) / f64::from(nv) - 0.5;
                            samples.push(LightSample {
                                kind: SampleKind::Point(p + su * area.u + sv * area.v),
                                ambient: l.ambient * k,
                                diffuse: l.diffuse * k,
                                specular: l.specular * k,
                                attenuation: l.attenuation,
                                spot,
                                light: index,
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
    /// sample is shadowed at P (then it adds only its ambient term).
    pub fn shade_with(
        &self,
        m: &Material,
        p: DVec3,
        n: DVec3,
        mut occluded: impl FnMut(&LightSample, DVec3) -> bool,
    ) -> DVec3 {
        let v = self.view_dir(p);
        let mut c = m.emission + m.ambient * self.ambient;
        for s in &self.samples {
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
