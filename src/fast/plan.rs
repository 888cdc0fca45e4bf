//! Scene analysis: what a scene needs, decided once per scene, so that a frame does not
//! pay for what the scene leaves out. The plan picks the lighting kernel (a const feature
//! set of [`super::kernel::features`]) and the interpolation steps; `machband render
//! --explain` and `machband bench` print it, one line per decision.
//!
//! Every choice is exact: a specialised kernel gives the same bytes as the general one
//! (tested in `tests/plan.rs`), it only leaves out terms that the scene makes zero.

use std::fmt::Write as _;

use glam::DVec3;

use super::kernel::{MaterialF32, features, folds_ambient, sample_counts};
use crate::lighting::{Lighting, SampleKind};
use crate::scene::{Cull, Light, Scene, Shading, SpecularModel};

/// Which of the work-saving culls a frame uses (both leave the image and the coverage
/// unchanged; switching them off is for measurement).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Culling {
    /// Clusters of triangles outside the frustum or facing the culled way are dropped
    /// before the vertex stage (the cull stage).
    pub clusters: bool,
    /// Per 8x8 block a conservative farthest depth; the raster skips the blocks of a
    /// triangle that is behind it (in the raster).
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

/// One decision of a plan: what, and the choice with its reason.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    pub what: &'static str,
    pub choice: String,
}

/// The facts of a scene that the plan's choices rest on, gathered once.
#[derive(Clone, Debug)]
struct Facts {
    shading: Shading,
    specular_model: SpecularModel,
    local_viewer: bool,
    /// Light samples by kind (directional, plain point, point with spot or attenuation).
    dirs: usize,
    points: usize,
    extras: usize,
    /// Samples of jittered distributed lights (placed per pixel).
    jittered: usize,
    samples: usize,
    area_lights: usize,
    /// Some material in use has a specular coefficient; some light a specular colour.
    specular_material: bool,
    specular_light: bool,
    /// Light samples whose ambient is folded into the material bases.
    folded: usize,
    attenuated: usize,
    spots: usize,
    shadows_asked: bool,
    has_lights: bool,
    point_lights: bool,
    orthographic: bool,
    perspective_correct: bool,
    pixel_samples: u32,
    clamp: bool,
}

impl Facts {
    /// The facts of `scene` lit by `lights` (the scene's, or a prepared scene's since),
    /// expanded into `lighting`, with `materials` of which `used` are in use. Allocates
    /// nothing (a prepared scene's new lights re-plan every frame).
    fn of(
        scene: &Scene,
        lights: &[Light],
        lighting: &Lighting,
        materials: &[MaterialF32],
        used: &[bool],
    ) -> Facts {
        let r = &scene.render;
        let (dirs, points, extras, jittered) = sample_counts(lighting);
        let s = &lighting.samples;
        Facts {
            shading: r.shading,
            specular_model: r.specular,
            local_viewer: r.local_viewer,
            dirs,
            points,
            extras,
            jittered,
            samples: s.len(),
            area_lights: lights.iter().filter(|l| l.area.is_some()).count(),
            specular_material: materials
                .iter()
                .zip(used)
                .any(|(m, &u)| u && m.has_specular()),
            specular_light: s.iter().any(|s| s.specular != DVec3::ZERO),
            folded: s.iter().filter(|s| folds_ambient(s)).count(),
            attenuated: s.iter().filter(|s| s.attenuation != DVec3::X).count(),
            spots: s.iter().filter(|s| s.spot.is_some()).count(),
            shadows_asked: r.shadows,
            has_lights: !lights.is_empty(),
            point_lights: s.iter().any(|s| matches!(s.kind, SampleKind::Point(_))),
            orthographic: scene.camera.is_orthographic(),
            perspective_correct: r.perspective_correct,
            pixel_samples: scene.output.samples,
            clamp: r.clamp,
        }
    }

    fn specular(&self) -> bool {
        self.specular_material && self.specular_light
    }

    fn shadows(&self) -> bool {
        self.shadows_asked && self.has_lights
    }

    /// The specular model and viewer flags of a kernel with a specular term.
    fn modes(&self) -> u32 {
        let blinn = self.specular_model == SpecularModel::Blinn;
        (if blinn { features::BLINN } else { 0 })
            | (if self.local_viewer {
                features::LOCAL_VIEWER
            } else {
                0
            })
    }

    /// JITTER where the frame has jittered light samples (which only the general kernel
    /// evaluates), else nothing: a frame without them runs the kernels it ran before.
    fn jitter(&self) -> u32 {
        if self.jittered > 0 {
            features::JITTER
        } else {
            0
        }
    }

    /// The least kernel that evaluates every term the scene has.
    fn features(&self) -> u32 {
        if self.jittered > 0 {
            features::ALL | self.modes() | features::JITTER
        } else if self.shadows() {
            features::ALL | self.modes()
        } else if self.specular() {
            features::LIT | self.modes()
        } else if self.point_lights {
            features::DIFFUSE
        } else {
            features::DIRECTIONAL_DIFFUSE
        }
    }
}

/// The scene's clusters, for the explanation.
#[derive(Clone, Copy, Debug)]
struct ClusterCount {
    clusters: usize,
    triangles: usize,
    cones: bool,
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
    facts: Facts,
    /// Per material: some mesh uses it (front, and back where two-sided); fixed by the
    /// meshes, which a prepared scene keeps.
    used: Vec<bool>,
    clusters: Option<ClusterCount>,
}

impl Plan {
    /// Analyses `scene` (with its expanded `lighting` and f32 `materials`).
    pub fn new(scene: &Scene, lighting: &Lighting, materials: &[MaterialF32]) -> Plan {
        let mut used = vec![false; materials.len()];
        for m in &scene.meshes {
            let back = scene.render.two_sided.then_some(m.back_material);
            for k in std::iter::once(m.material).chain(back) {
                if let Some(u) = used.get_mut(k as usize) {
                    *u = true;
                }
            }
        }
        let facts = Facts::of(scene, &scene.lights, lighting, materials, &used);
        Plan {
            features: facts.features(),
            general_features: features::ALL | facts.modes() | facts.jitter(),
            linear: facts.orthographic || !facts.perspective_correct,
            culling: Culling::default(),
            facts,
            used,
            clusters: None,
        }
    }

    /// Plans again for new `lights` (expanded into `lighting`) or `materials` of the
    /// scene's meshes: the kernel may gain or lose terms (a light given a specular colour,
    /// a material losing its own); the culling and clusters stay. Allocates nothing.
    pub fn relight(
        &mut self,
        scene: &Scene,
        lights: &[Light],
        lighting: &Lighting,
        materials: &[MaterialF32],
    ) {
        let facts = Facts::of(scene, lights, lighting, materials, &self.used);
        self.features = facts.features();
        self.general_features = features::ALL | facts.modes();
        self.facts = facts;
    }

    /// Records the scene's clusters for the explanation: `clusters` clusters over
    /// `triangles` triangles, culled by facing unless `cull` is none.
    pub fn describe_culling(&mut self, clusters: usize, triangles: usize, cull: Cull) {
        self.clusters = Some(ClusterCount {
            clusters,
            triangles,
            cones: cull != Cull::None,
        });
    }

    /// The decisions, one per line of [`Plan::explain`], the kernel last.
    pub fn decisions(&self) -> Vec<Decision> {
        let f = &self.facts;
        let mut d = Vec::new();
        let mut say = |what: &'static str, choice: String| d.push(Decision { what, choice });
        say("shading", shading_line(f.shading));
        say("lights", lights_line(f));
        say("specular", specular_line(f));
        say("viewer", viewer_line(f));
        say(
            "light ambient",
            format!(
                "{} of {} folded into the material bases (nothing scales them: no spot, no attenuation)",
                f.folded, f.samples
            ),
        );
        say(
            "attenuation",
            match f.attenuated {
                0 => "left out: every point light has [1, 0, 0]".into(),
                n => format!("on for {n} sample(s)"),
            },
        );
        say(
            "spot",
            match f.spots {
                0 => "left out: no spot light".into(),
                n => format!("on for {n} sample(s)"),
            },
        );
        say("shadows", shadows_line(f));
        if f.shading == Shading::Phong {
            say("positions", positions_line(self.features));
        }
        say("perspective divide", divide_line(f, self.features));
        say("samples", samples_line(f.pixel_samples));
        say(
            "clamp",
            if f.clamp {
                "on: colours clamped to [0, 1]".into()
            } else {
                "off: no clamping step (full range to EXR)".into()
            },
        );
        if let Some(c) = self.clusters {
            say("clusters", clusters_line(c));
            say(
                "coarse depth",
                "per 8x8 block a floor of the stored depths: large triangles skip blocks they cannot win; per tile an occluder drops what is wholly behind it".into(),
            );
        }
        say("kernel", kernel_line(self.features));
        d
    }

    /// The plan as text, one decision per line.
    pub fn explain(&self) -> String {
        let decisions = self.decisions();
        let width = decisions.iter().map(|d| d.what.len()).max().unwrap_or(0);
        let mut s = String::new();
        for d in &decisions {
            let _ = writeln!(s, "  {:width$}  {}", d.what, d.choice);
        }
        s
    }
}

fn shading_line(shading: Shading) -> String {
    match shading {
        Shading::Flat => "flat: lit once per triangle, nothing interpolated",
        Shading::Gouraud => "gouraud: lit once per vertex, colours interpolated (q, r, g, b)",
        Shading::Phong => "phong: normals (and positions if needed) interpolated, lit per pixel",
    }
    .into()
}

fn lights_line(f: &Facts) -> String {
    let area = if f.area_lights > 0 {
        format!(
            "; {} area light(s) expanded into their point samples",
            f.area_lights
        )
    } else {
        String::new()
    };
    let jittered = if f.jittered > 0 {
        format!(", {} jittered per pixel", f.jittered)
    } else {
        String::new()
    };
    format!(
        "{} light sample{} ({} directional, {} point, {} point with spot or attenuation{jittered}){area}",
        f.samples,
        if f.samples == 1 { "" } else { "s" },
        f.dirs,
        f.points,
        f.extras,
    )
}

fn specular_line(f: &Facts) -> String {
    if f.specular() {
        match f.specular_model {
            SpecularModel::Blinn => "on: Blinn, (N.H)^n",
            SpecularModel::Phong => "on: Phong, (R.V)^n",
        }
    } else if !f.specular_material {
        "left out: no material in use has a specular coefficient (or Schlick weight)"
    } else {
        "left out: no light has a specular colour"
    }
    .into()
}

fn viewer_line(f: &Facts) -> String {
    if !f.specular() {
        "irrelevant: V appears only in the specular term"
    } else if f.local_viewer {
        "local: V = normalize(eye - P) per point"
    } else {
        match f.specular_model {
            SpecularModel::Blinn => "infinite: V constant; H of each directional light hoisted",
            SpecularModel::Phong => {
                "infinite: V constant; N.V once per point, L.V per directional light hoisted"
            }
        }
    }
    .into()
}

fn shadows_line(f: &Facts) -> String {
    if f.shadows() {
        "on: one ray per light sample per shaded point (BVH built once per scene)"
    } else if f.shadows_asked {
        "left out: no lights"
    } else {
        "left out: render.shadows = false"
    }
    .into()
}

fn positions_line(kernel: u32) -> String {
    if features::needs_positions(kernel) {
        "interpolated per pixel (point lights, a local viewer or shadows need P)"
    } else {
        "not interpolated: directional lights only, no local viewer, no shadows"
    }
    .into()
}

fn divide_line(f: &Facts, kernel: u32) -> String {
    if f.shading == Shading::Flat {
        "none: flat interpolates nothing"
    } else if f.shading == Shading::Phong && !features::needs_positions(kernel) {
        "none: only normals are interpolated, and normalising cancels 1/q"
    } else if f.orthographic {
        "skipped: orthographic camera (q = 1)"
    } else if !f.perspective_correct {
        "skipped: perspective_correct = false (q = 1)"
    } else {
        "one 1/q per pixel and triangle"
    }
    .into()
}

fn samples_line(n: u32) -> String {
    if n == 1 {
        "1: shaded straight from the visibility buffer, no resolve".into()
    } else {
        format!(
            "{n}: pixels whose samples agree shaded once, edge pixels once per visible triangle, summed by share"
        )
    }
}

fn clusters_line(c: ClusterCount) -> String {
    let cones = if c.cones {
        "normal cones against the culled side"
    } else {
        "no normal cones (cull = \"none\")"
    };
    format!(
        "{} clusters of consecutive triangles ({:.0} on average), built once; per frame: frustum test, {cones}; culled clusters skip the vertex stage and binning",
        c.clusters,
        c.triangles as f64 / c.clusters.max(1) as f64
    )
}

fn kernel_line(kernel: u32) -> String {
    if kernel & features::JITTER != 0 {
        format!(
            "{} (jittered light samples: the general kernel, the only one placing them per pixel)",
            features::name(kernel)
        )
    } else if kernel & features::GENERAL != 0 {
        format!(
            "{} (shadow rays dominate; no specialised kernel with shadows)",
            features::name(kernel)
        )
    } else {
        features::name(kernel)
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
