//! The reference renderer: the textbook scan-line form in f64, single-threaded, written to
//! be read. It takes a [`Scene`] and gives a [`Frame`]: the linear-light image and, per
//! sample, the triangle that owns it. It is the oracle the fast renderer is checked against,
//! so every rule of `docs/scene-format.md` is followed literally:
//!
//! 1. **Vertices**: each triangle (global id = meshes in order, triangles in order) goes from
//!    world to clip space with `camera.view_projection(width, height)`.
//! 2. **Clipping** (`clip`): a triangle entirely outside one plane of the view volume is
//!    dropped; otherwise it is clipped against near (z >= -w) and far (z <= w) only where a
//!    vertex lies beyond them, then against the guard band (`GUARD_BAND` of
//!    `scene/camera.rs`) only where a vertex lies beyond that. The polygon becomes a fan from its first vertex; every
//!    piece keeps the triangle's id.
//! 3. **Window and snap** (`scanline`): x = (x/w + 1)/2 * width, y = (1 - y/w)/2 * height,
//!    then round(256 c), ties to even, as i64.
//! 4. **Facing** (per piece, from its snapped area, exact in i128): counter-clockwise on the
//!    screen is front. Zero area is dropped; `cull` removes back or front pieces.
//! 5. **Coverage** (`scanline`): samples at 256 x + 128 + 16 ox, 256 y + 128 + 16 oy for
//!    the standard offsets (ox, oy) ([`sample_offsets`]); spans from exact ceiling divisions,
//!    left and top edges inclusive (the top-left rule, row 0 at the top).
//! 6. **Depth**: nearness 1/w (perspective, larger is nearer) or -z_eye (orthographic,
//!    smaller is nearer), linear in the window on the plane through the unsnapped vertex
//!    positions (`scene::camera::key_plane`: coplanar triangles share it however they are cut),
//!    evaluated in f64 at each sample, rounded to f32; a fragment wins only when strictly nearer, so among equal
//!    values the first submitted stays.
//! 7. **Shading**, once per pixel at its centre (extrapolated when the centre is outside the
//!    triangle): flat (face normal at the centroid), gouraud (lit per vertex, colours
//!    interpolate) or phong (normal and position interpolate, renormalised). Attributes
//!    interpolate in the incremental form: down the window a row at a time by dI/dy, along
//!    the span a pixel at a time by dI/dx, from the snapped positions; with
//!    `perspective_correct`, a/w and 1/w interpolate and divide. Two-sided: back faces are
//!    lit with -N and the back material. Shadows (`shadow`): the hit test on every
//!    triangle (bounding boxes skip only triangles a ray cannot meet).
//! 8. **Resolve**: each pixel is the mean of its samples in linear colour; alpha 1.
//! 9. **AOVs** ([`render_with_aovs`]): where a piece wins samples of a pixel, its depth
//!    (1/key, or the key for an orthographic camera, of the depth plane at the centre) and
//!    shading normal (the interpolated vertex normals, Gouraud too, or the face normal,
//!    turned for the side) are kept with those samples; at the resolve each pixel takes
//!    those of the triangle that owns most of its samples (the background one more
//!    candidate; ties to the lowest first sample), the rule of [`crate::Dest::depth`].
//!
//! Two corner cases the format leaves open, decided here: a triangle with a non-finite clip
//! coordinate (world coordinates so large that the transform overflows) is dropped; and
//! where perspective-correct extrapolation at a pixel centre outside a sliver triangle gives
//! 1/w <= 0 (no valid perspective divide), that pixel is shaded at its first covered sample
//! instead.

mod clip;
mod scanline;
mod shadow;

use std::ops::ControlFlow;
use std::time::Instant;

use glam::{DMat4, DVec3, DVec4};

use crate::lighting::{Lighting, SampleKind};
use crate::output::{Aovs, Frame, Image, NO_TRIANGLE};
use crate::progress::{Progress, ProgressFn};
use crate::scene::camera::key_plane;
use crate::scene::{Cull, Material, Mesh, Shading};
use crate::{Error, Result, Scene, memory};

use clip::ClipVertex;
use scanline::{ScanTriangle, Snapped};
use shadow::Occluders;

/// The standard sample offsets (the scene format's Multisampling section).
pub use crate::scene::sample_offsets;

/// The largest window side the guard band is sized for (the format's limit).
pub const MAX_SIDE: u32 = crate::scene::MAX_SIDE;

/// Bound on snapped coordinates (1/256 px). After the guard band they lie within about
/// 2^47; only a vertex made by clipping an edge between two vertices of astronomical size
/// (clip coordinates beyond ~1e20, whose rounding alone exceeds the guard band) can land
/// further out, and is clamped here so that every edge product stays exact in i128.
const SNAP_LIMIT: i64 = 1 << 52;

/// Number of interpolated values: 1/w (or 1), then up to six attributes times it.
const NV: usize = 7;
type Varyings = [f64; NV];

/// Renders `scene` with the reference renderer.
pub fn render(scene: &Scene) -> Result<Frame> {
    render_with_progress(scene, &|_| ControlFlow::Continue(()))
}

/// [`render`], reporting the triangles drawn to `progress` (every 256th and the last; see
/// [`crate::Progress`]), which may cancel the render.
pub fn render_with_progress(scene: &Scene, progress: &ProgressFn) -> Result<Frame> {
    Ok(render_frame(scene, progress, false)?.0)
}

/// [`render_with_progress`], and the frame's AOVs (every one of [`Aovs`]), by the rule of
/// [`crate::Dest::depth`].
pub fn render_with_aovs(scene: &Scene, progress: &ProgressFn) -> Result<(Frame, Aovs)> {
    let (frame, aovs) = render_frame(scene, progress, true)?;
    Ok((frame, aovs.unwrap_or_default()))
}

/// The frame of `scene`, with its AOVs where `aovs` asks.
fn render_frame(scene: &Scene, progress: &ProgressFn, aovs: bool) -> Result<(Frame, Option<Aovs>)> {
    let start = Instant::now();
    validate(scene)?;
    let mut ctx = Context::new(scene)?;
    ctx.aovs = aovs;
    let mut fb = Framebuffer::new(&ctx, scene.output.background)?;
    let total = scene.triangle_count();
    let report = |done: usize| match progress(Progress {
        done,
        total,
        unit: "triangles",
        elapsed: start.elapsed(),
    }) {
        ControlFlow::Break(()) => Err(Error::Cancelled {
            done,
            total,
            unit: "triangles",
        }),
        ControlFlow::Continue(()) => Ok(()),
    };
    report(0)?;
    let mut id: u32 = 0;
    for mesh in &scene.meshes {
        for t in 0..mesh.triangles.len() {
            draw_triangle(&ctx, &mut fb, mesh, t, id);
            id += 1;
            if id.is_multiple_of(256) && (id as usize) < total {
                report(id as usize)?;
            }
        }
    }
    if total > 0 {
        report(total)?;
    }
    let aovs = fb.aov.take().map(|a| a.resolve(&fb, scene));
    Ok((fb.resolve()?, aovs))
}

/// Checks what the renderer relies on ([`Scene::validate`], and a triangle count its
/// coverage ids can hold), so that nothing below can panic on a hand-built scene.
fn validate(scene: &Scene) -> Result<()> {
    scene.validate()?;
    let n = scene.triangle_count();
    if n >= NO_TRIANGLE as usize {
        return Err(Error::Size {
            key: String::from("triangles"),
            message: format!(
                "{n} triangles; the reference renderer takes at most {}, draw fewer",
                NO_TRIANGLE - 1
            ),
        });
    }
    Ok(())
}

/// Everything fixed for the whole frame.
struct Context<'a> {
    scene: &'a Scene,
    lighting: Lighting,
    occluders: Option<Occluders>,
    view_proj: DMat4,
    view: DMat4,
    ortho: bool,
    width: u32,
    height: u32,
    /// Sample positions inside a pixel, in 1/256 px from its top-left corner.
    offsets: Vec<(i64, i64)>,
    /// The AOVs are asked for: pieces keep them per sample (Gouraud interpolates normals).
    aovs: bool,
}

impl<'a> Context<'a> {
    fn new(scene: &'a Scene) -> Result<Context<'a>> {
        let (width, height) = (scene.output.width, scene.output.height);
        let view_proj = scene.camera.view_projection(width, height);
        let view = scene.camera.view();
        let offsets = sample_offsets(scene.output.samples)
            .unwrap_or(&[(0, 0)])
            .iter()
            .map(|&(x, y)| (128 + 16 * i64::from(x), 128 + 16 * i64::from(y)))
            .collect();
        Ok(Context {
            scene,
            lighting: Lighting::new(scene),
            occluders: scene.render.shadows.then(|| Occluders::new(scene)),
            view_proj,
            view,
            ortho: scene.camera.is_orthographic(),
            width,
            height,
            offsets,
            aovs: false,
        })
    }

    /// The lit colour at `p` with unit normal `n` (already turned for the side), unclamped;
    /// `pixel` (x, y) where it is lit per pixel (jittered light samples move with it).
    fn light(&self, m: &Material, p: DVec3, n: DVec3, pixel: Option<[u32; 2]>) -> DVec3 {
        match &self.occluders {
            None => self.lighting.shade_at(m, p, n, pixel, |_, _| false),
            Some(occ) => self.lighting.shade_at(m, p, n, pixel, |s, p| {
                // A light facing away adds only its ambient term either way, so only rays
                // that could matter are traced.
                let towards = match s.kind {
                    SampleKind::Point(lp) => lp - p,
                    SampleKind::Directional(l) => l,
                };
                n.dot(towards) > 0.0 && occ.occluded(s, p)
            }),
        }
    }

    fn clamp(&self, c: DVec3) -> DVec3 {
        if self.scene.render.clamp {
            c.clamp(DVec3::ZERO, DVec3::ONE)
        } else {
            c
        }
    }
}

/// The per-sample buffers.
struct Framebuffer {
    width: u32,
    height: u32,
    samples: usize,
    colour: Vec<[f32; 3]>,
    /// Depth key, smaller is nearer: -(1/w) (perspective) or -z_eye (orthographic), as f32.
    depth: Vec<f32>,
    owner: Vec<u32>,
    /// With AOVs: per sample, those of the piece that owns it.
    aov: Option<SampleAovs>,
}

/// Per sample, the AOVs its owner has at the sample's pixel.
struct SampleAovs {
    depth: Vec<f32>,
    normal: Vec<[f32; 3]>,
}

impl SampleAovs {
    /// Each pixel's AOVs by the rule: those of the triangle that owns most of its samples
    /// in `fb` (the background one more candidate; ties to the lowest first sample).
    fn resolve(&self, fb: &Framebuffer, scene: &Scene) -> Aovs {
        let s = fb.samples;
        let n = fb.owner.len() / s;
        // The first global triangle id of each mesh, to split an id into mesh and index.
        let firsts: Vec<u32> = scene
            .meshes
            .iter()
            .scan(0u32, |next, m| {
                let first = *next;
                *next += m.triangles.len() as u32;
                Some(first)
            })
            .collect();
        let mut a = Aovs {
            width: fb.width,
            height: fb.height,
            depth: vec![f32::INFINITY; n],
            normals: vec![0.0; 3 * n],
            mesh_ids: vec![NO_TRIANGLE; n],
            triangle_ids: vec![NO_TRIANGLE; n],
        };
        for p in 0..n {
            let owners = &fb.owner[p * s..(p + 1) * s];
            let count = |id: u32| owners.iter().filter(|&&o| o == id).count();
            // The first sample of the most-owning candidate (max_by_key keeps the last
            // maximum: scanned from the last sample, that is the lowest first sample).
            let best = (0..s)
                .rev()
                .filter(|&k| !owners[..k].contains(&owners[k]))
                .max_by_key(|&k| count(owners[k]))
                .unwrap_or(0);
            let id = owners[best];
            if id == NO_TRIANGLE {
                continue;
            }
            let mesh = firsts.partition_point(|&f| f <= id) - 1;
            a.depth[p] = self.depth[p * s + best];
            a.normals[3 * p..3 * p + 3].copy_from_slice(&self.normal[p * s + best]);
            a.mesh_ids[p] = mesh as u32;
            a.triangle_ids[p] = id - firsts[mesh];
        }
        a
    }
}

fn alloc<T: Clone>(n: usize, value: T, what: &str) -> Result<Vec<T>> {
    memory::alloc(n, value, &format!("the reference renderer's {what}"))
}

impl Framebuffer {
    fn new(ctx: &Context, background: DVec3) -> Result<Framebuffer> {
        let samples = ctx.offsets.len();
        let n = (ctx.width as usize)
            .checked_mul(ctx.height as usize)
            .and_then(|n| n.checked_mul(samples))
            .ok_or_else(|| Error::Size {
                key: String::from("output"),
                message: String::from("the frame's samples overflow the address space"),
            })?;
        let bg = background.as_vec3().to_array();
        // The peak: colour, depth and owners while drawing; colour, owners and the image
        // while resolving (depth is dropped first).
        let pixels = n / samples;
        let drawing = memory::bytes_of::<[f32; 3]>(n) + memory::bytes_of::<u32>(n);
        let peak = drawing + memory::bytes_of::<f32>(n).max(memory::bytes_of::<[f32; 4]>(pixels));
        memory::check(
            peak,
            "the reference renderer's frame (colour, depth, owners, image)",
        )?;
        Ok(Framebuffer {
            width: ctx.width,
            height: ctx.height,
            samples,
            colour: alloc(n, bg, "colour")?,
            depth: alloc(n, f32::INFINITY, "depth")?,
            owner: alloc(n, NO_TRIANGLE, "coverage")?,
            aov: match ctx.aovs {
                true => Some(SampleAovs {
                    depth: alloc(n, f32::INFINITY, "AOV depth")?,
                    normal: alloc(n, [0.0; 3], "AOV normals")?,
                }),
                false => None,
            },
        })
    }

    fn resolve(self) -> Result<Frame> {
        let Framebuffer {
            width,
            height,
            samples: s,
            colour,
            depth,
            owner,
            aov: _,
        } = self;
        drop(depth);
        let mut pixels = alloc(colour.len() / s, [0f32; 4], "image")?;
        for (p, px) in pixels.iter_mut().zip(colour.chunks_exact(s)) {
            let mut sum = DVec3::ZERO;
            for c in px {
                sum += DVec3::from(c.map(f64::from));
            }
            let mean = (sum / s as f64).as_vec3();
            *p = [mean.x, mean.y, mean.z, 1.0];
        }
        Ok(Frame {
            image: Image {
                width,
                height,
                pixels,
            },
            samples: s as u32,
            coverage: owner,
        })
    }
}

/// Which side of a triangle faces the viewer, and so which normal and material light it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Front = 0,
    Back = 1,
}

/// One submitted triangle: its original vertices and lazily computed colours per side.
struct Triangle<'a> {
    id: u32,
    world: [DVec3; 3],
    normals: [DVec3; 3],
    /// -z_eye at each vertex (orthographic depth).
    neg_z_eye: [f64; 3],
    face_normal: DVec3,
    materials: [&'a Material; 2],
    flat: [Option<DVec3>; 2],
    gouraud: [Option<[DVec3; 3]>; 2],
}

impl<'a> Triangle<'a> {
    fn new(ctx: &Context<'a>, mesh: &Mesh, t: usize, id: u32) -> Triangle<'a> {
        let idx = mesh.triangles[t].map(|i| i as usize);
        let world = idx.map(|i| mesh.positions[i]);
        let materials = &ctx.scene.materials;
        Triangle {
            id,
            world,
            normals: idx.map(|i| mesh.normals[i]),
            neg_z_eye: world.map(|p| -(ctx.view * p.extend(1.0)).z),
            face_normal: mesh.face_normal(t),
            materials: [
                &materials[mesh.material as usize],
                &materials[mesh.back_material as usize],
            ],
            flat: [None; 2],
            gouraud: [None; 2],
        }
    }

    fn material(&self, side: Side) -> &'a Material {
        self.materials[side as usize]
    }

    /// N turned to the side being lit.
    fn turn(side: Side, n: DVec3) -> DVec3 {
        match side {
            Side::Front => n,
            Side::Back => -n,
        }
    }

    /// Flat: the face normal lit at the centroid, clamped per triangle.
    fn flat_colour(&mut self, ctx: &Context, side: Side) -> DVec3 {
        if let Some(c) = self.flat[side as usize] {
            return c;
        }
        let centroid = (self.world[0] + self.world[1] + self.world[2]) / 3.0;
        let n = Self::turn(side, self.face_normal);
        let c = ctx.clamp(ctx.light(self.material(side), centroid, n, None));
        self.flat[side as usize] = Some(c);
        c
    }

    /// Gouraud: each vertex lit with its normal, clamped per vertex.
    fn vertex_colours(&mut self, ctx: &Context, side: Side) -> [DVec3; 3] {
        if let Some(c) = self.gouraud[side as usize] {
            return c;
        }
        let m = self.material(side);
        let c = [0, 1, 2].map(|i| {
            let n = Self::turn(side, self.normals[i]);
            ctx.clamp(ctx.light(m, self.world[i], n, None))
        });
        self.gouraud[side as usize] = Some(c);
        c
    }
}

/// Barycentric combination of three values; zero weights are skipped, so an unclipped
/// vertex takes its own value exactly (even an infinite HDR colour, without 0 * inf).
fn mix(b: DVec3, v: [DVec3; 3]) -> DVec3 {
    let mut sum = DVec3::ZERO;
    for (w, v) in b.to_array().into_iter().zip(v) {
        if w != 0.0 {
            sum += w * v;
        }
    }
    sum
}

/// A piece vertex after the window transform.
#[derive(Clone, Copy, Debug)]
struct WindowVertex {
    snapped: Snapped,
    /// The window position before snapping, in 1/256 px (the depth plane's).
    unsnapped: (f64, f64),
    inv_w: f64,
    bary: DVec3,
}

/// Planes of the view volume; a polygon entirely outside one of them covers no sample.
const VIEW_VOLUME: [clip::Plane; 6] = [
    clip::NEAR,
    clip::FAR,
    DVec4::new(-1.0, 0.0, 0.0, 1.0),
    DVec4::new(1.0, 0.0, 0.0, 1.0),
    DVec4::new(0.0, -1.0, 0.0, 1.0),
    DVec4::new(0.0, 1.0, 0.0, 1.0),
];

fn draw_triangle(ctx: &Context, fb: &mut Framebuffer, mesh: &Mesh, t: usize, id: u32) {
    let corners = mesh.triangles[t].map(|i| mesh.positions[i as usize]);
    let clip_pos = corners.map(|p| ctx.view_proj * p.extend(1.0));
    if clip_pos.iter().any(|c| !c.is_finite()) {
        return;
    }
    let mut poly: Vec<ClipVertex> = [DVec3::X, DVec3::Y, DVec3::Z]
        .iter()
        .zip(clip_pos)
        .map(|(&bary, clip)| ClipVertex { clip, bary })
        .collect();
    if VIEW_VOLUME.iter().any(|&p| clip::all_outside(p, &poly)) {
        return;
    }
    poly = clip::clip_where_needed(&[clip::NEAR, clip::FAR], poly);
    if poly.len() >= 3 && clip::beyond_guard_band(&poly) {
        poly = clip::clip_where_needed(&clip::guard_planes(), poly);
    }
    if poly.len() < 3 {
        return;
    }
    let verts: Vec<WindowVertex> = poly
        .iter()
        .map(|v| {
            let w = v.clip.w;
            let (x, y) = scanline::ndc_to_window(v.clip.x / w, v.clip.y / w, ctx.width, ctx.height);
            WindowVertex {
                snapped: Snapped {
                    x: scanline::snap(x).clamp(-SNAP_LIMIT, SNAP_LIMIT),
                    y: scanline::snap(y).clamp(-SNAP_LIMIT, SNAP_LIMIT),
                },
                unsnapped: (x * 256.0, y * 256.0),
                inv_w: 1.0 / w,
                bary: v.bary,
            }
        })
        .collect();
    let mut tri = Triangle::new(ctx, mesh, t, id);
    for k in 1..verts.len() - 1 {
        draw_piece(ctx, fb, &mut tri, [verts[0], verts[k], verts[k + 1]]);
    }
}

/// Facing, culling and shading set-up of one piece, then its scan conversion.
fn draw_piece(ctx: &Context, fb: &mut Framebuffer, tri: &mut Triangle, v: [WindowVertex; 3]) {
    // The planes' origin is the vertex nearest the window (a cyclic turn: same facing):
    // from a vertex far out on the guard band (2^29 pixels) the gradients' products
    // cancel even in f64, and the values at the visible samples lose their digits.
    let (w, h) = (i64::from(ctx.width) * 256, i64::from(ctx.height) * 256);
    let out = |p: &WindowVertex| {
        let d = |c: i64, size: i64| (-c).max(c - size).max(0);
        d(p.snapped.x, w).max(d(p.snapped.y, h))
    };
    let o = (0..3).min_by_key(|&k| out(&v[k])).unwrap_or(0);
    let v = [v[o], v[(o + 1) % 3], v[(o + 2) % 3]];
    let snapped = v.map(|p| p.snapped);
    let area = scanline::area2_y_down(&snapped);
    if area == 0 {
        return;
    }
    // Counter-clockwise on the screen (y up) is a negative area with y down.
    let front = area < 0;
    let culled = match ctx.scene.render.cull {
        Cull::Back => !front,
        Cull::Front => front,
        Cull::None => false,
    };
    if culled {
        return;
    }
    let side = if front || !ctx.scene.render.two_sided {
        Side::Front
    } else {
        Side::Back
    };

    // The values interpolated over the piece: [q, a1 q, a2 q, ...] with q = 1/w
    // (perspective-correct) or 1.
    let shading = ctx.scene.render.shading;
    let gouraud = (shading == Shading::Gouraud).then(|| tri.vertex_colours(ctx, side));
    let flat = (shading == Shading::Flat).then(|| tri.flat_colour(ctx, side));
    let varyings: [Varyings; 3] = v.map(|p| {
        let q = if ctx.scene.render.perspective_correct {
            p.inv_w
        } else {
            1.0
        };
        let mut a = [0.0; NV];
        a[0] = q;
        match shading {
            Shading::Flat => {}
            Shading::Gouraud => {
                let c = mix(p.bary, gouraud.unwrap_or_default()) * q;
                a[1..4].copy_from_slice(&c.to_array());
                if ctx.aovs {
                    let n = mix(p.bary, tri.normals) * q;
                    a[4..7].copy_from_slice(&n.to_array());
                }
            }
            Shading::Phong => {
                let w = mix(p.bary, tri.world) * q;
                let n = mix(p.bary, tri.normals) * q;
                a[1..4].copy_from_slice(&w.to_array());
                a[4..7].copy_from_slice(&n.to_array());
            }
        }
        a
    });
    let depth = v.map(|p| {
        if ctx.ortho {
            p.bary.dot(DVec3::from(tri.neg_z_eye))
        } else {
            p.inv_w
        }
    });
    let piece = Piece {
        scan: ScanTriangle::new(&snapped),
        origin: snapped[0],
        depth_plane: key_plane(
            snapped.map(|p| (p.x as f64, p.y as f64)),
            v.map(|p| p.unsnapped),
            depth,
            (snapped[0].x as f64, snapped[0].y as f64),
        ),
        // A channel with an infinite vertex value (infinite attenuation, clamp = false) is
        // that infinity wherever the vertex has weight: a constant, not a plane through
        // inf - inf = NaN (0 where +inf and -inf meet).
        varyings0: std::array::from_fn(|k| {
            let f = [varyings[0][k], varyings[1][k], varyings[2][k]];
            if f.iter().all(|v| v.is_finite()) {
                f[0]
            } else {
                let s: f64 = f.iter().filter(|v| !v.is_finite()).sum();
                if s.is_nan() { 0.0 } else { s }
            }
        }),
        varying_grad: std::array::from_fn(|k| {
            let f = [varyings[0][k], varyings[1][k], varyings[2][k]];
            if f.iter().all(|v| v.is_finite()) {
                scanline::gradient(&snapped, f)
            } else {
                (0.0, 0.0)
            }
        }),
        side,
        flat: flat.unwrap_or_default(),
    };
    scan_piece(ctx, fb, tri, &piece);
}

/// A piece ready for scan conversion: its edges and its planes (gradients per 1/256 px).
struct Piece {
    scan: ScanTriangle,
    origin: Snapped,
    /// Depth key plane ([`key_plane`]): d/dx, d/dy per 1/256 px, value at `origin`.
    depth_plane: [f64; 3],
    varyings0: Varyings,
    varying_grad: [(f64, f64); NV],
    side: Side,
    flat: DVec3,
}

impl Piece {
    /// The depth key at a sample (1/256 px): linear in the window, rounded to f32; smaller
    /// is nearer.
    fn depth_key(&self, ortho: bool, x: i64, y: i64) -> f32 {
        let d = self.key_at(x, y);
        if ortho { d as f32 } else { -(d as f32) }
    }

    /// The depth plane's value at a point (1/256 px): 1/w, or -z_eye (orthographic).
    fn key_at(&self, x: i64, y: i64) -> f64 {
        let [gx, gy, k] = self.depth_plane;
        k + gx * (x - self.origin.x) as f64 + gy * (y - self.origin.y) as f64
    }

    /// The AOVs (eye depth, unit shading normal) of the triangle at pixel (x, y) whose
    /// varyings at the centre are `at`: at the centre, or at sample `first` where the
    /// centre's point of the plane is behind the eye.
    fn aovs_at(
        &self,
        ctx: &Context,
        tri: &Triangle,
        at: &Varyings,
        (x, y): (i64, i64),
        first: usize,
    ) -> (f32, [f32; 3]) {
        let mut key = self.key_at(256 * x + 128, 256 * y + 128);
        let mut at = *at;
        let in_front = key > 0.0 && key.is_finite();
        if !ctx.ortho && !in_front {
            let (cx, cy) = ctx.offsets[first];
            key = self.key_at(256 * x + cx, 256 * y + cy);
            at = self.varyings_at(256 * x + cx, 256 * y + cy);
        }
        let depth = if ctx.ortho { key } else { 1.0 / key };
        let n = match ctx.scene.render.shading {
            Shading::Flat => tri.face_normal,
            Shading::Gouraud | Shading::Phong => {
                let n = DVec3::new(at[4], at[5], at[6]) / at[0];
                let len = n.length();
                if len > 0.0 && len.is_finite() {
                    n / len
                } else {
                    tri.face_normal
                }
            }
        };
        (
            depth as f32,
            Triangle::turn(self.side, n).as_vec3().to_array(),
        )
    }

    /// The varyings at the centre of pixel (column, row), from the plane equations.
    fn varyings_at_centre(&self, column: i64, row: i64) -> Varyings {
        self.varyings_at(256 * column + 128, 256 * row + 128)
    }

    /// The varyings at a point (1/256 px) from the plane equations.
    fn varyings_at(&self, x: i64, y: i64) -> Varyings {
        let (dx, dy) = ((x - self.origin.x) as f64, (y - self.origin.y) as f64);
        std::array::from_fn(|k| {
            self.varyings0[k] + self.varying_grad[k].0 * dx + self.varying_grad[k].1 * dy
        })
    }
}

/// Scan conversion of one piece: row by row, the spans of each sample position, depth per
/// sample, colour once per pixel where some sample wins.
fn scan_piece(ctx: &Context, fb: &mut Framebuffer, tri: &Triangle, piece: &Piece) {
    let scan = &piece.scan;
    let first_row = scan.y_min.div_euclid(256).max(0);
    let last_row = (scan.y_max - 1)
        .div_euclid(256)
        .min(i64::from(ctx.height) - 1);
    if first_row > last_row {
        return;
    }
    let width = i64::from(ctx.width);
    let ns = ctx.offsets.len();
    // Per-pixel steps of the varyings, and their value at the centre of column 0 of the
    // first row; then I(y + 1) = I(y) + dI/dy, I(x + 1) = I(x) + dI/dx.
    let step_x: Varyings = std::array::from_fn(|k| piece.varying_grad[k].0 * 256.0);
    let step_y: Varyings = std::array::from_fn(|k| piece.varying_grad[k].1 * 256.0);
    let mut row_start = piece.varyings_at_centre(0, first_row);
    let mut spans = vec![(0i64, 0i64); ns];
    for row in first_row..=last_row {
        let mut lo = width;
        let mut hi = 0;
        for (s, &(cx, cy)) in ctx.offsets.iter().enumerate() {
            let yc = 256 * row + cy;
            spans[s] = (0, 0);
            if yc < scan.y_min || yc >= scan.y_max {
                continue;
            }
            if let Some((a, b)) = scan.span(yc, cx) {
                let a = a.clamp(0, i128::from(width)) as i64;
                let b = b.clamp(0, i128::from(width)) as i64;
                if a < b {
                    spans[s] = (a, b);
                    lo = lo.min(a);
                    hi = hi.max(b);
                }
            }
        }
        if lo < hi {
            let mut at: Varyings = std::array::from_fn(|k| row_start[k] + step_x[k] * lo as f64);
            for x in lo..hi {
                let pixel = (row * width + x) as usize * ns;
                let mut won = [0usize; 16];
                let mut n_won = 0;
                for (s, &(cx, cy)) in ctx.offsets.iter().enumerate() {
                    let (a, b) = spans[s];
                    if x < a || x >= b {
                        continue;
                    }
                    let key = piece.depth_key(ctx.ortho, 256 * x + cx, 256 * row + cy);
                    if key < fb.depth[pixel + s] {
                        fb.depth[pixel + s] = key;
                        fb.owner[pixel + s] = tri.id;
                        won[n_won] = s;
                        n_won += 1;
                    }
                }
                if n_won > 0 {
                    let px = [x as u32, row as u32];
                    let colour = if at[0] > 0.0 && at[0].is_finite() {
                        shade(ctx, tri, piece, &at, px)
                    } else {
                        let (cx, cy) = ctx.offsets[won[0]];
                        let fallback = piece.varyings_at(256 * x + cx, 256 * row + cy);
                        shade(ctx, tri, piece, &fallback, px)
                    };
                    let c = colour.as_vec3().to_array();
                    for &s in &won[..n_won] {
                        fb.colour[pixel + s] = c;
                    }
                    if let Some(aov) = &mut fb.aov {
                        let (depth, n) = piece.aovs_at(ctx, tri, &at, (x, row), won[0]);
                        for &s in &won[..n_won] {
                            aov.depth[pixel + s] = depth;
                            aov.normal[pixel + s] = n;
                        }
                    }
                }
                for k in 0..NV {
                    at[k] += step_x[k];
                }
            }
        }
        for k in 0..NV {
            row_start[k] += step_y[k];
        }
    }
}

/// The colour of pixel (x, y) from its interpolated values.
fn shade(ctx: &Context, tri: &Triangle, piece: &Piece, at: &Varyings, pixel: [u32; 2]) -> DVec3 {
    let q = at[0];
    let attr = |k: usize| DVec3::new(at[k], at[k + 1], at[k + 2]) / q;
    match ctx.scene.render.shading {
        Shading::Flat => piece.flat,
        // Interpolated clamped colours stay in [0, 1] but for extrapolation and rounding.
        Shading::Gouraud => ctx.clamp(attr(1)),
        Shading::Phong => {
            let p = attr(1);
            let n = attr(4);
            let len = n.length();
            let n = if len > 0.0 && len.is_finite() {
                n / len
            } else {
                tri.face_normal
            };
            let n = Triangle::turn(piece.side, n);
            ctx.clamp(ctx.light(tri.material(piece.side), p, n, Some(pixel)))
        }
    }
}
