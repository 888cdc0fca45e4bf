//! The scene plan (issue 6): which kernel each kind of scene gets, and that every
//! specialised kernel gives the general kernel's image bit for bit (linear f32 output,
//! so that no rounding to 8 bits hides a difference).

use crate::common;

use std::path::Path;

use machband::internals::features;
use machband::scene::{Scene, Shading};
use machband::{Dest, Image, Prepared, Renderer};

/// Renders `scene` with its plan and with the general kernel; the linear pixels of both.
fn plan_and_general(r: &mut Renderer, scene: &Scene) -> (u32, Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let mut p = Prepared::new(scene.clone()).expect("prepares");
    let (mut a, mut b) = (Image::default(), Image::default());
    let features = p.plan().features;
    r.render(&p, Dest::linear_image(&mut a)).expect("renders");
    let general = p.plan().general_features;
    p.plan_mut().features = general;
    r.render(&p, Dest::linear_image(&mut b)).expect("renders");
    (features, a.pixels, b.pixels)
}

#[test]
fn every_specialised_kernel_gives_the_general_kernels_image_bit_for_bit() {
    let mut r = Renderer::new(2).expect("pool");
    let mut specialised = 0;
    let mut kernels = std::collections::BTreeSet::new();
    for path in common::scene_files() {
        let base = Scene::load(&path).expect("scene loads");
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            for samples in [1, 4] {
                let mut scene = base.clone();
                scene.render.shading = shading;
                scene.output.samples = samples;
                // Small frames: the kernels, not the pixel count, are under test.
                let k = (scene.output.width / 240).max(1);
                scene.output.width = (scene.output.width / k).max(1);
                scene.output.height = (scene.output.height / k).max(1);
                let (f, a, b) = plan_and_general(&mut r, &scene);
                kernels.insert(features::name(f));
                if f & features::GENERAL == 0 {
                    specialised += 1;
                }
                let differ = a
                    .iter()
                    .zip(&b)
                    .filter(|(x, y)| x.map(f32::to_bits) != y.map(f32::to_bits))
                    .count();
                let worst = a
                    .iter()
                    .zip(&b)
                    .flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs()))
                    .fold(0f32, f32::max);
                assert_eq!(
                    differ,
                    0,
                    "{} {shading:?} {samples} spp, kernel {}: {differ} pixels differ from the general kernel (worst {worst:e})",
                    path.display(),
                    features::name(f)
                );
            }
        }
    }
    eprintln!("{specialised} specialised renders, kernels used: {kernels:?}");
    // The comparison means something only if specialised kernels ran.
    assert!(specialised >= 20, "only {specialised} specialised renders");
    assert!(
        kernels.len() >= 4,
        "the scenes exercise too few kernels: {kernels:?}"
    );
}

const BASE: &str = r#"
format = 1
[output]
width = 64
height = 48
[render]
shading = "phong"
specular = "SPEC"
local_viewer = LOCAL
shadows = SHADOWS
[camera]
eye = [0.0, 0.0, 5.0]
[[material]]
name = "m"
diffuse = [0.6, 0.5, 0.4]
specular = KS
shininess = 20.0
[[mesh]]
sphere = { radius = 1.5, segments = 16, rings = 8 }
material = "m"
"#;

fn plan_of(subst: &[(&str, &str)], lights: &str) -> machband::internals::Plan {
    let mut text = BASE.to_string();
    for (k, v) in [
        ("SPEC", "blinn"),
        ("LOCAL", "false"),
        ("SHADOWS", "false"),
        ("KS", "[0.0, 0.0, 0.0]"),
    ] {
        let v = subst.iter().find(|(s, _)| *s == k).map_or(v, |(_, v)| *v);
        text = text.replace(k, v);
    }
    text += lights;
    let scene = Scene::from_str(&text, Path::new("plan.toml"), Path::new(".")).expect("parses");
    Prepared::new(scene.clone())
        .expect("prepares")
        .plan()
        .clone()
}

const DIRECTIONAL: &str =
    "[[light]]\nposition = [1.0, 1.0, 1.0, 0.0]\nspecular = [1.0, 1.0, 1.0]\n";
const POINT: &str = "[[light]]\nposition = [1.0, 1.0, 3.0, 1.0]\nspecular = [1.0, 1.0, 1.0]\n";
const SPOT: &str = "[[light]]\nposition = [0.0, 3.0, 3.0, 1.0]\nspot_direction = [0.0, -1.0, -1.0]\nspot_cutoff_deg = 30.0\nspecular = [0.0, 0.0, 0.0]\n";

#[test]
fn the_plan_leaves_out_what_the_scene_does_not_use() {
    use features::*;
    let cases: Vec<(&str, machband::internals::Plan, u32)> = vec![
        (
            "directional, no specular",
            plan_of(&[], DIRECTIONAL),
            DIRECTIONAL_DIFFUSE,
        ),
        (
            "directional, no specular, local viewer (irrelevant)",
            plan_of(&[("LOCAL", "true")], DIRECTIONAL),
            DIRECTIONAL_DIFFUSE,
        ),
        ("point light, no specular", plan_of(&[], POINT), DIFFUSE),
        ("spot light, no specular", plan_of(&[], SPOT), DIFFUSE),
        (
            "specular material, Blinn, infinite viewer",
            plan_of(&[("KS", "[1.0, 1.0, 1.0]")], DIRECTIONAL),
            LIT | BLINN,
        ),
        (
            "specular material, Phong, local viewer",
            plan_of(
                &[
                    ("KS", "[1.0, 1.0, 1.0]"),
                    ("SPEC", "phong"),
                    ("LOCAL", "true"),
                ],
                POINT,
            ),
            LIT | LOCAL_VIEWER,
        ),
        (
            "specular material, lights without specular colour",
            plan_of(&[("KS", "[1.0, 1.0, 1.0]")], SPOT),
            DIFFUSE,
        ),
        (
            "shadows",
            plan_of(&[("SHADOWS", "true")], DIRECTIONAL),
            ALL | BLINN,
        ),
    ];
    for (what, plan, want) in cases {
        assert_eq!(
            plan.features,
            want,
            "{what}: kernel {} instead of {}\n{}",
            name(plan.features),
            name(want),
            plan.explain()
        );
        // One line per decision, the kernel named last.
        let text = plan.explain();
        assert_eq!(text.lines().count(), plan.decisions().len(), "{text}");
        assert!(
            text.lines().last().is_some_and(|l| l.contains(&name(want))),
            "{what}: {text}"
        );
    }
}
