//! Scenes built in code through the public API: the broken ones the issue found (a
//! material index past the list, a triangle index past the positions, fewer normals than
//! positions) are typed errors naming their key in every entry point, and a proptest of
//! random, often broken, scenes rendered by both renderers gives an error or an image
//! without NaN, never a panic.

use glam::DVec3;
use machband::scene::{Light, Material, Mesh, Normals, Projection, Shading};
use machband::{Error, Prepared, Renderer, Scene, reference};
use proptest::prelude::*;

/// A small valid scene: one lit quad in front of the default camera.
fn quad_scene() -> Scene {
    let mut s = Scene::new();
    s.output.width = 32;
    s.output.height = 24;
    s.lights.push(Light::point(DVec3::new(2.0, 3.0, 4.0)));
    let m = s.add_material(Material::new("red"));
    let mut quad = Mesh::from_triangles(
        vec![
            DVec3::new(-1.0, -1.0, 0.0),
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(-1.0, 1.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
        Normals::Average,
    )
    .expect("a valid quad");
    quad.material = m;
    quad.back_material = m;
    s.meshes.push(quad);
    s
}

/// Every entry point's error for `scene`, as (entry point, error).
fn errors_of(scene: &Scene) -> Vec<(&'static str, Error)> {
    let mut r = Renderer::new(1).expect("pool");
    let mut out = Vec::new();
    let mut push = |name, e: Option<Error>| out.push((name, e.expect("an error")));
    push("Prepared::new", Prepared::new(scene.clone()).err());
    push("Renderer::render_frame", r.render_frame(scene).err());
    push("Renderer::render_rgba8", r.render_rgba8(scene).err());
    push("reference::render", reference::render(scene).err());
    out
}

fn assert_invalid(scene: &Scene, key: &str, needle: &str) {
    for (entry, e) in errors_of(scene) {
        let text = e.to_string();
        match &e {
            Error::InvalidScene { key: k, .. } => {
                assert_eq!(k, key, "{entry}: {text}");
                assert!(text.contains(needle), "{entry}: {text}");
            }
            other => panic!("{entry}: expected Error::InvalidScene at {key}, got {other:?}"),
        }
    }
}

#[test]
fn the_scene_built_in_code_renders_in_both_renderers() {
    let s = quad_scene();
    s.validate().expect("valid");
    let img = Renderer::new(2)
        .expect("pool")
        .render_frame(&s)
        .expect("fast")
        .image;
    let reference = reference::render(&s).expect("reference");
    let lit = img.pixels.iter().filter(|p| p[0] > 0.0).count();
    assert!(
        lit > 100,
        "the quad covers much of the frame: {lit} lit pixels"
    );
    assert_eq!(img.pixels.len(), reference.image.pixels.len());
}

#[test]
fn a_material_index_past_the_list_is_an_error_naming_it() {
    let mut s = quad_scene();
    s.meshes[0].material = 99;
    assert_invalid(&s, "mesh[0].material", "material index 99");
}

#[test]
fn a_triangle_index_past_the_positions_is_an_error_naming_it() {
    let mut s = quad_scene();
    s.meshes[0].triangles[1] = [0, 1_000_000, 2];
    assert_invalid(&s, "mesh[0].triangles[1]", "has 4 positions");
    let e = Mesh::from_triangles(vec![DVec3::ZERO; 3], vec![[0, 1, 3]], Normals::Face)
        .expect_err("index 3 of 3 positions");
    assert!(e.to_string().starts_with("mesh.triangles[0]: "), "{e}");
}

#[test]
fn fewer_normals_than_positions_is_an_error_naming_it() {
    let mut s = quad_scene();
    s.meshes[0].normals.pop();
    assert_invalid(&s, "mesh[0].normals", "3 normals for 4 positions");
}

/// A change that breaks a valid scene.
type Change = fn(&mut Scene);

#[test]
fn values_out_of_range_are_errors_with_the_parsers_words() {
    let cases: [(Change, &str, &str); 6] = [
        (|s| s.camera.near = -1.0, "camera.near", "needs near > 0"),
        (
            |s| s.camera.up = DVec3::new(0.0, 0.0, -1.0),
            "camera.up",
            "parallel",
        ),
        (
            |s| s.camera.projection = Projection::Perspective { fovy_deg: 200.0 },
            "camera.fovy_deg",
            "0 < fovy_deg < 180",
        ),
        (
            |s| s.lights[0].attenuation.z = -1.0,
            "light[0].attenuation[2]",
            "must each be >= 0",
        ),
        (
            |s| s.materials[1].shininess.y = 1e5,
            "material[1].shininess[1]",
            "0 ..= 10000",
        ),
        (
            |s| s.meshes[0].positions[2].x = f64::NAN,
            "mesh[0].positions[2]",
            "finite",
        ),
    ];
    for (change, key, needle) in cases {
        let mut s = quad_scene();
        change(&mut s);
        assert_invalid(&s, key, needle);
    }
    let mut s = quad_scene();
    s.output.samples = 3;
    for (entry, e) in errors_of(&s) {
        assert!(
            matches!(&e, Error::Size { key, .. } if key == "output.samples"),
            "{entry}: {e:?}"
        );
    }
}

/// A number that is usually ordinary and sometimes not (zero, huge, tiny, NaN, infinite).
/// Coordinates and colours beyond 1e30 (`MAX_MAGNITUDE`) are an error.
fn num(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        150 => lo..hi,
        1 => prop::sample::select(vec![0.0, -0.0, 1e30, -1e30, 1e-300, f64::NAN, f64::INFINITY, -1e20, 1e20, 1e300, -1e39]),
    ]
}

fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = DVec3> {
    (num(lo, hi), num(lo, hi), num(lo, hi)).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

/// A colour: usually ordinary, sometimes NaN or infinite or beyond 1e30 (an error).
fn colour(lo: f64, hi: f64) -> impl Strategy<Value = DVec3> {
    let c = || {
        prop_oneof![
            150 => lo..hi,
            1 => prop::sample::select(vec![0.0, f64::NAN, f64::INFINITY, 1e6, 1e30, 1e300]),
        ]
    };
    (c(), c(), c()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn light() -> impl Strategy<Value = Light> {
    (
        any::<bool>(),
        vec3(-6.0, 6.0),
        colour(0.0, 1.5),
        prop_oneof![30 => vec3(0.0, 2.0), 1 => vec3(-0.5, 2.0)],
        colour(-0.1, 0.5),
        num(-10.0, 200.0),
        num(-5.0, 100.0),
        vec3(-1.0, 1.0),
    )
        .prop_map(
            |(directional, p, diffuse, att, amb, cutoff, exponent, dir)| {
                let mut l = if directional {
                    Light::directional(p)
                } else {
                    Light::point(p)
                };
                l.diffuse = diffuse;
                l.ambient = amb;
                if !directional {
                    l.attenuation = att;
                    l.spot_cutoff_deg = if cutoff > 100.0 { 180.0 } else { cutoff };
                    l.spot_exponent = exponent;
                    l.spot_direction = dir.normalize_or(dir);
                }
                l
            },
        )
}

fn material() -> impl Strategy<Value = Material> {
    (colour(0.0, 1.0), colour(0.0, 1.0), num(-10.0, 300.0)).prop_map(|(d, s, n)| Material {
        diffuse: d,
        specular: s,
        shininess: DVec3::splat(n),
        ..Material::new("m")
    })
}

/// A mesh of up to 12 positions and 16 triangles, with indices and normal counts that are
/// sometimes wrong.
fn mesh() -> impl Strategy<Value = (Vec<DVec3>, Vec<[u32; 3]>, u8, u32, i8)> {
    (
        prop::collection::vec(vec3(-3.0, 3.0), 0..12),
        prop::collection::vec([0u32..14, 0u32..14, 0u32..14], 0..16),
        prop_oneof![30 => 0u8..3, 1 => Just(3u8)],
        prop_oneof![30 => 0u32..3, 1 => Just(99u32)],
        prop_oneof![30 => Just(0i8), 1 => -1i8..=1],
        prop_oneof![30 => Just(false), 1 => Just(true)],
    )
        .prop_map(
            |(positions, mut triangles, rule, material, off, bad_index)| {
                // Indices within the positions, unless this mesh is to have a bad one.
                let n = positions.len().max(1) as u32;
                if !bad_index {
                    for t in &mut triangles {
                        *t = t.map(|i| i % n);
                    }
                }
                (positions, triangles, rule, material, off)
            },
        )
}

fn scene() -> impl Strategy<Value = Scene> {
    (
        (
            prop_oneof![30 => 1u32..40, 1 => prop::sample::select(vec![0u32, 40000])],
            1u32..30,
            prop_oneof![30 => prop::sample::select(vec![1u32, 4, 8, 16]), 1 => Just(3u32)],
            prop::sample::select(vec![Shading::Flat, Shading::Gouraud, Shading::Phong]),
            any::<(bool, bool, bool)>(),
        ),
        (
            vec3(-8.0, 8.0),
            vec3(-1.0, 1.0),
            num(0.01, 2.0),
            num(1.0, 120.0),
            num(0.0, 10.0),
        ),
        prop::collection::vec(light(), 0..4),
        prop::collection::vec(material(), 0..3),
        prop::collection::vec(mesh(), 0..4),
    )
        .prop_map(|(opts, cam, lights, materials, meshes)| {
            let (w, h, samples, shading, (shadows, two_sided, clamp)) = opts;
            let (eye, target, near, far, fovy) = cam;
            let mut s = Scene::new();
            s.output.width = w;
            s.output.height = h;
            s.output.samples = samples;
            s.render.shading = shading;
            s.render.shadows = shadows;
            s.render.two_sided = two_sided;
            s.render.clamp = clamp;
            s.camera.eye = eye;
            s.camera.target = target;
            s.camera.near = near;
            s.camera.far = near + far;
            s.camera.projection = if fovy > 100.0 {
                Projection::Orthographic {
                    height: fovy - 100.0,
                }
            } else {
                Projection::Perspective { fovy_deg: fovy }
            };
            s.lights = lights;
            for m in materials {
                s.add_material(m);
            }
            for (positions, triangles, rule, material, normals_off) in meshes {
                let normals = match rule {
                    0 => Normals::Average,
                    1 => Normals::Face,
                    2 => Normals::Given(vec![DVec3::Y; positions.len()]),
                    _ => Normals::Given(vec![DVec3::X; positions.len() + 1]),
                };
                // Through the constructor where it accepts the data, else raw.
                let mut mesh = Mesh::from_triangles(positions.clone(), triangles.clone(), normals)
                    .unwrap_or_else(|_| Mesh {
                        normals: vec![DVec3::Z; positions.len()],
                        positions,
                        triangles,
                        material: 0,
                        back_material: 0,
                    });
                match normals_off {
                    -1 => {
                        mesh.normals.pop();
                    }
                    1 => mesh.normals.push(DVec3::Z),
                    _ => {}
                }
                let count = s.materials.len() as u32;
                mesh.material = if material == 99 { 99 } else { material % count };
                mesh.back_material = mesh.material.min(count - 1);
                s.meshes.push(mesh);
            }
            s
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2048, ..ProptestConfig::default() })]

    /// Both renderers agree on whether a random scene is valid; where it is, neither image
    /// holds a NaN (and neither panics either way).
    #[test]
    fn random_scenes_are_an_error_or_an_image_without_nan(s in scene()) {
        let valid = s.validate();
        let mut r = Renderer::new(1).expect("pool");
        let fast = r.render_frame(&s);
        let slow = reference::render(&s);
        prop_assert_eq!(fast.is_ok(), valid.is_ok(), "fast: {:?}, validate: {:?}", fast.as_ref().err(), valid);
        prop_assert_eq!(slow.is_ok(), valid.is_ok(), "reference: {:?}", slow.as_ref().err());
        if let (Ok(f), Ok(g)) = (fast, slow) {
            let nan = |px: &[[f32; 4]]| px.iter().flatten().filter(|c| c.is_nan()).count();
            prop_assert_eq!(nan(&f.image.pixels), 0, "fast renderer NaN in {:?}", s);
            prop_assert_eq!(nan(&g.image.pixels), 0, "reference NaN in {:?}", s);
            let bytes = r.render_rgba8(&s).expect("valid");
            prop_assert_eq!(bytes.pixels.len(), f.image.pixels.len());
        }
    }
}
