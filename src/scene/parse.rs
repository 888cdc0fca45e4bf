//! Scene text (TOML) to [`Scene`]: every key, default and range of `docs/scene-format.md`.

use std::path::Path;

use crate::{Result, Scene};

pub fn parse_scene(_text: &str, _file: &Path, _dir: &Path) -> Result<Scene> {
    todo!("scene parser")
}
