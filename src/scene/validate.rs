//! The checks a scene passes before either renderer draws it: ranges, finiteness, counts
//! and indices. Shared by the scene file parser ([`super::parse`], which adds the file,
//! line and column) and [`Scene::validate`] (a scene built or changed in code; every
//! renderer's entry point calls it), so both paths say the same thing about the same value.
//!
//! Takes a [`Scene`] (or one of its parts); gives `Ok` or the first problem, named by its
//! key path in the scene format (`camera.near`, `light[1].attenuation[2]`,
//! `mesh[0].triangles[7]`) with what to change.

use std::fmt::Display;

use glam::DVec3;

use super::{Camera, Light, LightPosition, Material, Mesh, Projection, Scene};
use crate::{Error, Result};

/// A range a number of the format must lie in, and how an error states it.
pub(crate) struct Limit {
    /// Whether a value is in range.
    pub ok: fn(f64) -> bool,
    /// The range in words, after "expected".
    pub expected: &'static str,
}

/// `camera.fovy_deg`.
pub(crate) const FOVY_DEG: Limit = Limit {
    ok: |f| f > 0.0 && f < 180.0,
    expected: "an angle in degrees with 0 < fovy_deg < 180",
};
/// `camera.ortho_height`.
pub(crate) const ORTHO_HEIGHT: Limit = Limit {
    ok: |h| h > 0.0,
    expected: "a height > 0",
};
/// `light.spot_exponent`.
pub(crate) const SPOT_EXPONENT: Limit = Limit {
    ok: |e| (0.0..=10000.0).contains(&e),
    expected: "a number in 0 ..= 10000",
};
/// `light.spot_cutoff_deg`.
pub(crate) const SPOT_CUTOFF_DEG: Limit = Limit {
    ok: |c| c == 180.0 || (0.0..=90.0).contains(&c),
    expected: "180 (not a spot light) or an angle in 0 ..= 90 degrees",
};

/// The most point sources (nu * nv) one distributed light may have.
pub const MAX_AREA_SAMPLES: u64 = 1 << 16;

impl Limit {
    /// `Ok`, or the message for `x` out of range.
    fn check(&self, x: f64) -> std::result::Result<(), String> {
        if (self.ok)(x) {
            Ok(())
        } else {
            Err(format!("expected {}, got {x:?}", self.expected))
        }
    }
}

/// A problem with a camera: the keys that may be to blame (the parser blames the first
/// one the file sets; a scene in code the first), and the message.
pub(crate) struct CameraProblem {
    pub blame: &'static [&'static str],
    pub message: String,
}

/// Checks a camera for a `width` x `height` window: near and far, a view direction, an up
/// not along it, finite matrices (the projection's own range is checked first).
pub(crate) fn check_camera(
    c: &Camera,
    width: u32,
    height: u32,
) -> std::result::Result<(), CameraProblem> {
    let problem = |blame, message: String| Err(CameraProblem { blame, message });
    let (eye, target, up, near, far) = (c.eye, c.target, c.up, c.near, c.far);
    let perspective = matches!(c.projection, Projection::Perspective { .. });
    if perspective && near <= 0.0 {
        return problem(
            &["near"],
            format!("a perspective camera needs near > 0, got {near}"),
        );
    }
    if far <= near || far.is_nan() || near.is_nan() {
        return problem(
            &["far", "near"],
            format!("expected near < far, got near = {near}, far = {far}"),
        );
    }
    let view_dir = target - eye;
    if view_dir == DVec3::ZERO || !view_dir.is_finite() {
        return problem(
            &["target", "eye"],
            format!(
                "target - eye must be a nonzero finite vector (eye = {eye}, target = {target})"
            ),
        );
    }
    if up == DVec3::ZERO || !up.is_finite() {
        return problem(&["up"], String::from("up must be a nonzero vector"));
    }
    let sin = robust_normalize(view_dir)
        .cross(robust_normalize(up))
        .length();
    if sin.is_nan() || sin <= 1e-12 {
        return problem(
            &["up", "target", "eye"],
            format!(
                "up {up} is parallel to the view direction target - eye = {view_dir}; \
                 choose an up that is not along the view direction"
            ),
        );
    }
    if !c.view().is_finite() {
        return problem(
            &["up", "target", "eye"],
            String::from(
                "eye, target and up give a non-finite view matrix (values too large or too small)",
            ),
        );
    }
    if !c.view_projection(width, height).is_finite() {
        return problem(
            &["far", "near"],
            format!(
                "near = {near} and far = {far} give a non-finite projection matrix \
                 (values too large or too close)"
            ),
        );
    }
    Ok(())
}

/// The index of the first negative attenuation factor, with the message.
pub(crate) fn check_attenuation(a: DVec3) -> std::result::Result<(), (usize, &'static str)> {
    match (0..3).find(|&i| a[i].is_nan() || a[i] < 0.0) {
        Some(i) => Err((
            i,
            "attenuation factors (constant, linear, quadratic) must each be >= 0",
        )),
        None => Ok(()),
    }
}

/// A distributed light's sample counts: each at least 1, at most [`MAX_AREA_SAMPLES`] in all.
pub(crate) fn check_area_samples(samples: [u32; 2]) -> std::result::Result<(), String> {
    if samples.contains(&0) {
        return Err(format!(
            "expected at least 1 sample along each side, got {samples:?}"
        ));
    }
    let n = u64::from(samples[0]) * u64::from(samples[1]);
    if n > MAX_AREA_SAMPLES {
        return Err(format!(
            "{} x {} = {n} point sources; at most {MAX_AREA_SAMPLES} are allowed",
            samples[0], samples[1]
        ));
    }
    Ok(())
}

/// The index of the first shininess out of 0 ..= 10000, with the message.
pub(crate) fn check_shininess(s: DVec3) -> std::result::Result<(), (usize, String)> {
    match (0..3).find(|&i| !(0.0..=10000.0).contains(&s[i])) {
        Some(i) => Err((
            i,
            format!("shininess must be in 0 ..= 10000, got {:?}", s[i]),
        )),
        None => Ok(()),
    }
}

/// The message for a directional light of direction zero.
pub(crate) const DIRECTIONAL_ZERO: &str =
    "a directional light (w = 0) needs a nonzero direction xyz";

/// The message for a sample count other than 1, 4, 8 or 16.
pub(crate) fn samples_message(n: impl std::fmt::Display) -> String {
    format!("expected 1, 4, 8 or 16 samples per pixel, got {n}")
}

/// `v` scaled to unit length without overflow or underflow on the way (`v` nonzero, finite).
pub(crate) fn robust_normalize(v: DVec3) -> DVec3 {
    let len = v.length();
    if (1e-150..=1e150).contains(&len) {
        v / len
    } else {
        let m = v.abs().max_element();
        (v / m).normalize()
    }
}

/// The largest magnitude of a coordinate (mesh positions, camera eye and target, point
/// light positions, area light sides) and of a colour (every colour of the format) the
/// renderers take. The fast renderer computes in f32 (largest 3.4e38): beyond this,
/// positions, their differences and colour products overflow to infinity and inf - inf
/// or inf * 0 gives NaN; up to it, the stability suite's far vertices and lights (1e30)
/// and the fuzz targets find none.
pub const MAX_MAGNITUDE: f64 = 1e30;

/// How far from 1 the length of a vector the renderers take as unit may be.
const UNIT_TOLERANCE: f64 = 1e-6;

/// A key path, written out only when a check fails (`light[2]` then `.ambient`), so that
/// checking a valid value allocates nothing (a prepared scene's per-frame changes).
#[derive(Clone, Copy)]
struct Key<'a>(&'a dyn Display, &'a str);

impl Display for Key<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.0, self.1)
    }
}

/// The key of entry `.1` of the list `.0`: `light[2]`.
pub(crate) struct Indexed(pub &'static str, pub usize);

impl Display for Indexed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}[{}]", self.0, self.1)
    }
}

fn bad(key: impl Display, message: impl Into<String>) -> Error {
    Error::InvalidScene {
        key: key.to_string(),
        message: message.into(),
    }
}

fn finite(key: impl Display, v: DVec3) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(
            key,
            format!("expected finite numbers, got {v} (NaN and infinity are not allowed)"),
        ))
    }
}

/// Whether `v` is finite with no component beyond [`MAX_MAGNITUDE`].
pub(crate) fn within_magnitude(v: DVec3) -> bool {
    v.is_finite() && v.abs().max_element() <= MAX_MAGNITUDE
}

/// Finite, and no component beyond [`MAX_MAGNITUDE`].
fn bounded(key: impl Display + Copy, v: DVec3) -> Result<()> {
    finite(key, v)?;
    if !within_magnitude(v) {
        return Err(bad(
            key,
            format!(
                "got {v}: a magnitude beyond {MAX_MAGNITUDE:e}, the largest the format takes \
                 (the fast renderer computes in f32); scale the scene down"
            ),
        ));
    }
    Ok(())
}

fn unit(key: impl Display + Copy, v: DVec3) -> Result<()> {
    finite(key, v)?;
    if (v.length() - 1.0).abs() > UNIT_TOLERANCE {
        return Err(bad(
            key,
            format!(
                "expected a unit vector, got {v} (length {}); normalize it",
                v.length()
            ),
        ));
    }
    Ok(())
}

impl Scene {
    /// Checks everything the renderers rely on, as the scene file parser does for a file:
    /// sizes, ranges, finite numbers, unit vectors where the format normalises, and every
    /// index (materials, triangles) within its list, normals one per position. The first
    /// problem is an [`Error::Size`] or [`Error::InvalidScene`] naming its key or index.
    /// Every renderer's entry point calls this; a scene from [`Scene::load`] passes.
    pub fn validate(&self) -> Result<()> {
        self.validate_output()?;
        let (w, h) = (self.output.width, self.output.height);
        validate_camera(&self.camera, w, h)?;
        bounded("ambient.color", self.ambient)?;
        for (i, l) in self.lights.iter().enumerate() {
            validate_light(&Indexed("light", i), l)?;
        }
        for (i, m) in self.materials.iter().enumerate() {
            validate_material(&Indexed("material", i), m)?;
        }
        for (i, m) in self.meshes.iter().enumerate() {
            validate_mesh(&Indexed("mesh", i), m, self.materials.len())?;
        }
        Ok(())
    }

    fn validate_output(&self) -> Result<()> {
        let o = &self.output;
        for (key, v) in [("output.width", o.width), ("output.height", o.height)] {
            if !(1..=super::MAX_SIDE).contains(&v) {
                return Err(Error::Size {
                    key: key.to_owned(),
                    message: format!(
                        "{v} pixels is out of range; choose 1 ..= {}",
                        super::MAX_SIDE
                    ),
                });
            }
        }
        if super::sample_offsets(o.samples).is_none() {
            return Err(Error::Size {
                key: String::from("output.samples"),
                message: samples_message(o.samples),
            });
        }
        bounded("output.background", o.background)
    }
}

pub(crate) fn validate_camera(c: &Camera, width: u32, height: u32) -> Result<()> {
    bounded("camera.eye", c.eye)?;
    bounded("camera.target", c.target)?;
    finite("camera.up", c.up)?;
    let (key, x, limit) = match c.projection {
        Projection::Perspective { fovy_deg } => ("camera.fovy_deg", fovy_deg, &FOVY_DEG),
        Projection::Orthographic { height } => ("camera.ortho_height", height, &ORTHO_HEIGHT),
    };
    limit.check(x).map_err(|m| bad(key, m))?;
    check_camera(c, width, height).map_err(|p| bad(format!("camera.{}", p.blame[0]), p.message))
}

pub(crate) fn validate_light(key: &dyn Display, l: &Light) -> Result<()> {
    let k = |name| Key(key, name);
    match l.position {
        LightPosition::Point(p) => bounded(k("position"), p)?,
        LightPosition::Directional(d) if d == DVec3::ZERO => {
            return Err(bad(k("position"), DIRECTIONAL_ZERO));
        }
        LightPosition::Directional(d) => unit(k("position"), d)?,
    }
    bounded(k("ambient"), l.ambient)?;
    bounded(k("diffuse"), l.diffuse)?;
    bounded(k("specular"), l.specular)?;
    check_attenuation(l.attenuation)
        .map_err(|(i, m)| bad(format!("{}[{i}]", k("attenuation")), m))?;
    finite(k("attenuation"), l.attenuation)?;
    unit(k("spot_direction"), l.spot_direction)?;
    SPOT_EXPONENT
        .check(l.spot_exponent)
        .map_err(|m| bad(k("spot_exponent"), m))?;
    SPOT_CUTOFF_DEG
        .check(l.spot_cutoff_deg)
        .map_err(|m| bad(k("spot_cutoff_deg"), m))?;
    if let Some(a) = &l.area {
        bounded(k("area.u"), a.u)?;
        bounded(k("area.v"), a.v)?;
        check_area_samples(a.samples).map_err(|m| bad(k("area.samples"), m))?;
    }
    Ok(())
}

pub(crate) fn validate_material(key: &dyn Display, m: &Material) -> Result<()> {
    let k = |name| Key(key, name);
    bounded(k("ambient"), m.ambient)?;
    bounded(k("diffuse"), m.diffuse)?;
    bounded(k("specular"), m.specular)?;
    bounded(k("emission"), m.emission)?;
    check_shininess(m.shininess).map_err(|(i, msg)| bad(format!("{}[{i}]", k("shininess")), msg))
}

pub(crate) fn validate_mesh(key: &dyn Display, m: &Mesh, materials: usize) -> Result<()> {
    let k = |name| Key(key, name);
    for (name, mat) in [("material", m.material), ("back_material", m.back_material)] {
        if mat as usize >= materials {
            return Err(bad(
                k(name),
                format!(
                    "material index {mat}, but the scene has {materials} materials; use an \
                     index below {materials}"
                ),
            ));
        }
    }
    let n = m.positions.len();
    if n >= u32::MAX as usize {
        return Err(Error::Size {
            key: k("positions").to_string(),
            message: format!("{n} positions; u32 indices allow at most {}", u32::MAX - 1),
        });
    }
    if m.normals.len() != n {
        return Err(bad(
            k("normals"),
            format!(
                "{} normals for {n} positions; give one unit normal per position",
                m.normals.len()
            ),
        ));
    }
    if let Some(i) = m.positions.iter().position(|p| !within_magnitude(*p)) {
        bounded(&format!("{key}.positions[{i}]"), m.positions[i])?;
    }
    if let Some(i) = m
        .normals
        .iter()
        .position(|v| !v.is_finite() || (v.length() - 1.0).abs() > UNIT_TOLERANCE)
    {
        unit(&format!("{key}.normals[{i}]"), m.normals[i])?;
    }
    if let Some((t, tri)) = m
        .triangles
        .iter()
        .enumerate()
        .find(|(_, tri)| tri.iter().any(|&v| v as usize >= n))
    {
        return Err(bad(
            format!("{key}.triangles[{t}]"),
            format!("indices {tri:?}, but the mesh has {n} positions; use indices below {n}"),
        ));
    }
    Ok(())
}
