//! Python dicts of the scene format's keys to the library's types, and back.
//!
//! Takes dicts with the keys of `[camera]`, `[ambient]`, `[[light]]` and `[[material]]`
//! (docs/scene-format.md: the same names, types, defaults and ranges); gives the
//! `Camera`, lights, materials or ambient colour that a scene file with those tables
//! gives. There is one copy of each rule: the dicts become the TOML tables of a scene
//! document (`format = 1` and the tables asked for) that the library's own parser reads
//! (`Scene::from_str`), so a wrong value is the parser's `SceneError`, naming the same key
//! (`light[1].attenuation`) as in a file, without the document's line and column. The
//! way back (`camera_dict`, `light_dict`, `material_dict`) writes the same keys, so a dict
//! read from a scene sets it to the same values.

use std::path::Path;

use glam::DVec3;
use machband::scene::{
    Area, Camera, Light, LightPosition, Material, Output, Projection, SpecularWeight,
};
use machband::{Error, Scene};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use toml::{Table, Value};

use crate::to_py;

/// The name the generated document has in the parser's messages (never shown: errors
/// are rewritten without it).
const DOCUMENT: &str = "<python dict>";

/// The tables of one generated scene document: each one given replaces the format's
/// default in the parsed scene.
#[derive(Default)]
pub(crate) struct Tables {
    pub camera: Option<Table>,
    pub ambient: Option<Value>,
    pub lights: Option<Vec<Table>>,
    pub materials: Option<Vec<Table>>,
    /// (what the parser names, what the caller named): a key written under another
    /// name, such as `camera.fovy_deg` given as `fov`, or `material[0]` for the index
    /// a single material is set at.
    pub renames: Vec<(String, String)>,
}

impl Tables {
    /// The scene the library's parser makes of these tables, in a document whose
    /// `[output]` has `output`'s width and height (the camera's checks need its aspect);
    /// its materials are the default one (index 0) and then `materials`. A value the
    /// parser refuses is a SceneError naming the key.
    pub(crate) fn parse(self, py: Python<'_>, output: &Output) -> PyResult<Scene> {
        let mut doc = Table::new();
        doc.insert("format".into(), Value::Integer(1));
        let mut out = Table::new();
        // Out-of-range sizes are the render's error, not the camera's.
        let side = |n: u32| Value::Integer(i64::from(n.clamp(1, machband::scene::MAX_SIDE)));
        out.insert("width".into(), side(output.width));
        out.insert("height".into(), side(output.height));
        doc.insert("output".into(), Value::Table(out));
        if let Some(camera) = self.camera {
            doc.insert("camera".into(), Value::Table(camera));
        }
        if let Some(color) = self.ambient {
            let mut ambient = Table::new();
            ambient.insert("color".into(), color);
            doc.insert("ambient".into(), Value::Table(ambient));
        }
        let array =
            |tables: Vec<Table>| Value::Array(tables.into_iter().map(Value::Table).collect());
        if let Some(lights) = self.lights {
            doc.insert("light".into(), array(lights));
        }
        if let Some(materials) = self.materials {
            doc.insert("material".into(), array(materials));
        }
        let text = toml::to_string(&doc).map_err(|e| {
            PyTypeError::new_err(format!("the values cannot be written as a scene: {e}"))
        })?;
        Scene::from_str(&text, Path::new(DOCUMENT), Path::new(".")).map_err(|e| {
            let e = match e {
                Error::Scene { key, message, .. } => {
                    let rename = |s: &str| {
                        self.renames
                            .iter()
                            .fold(s.to_owned(), |s, (from, to)| s.replace(from, to))
                    };
                    Error::InvalidScene {
                        key: rename(&key),
                        message: rename(&message),
                    }
                }
                other => other,
            };
            to_py(py, e)
        })
    }
}

/// `value` (`key` in messages) as a TOML value: a bool, an integer, a float, a string, a
/// dict (a table) or a sequence (list, tuple, numpy array: an array); numpy scalars as
/// their numbers. None where it is None (a key left out).
pub(crate) fn value(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<Option<Value>> {
    if obj.is_none() {
        return Ok(None);
    }
    let v = if obj.is_instance_of::<PyBool>() {
        Value::Boolean(obj.extract()?)
    } else if obj.is_instance_of::<PyInt>() {
        match obj.extract::<i64>() {
            Ok(i) => Value::Integer(i),
            Err(_) => Value::Float(obj.extract()?),
        }
    } else if obj.is_instance_of::<PyFloat>() {
        Value::Float(obj.extract()?)
    } else if obj.is_instance_of::<PyString>() {
        Value::String(obj.extract()?)
    } else if let Ok(dict) = obj.cast::<PyDict>() {
        Value::Table(table(dict, key)?)
    } else if obj.hasattr("ndim")? && obj.getattr("ndim")?.extract::<usize>().ok() == Some(0) {
        // A numpy scalar or 0-d array: its Python number.
        return value(&obj.call_method0("item")?, key);
    } else if obj.hasattr("__len__")? && obj.hasattr("__iter__")? {
        let mut items = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            let item = item?;
            let key = format!("{key}[{i}]");
            let v = value(&item, &key)?.ok_or_else(|| {
                PyTypeError::new_err(format!("{key}: None is not a value in a list"))
            })?;
            items.push(v);
        }
        Value::Array(items)
    } else if obj.hasattr("__index__")? {
        Value::Integer(obj.extract()?)
    } else if let Ok(x) = obj.extract::<f64>() {
        Value::Float(x)
    } else {
        return Err(PyTypeError::new_err(format!(
            "{key}: a {} is not a scene value (a number, bool, string, list or dict)",
            type_name(obj)
        )));
    };
    Ok(Some(v))
}

/// A dict's entries as a TOML table (`path` its key in messages), those whose value is
/// None left out; every key a string.
pub(crate) fn table(dict: &Bound<'_, PyDict>, path: &str) -> PyResult<Table> {
    let mut t = Table::new();
    for (k, v) in dict.iter() {
        let name: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{path}: keys are strings (the scene format's names), got {}",
                type_name(&k)
            ))
        })?;
        let key = if path.is_empty() {
            name.clone()
        } else {
            format!("{path}.{name}")
        };
        if let Some(v) = value(&v, &key)? {
            t.insert(name, v);
        }
    }
    Ok(t)
}

/// `obj` as a dict (`what` in messages), or a TypeError.
fn dict<'a, 'py>(obj: &'a Bound<'py, PyAny>, what: &str) -> PyResult<&'a Bound<'py, PyDict>> {
    obj.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected a dict of the scene format's keys, got {}",
            type_name(obj)
        ))
    })
}

/// The items of a list (any sequence but a dict or a string; `name` in messages).
fn items<'py>(list: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if list.is_instance_of::<PyDict>() || list.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a list of dicts, got a {}",
            type_name(list)
        )));
    }
    list.try_iter()?.collect()
}

/// The lights of a list of `[[light]]` dicts, checked by the parser.
pub(crate) fn lights(
    py: Python<'_>,
    list: &Bound<'_, PyAny>,
    output: &Output,
) -> PyResult<Vec<Light>> {
    let mut lights = Vec::new();
    for (i, item) in items(list, "lights")?.iter().enumerate() {
        let key = format!("light[{i}]");
        lights.push(table(dict(item, &key)?, &key)?);
    }
    let tables = Tables {
        lights: Some(lights),
        ..Tables::default()
    };
    Ok(tables.parse(py, output)?.lights)
}

/// A `[[material]]` dict as a table; a dict without `name` gets `name` (the parser
/// requires one, a Python caller need not give it).
fn material_table(d: &Bound<'_, PyAny>, key: &str, name: &str) -> PyResult<Table> {
    let mut t = table(dict(d, key)?, key)?;
    t.entry("name")
        .or_insert_with(|| Value::String(name.to_owned()));
    Ok(t)
}

/// The materials of a list of `[[material]]` dicts, for a scene whose materials are
/// `current` now: each checked by the parser; one without a name keeps the name of the
/// material at its index (`material{i}` past them).
pub(crate) fn materials(
    py: Python<'_>,
    list: &Bound<'_, PyAny>,
    current: &[Material],
    output: &Output,
) -> PyResult<Vec<Material>> {
    let mut out = Vec::new();
    for (i, item) in items(list, "materials")?.iter().enumerate() {
        let name = current
            .get(i)
            .map_or_else(|| format!("material{i}"), |m| m.name.clone());
        out.push(material_table(item, &format!("material[{i}]"), &name)?);
    }
    let tables = Tables {
        materials: Some(out),
        ..Tables::default()
    };
    let mut parsed = tables.parse(py, output)?.materials;
    parsed.remove(0); // the parser's default material
    Ok(parsed)
}

/// The material of one `[[material]]` dict for index `index` (errors name
/// `material[index]`); without a name it keeps `name`.
pub(crate) fn material(
    py: Python<'_>,
    d: &Bound<'_, PyAny>,
    index: usize,
    name: &str,
    output: &Output,
) -> PyResult<Material> {
    let key = format!("material[{index}]");
    let tables = Tables {
        materials: Some(vec![material_table(d, &key, name)?]),
        renames: vec![("material[0]".into(), key)],
        ..Tables::default()
    };
    let mut parsed = tables.parse(py, output)?.materials;
    Ok(parsed.swap_remove(1))
}

/// The camera of `current` with a `[camera]` dict's keys put over it (each key left out
/// or None keeps its value; `fov` is `fovy_deg`, the vertical field of view in degrees;
/// giving `fov` or `ortho_height` picks the projection), checked by the parser.
pub(crate) fn camera(
    py: Python<'_>,
    d: &Bound<'_, PyAny>,
    current: &Camera,
    output: &Output,
) -> PyResult<Camera> {
    let mut given = table(dict(d, "camera")?, "camera")?;
    let mut renames = Vec::new();
    if let Some(fov) = given.remove("fov") {
        if given.contains_key("fovy_deg") {
            return Err(PyTypeError::new_err(
                "camera: fov and fovy_deg are the same key; give one",
            ));
        }
        given.insert("fovy_deg".into(), fov);
        renames.push(("camera.fovy_deg".into(), "camera.fov".into()));
    }
    let mut t = camera_table(current);
    if given.contains_key("fovy_deg") || given.contains_key("ortho_height") {
        t.remove("fovy_deg");
        t.remove("ortho_height");
    }
    t.extend(given);
    let tables = Tables {
        camera: Some(t),
        renames,
        ..Tables::default()
    };
    Ok(tables.parse(py, output)?.camera)
}

/// The global ambient colour of an `[ambient] color` value (3 numbers).
pub(crate) fn ambient(
    py: Python<'_>,
    color: &Bound<'_, PyAny>,
    output: &Output,
) -> PyResult<DVec3> {
    let tables = Tables {
        ambient: Some(
            value(color, "ambient.color")?
                .ok_or_else(|| PyTypeError::new_err("ambient: expected 3 numbers, got None"))?,
        ),
        ..Tables::default()
    };
    Ok(tables.parse(py, output)?.ambient)
}

fn vec3(v: DVec3) -> Value {
    Value::Array(v.to_array().map(Value::Float).into())
}

/// `camera` as its `[camera]` table.
fn camera_table(camera: &Camera) -> Table {
    let mut t = Table::new();
    t.insert("eye".into(), vec3(camera.eye));
    t.insert("target".into(), vec3(camera.target));
    t.insert("up".into(), vec3(camera.up));
    match camera.projection {
        Projection::Perspective { fovy_deg } => t.insert("fovy_deg".into(), Value::Float(fovy_deg)),
        Projection::Orthographic { height } => {
            t.insert("ortho_height".into(), Value::Float(height))
        }
    };
    t.insert("near".into(), Value::Float(camera.near));
    t.insert("far".into(), Value::Float(camera.far));
    t
}

/// `camera` as a dict: eye, target, up (3-tuples), fov (the vertical field of view in
/// degrees; None for an orthographic camera), ortho_height (None for a perspective one),
/// near and far.
pub(crate) fn camera_dict<'py>(py: Python<'py>, camera: &Camera) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("eye", camera.eye.to_array())?;
    d.set_item("target", camera.target.to_array())?;
    d.set_item("up", camera.up.to_array())?;
    let (fov, ortho_height) = match camera.projection {
        Projection::Perspective { fovy_deg } => (Some(fovy_deg), None),
        Projection::Orthographic { height } => (None, Some(height)),
    };
    d.set_item("fov", fov)?;
    d.set_item("ortho_height", ortho_height)?;
    d.set_item("near", camera.near)?;
    d.set_item("far", camera.far)?;
    Ok(d)
}

/// `light` as its `[[light]]` dict: position (x, y, z, w: 1 a point, 0 a direction),
/// ambient, diffuse, specular, and for a point light attenuation, spot_direction,
/// spot_exponent, spot_cutoff_deg and area (a dict, where it has one).
pub(crate) fn light_dict<'py>(py: Python<'py>, light: &Light) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (xyz, w) = match light.position {
        LightPosition::Point(p) => (p, 1.0),
        LightPosition::Directional(v) => (v, 0.0),
    };
    d.set_item("position", [xyz.x, xyz.y, xyz.z, w])?;
    d.set_item("ambient", light.ambient.to_array())?;
    d.set_item("diffuse", light.diffuse.to_array())?;
    d.set_item("specular", light.specular.to_array())?;
    if matches!(light.position, LightPosition::Point(_)) {
        d.set_item("attenuation", light.attenuation.to_array())?;
        d.set_item("spot_direction", light.spot_direction.to_array())?;
        d.set_item("spot_exponent", light.spot_exponent)?;
        d.set_item("spot_cutoff_deg", light.spot_cutoff_deg)?;
        if let Some(Area {
            u,
            v,
            samples,
            jitter,
        }) = light.area
        {
            let a = PyDict::new(py);
            a.set_item("u", u.to_array())?;
            a.set_item("v", v.to_array())?;
            a.set_item("samples", samples)?;
            a.set_item("jitter", jitter)?;
            d.set_item("area", a)?;
        }
    }
    Ok(d)
}

/// `material` as its `[[material]]` dict: name, ambient, diffuse, specular, emission
/// (3-tuples), shininess (a number, or 3 where the channels differ), specular_weight.
pub(crate) fn material_dict<'py>(py: Python<'py>, m: &Material) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &m.name)?;
    d.set_item("ambient", m.ambient.to_array())?;
    d.set_item("diffuse", m.diffuse.to_array())?;
    d.set_item("specular", m.specular.to_array())?;
    d.set_item("emission", m.emission.to_array())?;
    let s = m.shininess;
    if s.x == s.y && s.y == s.z {
        d.set_item("shininess", s.x)?;
    } else {
        d.set_item("shininess", s.to_array())?;
    }
    let weight = match m.specular_weight {
        SpecularWeight::Constant => "constant",
        SpecularWeight::Schlick => "schlick",
    };
    d.set_item("specular_weight", weight)?;
    Ok(d)
}

/// A list of dicts, one per item.
pub(crate) fn dict_list<'py, T>(
    py: Python<'py>,
    items: &[T],
    f: impl Fn(Python<'py>, &T) -> PyResult<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for item in items {
        list.append(f(py, item)?)?;
    }
    Ok(list)
}

/// A Python object's type name, for messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".into(), |n| n.to_string())
}
