//! Clipping in homogeneous clip space: takes a triangle's three clip-space vertices, gives
//! the convex polygon that lies inside the near plane (z >= -w), the far plane (z <= w) and,
//! for the rare triangle that needs it, a guard band (|x| <= G w, |y| <= G w), each plane
//! applied only where some vertex lies outside it.
//!
//! Each vertex carries, besides its clip position, its barycentric weights over the
//! original triangle's three vertices; a vertex made by clipping takes both interpolated
//! linearly at the clip parameter, so every other attribute (world position, normal, colour,
//! -z_eye) is the same linear interpolation, taken later through the weights.
//!
//! The clip parameter of an edge is always computed from its inside vertex towards its
//! outside vertex, `t = d_in / (d_in - d_out)` with `d = dot(plane, clip)`, and
//! `v = v_in + t * (v_out - v_in)`, so two triangles sharing an edge make bit-identical
//! vertices on it and stay watertight; then the coordinate the plane constrains is set
//! exactly on it (z = -w, z = w, x = +-G w, y = +-G w).
//! Polygon order (Sutherland-Hodgman): the input edges are walked v0->v1, v1->v2, ...,
//! each emitting its start vertex when inside and then the crossing point when the edge
//! crosses the plane; the result becomes a fan from its first vertex.

use glam::{DVec3, DVec4};

use crate::scene::camera::GUARD_BAND;

/// A polygon vertex: clip position and barycentric weights over the original triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipVertex {
    /// Clip-space position.
    pub clip: DVec4,
    /// Barycentric weights of the source triangle's vertices (for its attributes).
    pub bary: DVec3,
}

/// A clip plane as the linear form `dot(plane, clip) >= 0` (inside).
pub type Plane = DVec4;

/// z >= -w
pub const NEAR: Plane = DVec4::new(0.0, 0.0, 1.0, 1.0);
/// z <= w
pub const FAR: Plane = DVec4::new(0.0, 0.0, -1.0, 1.0);

/// The four guard band planes: x <= G w, x >= -G w, y <= G w, y >= -G w.
pub fn guard_planes() -> [Plane; 4] {
    [
        DVec4::new(-1.0, 0.0, 0.0, GUARD_BAND),
        DVec4::new(1.0, 0.0, 0.0, GUARD_BAND),
        DVec4::new(0.0, -1.0, 0.0, GUARD_BAND),
        DVec4::new(0.0, 1.0, 0.0, GUARD_BAND),
    ]
}

/// Signed distance-like value of a clip position to a plane (>= 0 inside).
fn dist(plane: Plane, v: &ClipVertex) -> f64 {
    plane.dot(v.clip)
}

/// Whether some vertex lies outside `plane`.
pub fn needs(plane: Plane, poly: &[ClipVertex]) -> bool {
    poly.iter().any(|v| dist(plane, v) < 0.0)
}

/// Whether every vertex lies outside `plane` (then the polygon is entirely outside).
pub fn all_outside(plane: Plane, poly: &[ClipVertex]) -> bool {
    poly.iter().all(|v| dist(plane, v) < 0.0)
}

/// The crossing point on the edge from `inside` to `outside`.
fn crossing(plane: Plane, inside: &ClipVertex, outside: &ClipVertex) -> ClipVertex {
    let di = dist(plane, inside);
    let d_o = dist(plane, outside);
    let t = di / (di - d_o);
    let mut clip = inside.clip + t * (outside.clip - inside.clip);
    // Every plane here is `c * clip[k] + g * w >= 0` for one axis k: the new vertex is put
    // exactly on it. (Interpolated, that coordinate would carry the rounding of the two
    // ends, which for guard-band crossings of huge ends can be far larger than the band.)
    for k in 0..3 {
        if plane[k] != 0.0 {
            clip[k] = -plane.w * clip.w / plane[k];
        }
    }
    ClipVertex {
        clip,
        bary: inside.bary + t * (outside.bary - inside.bary),
    }
}

/// Clips a convex polygon against one plane (Sutherland-Hodgman, order as in the module
/// documentation).
pub fn clip_polygon(plane: Plane, poly: &[ClipVertex]) -> Vec<ClipVertex> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (i, a) in poly.iter().enumerate() {
        let b = &poly[(i + 1) % poly.len()];
        let a_in = dist(plane, a) >= 0.0;
        let b_in = dist(plane, b) >= 0.0;
        if a_in {
            out.push(*a);
        }
        match (a_in, b_in) {
            (true, false) => out.push(crossing(plane, a, b)),
            (false, true) => out.push(crossing(plane, b, a)),
            _ => {}
        }
    }
    out
}

/// Clips against each plane that some vertex lies outside of, in order. Gives fewer than
/// three vertices when nothing is left.
pub fn clip_where_needed(planes: &[Plane], mut poly: Vec<ClipVertex>) -> Vec<ClipVertex> {
    for &plane in planes {
        if poly.len() < 3 {
            break;
        }
        if needs(plane, &poly) {
            poly = clip_polygon(plane, &poly);
        }
    }
    poly
}

/// Whether a polygon reaches beyond the guard band (and must be clipped to it).
pub fn beyond_guard_band(poly: &[ClipVertex]) -> bool {
    guard_planes().iter().any(|&p| needs(p, poly))
}
