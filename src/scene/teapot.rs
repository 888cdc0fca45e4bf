//! Newell's teapot: takes the 32 bicubic Bezier patches of `assets/models/teapot.bpt`
//! (embedded), gives an object-space triangle mesh with analytic normals, y up.
//!
//! The data's own coordinates are kept, rotated from z up to y up by
//! `(x, y, z) -> (x, z, -y)`: the teapot is about 6.5 units wide from the handle
//! (x = -3.0) to the spout's tip (x = 3.52), 4 deep (z = -2 ..= 2), 3.15 tall, with its
//! bottom at y = 0 and its axis on the y axis.
//!
//! Orientation is checked, not assumed: for each patch a few points just off its surface,
//! on either side, are classified inside or outside the (coarsely tessellated) teapot by
//! ray parity along several directions; where `du x dv` turns out to point inwards the
//! patch's control grid is transposed, so that for every patch `du x dv` points out and
//! the triangles below wind counter-clockwise seen from outside.
//!
//! Layout of [`tessellate`]`(n)`: patch by patch in the file's order; patch `k` owns the
//! `(n+1) x (n+1)` vertices from `k*(n+1)^2`, vertex `(r, c)` at index
//! `k*(n+1)^2 + r*(n+1) + c`, at `(u, v) = (r/n, c/n)` of the oriented patch. Its normal is
//! `normalize(du x dv)`; where that is degenerate (the collapsed rows at the poles of the
//! lid and the bottom) the vertex takes the normal of its neighbour one step across the
//! collapsed row (towards the patch's interior). Triangles: row by row (`r` outer, `c`
//! inner), with `a = (r, c)`, `b = (r+1, c)`, `c' = (r+1, c+1)`, `d = (r, c+1)`:
//! `(a, b, c')`, then `(a, c', d)`. A triangle with two coincident corners (only at the
//! poles, where a whole row is one point, set to exactly that point) is skipped; so `n`
//! subdivisions give `64 n^2 - 8 n` triangles (8 patches have one collapsed edge). At
//! `n = 1` the spout's tip gives 4 zero-area triangles (its patches' corners are
//! collinear); below `n = 6` a few triangles across the spout's curled lip disagree with
//! their corners' normals (the grid is too coarse for the curl); from 6 on none do.

use std::sync::OnceLock;

use glam::DVec3;

use crate::{Error, Result};

/// The classic data set, 32 patches in the plain BPT text layout (see `assets/models`).
const BPT: &str = include_str!("../../assets/models/teapot.bpt");
/// The name the embedded file goes by in error messages.
const BPT_NAME: &str = "assets/models/teapot.bpt";

/// How many patches the data holds.
pub const PATCH_COUNT: usize = 32;

/// A bicubic Bezier patch: control points `[row][column]` (row along u, column along v),
/// y up, oriented so that `du x dv` points out of the teapot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// The 4 x 4 control points.
    pub points: [[DVec3; 4]; 4],
}

/// Point and partial derivatives of a patch at `(u, v)`.
#[derive(Clone, Copy, Debug)]
pub struct PatchSample {
    /// The point.
    pub p: DVec3,
    /// The derivative along u.
    pub du: DVec3,
    /// The derivative along v.
    pub dv: DVec3,
}

/// A tessellated teapot, object space (see the module comment for the layout).
#[derive(Clone, Debug, Default)]
pub struct Tessellation {
    /// The vertex positions.
    pub positions: Vec<DVec3>,
    /// Unit normals, one per position, pointing out of the teapot.
    pub normals: Vec<DVec3>,
    /// Counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

fn bernstein(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t]
}

/// The quadratic Bernstein basis, for derivatives in difference form (a collapsed row
/// gives an exactly zero derivative).
fn bernstein2(t: f64) -> [f64; 3] {
    let s = 1.0 - t;
    [s * s, 2.0 * t * s, t * t]
}

impl Patch {
    /// Evaluates the patch and its partial derivatives at `(u, v)` in `[0, 1]^2`.
    pub fn eval(&self, u: f64, v: f64) -> PatchSample {
        let bu = bernstein(u);
        let bv = bernstein(v);
        let bu2 = bernstein2(u);
        let bv2 = bernstein2(v);
        let q = &self.points;
        let mut p = DVec3::ZERO;
        let mut du = DVec3::ZERO;
        let mut dv = DVec3::ZERO;
        for i in 0..4 {
            for j in 0..4 {
                p += bu[i] * bv[j] * q[i][j];
            }
        }
        for j in 0..4 {
            let mut d = DVec3::ZERO;
            for i in 0..3 {
                d += bu2[i] * (q[i + 1][j] - q[i][j]);
            }
            du += bv[j] * 3.0 * d;
        }
        for i in 0..4 {
            let mut d = DVec3::ZERO;
            for j in 0..3 {
                d += bv2[j] * (q[i][j + 1] - q[i][j]);
            }
            dv += bu[i] * 3.0 * d;
        }
        PatchSample { p, du, dv }
    }

    fn transposed(&self) -> Patch {
        let mut points = self.points;
        for (i, row) in points.iter_mut().enumerate() {
            for (j, point) in row.iter_mut().enumerate() {
                *point = self.points[j][i];
            }
        }
        Patch { points }
    }
}

/// `normalize(du x dv)`, or `None` where the cross product is degenerate (zero, or tiny
/// against `|du| |dv|`).
fn patch_normal(s: &PatchSample) -> Option<DVec3> {
    let c = s.du.cross(s.dv);
    let len = c.length();
    if len > 1e-9 * s.du.length() * s.dv.length() && len.is_finite() {
        Some(c / len)
    } else {
        None
    }
}

/// The oriented patches, parsed and checked once.
pub fn patches() -> Result<&'static [Patch]> {
    static PATCHES: OnceLock<std::result::Result<Vec<Patch>, (usize, String)>> = OnceLock::new();
    match PATCHES.get_or_init(|| parse_bpt(BPT).map(|raw| orient(&raw))) {
        Ok(p) => Ok(p),
        Err((line, message)) => Err(Error::Mesh {
            file: BPT_NAME.into(),
            line: *line,
            message: message.clone(),
        }),
    }
}

/// Parses the BPT text: the patch count, then per patch `3 3` and 16 points `x y z`, row
/// by row. Rotates z up to y up. Errors carry the 1-based line.
fn parse_bpt(text: &str) -> std::result::Result<Vec<Patch>, (usize, String)> {
    let mut tokens = text
        .lines()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)));
    let mut last_line = 0;
    let mut next = |what: &str| -> std::result::Result<(usize, &str), (usize, String)> {
        match tokens.next() {
            Some((line, t)) => {
                last_line = line;
                Ok((line, t))
            }
            None => Err((
                last_line,
                format!("unexpected end of data, expected {what}"),
            )),
        }
    };
    let (line, t) = next("the patch count")?;
    let count: usize = t
        .parse()
        .map_err(|_| (line, format!("expected the patch count, got '{t}'")))?;
    if count != PATCH_COUNT {
        return Err((line, format!("expected {PATCH_COUNT} patches, got {count}")));
    }
    let mut patches = Vec::with_capacity(count);
    for k in 0..count {
        for _ in 0..2 {
            let (line, t) = next("the patch degree '3 3'")?;
            if t != "3" {
                return Err((line, format!("patch {k}: expected degree 3, got '{t}'")));
            }
        }
        let mut points = [[DVec3::ZERO; 4]; 4];
        for row in points.iter_mut() {
            for point in row.iter_mut() {
                let mut xyz = [0.0; 3];
                for x in xyz.iter_mut() {
                    let (line, t) = next("a coordinate")?;
                    *x = t
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| (line, format!("patch {k}: bad coordinate '{t}'")))?;
                }
                // z up -> y up: (x, y, z) -> (x, z, -y), a rotation (det +1).
                // (+ 0.0 turns the -0.0 of a negated 0 into 0.)
                *point = DVec3::new(xyz[0], xyz[2], -xyz[1] + 0.0);
            }
        }
        patches.push(Patch { points });
    }
    if let Ok((line, t)) = next("") {
        return Err((line, format!("unexpected data after the last patch: '{t}'")));
    }
    Ok(patches)
}

/// Grid resolution of the coarse proxy mesh used by [`orient`]: 32 * 6 * 6 * 2 = 2304
/// triangles, fine enough that points 1e-4 off a vertex classify like the true surface.
const ORIENT_GRID: u32 = 6;
/// Distance of the probe points from the surface (the teapot is ~6 units wide).
const ORIENT_EPS: f64 = 1e-4;

/// Transposes every patch whose `du x dv` points into the teapot (see the module comment).
fn orient(raw: &[Patch]) -> Vec<Patch> {
    let proxy = grid_triangles(raw, ORIENT_GRID);
    // Generic directions (a golden-angle spiral, offset away from the symmetry planes).
    let dirs: Vec<DVec3> = (0..8)
        .map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / 8.0;
            let r = (1.0 - z * z).sqrt();
            let phi = 0.5 + k as f64 * 2.399_963_229_728_653;
            DVec3::new(r * phi.cos(), z, r * phi.sin())
        })
        .collect();
    let outside = |q: DVec3, d: DVec3| proxy.iter().filter(|t| ray_hits(q, d, t)).count() % 2 == 0;
    let n = ORIENT_GRID as f64;
    raw.iter()
        .map(|patch| {
            let mut score = 0i64;
            for r in [2.0, 4.0] {
                for c in [2.0, 4.0] {
                    let s = patch.eval(r / n, c / n);
                    let Some(nrm) = patch_normal(&s) else {
                        continue;
                    };
                    for &d in &dirs {
                        score += if outside(s.p + ORIENT_EPS * nrm, d) {
                            1
                        } else {
                            -1
                        };
                        score += if outside(s.p - ORIENT_EPS * nrm, d) {
                            -1
                        } else {
                            1
                        };
                    }
                }
            }
            if score < 0 {
                patch.transposed()
            } else {
                *patch
            }
        })
        .collect()
}

/// All grid triangles of `patches` at `n` subdivisions, as corner positions (any
/// orientation; degenerate ones left out).
fn grid_triangles(patches: &[Patch], n: u32) -> Vec<[DVec3; 3]> {
    let mut out = Vec::new();
    for patch in patches {
        let m = n as usize + 1;
        let grid: Vec<DVec3> = (0..m * m)
            .map(|i| {
                patch
                    .eval((i / m) as f64 / n as f64, (i % m) as f64 / n as f64)
                    .p
            })
            .collect();
        for r in 0..m - 1 {
            for c in 0..m - 1 {
                let a = grid[r * m + c];
                let b = grid[(r + 1) * m + c];
                let cc = grid[(r + 1) * m + c + 1];
                let d = grid[r * m + c + 1];
                for t in [[a, b, cc], [a, cc, d]] {
                    if (t[1] - t[0]).cross(t[2] - t[0]).length() > 0.0 {
                        out.push(t);
                    }
                }
            }
        }
    }
    out
}

/// Whether the ray `q + t d`, t > 0, crosses triangle `t` (Moller-Trumbore).
fn ray_hits(q: DVec3, d: DVec3, tri: &[DVec3; 3]) -> bool {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return false;
    }
    let inv = 1.0 / det;
    let s = q - tri[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    e2.dot(qv) * inv > 0.0
}

/// Tessellates every patch into an `(n+1) x (n+1)` grid, `n = subdivisions >= 1` (see the
/// module comment for the exact layout and triangle order). The caller bounds `n`.
pub fn tessellate(subdivisions: u32) -> Result<Tessellation> {
    if subdivisions == 0 {
        return Err(Error::Invalid(
            "teapot.subdivisions must be >= 1, got 0".to_string(),
        ));
    }
    let vertices = PATCH_COUNT as u128 * (subdivisions as u128 + 1).pow(2);
    if vertices > u32::MAX as u128 {
        return Err(Error::Invalid(format!(
            "teapot.subdivisions = {subdivisions} gives {vertices} vertices, more than u32 \
             indices can address"
        )));
    }
    let patches = patches()?;
    let n = subdivisions as usize;
    let m = n + 1;
    let per_patch = m * m;
    let mut out = Tessellation {
        positions: Vec::with_capacity(per_patch * patches.len()),
        normals: Vec::with_capacity(per_patch * patches.len()),
        triangles: Vec::with_capacity(2 * n * n * patches.len()),
    };
    let mut samples = Vec::with_capacity(per_patch);
    let mut normals: Vec<Option<DVec3>> = Vec::with_capacity(per_patch);
    for patch in patches {
        samples.clear();
        normals.clear();
        for r in 0..m {
            for c in 0..m {
                let s = patch.eval(r as f64 / n as f64, c as f64 / n as f64);
                normals.push(patch_normal(&s));
                samples.push(s);
            }
        }
        // A collapsed boundary row or column (a pole) is one point exactly: the basis sums
        // to 1 only up to rounding, so set it rather than trust the sum.
        let q = &patch.points;
        let pole = |pts: [DVec3; 4]| pts.iter().all(|&x| x == pts[0]).then_some(pts[0]);
        for (edge, point) in [
            (0, pole(q[0])),
            (1, pole(q[3])),
            (2, pole(q.map(|row| row[0]))),
            (3, pole(q.map(|row| row[3]))),
        ] {
            let Some(point) = point else { continue };
            for k in 0..m {
                let i = match edge {
                    0 => k,
                    1 => n * m + k,
                    2 => k * m,
                    _ => k * m + n,
                };
                samples[i].p = point;
            }
        }
        let base = out.positions.len();
        for r in 0..m {
            for c in 0..m {
                let i = r * m + c;
                let s = &samples[i];
                let normal = normals[i].unwrap_or_else(|| {
                    // The row through this vertex is collapsed along the direction with
                    // the smaller derivative: step across it, towards the interior first.
                    let across_rows = s.dv.length() <= s.du.length();
                    let (k, step) = if across_rows { (r, m) } else { (c, 1) };
                    let candidates = [
                        (k < n).then(|| i + step),
                        (k > 0).then(|| i.wrapping_sub(step)),
                    ];
                    candidates
                        .into_iter()
                        .flatten()
                        .find_map(|j| normals[j])
                        .or_else(|| normals.iter().flatten().next().copied())
                        .unwrap_or(DVec3::Y)
                });
                out.positions.push(s.p);
                out.normals.push(normal);
            }
        }
        for r in 0..n {
            for c in 0..n {
                let a = base + r * m + c;
                let b = a + m;
                let cc = b + 1;
                let d = a + 1;
                for t in [[a, b, cc], [a, cc, d]] {
                    let p = |k: usize| out.positions[t[k]];
                    if p(0) != p(1) && p(1) != p(2) && p(0) != p(2) {
                        out.triangles.push(t.map(|x| x as u32));
                    }
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The orientation check decides from the geometry alone: whichever way each patch
    /// comes in, the same oriented set comes out.
    #[test]
    fn orientation_does_not_depend_on_the_input_orientation() {
        let raw = parse_bpt(BPT).expect("embedded data parses");
        let oriented = orient(&raw);
        let flipped_count = raw.iter().zip(&oriented).filter(|(a, b)| a != b).count();
        eprintln!("{flipped_count} of {} patches transposed", raw.len());
        // Flip every other patch, then all of them.
        let some: Vec<Patch> = raw
            .iter()
            .enumerate()
            .map(|(k, p)| if k % 2 == 0 { p.transposed() } else { *p })
            .collect();
        let all: Vec<Patch> = raw.iter().map(Patch::transposed).collect();
        for (name, input) in [("every other", &some), ("all", &all)] {
            let again = orient(input);
            for (k, (a, b)) in oriented.iter().zip(&again).enumerate() {
                assert_eq!(a, b, "{name} flipped: patch {k} oriented differently");
            }
        }
    }

    #[test]
    fn bad_bpt_data_is_an_error_with_its_line() {
        let cases = [
            ("", 0, "patch count"),
            ("31\n", 1, "expected 32"),
            ("32\n3 4\n", 2, "degree 3"),
            ("32\n3 3\n1 2 x\n", 3, "bad coordinate"),
            ("32\n3 3\n1 2 3\n", 3, "end of data"),
        ];
        for (text, line, needle) in cases {
            let (l, m) = parse_bpt(text).expect_err(text);
            assert_eq!(l, line, "{text:?}: {m}");
            assert!(m.contains(needle), "{text:?}: {m}");
        }
        let mut extra = BPT.to_string();
        extra.push_str("\n1.0\n");
        let (_, m) = parse_bpt(&extra).expect_err("trailing data");
        assert!(m.contains("after the last patch"), "{m}");
    }
}
