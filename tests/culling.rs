//! Culling changes nothing that can be seen: with cluster culling and the coarse depth
//! bound on, each alone, and both off, the images (f32 bits), the per-sample coverage and
//! the coverage counts are identical, over the bench scenes, the test scenes (near
//! clipping, orthographic, multisampling, front culling, shadows, giant triangles) and a
//! sweep of cameras (inside and around meshes, the near plane through them, sub-pixel
//! triangles at silhouettes), with every `cull` setting and every shading mode (Gouraud
//! lights vertices, so a vertex culling skipped must not be one a visible triangle uses).
//! The sweep also checks that culling dropped something, so that it is exercised.

use std::path::{Path, PathBuf};

use glam::DVec3;
use machband::CullStats;
use machband::Scene;
use machband::output::NO_TRIANGLE;
use machband::scene::{Cull, Projection, Shading};
use machband::{Culling, Dest, Image, Prepared, Renderer};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(rel: &str) -> Scene {
    Scene::load(&root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// One frame: linear pixels as bits, coverage, coverage counts, and the culling counts.
fn frame(
    r: &mut Renderer,
    scene: &Scene,
    culling: Culling,
) -> (Vec<[u32; 4]>, Vec<u32>, Vec<u32>, CullStats) {
    let mut p = Prepared::new(scene.clone()).expect("prepare");
    p.set_culling(culling);
    let n = scene.output.width as usize * scene.output.height as usize;
    let mut image = Image::default();
    let mut cov = vec![NO_TRIANGLE; n * scene.output.samples as usize];
    r.render(&p, Dest::linear_image(&mut image).coverage(&mut cov))
        .expect("frame");
    let stats = r.cull_stats;
    let mut counts = vec![0; cov.len()];
    r.render(&p, Dest::coverage_counts(&mut counts))
        .expect("counts");
    (
        image.pixels.iter().map(|c| c.map(f32::to_bits)).collect(),
        cov,
        counts,
        stats,
    )
}

const OFF: Culling = Culling {
    clusters: false,
    coarse_depth: false,
};

/// Renders `scene` with every culling combination and panics, with the figures, where
/// any output differs from culling off. Returns the culling counts with everything on.
fn check(label: &str, scene: &Scene) -> CullStats {
    let mut r = Renderer::new(2).expect("pool");
    let (px, cov, counts, _) = frame(&mut r, scene, OFF);
    let mut on_stats = CullStats::default();
    for culling in [
        Culling::default(),
        Culling {
            clusters: true,
            coarse_depth: false,
        },
        Culling {
            clusters: false,
            coarse_depth: true,
        },
    ] {
        let (px2, cov2, counts2, stats) = frame(&mut r, scene, culling);
        let w = scene.output.width as usize;
        let s = scene.output.samples as usize;
        let pixel = |i: usize| (i % w, i / w);
        if let Some(i) = (0..px.len()).find(|&i| px[i] != px2[i]) {
            panic!(
                "{label} with {culling:?}: pixel {:?} is {:?}, {:?} with culling off ({} pixels differ); {stats:?}",
                pixel(i),
                px2[i].map(f32::from_bits),
                px[i].map(f32::from_bits),
                (0..px.len()).filter(|&i| px[i] != px2[i]).count()
            );
        }
        if let Some(i) = (0..cov.len()).find(|&i| cov[i] != cov2[i]) {
            panic!(
                "{label} with {culling:?}: sample {} of pixel {:?} is owned by triangle {}, {} with culling off; {stats:?}",
                i % s,
                pixel(i / s),
                cov2[i],
                cov[i]
            );
        }
        if let Some(i) = (0..counts.len()).find(|&i| counts[i] != counts2[i]) {
            panic!(
                "{label} with {culling:?}: sample {} of pixel {:?} is covered {} times, {} with culling off; {stats:?}",
                i % s,
                pixel(i / s),
                counts2[i],
                counts[i]
            );
        }
        if culling == Culling::default() {
            on_stats = stats;
        }
    }
    on_stats
}

fn each_shading(label: &str, scene: &Scene) -> CullStats {
    let mut total = CullStats::default();
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let mut s = scene.clone();
        s.render.shading = shading;
        let st = check(&format!("{label} ({shading:?})"), &s);
        total.clusters += st.clusters;
        total.outside += st.outside;
        total.facing += st.facing;
    }
    total
}

fn sized(mut s: Scene, w: u32, h: u32) -> Scene {
    s.output.width = w;
    s.output.height = h;
    s
}

#[test]
fn bench_scenes_are_the_same_with_culling_off() {
    for name in ["sphere", "bunny", "fill", "overdraw-front", "overdraw-back"] {
        let s = sized(load(&format!("assets/scenes/bench/{name}.toml")), 480, 270);
        each_shading(name, &s);
    }
    // The million-triangle scenes at a quarter of their size, Gouraud only (the mode that
    // lights vertices).
    for name in ["stress", "offscreen"] {
        let s = sized(load(&format!("assets/scenes/bench/{name}.toml")), 960, 540);
        let st = check(name, &s);
        if name == "offscreen" {
            assert!(
                st.outside * 10 > st.clusters * 8,
                "offscreen: most clusters should be outside the view: {st:?}"
            );
        } else {
            assert!(st.facing > 0, "stress: no cluster faced away: {st:?}");
        }
    }
}

#[test]
fn test_scenes_are_the_same_with_culling_off() {
    for name in [
        "near-clipping",
        "orthographic",
        "msaa4",
        "msaa16",
        "cull-front",
        "shadows",
        "giant",
        "linear-interpolation",
    ] {
        each_shading(name, &load(&format!("tests/scenes/{name}.toml")));
    }
    for name in ["two-sided", "spot", "default"] {
        each_shading(
            name,
            &sized(load(&format!("assets/scenes/{name}.toml")), 200, 120),
        );
    }
}

/// Cameras all around and inside a scene of a dense sphere (sub-pixel triangles at the
/// silhouette), a mirrored torus, a teapot and a ground plane, perspective and
/// orthographic, with each `cull` setting.
#[test]
fn a_camera_sweep_is_the_same_with_culling_off() {
    let text = r#"
format = 1
[output]
width = 160
height = 100
[render]
shading = "gouraud"
local_viewer = true
[camera]
eye = [0.0, 0.0, 6.0]
near = 0.05
far = 40.0
[[light]]
position = [2.0, 3.0, 4.0, 1.0]
specular = [0.6, 0.6, 0.6]
[[material]]
name = "m"
specular = [0.6, 0.6, 0.6]
shininess = 20.0
[[mesh]]
sphere = { radius = 1.0, segments = 192, rings = 96 }
material = "m"
[[mesh]]
torus = { major = 0.9, minor = 0.3, segments = 32, sides = 16 }
material = "m"
translate = [2.2, 0.3, -0.5]
scale = [-1.0, 1.0, 1.0]
rotate_deg = [60.0, 0.0, 0.0]
[[mesh]]
teapot = { subdivisions = 4 }
material = "m"
translate = [-2.3, -0.6, 0.2]
scale = 0.5
[[mesh]]
plane = { size = [12.0, 12.0], subdivisions = [6, 6] }
material = "m"
translate = [0.0, -1.1, 0.0]
"#;
    let base = Scene::from_str(text, Path::new("sweep.toml"), &root()).expect("sweep scene");
    let eyes = [
        DVec3::new(0.0, 0.0, 6.0),
        DVec3::new(5.0, 2.0, 3.0),
        DVec3::new(-4.0, -0.5, -4.0),
        DVec3::new(0.0, 8.0, 0.5),
        DVec3::new(0.0, 0.0, 1.02),   // the near plane cuts the sphere
        DVec3::new(0.3, 0.2, 0.1),    // inside the sphere
        DVec3::new(2.2, 0.3, 0.2),    // inside the torus' hole
        DVec3::new(40.0, 10.0, 30.0), // far: tiny triangles
    ];
    let targets = [
        DVec3::ZERO,
        DVec3::new(3.0, 0.0, -2.0),
        DVec3::new(-6.0, 1.0, 0.0),
    ];
    let mut total = CullStats::default();
    for (e, eye) in eyes.iter().enumerate() {
        for (t, target) in targets.iter().enumerate() {
            for cull in [Cull::Back, Cull::Front, Cull::None] {
                for ortho in [false, true] {
                    let mut s = base.clone();
                    s.camera.eye = *eye;
                    s.camera.target = *target;
                    s.render.cull = cull;
                    if ortho {
                        s.camera.projection = Projection::Orthographic { height: 3.0 };
                        s.camera.near = -20.0;
                    }
                    if e == 5 || e == 6 {
                        s.render.two_sided = true;
                    }
                    let st = check(
                        &format!("sweep eye {eye} target {target} {cull:?} ortho {ortho}"),
                        &s,
                    );
                    total.clusters += st.clusters;
                    total.outside += st.outside;
                    total.facing += st.facing;
                    let _ = t;
                }
            }
        }
    }
    assert!(
        total.outside > 0 && total.facing > 0,
        "the sweep should cull by frustum and by facing: {total:?}"
    );
}

/// Depth ties and near-ties, where the coarse bounds decide by a hair: a small quad
/// coplanar with a full-window quad submitted after it (the tie goes to the small one,
/// which the later occluder must not hide), the same layers submitted the other way,
/// and a quad turned by a microradian through another (keys a few ulp apart, crossing).
#[test]
fn depth_ties_are_the_same_with_culling_off() {
    let text = r#"
format = 1
[output]
width = 256
height = 192
[render]
shading = "flat"
[camera]
eye = [0.0, 0.0, 5.0]
near = 0.5
far = 50.0
[[light]]
position = [0.3, 0.5, 1.0, 0.0]
[[material]]
name = "a"
diffuse = [0.9, 0.2, 0.2]
[[material]]
name = "b"
diffuse = [0.2, 0.9, 0.2]
[[material]]
name = "c"
diffuse = [0.2, 0.2, 0.9]
[[mesh]]
plane = { size = [1.0, 0.7], subdivisions = [1, 1] }
material = "a"
rotate_deg = [90.0, 0.0, 0.0]
translate = [0.3, 0.1, 0.0]
[[mesh]]
plane = { size = [20.0, 20.0], subdivisions = [1, 1] }
material = "b"
rotate_deg = [90.0, 0.0, 0.0]
[[mesh]]
plane = { size = [20.0, 20.0], subdivisions = [3, 3] }
material = "c"
rotate_deg = [90.0, 0.00006, 0.0]
[[mesh]]
plane = { size = [20.0, 20.0], subdivisions = [1, 1] }
material = "a"
rotate_deg = [90.0, 0.0, 0.0]
translate = [0.0, 0.0, -1.0]
"#;
    let base = Scene::from_str(text, Path::new("ties.toml"), &root()).expect("ties scene");
    check("ties", &base);
    let mut reversed = base.clone();
    reversed.meshes.reverse();
    check("ties, reversed", &reversed);
    let mut msaa = base.clone();
    msaa.output.samples = 4;
    check("ties, 4 samples", &msaa);
}
