//! The `hand_built` fuzz target's input: a scene built in code through the public API
//! ([`Scene::new`], [`Light::point`], [`Light::directional`], [`Material::new`],
//! [`Mesh::from_triangles`], and raw fields where the constructor refuses), decoded from
//! any bytes: up to 8x8 pixels, a few meshes of a few triangles (indices sometimes past
//! the positions, normal counts sometimes wrong, material indices sometimes past the
//! list), lights, materials and camera, with extreme and non-finite values anywhere.
//! Rendered by both renderers and checked. Shared by the fuzz target and by
//! `tests/fuzz_regressions.rs`, which replays every committed input through the same
//! decoding.

use glam::DVec3;
use machband::scene::{
    Area, Cull, Light, Material, Mesh, Normals, Projection, Shading, SpecularModel, SpecularWeight,
};
use machband::{Renderer, Scene, reference};

/// Reads the next byte-derived value (0 once the bytes run out).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }

    fn pick<T: Copy>(&mut self, options: &[T]) -> T {
        options[usize::from(self.u8()) % options.len()]
    }

    /// A number in [lo, hi), or (after the byte 255) an extreme one: zero, huge (up to
    /// f64::MAX), tiny, subnormal, NaN, infinite.
    fn num(&mut self, lo: f64, hi: f64) -> f64 {
        let b = self.u8();
        if b < 255 {
            lo + (hi - lo) * (f64::from(b) + f64::from(self.u8()) / 256.0) / 255.0
        } else {
            [
                0.0,
                -0.0,
                1e6,
                -1e6,
                1e12,
                1e20,
                -1e20,
                1e30,
                -1e30,
                1e38,
                -1e39,
                1e100,
                1e300,
                -1e300,
                f64::MAX,
                -f64::MAX,
                1e-7,
                1e-30,
                1e-300,
                5e-324,
                -1e-300,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::EPSILON,
                0.5,
                1.0,
                -1.0,
                2.0,
                100.0,
                1e4,
                1e5,
            ][usize::from(self.u8() % 32)]
        }
    }

    fn vec3(&mut self, lo: f64, hi: f64) -> DVec3 {
        DVec3::new(self.num(lo, hi), self.num(lo, hi), self.num(lo, hi))
    }
}

fn light(b: &mut Bytes) -> Light {
    let kind = b.u8() % 4;
    let p = b.vec3(-6.0, 6.0);
    let mut l = if kind == 0 {
        Light::directional(p)
    } else {
        Light::point(p)
    };
    l.diffuse = b.vec3(0.0, 1.5);
    l.specular = b.vec3(0.0, 1.5);
    l.ambient = b.vec3(0.0, 0.5);
    if kind != 0 {
        l.attenuation = b.vec3(0.0, 2.0);
    }
    if kind == 2 {
        l.spot_cutoff_deg = b.pick(&[0.0, 45.0, 90.0, 180.0, 10.0, 30.0, 60.0, 91.0]);
        l.spot_exponent = b.num(0.0, 128.0);
        let d = b.vec3(-1.0, 1.0);
        l.spot_direction = if b.u8().is_multiple_of(8) {
            d
        } else {
            d.normalize_or(DVec3::NEG_Z)
        };
    }
    if kind == 3 {
        let (u, v) = (b.vec3(-1.0, 1.0), b.vec3(-1.0, 1.0));
        let samples: [u32; 2] = [b.pick(&[1, 2, 3, 1, 2, 3, 4, 0]), b.pick(&[1, 2, 3, 4])];
        // Jittered where the grid's first count is even: no byte of its own, so the
        // committed inputs decode as before.
        let jitter = samples[0].is_multiple_of(2);
        l.area = Some(Area {
            u,
            v,
            samples,
            jitter,
        });
    }
    l
}

fn material(b: &mut Bytes) -> Material {
    Material {
        ambient: b.vec3(0.0, 1.0),
        diffuse: b.vec3(0.0, 1.0),
        specular: b.vec3(0.0, 1.0),
        emission: if b.u8().is_multiple_of(4) {
            b.vec3(0.0, 1.0)
        } else {
            DVec3::ZERO
        },
        shininess: DVec3::splat(b.num(0.0, 256.0)),
        specular_weight: b.pick(&[SpecularWeight::Constant, SpecularWeight::Schlick]),
        ..Material::new("m")
    }
}

fn mesh(b: &mut Bytes, materials: u32) -> Mesh {
    let n = usize::from(b.u8() % 10);
    let positions: Vec<DVec3> = (0..n).map(|_| b.vec3(-3.0, 3.0)).collect();
    let bad_index = b.u8().is_multiple_of(16);
    let m = u32::try_from(n).unwrap_or(u32::MAX).max(1);
    let triangles: Vec<[u32; 3]> = (0..b.u8() % 9)
        .map(|_| {
            [0, 1, 2].map(|_| {
                let i = u32::from(b.u8());
                if bad_index {
                    [i, i + m, u32::MAX, 1_000_000][usize::from(b.u8() % 4)]
                } else {
                    i % m
                }
            })
        })
        .collect();
    let normals = match b.u8() % 8 {
        0 | 1 => Normals::Average,
        2 | 3 => Normals::Face,
        4 => Normals::Given(vec![DVec3::Y; n]),
        5 => Normals::Given(
            (0..n)
                .map(|_| b.vec3(-1.0, 1.0).normalize_or_zero())
                .collect(),
        ),
        6 => Normals::Given((0..n).map(|_| b.vec3(-1.0, 1.0)).collect()),
        _ => Normals::Given(vec![DVec3::X; n + 1]),
    };
    // Through the constructor where it accepts the data, else the raw fields.
    let mut mesh = Mesh::from_triangles(positions.clone(), triangles.clone(), normals)
        .unwrap_or_else(|_| Mesh {
            normals: vec![DVec3::Z; positions.len()],
            positions,
            triangles,
            material: 0,
            back_material: 0,
        });
    match b.u8() % 32 {
        0 => {
            mesh.normals.pop();
        }
        1 => mesh.normals.push(DVec3::Z),
        _ => {}
    }
    let pick = |x: u8| match x % 16 {
        0 => 99,
        _ => u32::from(x) % materials.max(1),
    };
    mesh.material = pick(b.u8());
    mesh.back_material = pick(b.u8());
    mesh
}

/// The scene the bytes decode to.
pub fn decode(data: &[u8]) -> Scene {
    let mut b = Bytes(data);
    let mut s = Scene::new();
    s.output.width = b.pick(&[1, 2, 3, 5, 8, 7, 4, 6, 1, 2, 3, 5, 8, 7, 4, 0]);
    s.output.height = b.pick(&[1, 2, 3, 5, 8, 7, 4, 6, 1, 2, 3, 5, 8, 7, 4, 40000]);
    s.output.samples = b.pick(&[1, 4, 8, 16, 1, 4, 1, 4, 1, 4, 8, 16, 1, 4, 1, 3]);
    s.output.background = if b.u8().is_multiple_of(4) {
        b.vec3(0.0, 1.0)
    } else {
        DVec3::ZERO
    };
    s.render.shading = b.pick(&Shading::ALL);
    s.render.cull = b.pick(&[Cull::Back, Cull::Front, Cull::None]);
    let flags = b.u8();
    s.render.two_sided = flags & 1 != 0;
    s.render.clamp = flags & 2 == 0;
    s.render.perspective_correct = flags & 4 == 0;
    s.render.shadows = flags & 8 != 0;
    s.render.local_viewer = flags & 16 != 0;
    s.render.specular = if flags & 32 != 0 {
        SpecularModel::Phong
    } else {
        SpecularModel::Blinn
    };
    s.ambient = b.vec3(0.0, 0.5);
    s.camera.eye = DVec3::new(0.0, 0.0, 5.0) + b.vec3(-4.0, 4.0);
    s.camera.target = b.vec3(-1.0, 1.0);
    if b.u8().is_multiple_of(8) {
        s.camera.up = b.vec3(-1.0, 1.0);
    }
    s.camera.near = b.num(0.01, 2.0);
    s.camera.far = s.camera.near + b.num(0.0, 20.0);
    let fov = b.num(1.0, 179.0);
    s.camera.projection = if b.u8().is_multiple_of(4) {
        Projection::Orthographic { height: fov / 20.0 }
    } else {
        Projection::Perspective { fovy_deg: fov }
    };
    for _ in 0..b.u8() % 4 {
        s.lights.push(light(&mut b));
    }
    for _ in 0..b.u8() % 3 {
        let m = material(&mut b);
        s.add_material(m);
    }
    let count = s.materials.len() as u32;
    for _ in 0..b.u8() % 4 {
        s.meshes.push(mesh(&mut b, count));
    }
    s
}

/// Decodes `data` and renders the scene with `renderer` and with the reference renderer.
/// Both must agree with [`Scene::validate`]: an error where it refuses the scene, else an
/// image with no NaN (and no infinity with clamping on); the RGBA8 target must be the fast
/// renderer's linear image encoded by the format's rule. Panics are left to the caller's
/// harness.
pub fn render_and_check(renderer: &mut Renderer, data: &[u8]) -> Result<(), String> {
    let scene = decode(data);
    let valid = scene.validate();
    let fast = renderer.render_frame(&scene);
    let slow = reference::render(&scene);
    for (name, r) in [("fast", &fast), ("reference", &slow)] {
        if r.is_ok() != valid.is_ok() {
            return Err(format!(
                "the {name} renderer gave {:?} where validate gave {valid:?}, for\n{scene:?}",
                r.as_ref().err()
            ));
        }
        let Ok(frame) = r else { continue };
        for &c in frame.image.pixels.iter().flatten() {
            if c.is_nan() || (scene.render.clamp && !c.is_finite()) {
                return Err(format!("{c} in the {name} renderer's output of\n{scene:?}"));
            }
        }
    }
    let Ok(frame) = fast else { return Ok(()) };
    let bytes = renderer
        .render_rgba8(&scene)
        .map_err(|e| format!("render_rgba8 failed ({e}) for\n{scene:?}"))?;
    let want = frame.image.to_rgba8(scene.output.encoding);
    let got: Vec<u8> = bytes.pixels.iter().flatten().copied().collect();
    if want != got {
        return Err(format!(
            "the RGBA8 target differs from the linear image encoded, for\n{scene:?}"
        ));
    }
    Ok(())
}
