//! Animation: a scene file's `[animation]` (frame count and rate, keyframes for the
//! camera, lights and mesh transforms, the `turntable` shortcut) and the scene of each
//! frame.
//!
//! Takes the parsed scene (its meshes built once) with its mesh descriptions and the
//! animation's tracks; gives, for frame `f`, the still scene whose keyed values are those
//! of frame `f`: each keyed value is interpolated linearly between the two keys around `f`
//! (held before the first key and after the last), then the turntable turns the eye. A
//! frame depends only on its number, so it is the same scene, and the same image, whether
//! rendered alone or in a range. Only the meshes whose transform is keyed are built again
//! for a frame.

use glam::{DMat3, DVec3};

use super::mesh::{self, MeshDesc, MeshParts};
use super::{LightPosition, Projection, Scene};
use crate::{Error, Result};

/// What a track animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// `camera.eye`.
    Eye,
    /// `camera.target`.
    Target,
    /// `camera.up`.
    Up,
    /// `camera.fovy_deg` (a perspective camera).
    FovyDeg,
    /// `camera.ortho_height` (an orthographic camera).
    OrthoHeight,
    /// Light `i`'s position (xyz; its w is the light's own).
    LightPosition(usize),
    /// Light `i`'s ambient colour.
    LightAmbient(usize),
    /// Light `i`'s diffuse colour.
    LightDiffuse(usize),
    /// Light `i`'s specular colour.
    LightSpecular(usize),
    /// Mesh `i`'s (the `i`-th `[[mesh]]`) translation.
    MeshTranslate(usize),
    /// Mesh `i`'s rotation in degrees about x, y, z.
    MeshRotateDeg(usize),
    /// Mesh `i`'s scale.
    MeshScale(usize),
}

/// One animated value: its keys `(frame, value)`, in increasing frame order, one per frame
/// (scalars in `.x`).
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// The value it animates.
    pub channel: Channel,
    /// `(frame, value)`, frames increasing.
    pub keys: Vec<(u32, DVec3)>,
}

impl Track {
    /// The value at `frame`: linear between the keys around it, held outside them.
    pub fn at(&self, frame: u32) -> DVec3 {
        let k = &self.keys;
        let next = k.partition_point(|&(f, _)| f <= frame);
        if next == 0 {
            return k[0].1;
        }
        let (fa, a) = k[next - 1];
        match k.get(next) {
            Some(&(fb, b)) if fa != frame => {
                let t = f64::from(frame - fa) / f64::from(fb - fa);
                a + (b - a) * t
            }
            _ => a,
        }
    }
}

/// A scene file's `[animation]`: frames `1 ..= frames`.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// The number of frames, numbered from 1.
    pub frames: u32,
    /// Frames per second (for whoever encodes the frames into a video).
    pub fps: f64,
    /// The eye orbits the target once over the frames, about the camera's up axis:
    /// frame `f` turns it by 360 * (f - 1) / frames degrees (after the keys).
    pub turntable: bool,
    /// The keyed values.
    pub tracks: Vec<Track>,
}

impl Default for Animation {
    /// A still: one frame, nothing animated.
    fn default() -> Animation {
        Animation {
            frames: 1,
            fps: 24.0,
            turntable: false,
            tracks: Vec::new(),
        }
    }
}

/// A scene with its animation, loaded once: the scene as the file states it (meshes
/// built) and what each frame changes.
#[derive(Clone, Debug)]
pub struct Animated {
    /// The scene as the file states it.
    pub scene: Scene,
    /// One per `[[mesh]]`, to build a mesh again where a frame changes its transform.
    pub meshes: Vec<MeshDesc>,
    /// Where each `[[mesh]]` went in `scene` (a mesh with file materials is several).
    pub parts: Vec<MeshParts>,
    /// What each frame changes.
    pub animation: Animation,
}

/// (Loading: [`Animated::load`], in the scene module beside [`Scene::load`].)
impl Animated {
    /// The scene of frame `frame` (1 ..= frames); an error naming the frame where it is
    /// outside the animation or its interpolated values make no valid scene.
    pub fn frame(&self, frame: u32) -> Result<Scene> {
        let a = &self.animation;
        if !(1..=a.frames).contains(&frame) {
            return Err(Error::Invalid(format!(
                "frame {frame}: outside the scene's frames 1-{}",
                a.frames
            )));
        }
        let mut scene = self.scene.clone();
        let mut rebuild = vec![false; self.meshes.len()];
        let mut meshes = self.meshes.clone();
        for t in &a.tracks {
            let v = t.at(frame);
            let cam = &mut scene.camera;
            match t.channel {
                Channel::Eye => cam.eye = v,
                Channel::Target => cam.target = v,
                Channel::Up => cam.up = v,
                Channel::FovyDeg => cam.projection = Projection::Perspective { fovy_deg: v.x },
                Channel::OrthoHeight => cam.projection = Projection::Orthographic { height: v.x },
                Channel::LightPosition(i) => {
                    let l = &mut scene.lights[i];
                    l.position = match l.position {
                        LightPosition::Point(_) => LightPosition::Point(v),
                        LightPosition::Directional(_) => LightPosition::Directional(v),
                    };
                }
                Channel::LightAmbient(i) => scene.lights[i].ambient = v,
                Channel::LightDiffuse(i) => scene.lights[i].diffuse = v,
                Channel::LightSpecular(i) => scene.lights[i].specular = v,
                Channel::MeshTranslate(i) => (meshes[i].translate, rebuild[i]) = (v, true),
                Channel::MeshRotateDeg(i) => (meshes[i].rotate_deg, rebuild[i]) = (v, true),
                Channel::MeshScale(i) => (meshes[i].scale, rebuild[i]) = (v, true),
            }
        }
        if a.turntable {
            let c = &mut scene.camera;
            let angle = std::f64::consts::TAU * f64::from(frame - 1) / f64::from(a.frames);
            let axis = c.up.normalize_or_zero();
            c.eye = c.target + DMat3::from_axis_angle(axis, angle) * (c.eye - c.target);
        }
        check_meshes(&meshes, &rebuild, frame)?;
        for (i, d) in meshes.iter().enumerate().filter(|&(i, _)| rebuild[i]) {
            // A transform changes no material run, so the parts keep their places.
            let at = &self.parts[i];
            let built = mesh::build_parts(d, at.first_material)?.meshes;
            if built.len() != at.meshes.len() {
                return Err(Error::Invalid(format!(
                    "frame {frame}: mesh[{i}] built into {} parts, not {}",
                    built.len(),
                    at.meshes.len()
                )));
            }
            for (dst, m) in scene.meshes[at.meshes.clone()].iter_mut().zip(built) {
                *dst = m;
            }
        }
        scene
            .validate()
            .map_err(|e| Error::Invalid(format!("frame {frame}: {e}")))?;
        Ok(scene)
    }
}

/// What interpolation may break before a mesh is built again: a zero scale factor (the
/// rest, a camera without a view or a field of view out of range, [`Scene::validate`]
/// finds in the frame's scene).
fn check_meshes(meshes: &[MeshDesc], rebuilt: &[bool], frame: u32) -> Result<()> {
    for (i, d) in meshes.iter().enumerate().filter(|&(i, _)| rebuilt[i]) {
        if d.scale.to_array().contains(&0.0) {
            return Err(Error::Invalid(format!(
                "frame {frame}: mesh[{i}].scale = {}: a zero factor",
                d.scale
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_interpolate_linearly_and_hold_outside_their_keys() {
        let t = Track {
            channel: Channel::Eye,
            keys: vec![
                (3, DVec3::ZERO),
                (7, DVec3::new(4.0, 8.0, -4.0)),
                (9, DVec3::ONE),
            ],
        };
        assert_eq!(t.at(1), DVec3::ZERO);
        assert_eq!(t.at(3), DVec3::ZERO);
        assert_eq!(t.at(4), DVec3::new(1.0, 2.0, -1.0));
        assert_eq!(t.at(7), DVec3::new(4.0, 8.0, -4.0));
        assert_eq!(t.at(8), DVec3::new(2.5, 4.5, -1.5));
        assert_eq!(t.at(9), DVec3::ONE);
        assert_eq!(t.at(100), DVec3::ONE);
    }
}
