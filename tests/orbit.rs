//! A camera moved on a prepared scene ([`Prepared::set_camera`]) gives, frame after frame,
//! exactly the bytes of the scene prepared afresh with that camera; a bad camera or a
//! change of projection kind is an error that leaves the prepared scene as it was.

use std::path::Path;

use glam::DVec3;
use machband::scene::{Projection, Shading};
use machband::{Error, Prepared, Renderer, Scene, Target};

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
        let mut p = Prepared::new(&base).expect("prepare");
        let n = (base.output.width * base.output.height) as usize;
        let mut px = vec![[0u8; 4]; n];
        for k in 1..6 {
            let cam = orbit_camera(&base, k);
            p.set_camera(cam).expect("camera");
            r.render_prepared(&p, Target::Rgba8(&mut px, base.output.encoding), None)
                .expect("frame");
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
    let mut p = Prepared::new(&base).expect("prepare");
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
