//! The Wavefront MTL reader: takes a material library's path, gives its materials in file
//! order, mapped onto the scene's lighting model (`docs/scene-format.md`, OBJ materials).
//!
//! Read: `newmtl name`, and in a material `Ka`, `Kd`, `Ks`, `Ke` (three finite numbers,
//! or one copied to all three channels) and `Ns` (one number in 0 ..= 10000). Every other
//! statement (`illum`, `d`, `Ni`, `Tr`, `map_*`, ...) and anything after `#` is ignored.
//! Keys a material does not give keep the format's defaults (OpenGL's material). Errors
//! name the file and line: a colour before any `newmtl`, a bad or non-finite number, a
//! wrong count of values, `Ns` out of range, a material defined twice, `newmtl` without
//! a name; an unreadable file is [`Error::Io`].

use std::path::Path;

use glam::DVec3;

use super::Material;
use crate::{Error, Result};

/// Reads the materials of the MTL file at `path`.
pub(crate) fn load_mtl(path: &Path) -> Result<Vec<Material>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        file: path.to_path_buf(),
        source,
    })?;
    parse_mtl(&bytes).map_err(|(line, message)| Error::Mesh {
        file: path.to_path_buf(),
        line,
        message,
    })
}

/// The materials of MTL text; an error is (line, message).
pub(crate) fn parse_mtl(bytes: &[u8]) -> std::result::Result<Vec<Material>, (usize, String)> {
    let mut out: Vec<Material> = Vec::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        let raw = match raw.iter().position(|&b| b == b'#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        let text = std::str::from_utf8(raw).map_err(|_| (line, "not UTF-8 text".to_string()))?;
        let mut words = text.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let args: Vec<&str> = words.collect();
        statement(&mut out, keyword, &args).map_err(|m| (line, m))?;
    }
    Ok(out)
}

/// Applies one statement to the materials read so far.
fn statement(
    out: &mut Vec<Material>,
    keyword: &str,
    args: &[&str],
) -> std::result::Result<(), String> {
    if keyword == "newmtl" {
        let name = args.join(" ");
        if name.is_empty() {
            return Err("newmtl: expected a material name".to_string());
        }
        if out.iter().any(|m| m.name == name) {
            return Err(format!("newmtl: material {name:?} is defined twice"));
        }
        out.push(Material {
            name,
            ..Material::default()
        });
        return Ok(());
    }
    if !matches!(keyword, "Ka" | "Kd" | "Ks" | "Ke" | "Ns") {
        return Ok(());
    }
    let Some(m) = out.last_mut() else {
        return Err(format!("{keyword}: comes before any newmtl"));
    };
    if keyword == "Ns" {
        let [n] = numbers::<1>(keyword, args)?;
        if !(0.0..=10000.0).contains(&n) {
            return Err(format!("Ns: shininess must be in 0 ..= 10000, got {n}"));
        }
        m.shininess = DVec3::splat(n);
        return Ok(());
    }
    let c = if args.len() == 1 {
        DVec3::splat(numbers::<1>(keyword, args)?[0])
    } else {
        DVec3::from_array(numbers::<3>(keyword, args)?)
    };
    match keyword {
        "Ka" => m.ambient = c,
        "Kd" => m.diffuse = c,
        "Ks" => m.specular = c,
        _ => m.emission = c,
    }
    Ok(())
}

/// Exactly `N` finite numbers.
fn numbers<const N: usize>(keyword: &str, args: &[&str]) -> std::result::Result<[f64; N], String> {
    if args.len() != N {
        let expected = if N == 1 { "1 value" } else { "3 values (or 1)" };
        return Err(format!(
            "{keyword}: expected {expected}, got {}",
            args.len()
        ));
    }
    let mut out = [0.0; N];
    for (o, w) in out.iter_mut().zip(args) {
        let x: f64 = w
            .parse()
            .map_err(|_| format!("{keyword}: '{w}' is not a number"))?;
        if !x.is_finite() {
            return Err(format!("{keyword}: '{w}' is not finite"));
        }
        *o = x;
    }
    Ok(out)
}
