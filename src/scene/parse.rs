//! Scene text (TOML) to [`Scene`]: every key, default, type and range of
//! `docs/scene-format.md`.
//!
//! [`parse_desc`] takes the text of a scene file, the file's name (for errors) and the
//! folder that relative paths resolve against, and gives a [`SceneDesc`]: the scene with
//! its options, camera, lights and materials checked and resolved, and one [`MeshDesc`]
//! per `[[mesh]]`, not yet built. [`parse_scene`] then builds each with [`mesh::build`].
//! Every problem (TOML syntax, unknown key, wrong type, out of range, NaN or infinity, a
//! name that does not resolve, an absurd size) is an [`Error::Scene`] naming the file, the
//! 1-based line and column of the offending key or value, and its dotted key path
//! (`light[1].position`, `mesh[0].sphere.radius`).

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

use glam::DVec3;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::anim::{Animation, Channel, Track};
use super::mesh::{self, MeshDesc, MeshSource, NormalRule};
use super::validate::{
    self, FOVY_DEG, ORTHO_HEIGHT, SPOT_CUTOFF_DEG, SPOT_EXPONENT, check_area_samples,
    check_attenuation, check_camera, check_shininess, robust_normalize,
};
use super::{
    Area, Camera, Cull, Encoding, Light, LightPosition, Material, Output, Projection,
    RenderOptions, Scene, Shading, SpecularModel, SpecularWeight,
};
use crate::{Error, Result};

/// The most vertices, and the most triangles, that one `[[mesh]]` (all its `array` copies)
/// may make; also the most `array` copies of one mesh. Procedural sizes are checked here;
/// for an OBJ the builder must check copies times the file's size.
pub const MAX_MESH_ELEMENTS: u64 = 1 << 28;

/// The most triangles that the procedural meshes of one scene may make together.
pub const MAX_SCENE_TRIANGLES: u64 = 1 << 28;

pub use validate::MAX_AREA_SAMPLES;

/// A procedural mesh's radii.
const RADIUS: validate::Limit = validate::Limit {
    ok: |r| r > 0.0,
    expected: "a radius > 0",
};
/// `animation.fps`.
const FPS: validate::Limit = validate::Limit {
    ok: |x| x > 0.0 && x <= 1000.0,
    expected: "0 < fps <= 1000",
};
/// A cube's edge.
const EDGE: validate::Limit = validate::Limit {
    ok: |s| s > 0.0,
    expected: "an edge length > 0",
};

/// A parsed and checked scene whose meshes are not yet built.
#[derive(Clone, Debug)]
pub struct SceneDesc {
    /// Everything but the meshes (`scene.meshes` is empty).
    pub scene: Scene,
    /// One description per `[[mesh]]`, in file order.
    pub meshes: Vec<MeshDesc>,
    /// `[animation]` (a still without it).
    pub animation: Animation,
}

/// Parses and checks scene text, then builds its meshes in file order.
pub fn parse_scene(text: &str, file: &Path, dir: &Path) -> Result<Scene> {
    let SceneDesc {
        mut scene, meshes, ..
    } = parse_desc(text, file, dir)?;
    build_meshes(&mut scene, &meshes)?;
    Ok(scene)
}

/// Builds every `[[mesh]]` into `scene` (meshes, file materials, warnings), in order;
/// where each one went.
pub(crate) fn build_meshes(scene: &mut Scene, descs: &[MeshDesc]) -> Result<Vec<mesh::MeshParts>> {
    scene.meshes.reserve(descs.len());
    let mut out = Vec::with_capacity(descs.len());
    for desc in descs {
        let first_material = scene.materials.len() as u32;
        let parts = mesh::build_parts(desc, first_material)?;
        let start = scene.meshes.len();
        scene.meshes.extend(parts.meshes);
        scene.materials.extend(parts.materials);
        scene.warnings.extend(parts.warnings);
        out.push(mesh::MeshParts {
            meshes: start..scene.meshes.len(),
            first_material,
        });
    }
    Ok(out)
}

/// Parses and checks scene text. `file` names the text in errors; `dir` is where relative
/// OBJ paths resolve (they are not opened here).
pub fn parse_desc(text: &str, file: &Path, dir: &Path) -> Result<SceneDesc> {
    let cx = Ctx { file, text };
    let root = DeTable::parse(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        cx.error(&span, "(syntax)", format!("invalid TOML: {}", e.message()))
    })?;
    let empty = DeTable::new();
    let top = Table {
        cx: &cx,
        path: String::new(),
        span: 0..0,
        map: root.get_ref(),
    };

    // The version first: a file of another format may well have keys this one lacks.
    match top.get("format") {
        None => {
            return Err(cx.error(
                &(0..0),
                "format",
                "missing required key `format`; expected `format = 1` (the format version)",
            ));
        }
        Some(v) => {
            let n = integer(&cx, "format", v)?;
            if n != 1 {
                return Err(cx.error(
                    &v.span(),
                    "format",
                    format!("unsupported format version {n}; this build reads format 1"),
                ));
            }
        }
    }
    top.check_keys(&[
        "format",
        "output",
        "render",
        "camera",
        "ambient",
        "light",
        "material",
        "mesh",
        "animation",
    ])?;

    let output = parse_output(&top.table_or("output", &empty, OUTPUT_KEYS)?)?;
    let render = parse_render(&top.table_or("render", &empty, RENDER_KEYS)?)?;
    let camera = parse_camera(&top.table_or("camera", &empty, CAMERA_KEYS)?, &output)?;
    let ambient = top
        .table_or("ambient", &empty, &["color"])?
        .vec3_or("color", DVec3::splat(0.2))?;

    let mut lights = Vec::new();
    for t in top.tables("light", LIGHT_KEYS)? {
        lights.push(parse_light(&t)?);
    }

    let mut materials = vec![Material::default()];
    let mut names: HashMap<String, (u32, String)> = HashMap::new();
    for t in top.tables("material", MATERIAL_KEYS)? {
        let m = parse_material(&t)?;
        if let Some((_, first)) = names.get(&m.name) {
            let span = t.value_span("name");
            return Err(cx.error(
                &span,
                &t.key("name"),
                format!(
                    "material name {:?} is already used by {first}; names must be unique",
                    m.name
                ),
            ));
        }
        let index = u32::try_from(materials.len())
            .map_err(|_| cx.error(&t.span, &t.path, "too many materials (at most 2^32 - 1)"))?;
        names.insert(m.name.clone(), (index, t.path.clone()));
        materials.push(m);
    }

    let mut meshes = Vec::new();
    let mut scene_triangles: u128 = 0;
    for t in top.tables("mesh", MESH_KEYS)? {
        let (desc, triangles) = parse_mesh(&t, dir, &names)?;
        scene_triangles += triangles;
        if scene_triangles > u128::from(MAX_SCENE_TRIANGLES) {
            return Err(cx.error(
                &t.span,
                &t.path,
                format!(
                    "the scene's procedural meshes make {scene_triangles} triangles up to and \
                     including this one; at most {MAX_SCENE_TRIANGLES} (2^28) are allowed"
                ),
            ));
        }
        meshes.push(desc);
    }

    let scene = Scene {
        output,
        render,
        camera,
        ambient,
        lights,
        materials,
        meshes: Vec::new(),
        warnings: Vec::new(),
    };
    // What only the scene as a whole can check (the magnitude limit of its coordinates
    // and colours, `MAX_MAGNITUDE`), with the file named; the meshes are checked as built.
    scene.validate().map_err(|e| match e {
        Error::InvalidScene { key, message } => Error::Scene {
            file: file.to_path_buf(),
            line: 0,
            column: 0,
            key,
            message,
        },
        other => other,
    })?;
    let animation = match top.table("animation", ANIMATION_KEYS)? {
        Some(t) => parse_animation(&t, &scene, meshes.len())?,
        None => Animation::default(),
    };
    Ok(SceneDesc {
        scene,
        meshes,
        animation,
    })
}

const ANIMATION_KEYS: &[&str] = &["frames", "fps", "turntable", "key"];
const KEY_KEYS: &[&str] = &["frame", "camera", "light", "mesh"];
const KEY_CAMERA_KEYS: &[&str] = &["eye", "target", "up", "fovy_deg", "ortho_height"];
const KEY_LIGHT_KEYS: &[&str] = &["index", "position", "ambient", "diffuse", "specular"];
const KEY_MESH_KEYS: &[&str] = &["index", "translate", "rotate_deg", "scale"];

/// `[animation]` and its `[[animation.key]]`s, checked against the still `scene` (with
/// `meshes` meshes): frames in range, indices that exist, one key per value and frame,
/// values of the kind the still has (a light keeps its w, a camera its projection).
fn parse_animation(t: &Table, scene: &Scene, meshes: usize) -> Result<Animation> {
    if t.get("frames").is_none() {
        return Err(t.value_error(
            "frames",
            "missing `frames`, the frame count (frames 1 ..= frames)",
        ));
    }
    let frames = t.u32_in("frames", 1, 1, 1_000_000)?;
    let fps = t.f64_in("fps", 24.0, FPS)?;
    let turntable = t.bool_or("turntable", false)?;
    // Per channel: (frame, value, the key's path for errors).
    type Keys = Vec<(u32, DVec3, String)>;
    let mut tracks: Vec<(Channel, Keys)> = Vec::new();
    let mut add = |channel: Channel, frame: u32, value: DVec3, path: String| match tracks
        .iter_mut()
        .find(|(c, _)| *c == channel)
    {
        Some((_, keys)) => keys.push((frame, value, path)),
        None => tracks.push((channel, vec![(frame, value, path)])),
    };
    for k in t.tables("key", KEY_KEYS)? {
        if k.get("frame").is_none() {
            return Err(k.value_error("frame", "missing `frame`, the key's frame number"));
        }
        let frame = k.u32_in("frame", 1, 1, i64::from(frames))?;
        if let Some(c) = k.table("camera", KEY_CAMERA_KEYS)? {
            for (key, ch) in [
                ("eye", Channel::Eye),
                ("target", Channel::Target),
                ("up", Channel::Up),
            ] {
                if c.get(key).is_some() {
                    add(ch, frame, c.vec3_or(key, DVec3::ZERO)?, c.key(key));
                }
            }
            let perspective = matches!(scene.camera.projection, Projection::Perspective { .. });
            for (key, ch, valid, limit) in [
                ("fovy_deg", Channel::FovyDeg, perspective, FOVY_DEG),
                (
                    "ortho_height",
                    Channel::OrthoHeight,
                    !perspective,
                    ORTHO_HEIGHT,
                ),
            ] {
                if c.get(key).is_none() {
                    continue;
                }
                if !valid {
                    return Err(c.value_error(
                        key,
                        format!("{key} keyed, but the camera's projection is the other kind"),
                    ));
                }
                let v = c.f64_in(key, 1.0, limit)?;
                add(ch, frame, DVec3::splat(v), c.key(key));
            }
        }
        for l in k.tables("light", KEY_LIGHT_KEYS)? {
            let i = required_index(&l, scene.lights.len(), "light")?;
            if l.get("position").is_some() {
                let [x, y, z, w] = l.numbers_or("position", [0.0; 4])?;
                let base_w = match scene.lights[i].position {
                    LightPosition::Point(_) => 1.0,
                    LightPosition::Directional(_) => 0.0,
                };
                if w != base_w {
                    return Err(l.value_error(
                        "position",
                        format!(
                            "w = {w}, but light[{i}] has w = {base_w}; a key keeps the light's kind"
                        ),
                    ));
                }
                add(
                    Channel::LightPosition(i),
                    frame,
                    DVec3::new(x, y, z),
                    l.key("position"),
                );
            }
            for (key, ch) in [
                ("ambient", Channel::LightAmbient(i)),
                ("diffuse", Channel::LightDiffuse(i)),
                ("specular", Channel::LightSpecular(i)),
            ] {
                if l.get(key).is_some() {
                    add(ch, frame, l.vec3_or(key, DVec3::ZERO)?, l.key(key));
                }
            }
        }
        for m in k.tables("mesh", KEY_MESH_KEYS)? {
            let i = required_index(&m, meshes, "mesh")?;
            for (key, ch) in [
                ("translate", Channel::MeshTranslate(i)),
                ("rotate_deg", Channel::MeshRotateDeg(i)),
            ] {
                if m.get(key).is_some() {
                    add(ch, frame, m.vec3_or(key, DVec3::ZERO)?, m.key(key));
                }
            }
            if m.get("scale").is_some() {
                let v = m.scalar_or_vec3("scale", 1.0)?;
                if v.to_array().contains(&0.0) {
                    return Err(m.value_error("scale", "a zero scale factor"));
                }
                add(Channel::MeshScale(i), frame, v, m.key("scale"));
            }
        }
    }
    let mut out = Vec::with_capacity(tracks.len());
    for (channel, mut keys) in tracks {
        keys.sort_by_key(|k| k.0);
        if let Some(w) = keys.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(Error::Invalid(format!(
                "{}: {} and {} both key frame {}; one key per value and frame",
                t.cx.file.display(),
                w[0].2,
                w[1].2,
                w[0].0
            )));
        }
        out.push(Track {
            channel,
            keys: keys.into_iter().map(|(f, v, _)| (f, v)).collect(),
        });
    }
    Ok(Animation {
        frames,
        fps,
        turntable,
        tracks: out,
    })
}

/// A key's `index` into the still's `count` lights or meshes.
fn required_index(t: &Table, count: usize, what: &str) -> Result<usize> {
    if t.get("index").is_none() {
        return Err(t.value_error(
            "index",
            format!("missing `index`, the {what}'s place (from 0)"),
        ));
    }
    if count == 0 {
        return Err(t.value_error("index", format!("the scene has no {what}")));
    }
    Ok(t.u32_in("index", 0, 0, count as i64 - 1)? as usize)
}

const OUTPUT_KEYS: &[&str] = &["width", "height", "background", "encoding", "samples"];
const RENDER_KEYS: &[&str] = &[
    "shading",
    "specular",
    "local_viewer",
    "two_sided",
    "cull",
    "perspective_correct",
    "shadows",
    "clamp",
];
const CAMERA_KEYS: &[&str] = &[
    "eye",
    "target",
    "up",
    "fovy_deg",
    "ortho_height",
    "near",
    "far",
];
const LIGHT_KEYS: &[&str] = &[
    "position",
    "ambient",
    "diffuse",
    "specular",
    "attenuation",
    "spot_direction",
    "spot_exponent",
    "spot_cutoff_deg",
    "area",
];
const MATERIAL_KEYS: &[&str] = &[
    "name",
    "ambient",
    "diffuse",
    "specular",
    "emission",
    "shininess",
    "specular_weight",
];
const SOURCE_KEYS: &[&str] = &["obj", "gltf", "sphere", "plane", "torus", "cube", "teapot"];
const MESH_KEYS: &[&str] = &[
    "obj",
    "gltf",
    "sphere",
    "plane",
    "torus",
    "cube",
    "teapot",
    "material",
    "back_material",
    "normals",
    "translate",
    "rotate_deg",
    "scale",
    "array",
];

fn parse_output(t: &Table) -> Result<Output> {
    let width = t.u32_in("width", 1920, 1, i64::from(super::MAX_SIDE))?;
    let height = t.u32_in("height", 1080, 1, i64::from(super::MAX_SIDE))?;
    let background = t.vec3_or("background", DVec3::ZERO)?;
    let encoding = t.choice(
        "encoding",
        Encoding::Direct,
        &[("direct", Encoding::Direct), ("srgb", Encoding::Srgb)],
    )?;
    let samples = match t.get("samples") {
        None => 1,
        Some(v) => match integer(t.cx, &t.key("samples"), v)? {
            n @ (1 | 4 | 8 | 16) => n as u32,
            n => {
                return Err(t.value_error("samples", validate::samples_message(n)));
            }
        },
    };
    Ok(Output {
        width,
        height,
        background,
        encoding,
        samples,
    })
}

fn parse_render(t: &Table) -> Result<RenderOptions> {
    Ok(RenderOptions {
        shading: t.choice(
            "shading",
            Shading::Gouraud,
            &Shading::ALL.map(|s| (s.name(), s)),
        )?,
        specular: t.choice(
            "specular",
            SpecularModel::Blinn,
            &[
                ("blinn", SpecularModel::Blinn),
                ("phong", SpecularModel::Phong),
            ],
        )?,
        local_viewer: t.bool_or("local_viewer", false)?,
        two_sided: t.bool_or("two_sided", false)?,
        cull: t.choice(
            "cull",
            Cull::Back,
            &[
                ("back", Cull::Back),
                ("front", Cull::Front),
                ("none", Cull::None),
            ],
        )?,
        perspective_correct: t.bool_or("perspective_correct", true)?,
        shadows: t.bool_or("shadows", false)?,
        clamp: t.bool_or("clamp", true)?,
    })
}

fn parse_camera(t: &Table, output: &Output) -> Result<Camera> {
    let eye = t.vec3_or("eye", DVec3::new(0.0, 0.0, 5.0))?;
    let target = t.vec3_or("target", DVec3::ZERO)?;
    let up = t.vec3_or("up", DVec3::Y)?;

    let projection = match (t.key_span("fovy_deg"), t.key_span("ortho_height")) {
        (Some(a), Some(b)) => {
            let (span, key) = if a.start > b.start {
                (a, "fovy_deg")
            } else {
                (b, "ortho_height")
            };
            return Err(t.cx.error(
                &span,
                &t.key(key),
                format!(
                    "{} and {} are both set; a camera is perspective (fovy_deg) or \
                     orthographic (ortho_height), not both",
                    t.key("fovy_deg"),
                    t.key("ortho_height")
                ),
            ));
        }
        (None, Some(_)) => Projection::Orthographic {
            height: t.f64_in("ortho_height", 4.0, ORTHO_HEIGHT)?,
        },
        _ => Projection::Perspective {
            fovy_deg: t.f64_in("fovy_deg", 45.0, FOVY_DEG)?,
        },
    };

    let camera = Camera {
        eye,
        target,
        up,
        projection,
        near: t.f64_or("near", 0.1)?,
        far: t.f64_or("far", 100.0)?,
    };
    // The problem's first key the file sets is to blame (else the first: a default).
    check_camera(&camera, output.width, output.height).map_err(|p| {
        let key = p
            .blame
            .iter()
            .copied()
            .find(|k| t.get(k).is_some())
            .unwrap_or(p.blame[0]);
        t.value_error(key, p.message)
    })?;
    Ok(camera)
}

fn parse_light(t: &Table) -> Result<Light> {
    let [x, y, z, w] = t.numbers_or("position", [0.0, 0.0, 1.0, 0.0])?;
    let xyz = DVec3::new(x, y, z);
    let ambient = t.vec3_or("ambient", DVec3::ZERO)?;
    let diffuse = t.vec3_or("diffuse", DVec3::ONE)?;
    let specular = t.vec3_or("specular", DVec3::ONE)?;

    if w == 0.0 {
        if xyz == DVec3::ZERO {
            return Err(t.value_error("position", validate::DIRECTIONAL_ZERO));
        }
        for key in [
            "attenuation",
            "spot_direction",
            "spot_exponent",
            "spot_cutoff_deg",
            "area",
        ] {
            if let Some(span) = t.key_span(key) {
                return Err(t.cx.error(
                    &span,
                    &t.key(key),
                    format!(
                        "`{key}` is only allowed on a point light (position w = 1); \
                         this light is directional (w = 0)"
                    ),
                ));
            }
        }
        return Ok(Light {
            position: LightPosition::Directional(robust_normalize(xyz)),
            ambient,
            diffuse,
            specular,
            attenuation: DVec3::X,
            spot_direction: DVec3::NEG_Z,
            spot_exponent: 0.0,
            spot_cutoff_deg: 180.0,
            area: None,
        });
    }
    if w != 1.0 {
        let span = t
            .get("position")
            .and_then(|v| v.get_ref().as_array())
            .and_then(|a| a.get(3))
            .map_or_else(|| t.value_span("position"), |v| v.span());
        return Err(t.cx.error(
            &span,
            &t.key("position"),
            format!(
                "w (the 4th number) must be 1 (a point light) or 0 (a directional light), got {}",
                t.cx.snippet(&span)
            ),
        ));
    }

    let attenuation = t.vec3_or("attenuation", DVec3::X)?;
    check_attenuation(attenuation).map_err(|(i, m)| t.element_error("attenuation", i, m))?;
    let dir = t.vec3_or("spot_direction", DVec3::NEG_Z)?;
    if dir == DVec3::ZERO {
        return Err(t.value_error("spot_direction", "spot_direction must be nonzero"));
    }
    let spot_exponent = t.f64_in("spot_exponent", 0.0, SPOT_EXPONENT)?;
    let spot_cutoff_deg = t.f64_in("spot_cutoff_deg", 180.0, SPOT_CUTOFF_DEG)?;
    let area = match t.table("area", &["u", "v", "samples", "jitter"])? {
        None => None,
        Some(a) => {
            let samples = a.u32s_or("samples", [4, 4], 1, u32::MAX)?;
            check_area_samples(samples).map_err(|m| a.value_error("samples", m))?;
            Some(Area {
                u: a.vec3_or("u", DVec3::X)?,
                v: a.vec3_or("v", DVec3::Z)?,
                samples,
                jitter: a.bool_or("jitter", false)?,
            })
        }
    };
    Ok(Light {
        position: LightPosition::Point(xyz),
        ambient,
        diffuse,
        specular,
        attenuation,
        spot_direction: robust_normalize(dir),
        spot_exponent,
        spot_cutoff_deg,
        area,
    })
}

fn parse_material(t: &Table) -> Result<Material> {
    let name = t
        .str_opt("name")?
        .ok_or_else(|| {
            t.cx.error(
                &t.span,
                &t.key("name"),
                "missing required key `name` (a material's unique name)",
            )
        })?
        .to_owned();
    let shininess = t.scalar_or_vec3("shininess", 0.0)?;
    check_shininess(shininess).map_err(|(i, m)| t.element_error("shininess", i, m))?;
    Ok(Material {
        name,
        ambient: t.vec3_or("ambient", DVec3::splat(0.2))?,
        diffuse: t.vec3_or("diffuse", DVec3::splat(0.8))?,
        specular: t.vec3_or("specular", DVec3::ZERO)?,
        emission: t.vec3_or("emission", DVec3::ZERO)?,
        shininess,
        specular_weight: t.choice(
            "specular_weight",
            SpecularWeight::Constant,
            &[
                ("constant", SpecularWeight::Constant),
                ("schlick", SpecularWeight::Schlick),
            ],
        )?,
    })
}

/// A mesh description and the triangles its procedural source makes (0 for OBJ).
fn parse_mesh(
    t: &Table,
    dir: &Path,
    names: &HashMap<String, (u32, String)>,
) -> Result<(MeshDesc, u128)> {
    let mut sources: Vec<(&str, Range<usize>)> = SOURCE_KEYS
        .iter()
        .filter_map(|&k| t.key_span(k).map(|s| (k, s)))
        .collect();
    sources.sort_by_key(|(_, s)| s.start);
    let source_key = match sources.as_slice() {
        [] => {
            return Err(t.cx.error(
                &t.span,
                &t.path,
                format!(
                    "no geometry source; expected exactly one of {}",
                    SOURCE_KEYS.join(", ")
                ),
            ));
        }
        [(k, _)] => *k,
        [(a, _), (b, span), ..] => {
            return Err(t.cx.error(
                span,
                &t.key(b),
                format!(
                    "more than one geometry source (`{a}` and `{b}`); expected exactly one of {}",
                    SOURCE_KEYS.join(", ")
                ),
            ));
        }
    };

    let (source, verts, tris) = parse_source(t, source_key, dir)?;

    let file_materials = t.str_opt("material")?.is_none();
    let material = match t.str_opt("material")? {
        None => 0,
        Some(name) => lookup_material(t, "material", name, names)?,
    };
    let back_material = match t.str_opt("back_material")? {
        None => material,
        Some(name) => lookup_material(t, "back_material", name, names)?,
    };
    let normals = t.choice(
        "normals",
        NormalRule::Auto,
        &[
            ("auto", NormalRule::Auto),
            ("average", NormalRule::Average),
            ("face", NormalRule::Face),
        ],
    )?;
    let translate = t.vec3_or("translate", DVec3::ZERO)?;
    let rotate_deg = t.vec3_or("rotate_deg", DVec3::ZERO)?;
    let scale = t.scalar_or_vec3("scale", 1.0)?;
    if let Some(i) = (0..3).find(|&i| scale[i] == 0.0) {
        return Err(t.element_error(
            "scale",
            i,
            "a zero scale factor collapses the mesh; scale factors must be nonzero",
        ));
    }
    let (array_count, array_spacing) = match t.table("array", &["count", "spacing"])? {
        None => ([1, 1, 1], DVec3::ZERO),
        Some(a) => (
            a.u32s_or("count", [1, 1, 1], 1, u32::MAX)?,
            a.vec3_or("spacing", DVec3::ZERO)?,
        ),
    };

    let copies: u128 = array_count.iter().map(|&c| u128::from(c)).product();
    let cap = u128::from(MAX_MESH_ELEMENTS);
    if copies > cap || verts * copies > cap || tris * copies > cap {
        let key = if copies > 1 { "array" } else { source_key };
        return Err(t.value_error(
            key,
            format!(
                "mesh too large: {copies} copies of {verts} vertices and {tris} triangles; \
                 one [[mesh]] may have at most {MAX_MESH_ELEMENTS} (2^28) vertices, \
                 triangles and copies"
            ),
        ));
    }

    Ok((
        MeshDesc {
            source,
            normals,
            translate,
            rotate_deg,
            scale,
            array_count,
            array_spacing,
            material,
            back_material,
            file_materials,
        },
        tris * copies,
    ))
}

/// A source, its vertices per copy and its triangles per copy (0 and 0 for files).
type SourceCounts = (MeshSource, u128, u128);

/// The `[[mesh]]`'s geometry source under `key` (one of [`SOURCE_KEYS`]).
fn parse_source(t: &Table, key: &str, dir: &Path) -> Result<SourceCounts> {
    match key {
        "obj" => obj_source(t, dir),
        "gltf" => gltf_source(t, dir),
        "sphere" => sphere_source(t),
        "plane" => plane_source(t),
        "torus" => torus_source(t),
        "cube" => cube_source(t),
        _ => teapot_source(t),
    }
}

/// `obj = ...`.
fn obj_source(t: &Table, dir: &Path) -> Result<SourceCounts> {
    let path = t.str_opt("obj")?.unwrap_or_default();
    if path.is_empty() {
        return Err(t.value_error("obj", "expected a non-empty path to an OBJ file"));
    }
    Ok((MeshSource::Obj(dir.join(path)), 0, 0))
}

/// `gltf = ...`.
fn gltf_source(t: &Table, dir: &Path) -> Result<SourceCounts> {
    let path = t.str_opt("gltf")?.unwrap_or_default();
    if path.is_empty() {
        return Err(t.value_error("gltf", "expected a non-empty path to a .gltf or .glb file"));
    }
    Ok((MeshSource::Gltf(dir.join(path)), 0, 0))
}

/// `sphere = ...`.
fn sphere_source(t: &Table) -> Result<SourceCounts> {
    let s = t.table_required("sphere", &["radius", "segments", "rings"])?;
    let radius = s.f64_in("radius", 1.0, RADIUS)?;
    let segments = s.u32_in("segments", 32, 3, i64::from(u32::MAX))?;
    let rings = s.u32_in("rings", 16, 2, i64::from(u32::MAX))?;
    let (sg, rg) = (u128::from(segments), u128::from(rings));
    Ok((
        MeshSource::Sphere {
            radius,
            segments,
            rings,
        },
        (rg + 1) * (sg + 1),
        sg * (2 * rg - 2),
    ))
}

/// `plane = ...`.
fn plane_source(t: &Table) -> Result<SourceCounts> {
    let p = t.table_required("plane", &["size", "subdivisions"])?;
    let size = p.numbers_or("size", [2.0, 2.0])?;
    if let Some(i) = (0..2).find(|&i| size[i] <= 0.0) {
        return Err(p.element_error("size", i, "plane sizes must each be > 0"));
    }
    let subdivisions = p.u32s_or("subdivisions", [1, 1], 1, u32::MAX)?;
    let (nx, nz) = (u128::from(subdivisions[0]), u128::from(subdivisions[1]));
    Ok((
        MeshSource::Plane { size, subdivisions },
        (nx + 1) * (nz + 1),
        2 * nx * nz,
    ))
}

/// `torus = ...`.
fn torus_source(t: &Table) -> Result<SourceCounts> {
    let s = t.table_required("torus", &["major", "minor", "segments", "sides"])?;
    let major = s.f64_in("major", 1.0, RADIUS)?;
    let minor = s.f64_in("minor", 0.25, RADIUS)?;
    let segments = s.u32_in("segments", 48, 3, i64::from(u32::MAX))?;
    let sides = s.u32_in("sides", 24, 3, i64::from(u32::MAX))?;
    let (sg, sd) = (u128::from(segments), u128::from(sides));
    Ok((
        MeshSource::Torus {
            major,
            minor,
            segments,
            sides,
        },
        (sg + 1) * (sd + 1),
        2 * sg * sd,
    ))
}

/// `cube = ...`.
fn cube_source(t: &Table) -> Result<SourceCounts> {
    let c = t.table_required("cube", &["size"])?;
    let size = c.f64_in("size", 1.0, EDGE)?;
    Ok((MeshSource::Cube { size }, 24, 12))
}

/// `teapot = ...`.
fn teapot_source(t: &Table) -> Result<SourceCounts> {
    let p = t.table_required("teapot", &["subdivisions"])?;
    let subdivisions = p.u32_in("subdivisions", 8, 1, i64::from(u32::MAX))?;
    let n = u128::from(subdivisions);
    Ok((
        MeshSource::Teapot { subdivisions },
        32 * (n + 1) * (n + 1),
        64 * n * n,
    ))
}

fn lookup_material(
    t: &Table,
    key: &str,
    name: &str,
    names: &HashMap<String, (u32, String)>,
) -> Result<u32> {
    match names.get(name) {
        Some(&(index, _)) => Ok(index),
        None => {
            let mut known: Vec<&str> = names.keys().map(String::as_str).collect();
            known.sort_unstable();
            let known = if known.is_empty() {
                String::from("the file defines no [[material]]")
            } else {
                format!("known materials: {}", known.join(", "))
            };
            Err(t.value_error(key, format!("no material named {name:?}; {known}")))
        }
    }
}

/// The text, for errors.
struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    /// 1-based line and column (in characters) of a byte offset.
    fn position(&self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &self.text[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let line = before.as_bytes()[..line_start]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        let column = before[line_start..].chars().count() + 1;
        (line, column)
    }

    fn error(&self, span: &Range<usize>, key: &str, message: impl Into<String>) -> Error {
        let (line, column) = self.position(span.start);
        Error::Scene {
            file: self.file.to_path_buf(),
            line,
            column,
            key: key.to_owned(),
            message: message.into(),
        }
    }

    /// The source text of a span, shortened for a message.
    fn snippet(&self, span: &Range<usize>) -> String {
        let s = self.text.get(span.clone()).unwrap_or("").trim();
        let s = s.lines().next().unwrap_or("");
        if s.chars().count() > 40 {
            format!("{}...", s.chars().take(40).collect::<String>())
        } else {
            s.to_owned()
        }
    }

    /// What a value is, for a type error.
    fn describe(&self, v: &Spanned<DeValue>) -> String {
        let kind = match v.get_ref() {
            DeValue::String(_) => "a string",
            DeValue::Integer(_) => "an integer",
            DeValue::Float(_) => "a float",
            DeValue::Boolean(_) => "a boolean",
            DeValue::Datetime(_) => "a date-time",
            DeValue::Array(a) => return format!("an array of {} elements", a.len()),
            DeValue::Table(_) => return String::from("a table"),
        };
        format!("{kind} ({})", self.snippet(&v.span()))
    }
}

/// A finite number; integers are accepted.
fn number(cx: &Ctx, key: &str, v: &Spanned<DeValue>) -> Result<f64> {
    let x = match v.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .map_err(|_| cx.error(&v.span(), key, "integer out of range"))?
            as f64,
        DeValue::Float(f) => f
            .as_str()
            .parse::<f64>()
            .map_err(|_| cx.error(&v.span(), key, "not a valid number"))?,
        _ => {
            return Err(cx.error(
                &v.span(),
                key,
                format!("expected a number, got {}", cx.describe(v)),
            ));
        }
    };
    if !x.is_finite() {
        return Err(cx.error(
            &v.span(),
            key,
            format!(
                "expected a finite number, got {} (NaN and infinity are not allowed)",
                cx.snippet(&v.span())
            ),
        ));
    }
    Ok(x)
}

/// An integer (floats are not accepted).
fn integer(cx: &Ctx, key: &str, v: &Spanned<DeValue>) -> Result<i64> {
    match v.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .map_err(|_| cx.error(&v.span(), key, "integer out of range")),
        DeValue::Float(_) => Err(cx.error(
            &v.span(),
            key,
            format!(
                "expected an integer, got a float ({}); write it without a decimal point",
                cx.snippet(&v.span())
            ),
        )),
        _ => Err(cx.error(
            &v.span(),
            key,
            format!("expected an integer, got {}", cx.describe(v)),
        )),
    }
}

/// An array of exactly `N` elements.
fn array<'a, 'i, const N: usize>(
    cx: &Ctx,
    key: &str,
    v: &'a Spanned<DeValue<'i>>,
    what: &str,
) -> Result<&'a [Spanned<DeValue<'i>>]> {
    match v.get_ref() {
        DeValue::Array(a) if a.len() == N => Ok(a),
        DeValue::Array(a) => Err(cx.error(
            &v.span(),
            key,
            format!("expected an array of {N} {what}, got {} elements", a.len()),
        )),
        _ => Err(cx.error(
            &v.span(),
            key,
            format!("expected an array of {N} {what}, got {}", cx.describe(v)),
        )),
    }
}

fn numbers<const N: usize>(cx: &Ctx, key: &str, v: &Spanned<DeValue>) -> Result<[f64; N]> {
    let a = array::<N>(cx, key, v, "numbers")?;
    let mut out = [0.0; N];
    for (o, e) in out.iter_mut().zip(a) {
        *o = number(cx, key, e)?;
    }
    Ok(out)
}

/// A table being read: its dotted path, where it is, and its entries.
struct Table<'a, 'i> {
    cx: &'a Ctx<'a>,
    /// Dotted key path, e.g. `mesh[0].sphere`; empty for the document.
    path: String,
    span: Range<usize>,
    map: &'a DeTable<'i>,
}

impl<'a, 'i> Table<'a, 'i> {
    fn open(
        cx: &'a Ctx<'a>,
        path: String,
        v: &'a Spanned<DeValue<'i>>,
        allowed: &[&str],
    ) -> Result<Self> {
        let DeValue::Table(map) = v.get_ref() else {
            return Err(cx.error(
                &v.span(),
                &path,
                format!("expected a table, got {}", cx.describe(v)),
            ));
        };
        let t = Table {
            cx,
            path,
            span: v.span(),
            map,
        };
        t.check_keys(allowed)?;
        Ok(t)
    }

    /// An unknown key is an error (the first one in the file is reported).
    fn check_keys(&self, allowed: &[&str]) -> Result<()> {
        let unknown = self
            .map
            .iter()
            .filter(|(k, _)| !allowed.contains(&k.get_ref().as_ref()))
            .min_by_key(|(k, _)| k.span().start);
        match unknown {
            None => Ok(()),
            Some((k, _)) => {
                let where_ = if self.path.is_empty() {
                    String::from("at the top level")
                } else {
                    format!("in {}", self.path)
                };
                Err(self.cx.error(
                    &k.span(),
                    &self.key(k.get_ref()),
                    format!(
                        "unknown key `{}` {where_}; expected one of: {}",
                        k.get_ref(),
                        allowed.join(", ")
                    ),
                ))
            }
        }
    }

    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_owned()
        } else {
            format!("{}.{k}", self.path)
        }
    }

    fn get(&self, k: &str) -> Option<&'a Spanned<DeValue<'i>>> {
        self.map.get(k)
    }

    fn key_span(&self, k: &str) -> Option<Range<usize>> {
        self.map.get_key_value(k).map(|(k, _)| k.span())
    }

    /// Where the value of `k` is, or the table itself where `k` is absent.
    fn value_span(&self, k: &str) -> Range<usize> {
        self.get(k).map_or_else(|| self.span.clone(), |v| v.span())
    }

    fn value_error(&self, k: &str, message: impl Into<String>) -> Error {
        self.cx.error(&self.value_span(k), &self.key(k), message)
    }

    /// An error at element `i` of the array `k` (or at `k` where it is not an array).
    fn element_error(&self, k: &str, i: usize, message: impl Into<String>) -> Error {
        let span = self
            .get(k)
            .and_then(|v| v.get_ref().as_array())
            .and_then(|a| a.get(i))
            .map_or_else(|| self.value_span(k), |e| e.span());
        self.cx.error(&span, &self.key(k), message)
    }

    fn f64_or(&self, k: &str, default: f64) -> Result<f64> {
        match self.get(k) {
            None => Ok(default),
            Some(v) => number(self.cx, &self.key(k), v),
        }
    }

    fn f64_in(&self, k: &str, default: f64, limit: validate::Limit) -> Result<f64> {
        let x = self.f64_or(k, default)?;
        if (limit.ok)(x) {
            Ok(x)
        } else {
            Err(self.value_error(
                k,
                format!(
                    "expected {}, got {}",
                    limit.expected,
                    self.cx.snippet(&self.value_span(k))
                ),
            ))
        }
    }

    fn numbers_or<const N: usize>(&self, k: &str, default: [f64; N]) -> Result<[f64; N]> {
        match self.get(k) {
            None => Ok(default),
            Some(v) => numbers(self.cx, &self.key(k), v),
        }
    }

    fn vec3_or(&self, k: &str, default: DVec3) -> Result<DVec3> {
        self.numbers_or(k, default.to_array()).map(DVec3::from)
    }

    /// A number copied to all three channels, or an array of 3 numbers.
    fn scalar_or_vec3(&self, k: &str, default: f64) -> Result<DVec3> {
        let key = self.key(k);
        match self.get(k) {
            None => Ok(DVec3::splat(default)),
            Some(v) => match v.get_ref() {
                DeValue::Integer(_) | DeValue::Float(_) => {
                    number(self.cx, &key, v).map(DVec3::splat)
                }
                DeValue::Array(_) => numbers::<3>(self.cx, &key, v).map(DVec3::from),
                _ => Err(self.cx.error(
                    &v.span(),
                    &key,
                    format!(
                        "expected a number or an array of 3 numbers, got {}",
                        self.cx.describe(v)
                    ),
                )),
            },
        }
    }

    fn u32_in(&self, k: &str, default: u32, min: i64, max: i64) -> Result<u32> {
        let Some(v) = self.get(k) else {
            return Ok(default);
        };
        let key = self.key(k);
        let n = integer(self.cx, &key, v)?;
        check_int(self.cx, &key, v, n, min, max)
    }

    fn u32s_or<const N: usize>(
        &self,
        k: &str,
        default: [u32; N],
        min: u32,
        max: u32,
    ) -> Result<[u32; N]> {
        let Some(v) = self.get(k) else {
            return Ok(default);
        };
        let key = self.key(k);
        let a = array::<N>(self.cx, &key, v, "integers")?;
        let mut out = [0; N];
        for (o, e) in out.iter_mut().zip(a) {
            let n = integer(self.cx, &key, e)?;
            *o = check_int(self.cx, &key, e, n, i64::from(min), i64::from(max))?;
        }
        Ok(out)
    }

    fn bool_or(&self, k: &str, default: bool) -> Result<bool> {
        match self.get(k) {
            None => Ok(default),
            Some(v) => match v.get_ref() {
                DeValue::Boolean(b) => Ok(*b),
                _ => Err(self.cx.error(
                    &v.span(),
                    &self.key(k),
                    format!("expected true or false, got {}", self.cx.describe(v)),
                )),
            },
        }
    }

    fn str_opt(&self, k: &str) -> Result<Option<&'a str>> {
        match self.get(k) {
            None => Ok(None),
            Some(v) => match v.get_ref() {
                DeValue::String(s) => Ok(Some(s.as_ref())),
                _ => Err(self.cx.error(
                    &v.span(),
                    &self.key(k),
                    format!("expected a string, got {}", self.cx.describe(v)),
                )),
            },
        }
    }

    fn choice<T: Copy>(&self, k: &str, default: T, options: &[(&str, T)]) -> Result<T> {
        let Some(s) = self.str_opt(k).map_err(|_| {
            let v = self.get(k).map(|v| self.cx.describe(v)).unwrap_or_default();
            self.value_error(k, format!("expected one of {}, got {v}", quoted(options)))
        })?
        else {
            return Ok(default);
        };
        options
            .iter()
            .find(|(name, _)| *name == s)
            .map(|&(_, value)| value)
            .ok_or_else(|| {
                self.value_error(k, format!("expected one of {}, got {s:?}", quoted(options)))
            })
    }

    /// The sub-table `k`, if present.
    fn table(&self, k: &str, allowed: &[&str]) -> Result<Option<Table<'a, 'i>>> {
        self.get(k)
            .map(|v| Table::open(self.cx, self.key(k), v, allowed))
            .transpose()
    }

    /// The sub-table `k`, which the caller knows is present.
    fn table_required(&self, k: &str, allowed: &[&str]) -> Result<Table<'a, 'i>> {
        self.table(k, allowed)?
            .ok_or_else(|| self.value_error(k, format!("missing table `{k}`")))
    }

    /// The sub-table `k`, or `empty` (all defaults) where absent.
    fn table_or(&self, k: &str, empty: &'a DeTable<'i>, allowed: &[&str]) -> Result<Table<'a, 'i>> {
        Ok(self.table(k, allowed)?.unwrap_or_else(|| Table {
            cx: self.cx,
            path: self.key(k),
            span: 0..0,
            map: empty,
        }))
    }

    /// The array of tables `k` (`[[k]]`), empty where absent.
    fn tables(&self, k: &str, allowed: &[&str]) -> Result<Vec<Table<'a, 'i>>> {
        let Some(v) = self.get(k) else {
            return Ok(Vec::new());
        };
        let key = self.key(k);
        let DeValue::Array(items) = v.get_ref() else {
            return Err(self.cx.error(
                &v.span(),
                &key,
                format!(
                    "expected an array of tables (`[[{k}]]`), got {}",
                    self.cx.describe(v)
                ),
            ));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, item)| Table::open(self.cx, format!("{key}[{i}]"), item, allowed))
            .collect()
    }
}

fn check_int(cx: &Ctx, key: &str, v: &Spanned<DeValue>, n: i64, min: i64, max: i64) -> Result<u32> {
    if n < min || n > max {
        let expected = if max >= i64::from(u32::MAX) {
            format!("an integer >= {min}")
        } else {
            format!("an integer in {min} ..= {max}")
        };
        return Err(cx.error(&v.span(), key, format!("expected {expected}, got {n}")));
    }
    u32::try_from(n).map_err(|_| cx.error(&v.span(), key, "integer out of range"))
}

fn quoted<T>(options: &[(&str, T)]) -> String {
    options
        .iter()
        .map(|(name, _)| format!("{name:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}
