//! Scene analysis: what a scene needs, decided once per scene, so that a frame does not
//! pay for what the scene leaves out. The plan picks the lighting kernel (a const feature
//! set of [`super::kernel::features`]) and the interpolation steps; `machband render
//! --explain` and `machband bench` print it, one line per decision.
//!
//! Every choice is exact: a specialised kernel gives the same bytes as the general one
//! (tested in `tests/plan.rs`), it only leaves out terms that the scene makes zero.

use std::fmt::Write as _;

use super::kernel::{LightKernel, MaterialF32, features, folds_ambient};
use crate::lighting::{Lighting, SampleKind};
use crate::scene::{Cull, Scene, Shading, SpecularModel};

/// Which of the work-saving culls a frame uses (both leave the image and the coverage
/// unchanged; switching them off is for measurement).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Culling {
    /// Clusters of triangles outside the frustum or facing the culled way are dropped
    /// before the vertex stage ([`super::cull`]).
    pub clusters: bool,
    /// Per 8x8 block a conservative farthest depth; the raster skips the blocks of a
    /// triangle that is behind it ([`super::raster`]).
    pub coarse_depth: bool,
}

impl Default for Culling {
    fn default() -> Culling {
        Culling {
            clusters: true,
            coarse_depth: true,
        }
    }
}

/// One decision of a plan: what, the choice, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    pub what: &'static str,
    pub choice: String,
}

/// What a frame of one scene runs.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The lighting kernel's feature set.
    pub features: u32,
    /// The general kernel's feature set for this scene (every term; same image).
    pub general_features: u32,
    /// q = 1 everywhere (orthographic, or `perspective_correct = false`): no divide.
    pub linear: bool,
    /// The work-saving culls (on by default).
    pub culling: Culling,
    /// What was decided, in order (`render --explain`).
    pub decisions: Vec<Decision>,
}

impl Plan {
    /// Analyses `scene` (with its expanded `lighting` and f32 `materials`).
    pub fn new(scene: &Scene, lighting: &Lighting, materials: &[MaterialF32]) -> Plan {
        let r = &scene.render;
        let mut kernel = LightKernel::default();
        kernel.update(lighting);
        let (dirs, points, extras) = kernel.counts();
        let samples = lighting.samples.len();
        let mut d = Vec::new();
        let mut say = |what: &'static str, choice: String| d.push(Decision { what, choice });

        say(
            "shading",
            match r.shading {
                Shading::Flat => "flat: lit once per triangle, nothing interpolated".into(),
                Shading::Gouraud => {
                    "gouraud: lit once per vertex, colours interpolated (q, r, g, b)".into()
                }
                Shading::Phong => {
                    "phong: normals (and positions if needed) interpolated, lit per pixel".into()
                }
            },
        );
        let area = scene.lights.iter().filter(|l| l.area.is_some()).count();
        say(
            "lights",
            format!(
                "{} light sample{} ({dirs} directional, {points} point, {extras} point with spot or attenuation){}",
                samples,
                if samples == 1 { "" } else { "s" },
                if area > 0 {
                    format!("; {area} area light(s) expanded into their point samples")
                } else {
                    String::new()
                }
            ),
        );

        // Materials that some mesh uses (front, and back where two-sided).
        let mut used = vec![false; materials.len()];
        for m in &scene.meshes {
            used[m.material as usize] = true;
            if r.two_sided {
                used[m.back_material as usize] = true;
            }
        }
        let spec_material = materials
            .iter()
            .zip(&used)
            .any(|(m, &u)| u && m.has_specular());
        let spec_light = lighting
            .samples
            .iter()
            .any(|s| s.specular != glam::DVec3::ZERO);
        let specular = spec_material && spec_light;
        say(
            "specular",
            if specular {
                match r.specular {
                    SpecularModel::Blinn => "on: Blinn, (N.H)^n".into(),
                    SpecularModel::Phong => "on: Phong, (R.V)^n".into(),
                }
            } else if !spec_material {
                "left out: no material in use has a specular coefficient (or Schlick weight)".into()
            } else {
                "left out: no light has a specular colour".into()
            },
        );
        say(
            "viewer",
            if !specular {
                "irrelevant: V appears only in the specular term".into()
            } else if r.local_viewer {
                "local: V = normalize(eye - P) per point".into()
            } else {
                match r.specular {
                    SpecularModel::Blinn => {
                        "infinite: V constant; H of each directional light hoisted".into()
                    }
                    SpecularModel::Phong => {
                        "infinite: V constant; N.V once per point, L.V per directional light hoisted"
                            .into()
                    }
                }
            },
        );
        let folded = lighting.samples.iter().filter(|s| folds_ambient(s)).count();
        say(
            "light ambient",
            format!(
                "{folded} of {samples} folded into the material bases (nothing scales them: no spot, no attenuation)"
            ),
        );
        let att = lighting
            .samples
            .iter()
            .filter(|s| s.attenuation != glam::DVec3::new(1.0, 0.0, 0.0))
            .count();
        let spots = lighting.samples.iter().filter(|s| s.spot.is_some()).count();
        say(
            "attenuation",
            if att == 0 {
                "left out: every point light has [1, 0, 0]".into()
            } else {
                format!("on for {att} sample(s)")
            },
        );
        say(
            "spot",
            if spots == 0 {
                "left out: no spot light".into()
            } else {
                format!("on for {spots} sample(s)")
            },
        );
        let shadows = r.shadows && !scene.lights.is_empty();
        say(
            "shadows",
            if shadows {
                "on: one ray per light sample per shaded point (BVH built once per scene)".into()
            } else if r.shadows {
                "left out: no lights".into()
            } else {
                "left out: render.shadows = false".into()
            },
        );

        let modes = |spec: bool| {
            let mut f = 0;
            if spec && r.specular == SpecularModel::Blinn {
                f |= features::BLINN;
            }
            if spec && r.local_viewer {
                f |= features::LOCAL_VIEWER;
            }
            f
        };
        let point_lights = lighting
            .samples
            .iter()
            .any(|s| matches!(s.kind, SampleKind::Point(_)));
        let features = if shadows {
            features::ALL | modes(true)
        } else if specular {
            features::LIT | modes(true)
        } else if point_lights {
            features::DIFFUSE
        } else {
            features::DIRECTIONAL_DIFFUSE
        };
        let general_features = features::ALL | modes(true);
        if r.shading == Shading::Phong {
            say(
                "positions",
                if features::needs_positions(features) {
                    "interpolated per pixel (point lights, a local viewer or shadows need P)".into()
                } else {
                    "not interpolated: directional lights only, no local viewer, no shadows".into()
                },
            );
        }
        let linear = scene.camera.is_orthographic() || !r.perspective_correct;
        say(
            "perspective divide",
            if r.shading == Shading::Flat {
                "none: flat interpolates nothing".into()
            } else if r.shading == Shading::Phong && !features::needs_positions(features) {
                "none: only normals are interpolated, and normalising cancels 1/q".into()
            } else if scene.camera.is_orthographic() {
                "skipped: orthographic camera (q = 1)".into()
            } else if !r.perspective_correct {
                "skipped: perspective_correct = false (q = 1)".into()
            } else {
                "one 1/q per pixel and triangle".into()
            },
        );
        let n = scene.output.samples;
        say(
            "samples",
            if n == 1 {
                "1: shaded straight from the visibility buffer, no resolve".into()
            } else {
                format!("{n}: one shading per (pixel, visible triangle), resolved with weights")
            },
        );
        say(
            "clamp",
            if r.clamp {
                "on: colours clamped to [0, 1]".into()
            } else {
                "off: no clamping step (full range to EXR)".into()
            },
        );
        say(
            "kernel",
            if features & features::GENERAL != 0 {
                format!(
                    "{} (shadow rays dominate; no specialised kernel with shadows)",
                    features::name(features)
                )
            } else {
                features::name(features)
            },
        );
        Plan {
            features,
            general_features,
            linear,
            culling: Culling::default(),
            decisions: d,
        }
    }

    /// Adds the culling decisions (before the kernel's line): `clusters` clusters over
    /// `triangles` triangles.
    pub fn describe_culling(&mut self, clusters: usize, triangles: usize, cull: Cull) {
        let at = self.decisions.len().saturating_sub(1);
        let cones = match cull {
            Cull::None => "no normal cones (cull = \"none\")",
            _ => "normal cones against the culled side",
        };
        self.decisions.insert(
            at,
            Decision {
                what: "clusters",
                choice: format!(
                    "{clusters} clusters of consecutive triangles ({:.0} on average), built once; per frame: frustum test, {cones}; culled clusters skip the vertex stage and binning",
                    triangles as f64 / clusters.max(1) as f64
                ),
            },
        );
        self.decisions.insert(
            at + 1,
            Decision {
                what: "coarse depth",
                choice: "per 8x8 block a floor of the stored depths: large triangles skip blocks they cannot win; per tile an occluder drops what is wholly behind it".into(),
            },
        );
    }

    /// The same plan with the general kernel (for ablation: same image, every term).
    pub fn general(mut self) -> Plan {
        self.features = self.general_features;
        self
    }

    /// The plan as text, one decision per line.
    pub fn explain(&self) -> String {
        let mut s = String::new();
        let width = self
            .decisions
            .iter()
            .map(|d| d.what.len())
            .max()
            .unwrap_or(0);
        for d in &self.decisions {
            let _ = writeln!(s, "  {:width$}  {}", d.what, d.choice);
        }
        s
    }
}

/// One way to run a scene's frames, for ablation: a change to its plan.
#[derive(Clone, Copy)]
pub struct Variant {
    /// The variant's name.
    pub name: &'static str,
    /// Changes a plan into the variant.
    pub apply: fn(&mut Plan),
}

/// The variants `machband bench --ablate` compares with the scene's own plan (first).
pub fn ablation_variants() -> Vec<Variant> {
    vec![
        Variant {
            name: "plan",
            apply: |_| {},
        },
        Variant {
            name: "general kernel",
            apply: |p| p.features = p.general_features,
        },
        Variant {
            name: "no cluster culling",
            apply: |p| p.culling.clusters = false,
        },
        Variant {
            name: "no coarse depth",
            apply: |p| p.culling.coarse_depth = false,
        },
    ]
}
