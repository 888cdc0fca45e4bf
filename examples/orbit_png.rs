//! An orbit animation written as PNG frames: the default scene prepared once, the camera
//! moved around it before each frame. `cargo run --release --example orbit_png [DIR]`
//! (default: `orbit-frames/`).
use glam::DVec3;
use machband::{Dest, Prepared, Renderer, Rgba8Image, Scene};

fn main() -> machband::Result<()> {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or("orbit-frames".into()));
    std::fs::create_dir_all(&dir).map_err(|source| machband::Error::Io {
        file: dir.clone(),
        source,
    })?;
    let mut scene = Scene::default_scene()?;
    scene.output.width = 480;
    scene.output.height = 270;
    let start = scene.camera;
    let mut prepared = Prepared::new(scene)?;
    let mut renderer = Renderer::new(0)?;
    // Sized by the first frame, reused by the others.
    let mut image = Rgba8Image::default();
    let d = start.eye - start.target;
    let radius = (d.x * d.x + d.z * d.z).sqrt();
    let frames = 24;
    for k in 0..frames {
        let angle = std::f64::consts::TAU * k as f64 / frames as f64;
        let mut camera = start;
        camera.eye = start.target + DVec3::new(radius * angle.sin(), d.y, radius * angle.cos());
        prepared.set_camera(camera)?;
        let t = std::time::Instant::now();
        renderer.render(&prepared, Dest::image(&mut image))?;
        let file = dir.join(format!("frame-{k:03}.png"));
        image.write_png(&file)?;
        println!(
            "{}: {:.1} ms",
            file.display(),
            t.elapsed().as_secs_f64() * 1e3
        );
    }
    Ok(())
}
