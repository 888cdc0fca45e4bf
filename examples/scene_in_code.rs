//! A scene built in code, without a file: a faceted pyramid on a ground quad under a point
//! light and a directional light, checked, rendered by both renderers and saved.
//! `cargo run --release --example scene_in_code [OUT.png]`
use glam::DVec3;
use machband::scene::{Light, Material, Mesh, Normals, Shading};
use machband::{Renderer, Scene};

fn main() -> machband::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or("scene-in-code.png".into());
    let mut scene = Scene::new(); // the format's defaults
    scene.output.width = 400;
    scene.output.height = 300;
    scene.render.shading = Shading::Phong;
    scene.camera.eye = DVec3::new(3.0, 2.5, 4.0);
    scene.camera.target = DVec3::new(0.0, 0.5, 0.0);
    let mut lamp = Light::point(DVec3::new(2.0, 4.0, 3.0));
    lamp.attenuation = DVec3::new(1.0, 0.05, 0.01);
    scene.lights.push(lamp);
    scene
        .lights
        .push(Light::directional(DVec3::new(-1.0, 1.0, 0.5)));

    let gold = scene.add_material(Material {
        diffuse: DVec3::new(0.75, 0.6, 0.2),
        specular: DVec3::splat(0.6),
        shininess: DVec3::splat(40.0),
        ..Material::new("gold")
    });
    let apex = DVec3::new(0.0, 1.5, 0.0);
    let base =
        [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)].map(|(x, z)| DVec3::new(x, 0.0, z));
    let mut pyramid = Mesh::from_triangles(
        vec![base[0], base[1], base[2], base[3], apex],
        vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
        Normals::Face,
    )?;
    pyramid.material = gold;
    scene.meshes.push(pyramid);
    let ground = Mesh::from_triangles(
        [(-4.0, 4.0), (4.0, 4.0), (4.0, -4.0), (-4.0, -4.0)]
            .map(|(x, z)| DVec3::new(x, 0.0, z))
            .to_vec(),
        vec![[0, 1, 2], [0, 2, 3]],
        Normals::Given(vec![DVec3::Y; 4]),
    )?;
    scene.meshes.push(ground);
    scene.validate()?; // the renderers check too; this says what is wrong before rendering

    let fast = Renderer::new(0)?.render_rgba8(&scene)?;
    fast.write_png(std::path::Path::new(&out))?;
    let reference = machband::reference::render(&scene)?;
    let fast_linear = Renderer::new(0)?.render_frame(&scene)?.image;
    let worst = fast_linear
        .pixels
        .iter()
        .zip(&reference.image.pixels)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max);
    println!(
        "{out}: {} triangles; fast vs reference: largest difference {worst:.4}",
        scene.triangle_count()
    );
    Ok(())
}
