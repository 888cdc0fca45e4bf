//! The reference renderer: the textbook scan-line form in f64.

use crate::output::Frame;
use crate::{Result, Scene};

/// Renders `scene` with the reference renderer.
pub fn render(scene: &Scene) -> Result<Frame> {
    let _ = scene;
    todo!("reference renderer")
}
