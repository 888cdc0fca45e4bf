//! Per-frame changes on a prepared scene: a camera moved ([`Prepared::set_camera`]),
//! lights, materials and meshes changed ([`Prepared::set_lights`], `set_material`,
//! `set_mesh`, or all at once by [`Prepared::update`]) give, frame after frame, exactly
//! the bytes and the plan of the changed scene prepared afresh, in every shading mode,
//! with shadows on and off and with multisampling; a bad change (a bad value, an index
//! past its list, a scene of another shape) is an error naming its key that leaves the
//! prepared scene as it was. A turntable of one object (its mesh built again each frame
//! with the frame's rotation, taken by `set_mesh`) is the freshly prepared frames too.

use std::path::Path;

use glam::{DMat3, DVec3};
use machband::scene::{LightPosition, Mesh, Projection, Shading};
use machband::{Dest, Error, Prepared, Renderer, Rgba8Image, Scene};

fn orbit_camera(base: &Scene, k: usize) -> machband::scene::Camera {
    let mut c = base.camera;
    let angle = k as f64 * 0.7;
    let d = c.eye - c.target;
    let r = (d.x * d.x + d.z * d.z).sqrt();
    c.eye = c.target + DVec3::new(r * angle.sin(), d.y + 0.3 * k as f64, r * angle.cos());
    c
}

#[test]
fn an_orbit_on_a_prepared_scene_is_the_freshly_prepared_frames() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/phong-local.toml");
    let mut base = Scene::load(&path).expect("scene");
    base.output.width = 120;
    base.output.height = 80;
    let mut r = Renderer::new(2).expect("pool");
    for shading in Shading::ALL {
        base.render.shading = shading;
        let mut p = Prepared::new(base.clone()).expect("prepare");
        let mut image = Rgba8Image::default();
        for k in 1..6 {
            let cam = orbit_camera(&base, k);
            p.set_camera(cam).expect("camera");
            r.render(&p, Dest::image(&mut image)).expect("frame");
            let px = &image.pixels;
            let mut fresh = base.clone();
            fresh.camera = cam;
            let want = r.render_rgba8(&fresh).expect("fresh");
            let differing = px.iter().zip(&want.pixels).filter(|(a, b)| a != b).count();
            assert_eq!(
                differing, 0,
                "{shading:?}, frame {k}: {differing} pixels differ"
            );
        }
    }
}

#[test]
fn a_bad_camera_is_refused_and_the_old_one_kept() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/phong-local.toml");
    let base = Scene::load(&path).expect("scene");
    let mut p = Prepared::new(base.clone()).expect("prepare");
    let mut bad = base.camera;
    bad.up = bad.target - bad.eye;
    match p.set_camera(bad) {
        Err(Error::InvalidScene { key, .. }) => assert_eq!(key, "camera.up"),
        other => panic!("expected an error at camera.up, got {other:?}"),
    }
    let mut ortho = base.camera;
    ortho.projection = Projection::Orthographic { height: 3.0 };
    assert!(matches!(
        p.set_camera(ortho),
        Err(Error::InvalidScene { .. })
    ));
    assert_eq!(*p.camera(), base.camera);
}

/// A scene for the in-place changes: a teapot, a sphere and a floor, a point and a
/// directional light without specular colours (so that the plan starts without a
/// specular term), two materials.
const CHANGING: &str = r#"
format = 1
[output]
width = 96
height = 64
[render]
shading = "phong"
[camera]
eye = [0.0, 2.5, 6.0]
target = [0.0, 0.4, 0.0]
fovy_deg = 40.0
[[light]]
position = [3.0, 5.0, 4.0, 1.0]
specular = [0.0, 0.0, 0.0]
[[light]]
position = [-0.3, 1.0, 0.5, 0.0]
diffuse = [0.3, 0.3, 0.5]
specular = [0.0, 0.0, 0.0]
[[material]]
name = "red"
diffuse = [0.8, 0.1, 0.1]
specular = [0.5, 0.5, 0.5]
shininess = 40.0
[[material]]
name = "matte"
diffuse = [0.2, 0.7, 0.3]
[[mesh]]
teapot = { subdivisions = 3 }
material = "red"
scale = 0.5
[[mesh]]
sphere = { radius = 0.4, segments = 16, rings = 8 }
translate = [-1.4, 0.4, 0.8]
material = "matte"
[[mesh]]
plane = { size = [6.0, 6.0] }
"#;

fn changing_scene() -> Scene {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    Scene::from_str(CHANGING, &dir.join("changing.toml"), dir).expect("scene")
}

/// `m` turned by `angle` about y, scaled by `s` (x by `-s` where `mirror`, which reverses
/// the winding) and moved by `t`, as a `[[mesh]]` transform builds it.
fn transformed(m: &Mesh, angle: f64, s: f64, mirror: bool, t: DVec3) -> Mesh {
    let rot = DMat3::from_rotation_y(angle);
    let flip = if mirror { -1.0 } else { 1.0 };
    let scale = DVec3::new(flip * s, s, s);
    Mesh {
        positions: m.positions.iter().map(|&p| rot * (p * scale) + t).collect(),
        normals: m
            .normals
            .iter()
            .map(|&n| (rot * (n / scale)).normalize())
            .collect(),
        triangles: if mirror {
            m.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect()
        } else {
            m.triangles.clone()
        },
        ..m.clone()
    }
}

/// The scene after change `step` of the sequence the test applies, cumulatively.
fn changed(base: &Scene, step: usize) -> Scene {
    let mut s = base.clone();
    if step >= 1 {
        s.camera = orbit_camera(base, 2);
    }
    if step >= 2 {
        // Moved, recoloured, a specular colour (the kernel gains its specular term) and a
        // spot cone.
        s.lights[0].position = LightPosition::Point(DVec3::new(-2.0, 4.0, 3.0));
        s.lights[0].diffuse = DVec3::new(1.0, 0.6, 0.3);
        s.lights[0].spot_direction = DVec3::new(2.0, -4.0, -3.0).normalize();
        s.lights[0].spot_cutoff_deg = 40.0;
        s.lights[0].spot_exponent = 2.0;
        s.lights[1].specular = DVec3::splat(0.7);
        s.lights[1].position = LightPosition::Directional(DVec3::new(0.5, 1.0, 0.2).normalize());
    }
    if step >= 3 {
        // The specular material loses it; the matte one changes colour.
        s.materials[1].specular = DVec3::ZERO;
        s.materials[2].diffuse = DVec3::new(0.9, 0.9, 0.2);
        s.materials[2].emission = DVec3::splat(0.05);
    }
    if step >= 4 {
        // A turntable of the teapot, the sphere moved, grown and mirrored.
        s.meshes[0] = transformed(&base.meshes[0], 0.9, 1.0, false, DVec3::ZERO);
        s.meshes[1] = transformed(&base.meshes[1], 0.0, 1.5, true, DVec3::new(1.0, 0.3, 0.0));
    }
    if step >= 5 {
        // One light left.
        s.lights.truncate(1);
    }
    if step >= 6 {
        // No light at all, then (7) two again.
        s.lights.clear();
    }
    if step >= 7 {
        s.lights = base.lights.clone();
    }
    s
}

/// Applies the difference between scenes `from` and `to` through the setters.
fn apply(p: &mut Prepared, from: &Scene, to: &Scene) {
    if to.camera != from.camera {
        p.set_camera(to.camera).expect("camera");
    }
    if to.lights != from.lights {
        p.set_lights(&to.lights).expect("lights");
    }
    for (i, (a, b)) in from.materials.iter().zip(&to.materials).enumerate() {
        if a != b {
            p.set_material(i, b.clone()).expect("material");
        }
    }
    for (i, (a, b)) in from.meshes.iter().zip(&to.meshes).enumerate() {
        if a.positions != b.positions || a.triangles != b.triangles {
            p.set_mesh(i, b).expect("mesh");
        }
    }
}

fn frame(r: &mut Renderer, p: &Prepared) -> Vec<[u8; 4]> {
    let mut image = Rgba8Image::default();
    r.render(p, Dest::image(&mut image)).expect("frame");
    image.pixels
}

#[test]
fn changes_in_place_give_the_freshly_prepared_frames() {
    let mut r = Renderer::new(2).expect("pool");
    let mut checked = 0;
    let mut kernels = std::collections::BTreeSet::new();
    for shading in Shading::ALL {
        for (shadows, samples) in [(false, 1), (true, 1), (true, 4)] {
            let mut base = changing_scene();
            base.render.shading = shading;
            base.render.shadows = shadows;
            base.output.samples = samples;
            // One prepared scene changed through the setters, one through update.
            let mut by_setters = Prepared::new(base.clone()).expect("prepare");
            let mut by_update = Prepared::new(base.clone()).expect("prepare");
            for step in 1..=7 {
                let (before, after) = (changed(&base, step - 1), changed(&base, step));
                apply(&mut by_setters, &before, &after);
                by_update.update(&after).expect("update");
                let fresh = Prepared::new(after.clone()).expect("fresh");
                let want = frame(&mut r, &fresh);
                let case =
                    format!("{shading:?}, shadows {shadows}, {samples} samples, step {step}");
                for (how, p) in [("setters", &by_setters), ("update", &by_update)] {
                    let got = frame(&mut r, p);
                    let differing = got.iter().zip(&want).filter(|(a, b)| a != b).count();
                    assert_eq!(differing, 0, "{case}, by {how}: {differing} pixels differ");
                    assert_eq!(
                        p.plan().features,
                        fresh.plan().features,
                        "{case}, by {how}: the plan's kernel"
                    );
                    assert_eq!(p.explain(), fresh.explain(), "{case}, by {how}: the plan");
                }
                kernels.insert(fresh.plan().features);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 63);
    assert!(
        kernels.len() >= 4,
        "the changes should move the plan between kernels: {kernels:?}"
    );
}

#[test]
fn a_bad_change_is_refused_and_nothing_changes() {
    let base = changing_scene();
    let mut r = Renderer::new(2).expect("pool");
    let mut p = Prepared::new(base.clone()).expect("prepare");
    let before = frame(&mut r, &p);
    let key_of = |e: Error| match e {
        Error::InvalidScene { key, .. } => key,
        other => panic!("expected an InvalidScene error, got {other:?}"),
    };
    let mut lights = base.lights.clone();
    lights[1].position = LightPosition::Directional(DVec3::new(f64::NAN, 1.0, 0.0));
    assert_eq!(
        key_of(p.set_lights(&lights).unwrap_err()),
        "light[1].position"
    );
    lights[1] = base.lights[1].clone();
    lights[0].attenuation = DVec3::new(1.0, -1.0, 0.0);
    assert_eq!(
        key_of(p.set_lights(&lights).unwrap_err()),
        "light[0].attenuation[1]"
    );
    let mut m = base.materials[1].clone();
    assert_eq!(
        key_of(p.set_material(9, m.clone()).unwrap_err()),
        "material[9]"
    );
    m.shininess = DVec3::new(-1.0, 1.0, 1.0);
    assert_eq!(
        key_of(p.set_material(1, m).unwrap_err()),
        "material[1].shininess[0]"
    );
    let mut short = base.meshes[1].clone();
    short.triangles.pop();
    assert_eq!(key_of(p.set_mesh(1, &short).unwrap_err()), "mesh[1]");
    let mut other_material = base.meshes[1].clone();
    other_material.material = 1;
    assert_eq!(
        key_of(p.set_mesh(1, &other_material).unwrap_err()),
        "mesh[1]"
    );
    assert_eq!(
        key_of(p.set_mesh(7, &base.meshes[1]).unwrap_err()),
        "mesh[7]"
    );
    let mut bad = base.meshes[1].clone();
    bad.normals[3] = DVec3::new(0.0, 2.0, 0.0);
    assert_eq!(
        key_of(p.set_mesh(1, &bad).unwrap_err()),
        "mesh[1].normals[3]"
    );
    let mut other = changed(&base, 4);
    other.output.width += 1;
    assert_eq!(key_of(p.update(&other).unwrap_err()), "output");
    let mut other = changed(&base, 4);
    other.render.shadows = true;
    assert_eq!(key_of(p.update(&other).unwrap_err()), "render");
    let mut other = changed(&base, 4);
    other.meshes[1].positions.push(DVec3::ZERO);
    other.meshes[1].normals.push(DVec3::Y);
    assert_eq!(key_of(p.update(&other).unwrap_err()), "mesh[1]");
    let mut other = changed(&base, 4);
    other.lights[0].spot_cutoff_deg = 120.0;
    assert_eq!(
        key_of(p.update(&other).unwrap_err()),
        "light[0].spot_cutoff_deg"
    );
    assert_eq!(p.lights(), &base.lights[..]);
    assert_eq!(p.materials(), &base.materials[..]);
    let after = frame(&mut r, &p);
    let differing = after.iter().zip(&before).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "a refused change changed {differing} pixels");
}

/// A turntable of one object, as an animation's `rotate_deg` key makes it: the teapot
/// turned a step about y each frame (its `[[mesh]]` built again with the frame's
/// transform), taken by [`Prepared::set_mesh`] with the camera and the rest kept; each
/// frame is the frame of that scene prepared afresh, with shadows (the shadow BVH
/// rebuilt: the teapot's shadow turns on the floor) and without.
#[test]
fn a_turntable_of_one_mesh_through_set_mesh_is_the_freshly_prepared_frames() {
    let text = format!(
        "{CHANGING}
[animation]
frames = 6
[[animation.key]]
frame = 1
mesh = [{{ index = 0, rotate_deg = [0.0, 0.0, 0.0], scale = 0.5 }}]
[[animation.key]]
frame = 6
mesh = [{{ index = 0, rotate_deg = [0.0, 300.0, 0.0], scale = 0.5 }}]
"
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let anim =
        machband::scene::Animated::from_str(&text, &dir.join("tt.toml"), dir).expect("animation");
    let mut r = Renderer::new(2).expect("pool");
    for shadows in [false, true] {
        let mut a = anim.clone();
        a.scene.render.shadows = shadows;
        let mut p = Prepared::new(a.scene.clone()).expect("prepare");
        let mut previous: Option<Vec<[u8; 4]>> = None;
        for f in 1..=6 {
            let scene = a.frame(f).expect("frame");
            for (m, b) in scene.meshes.iter().zip(&a.scene.meshes).skip(1) {
                assert_eq!(m.positions, b.positions, "only the teapot turns");
            }
            p.set_mesh(0, &scene.meshes[0]).expect("mesh");
            let got = frame(&mut r, &p);
            let want = frame(&mut r, &Prepared::new(scene.clone()).expect("fresh"));
            let differing = got.iter().zip(&want).filter(|(a, b)| a != b).count();
            assert_eq!(
                differing, 0,
                "shadows {shadows}, frame {f}: {differing} pixels differ"
            );
            if let Some(prev) = previous.replace(got) {
                assert!(
                    prev != want,
                    "shadows {shadows}, frame {f}: the teapot should turn"
                );
            }
        }
    }
}
