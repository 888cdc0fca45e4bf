//! A glTF 2.0 file as a whole scene ([`Scene::from_gltf`], `machband render model.glb`).
//! Takes the file's path; gives a [`Scene`] of its meshes (as a `[[mesh]]` naming the
//! file gives them, [`super::gltf`]), its camera and its `KHR_lights_punctual` lights,
//! mapped onto the format by the rules of `docs/scene-format.md` (glTF files rendered
//! directly): the first camera that the scene's nodes place, in node order, else a camera
//! framing the meshes' bounds; every light the nodes place, else a rig of two
//! directional lights in the camera's axes. Errors name the file and the JSON path of a
//! camera or light value out of glTF's range (non-finite, negative, zero, an aspect ratio
//! of zero, spot cone angles outside 0 <= inner < outer <= pi/2) or the node whose
//! transform gives it no direction.

use std::f64::consts::{LN_2, PI, SQRT_2};
use std::path::Path;

use glam::{DMat4, DVec3};
use gltf::json::camera::Type as CameraType;
use gltf::json::extensions::scene::khr_lights_punctual::{self as khr, Type as LightType};
use gltf::json::validation::Checked;

use super::gltf::{Source, parse, visit_nodes};
use super::mesh::{MeshDesc, MeshSource};
use super::validate::{SPOT_EXPONENT, check_camera, robust_normalize};
use super::{Camera, Encoding, Light, MAX_SIDE, Projection, Scene, Shading};
use crate::Result;

/// A light's `range` r as the linear attenuation factor `RANGE_LINEAR * r` beside glTF's
/// inverse square (`attenuation = [0, RANGE_LINEAR * r, 1]`): the factor whose falloff
/// 1 / (d^2 + k d) stays nearest, as a ratio, to glTF's recommended windowed falloff
/// (1 - (d/r)^4) / d^2 from r/10 to 9r/10 (within a factor 2.5 both ways; inverse
/// square alone is 2.9 times too bright at 9r/10). The format has no cut-off: past r
/// the light still shines.
const RANGE_LINEAR: f64 = 0.15;

/// The format's largest spot exponent: a spot whose cones are too narrow for one.
const MAX_SPOT_EXPONENT: f64 = 10000.0;

/// The cameras and lights the scene's nodes place, in node order, with their world
/// transforms and nodes.
struct Placed {
    cameras: Vec<(usize, DMat4, usize)>,
    lights: Vec<(usize, DMat4, usize)>,
}

/// Reads the glTF file at `path` as a scene (see the module's documentation).
pub(super) fn load(path: &Path) -> Result<Scene> {
    let mut scene = Scene::new();
    scene.output.encoding = Encoding::Srgb;
    scene.render.shading = Shading::Phong;
    scene.render.local_viewer = true;
    super::parse::build_meshes(&mut scene, &[file_mesh(path)])?;

    let bytes = std::fs::read(path).map_err(|source| crate::Error::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let src = Source { path };
    let file = parse(&src, &bytes)?;
    let root = file.document.as_json();
    let placed = placed(&src, &file.document)?;
    let bounds = scene.centre_and_radius();

    match placed.cameras.first() {
        Some(&(index, world, node)) => {
            let (camera, aspect) = file_camera(&src, root, index, world, node, bounds)?;
            if let Some(a) = aspect {
                let width = (f64::from(scene.output.height) * a).round();
                scene.output.width = width.clamp(1.0, f64::from(MAX_SIDE)) as u32;
            }
            check_camera(&camera, scene.output.width, scene.output.height)
                .map_err(|p| src.err(&format!("nodes[{node}] (cameras[{index}])"), p.message))?;
            scene.camera = camera;
        }
        None => {
            scene.camera = Camera::framing(bounds);
            check_camera(&scene.camera, scene.output.width, scene.output.height).map_err(|p| {
                src.err(
                    "(bounds)",
                    format!("no camera frames the meshes: {}", p.message),
                )
            })?;
        }
    }
    if placed.cameras.len() > 1 {
        scene.warnings.push(format!(
            "{}: {} cameras placed; the first in node order (nodes[{}]) is used",
            path.display(),
            placed.cameras.len(),
            placed.cameras[0].2
        ));
    }

    let mut ranges = 0;
    for &(index, world, node) in &placed.lights {
        let json = &khr_lights(root)[index];
        ranges += usize::from(json.range.is_some());
        scene
            .lights
            .push(file_light(&src, json, index, world, node)?);
    }
    if ranges > 0 {
        scene.warnings.push(format!(
            "{}: the range of {ranges} lights approximated by a linear attenuation term \
             (the format's attenuation has no cut-off: they still light past it)",
            path.display()
        ));
    }
    if placed.lights.is_empty() {
        scene.lights = Light::rig(&scene.camera);
    }
    Ok(scene)
}

/// The `[[mesh]]` of `gltf = path` with every default (the file's own materials).
fn file_mesh(path: &Path) -> MeshDesc {
    MeshDesc::new(MeshSource::Gltf(path.to_path_buf()))
}

/// The file's `KHR_lights_punctual` lights (none without the extension).
fn khr_lights(root: &gltf::json::Root) -> &[khr::Light] {
    root.extensions
        .as_ref()
        .and_then(|e| e.khr_lights_punctual.as_ref())
        .map_or(&[], |k| k.lights.as_slice())
}

/// Every camera and light a node of the scene places (camera and light indices checked
/// in range).
fn placed(src: &Source, doc: &gltf::Document) -> Result<Placed> {
    let root = doc.as_json();
    let mut out = Placed {
        cameras: Vec::new(),
        lights: Vec::new(),
    };
    visit_nodes(src, doc, &mut |node, world| {
        let i = node.index();
        let json = &root.nodes[i];
        if let Some(c) = json.camera {
            if c.value() >= root.cameras.len() {
                return Err(src.err(&format!("nodes[{i}].camera"), "no such camera"));
            }
            out.cameras.push((c.value(), world, i));
        }
        let light = json
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref());
        if let Some(l) = light {
            if l.light.value() >= khr_lights(root).len() {
                return Err(src.err(
                    &format!("nodes[{i}].extensions.KHR_lights_punctual.light"),
                    "no such light",
                ));
            }
            out.lights.push((l.light.value(), world, i));
        }
        Ok(())
    })?;
    Ok(out)
}

/// `x` as f64 where it is finite and `ok`, else an error at `key` saying `expected`.
fn value(src: &Source, key: &str, x: f32, ok: bool, expected: &str) -> Result<f64> {
    if x.is_finite() && ok {
        Ok(f64::from(x))
    } else {
        Err(src.err(key, format!("expected {expected}, got {x}")))
    }
}

/// The node's axis `axis` (its transform's column) as a direction, or an error naming
/// the node where the transform collapses or overflows it.
fn direction(src: &Source, node: usize, axis: DVec3, what: &str) -> Result<DVec3> {
    if axis == DVec3::ZERO || !axis.is_finite() {
        return Err(src.err(
            &format!("nodes[{node}]"),
            format!("its transform gives the {what} no direction ({axis})"),
        ));
    }
    Ok(robust_normalize(axis))
}

/// Camera `index` placed by `world` (node `node`): the view along the node's -z axis with
/// its +y axis up, and the projection; with the aspect ratio the camera states, if any.
/// A perspective camera without `zfar` reaches past the meshes' `bounds`.
fn file_camera(
    src: &Source,
    root: &gltf::json::Root,
    index: usize,
    world: DMat4,
    node: usize,
    (centre, radius): (DVec3, f64),
) -> Result<(Camera, Option<f64>)> {
    let key = format!("cameras[{index}]");
    let json = &root.cameras[index];
    let eye = world.w_axis.truncate();
    let forward = direction(src, node, -world.z_axis.truncate(), "camera")?;
    let up = world.y_axis.truncate();
    let view = |projection, near, far| Camera {
        eye,
        target: eye + forward,
        up,
        projection,
        near,
        far,
    };
    match (json.type_, &json.perspective, &json.orthographic) {
        (Checked::Valid(CameraType::Perspective), Some(p), _) => {
            let k = |name: &str| format!("{key}.perspective.{name}");
            let yfov = value(src, &k("yfov"), p.yfov, p.yfov > 0.0, "0 < yfov < pi")?;
            let fovy_deg = yfov.to_degrees();
            if fovy_deg >= 180.0 {
                return Err(src.err(&k("yfov"), format!("expected 0 < yfov < pi, got {yfov}")));
            }
            let near = value(src, &k("znear"), p.znear, p.znear > 0.0, "znear > 0")?;
            let far = match p.zfar {
                Some(f) => value(src, &k("zfar"), f, f64::from(f) > near, "zfar > znear")?,
                None => (2.0 * (eye.distance(centre) + radius)).max(2.0 * near),
            };
            let aspect = match p.aspect_ratio {
                Some(a) => Some(value(
                    src,
                    &k("aspectRatio"),
                    a,
                    a > 0.0,
                    "aspectRatio > 0",
                )?),
                None => None,
            };
            Ok((
                view(Projection::Perspective { fovy_deg }, near, far),
                aspect,
            ))
        }
        (Checked::Valid(CameraType::Orthographic), _, Some(o)) => {
            let k = |name: &str| format!("{key}.orthographic.{name}");
            let xmag = value(src, &k("xmag"), o.xmag, o.xmag > 0.0, "xmag > 0")?;
            let ymag = value(src, &k("ymag"), o.ymag, o.ymag > 0.0, "ymag > 0")?;
            let near = value(src, &k("znear"), o.znear, o.znear >= 0.0, "znear >= 0")?;
            let far = value(
                src,
                &k("zfar"),
                o.zfar,
                f64::from(o.zfar) > near,
                "zfar > znear",
            )?;
            let projection = Projection::Orthographic { height: 2.0 * ymag };
            Ok((view(projection, near, far), Some(xmag / ymag)))
        }
        (Checked::Valid(t), _, _) => {
            let name = match t {
                CameraType::Perspective => "perspective",
                CameraType::Orthographic => "orthographic",
            };
            Err(src.err(&key, format!("of type {name} without its `{name}` object")))
        }
        (Checked::Invalid, _, _) => Err(src.err(&format!("{key}.type"), "unknown camera type")),
    }
}

/// Light `index` placed by `world` (node `node`): colour times intensity over pi as the
/// diffuse and specular intensity; a point or spot light at the node's origin with
/// inverse-square attenuation (a linear term for a `range`: [`RANGE_LINEAR`]), a spot along the node's -z axis (cutoff: the outer cone
/// angle; exponent: half the intensity at the angle where glTF's falloff has half), a
/// directional light along the node's -z axis.
fn file_light(
    src: &Source,
    json: &khr::Light,
    index: usize,
    world: DMat4,
    node: usize,
) -> Result<Light> {
    let key = format!("extensions.KHR_lights_punctual.lights[{index}]");
    let k = |name: &str| format!("{key}.{name}");
    let mut color = DVec3::ZERO;
    for (i, &c) in json.color.iter().enumerate() {
        color[i] = value(
            src,
            &format!("{key}.color[{i}]"),
            c,
            c >= 0.0,
            "a colour >= 0",
        )?;
    }
    let i = json.intensity;
    let intensity = value(src, &k("intensity"), i, i >= 0.0, "an intensity >= 0")?;
    let attenuation = match json.range {
        Some(r) => DVec3::new(
            0.0,
            RANGE_LINEAR * value(src, &k("range"), r, r > 0.0, "range > 0")?,
            1.0,
        ),
        None => DVec3::Z,
    };
    let radiance = color * intensity / PI;
    let at = world.w_axis.truncate();
    let light = match json.type_ {
        Checked::Valid(LightType::Directional) => {
            Light::directional(direction(src, node, world.z_axis.truncate(), "light")?)
        }
        Checked::Valid(LightType::Point) => Light {
            attenuation,
            ..Light::point(at)
        },
        Checked::Valid(LightType::Spot) => {
            let spot = json
                .spot
                .as_ref()
                .ok_or_else(|| src.err(&k("spot"), "missing"))?;
            let (inner, outer) = cone(src, &k("spot"), spot)?;
            Light {
                attenuation,
                spot_direction: direction(src, node, -world.z_axis.truncate(), "spot light")?,
                spot_exponent: spot_exponent(inner, outer),
                spot_cutoff_deg: outer.to_degrees().min(90.0),
                ..Light::point(at)
            }
        }
        Checked::Invalid => return Err(src.err(&k("type"), "unknown light type")),
    };
    Ok(Light {
        diffuse: radiance,
        specular: radiance,
        ..light
    })
}

/// A spot's inner and outer cone angles, checked 0 <= inner < outer <= pi/2.
fn cone(src: &Source, key: &str, spot: &khr::Spot) -> Result<(f64, f64)> {
    let (i, o) = (spot.inner_cone_angle, spot.outer_cone_angle);
    let outer = value(
        src,
        &format!("{key}.outerConeAngle"),
        o,
        o > 0.0 && o <= std::f32::consts::FRAC_PI_2,
        "0 < outerConeAngle <= pi/2",
    )?;
    let inner = value(
        src,
        &format!("{key}.innerConeAngle"),
        i,
        i >= 0.0 && i < o,
        "0 <= innerConeAngle < outerConeAngle",
    )?;
    Ok((inner, outer))
}

/// The spot exponent e whose falloff cos^e is one half at the angle where glTF's
/// smooth falloff t^2 (t linear in the cosine, 1 at the inner and 0 at the outer cone
/// angle) is one half: cos = cos(outer) + (cos(inner) - cos(outer)) / sqrt(2).
fn spot_exponent(inner: f64, outer: f64) -> f64 {
    let (ci, co) = (inner.cos(), outer.cos());
    let half = co + (ci - co) / SQRT_2;
    let e = -LN_2 / half.ln();
    if (SPOT_EXPONENT.ok)(e) {
        e
    } else {
        MAX_SPOT_EXPONENT
    }
}
