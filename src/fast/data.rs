//! The data that passes between the fast renderer's stages, in one place: every stage
//! imports what it takes and gives from here, so a stage imports only this, the shared
//! support modules and the stages before it. What each stage makes is built by that stage
//! (its `impl` blocks live there); the types and the constants that tie stages together
//! (chunk sizes, the tile size, outcodes, the fixed-point grid, setup ids) live here.

use glam::DVec3;

use crate::scene::{Mesh, Scene, Shading};

// ---- Scene geometry and its clusters (built once per scene) --------------------

/// Vertices per parallel job.
pub const VERTEX_CHUNK: usize = 4096;

/// One mesh's slice of the geometry.
#[derive(Clone, Copy, Debug)]
pub struct MeshRange {
    pub end_vertex: usize,
    pub first_triangle: usize,
    pub end_triangle: usize,
    pub material: u32,
    pub back_material: u32,
}

/// The scene's geometry in the fast path's layout, built once per scene.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// World positions, f64 (exact transform), padded by 8 lanes.
    pub px: Vec<f64>,
    pub py: Vec<f64>,
    pub pz: Vec<f64>,
    /// World positions and unit normals, f32 (lighting), padded by 8 lanes.
    pub wx: Vec<f32>,
    pub wy: Vec<f32>,
    pub wz: Vec<f32>,
    pub nx: Vec<f32>,
    pub ny: Vec<f32>,
    pub nz: Vec<f32>,
    /// Triangles with global vertex indices, in submission order.
    pub triangles: Vec<[u32; 3]>,
    pub meshes: Vec<MeshRange>,
    pub vertex_count: usize,
}

impl Geometry {
    /// The scene's meshes in one vertex array (padded by 8 lanes) and one triangle list.
    pub fn new(scene: &Scene) -> Geometry {
        let mut g = Geometry::default();
        for mesh in &scene.meshes {
            let base = g.vertex_count as u32;
            let first_triangle = g.triangles.len();
            g.vertex_count += mesh.positions.len();
            g.triangles
                .extend(mesh.triangles.iter().map(|t| t.map(|i| i + base)));
            g.meshes.push(MeshRange {
                end_vertex: g.vertex_count,
                first_triangle,
                end_triangle: g.triangles.len(),
                material: mesh.material,
                back_material: mesh.back_material,
            });
        }
        let n = g.vertex_count + 8;
        for v in [&mut g.px, &mut g.py, &mut g.pz] {
            v.resize(n, 0.0);
        }
        for v in [
            &mut g.wx, &mut g.wy, &mut g.wz, &mut g.nx, &mut g.ny, &mut g.nz,
        ] {
            v.resize(n, 0.0);
        }
        let mut start = 0;
        for mesh in &scene.meshes {
            g.write_vertices(start, mesh);
            start += mesh.positions.len();
        }
        g
    }

    /// Writes `mesh`'s positions (f64 and f32) and normals (f32) from global vertex
    /// `start` on: building the geometry, and a prepared scene's moved mesh.
    pub fn write_vertices(&mut self, start: usize, mesh: &Mesh) {
        for (k, (p, n)) in mesh.positions.iter().zip(&mesh.normals).enumerate() {
            let v = start + k;
            (self.px[v], self.py[v], self.pz[v]) = (p.x, p.y, p.z);
            (self.wx[v], self.wy[v], self.wz[v]) = (p.x as f32, p.y as f32, p.z as f32);
            (self.nx[v], self.ny[v], self.nz[v]) = (n.x as f32, n.y as f32, n.z as f32);
        }
    }

    /// The mesh that owns global triangle `t`.
    pub fn mesh_of_triangle(&self, t: usize) -> &MeshRange {
        let i = self.meshes.partition_point(|m| m.end_triangle <= t);
        &self.meshes[i]
    }
}

/// At most this many triangles per cluster.
pub const CLUSTER_TRIANGLES: usize = 128;

/// One run of consecutive triangles of one mesh, within one chunk of triangles.
#[derive(Clone, Copy, Debug)]
pub struct Cluster {
    pub first_triangle: u32,
    pub end_triangle: u32,
    /// Global vertex range its triangles use: [first_vertex, end_vertex).
    pub first_vertex: u32,
    pub end_vertex: u32,
    /// World-space box of its vertices: centre and half extents (rounded outwards).
    pub center: DVec3,
    pub half: DVec3,
    /// Normal cone (unit axis, cosine and sine of the half angle), for facing culling;
    /// `min_area2 > 0` only where every triangle has a reliable normal.
    pub axis: DVec3,
    pub cone_cos: f64,
    pub cone_sin: f64,
    /// Smallest |(p1 - p0) x (p2 - p0)| (twice the area) and longest edge of its triangles.
    pub min_area2: f64,
    pub max_edge: f64,
}

/// The clusters of a scene, built once ([`Clusters::new`]).
#[derive(Clone, Debug, Default)]
pub struct Clusters {
    /// In submission order.
    pub list: Vec<Cluster>,
    /// Binner chunk `c` holds clusters `chunk_first[c] .. chunk_first[c + 1]`.
    pub chunk_first: Vec<u32>,
    /// Vertex chunk `k` ([`VERTEX_CHUNK`] vertices) is used by the clusters
    /// `vchunk_list[vchunk_first[k] .. vchunk_first[k + 1]]`.
    pub vchunk_first: Vec<u32>,
    pub vchunk_list: Vec<u32>,
    /// Boxes of clusters `GROUP k .. GROUP (k + 1)`: (centre, half extents).
    pub groups: Vec<(DVec3, DVec3)>,
    /// Whether cones were built (the scene culls a side).
    pub cones: bool,
}

/// Per-frame counts of the classification.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CullStats {
    /// Clusters classified.
    pub clusters: usize,
    /// Clusters dropped as outside the frustum, and as facing the culled way.
    pub outside: usize,
    /// Dropped as facing the culled way.
    pub facing: usize,
}

// ---- Vertex stage output ---------------------------------------------------------

/// Cluster culling's verdict for the vertex stage: the clusters and which are visible.
#[derive(Clone, Copy)]
pub struct Needed<'a> {
    pub clusters: &'a Clusters,
    pub visible: &'a [u8],
}

/// Which vertices of one [`VERTEX_CHUNK`] the visible clusters use, one bit each (bit `i % 64` of
/// word `i / 64`, relative to the chunk's first vertex).
pub type ChunkMask = [u64; VERTEX_CHUNK / 64];

impl Needed<'_> {
    /// The vertices of chunk `c` (first vertex `start`, `len` of them) that visible
    /// clusters use: `None` when there are none, all of them (`Some(None)`) when no
    /// cluster that uses the chunk is culled.
    pub fn mask(&self, c: usize, start: usize, len: usize) -> Option<Option<ChunkMask>> {
        let k = self.clusters;
        let (a, b) = (k.vchunk_first[c] as usize, k.vchunk_first[c + 1] as usize);
        let users = &k.vchunk_list[a..b];
        if users.iter().all(|&i| self.visible[i as usize] != 0) {
            return Some(None);
        }
        let mut mask = [0u64; VERTEX_CHUNK / 64];
        let mut any = false;
        for &i in users {
            if self.visible[i as usize] == 0 {
                continue;
            }
            let cl = &k.list[i as usize];
            let lo = (cl.first_vertex as usize).max(start) - start;
            let hi = (cl.end_vertex as usize).min(start + len) - start;
            if lo < hi {
                set_bits(&mut mask, lo, hi);
                any = true;
            }
        }
        any.then_some(Some(mask))
    }
}

/// Sets bits lo .. hi.
fn set_bits(mask: &mut ChunkMask, lo: usize, hi: usize) {
    let (wa, wb) = (lo / 64, (hi - 1) / 64);
    for (w, word) in mask.iter_mut().enumerate().take(wb + 1).skip(wa) {
        let from = if w == wa { lo % 64 } else { 0 };
        let to = if w == wb { (hi - 1) % 64 + 1 } else { 64 };
        let bits = if to - from == 64 {
            u64::MAX
        } else {
            ((1u64 << (to - from)) - 1) << from
        };
        *word |= bits;
    }
}

/// A transformed vertex.
#[derive(Clone, Copy, Debug, Default)]
pub struct VertexOut {
    pub clip: [f64; 4],
    /// Window position snapped to 1/256 pixel, in 1/256 pixel units (integer-valued).
    pub sx: f64,
    pub sy: f64,
    /// `sx`, `sy` as integers (clamped to +-2^52; converted once per vertex, not per
    /// triangle).
    pub ix: i64,
    pub iy: i64,
    /// The window position before snapping, in 1/256 pixel units (the depth plane's,
    /// [`crate::scene::camera::key_plane`]).
    pub ux: f64,
    pub uy: f64,
    /// Depth key, larger is nearer: 1/w (perspective) or z_eye (orthographic).
    pub key: f64,
    /// [`outcode`] of `clip`.
    pub code: u8,
}

/// Per-frame vertex stage output, reused across frames.
#[derive(Clone, Debug, Default)]
pub struct VertexBuffers {
    pub verts: Vec<VertexOut>,
    /// Gouraud: lit (and, when clamping, clamped) colour per vertex, front and back.
    pub front: Vec<[f32; 4]>,
    pub back: Vec<[f32; 4]>,
}

pub(crate) use crate::scene::camera::GUARD_BAND;

/// Outcode bits: behind the near plane, beyond the far plane, outside the guard band.
pub const NEAR: u8 = 1;
pub const FAR: u8 = 2;
pub const GUARD: u8 = 4;

/// Where a vertex lies against the near and far planes and the guard band.
#[inline]
pub fn outcode(clip: &[f64; 4]) -> u8 {
    let (x, y, z, w) = (clip[0], clip[1], clip[2], clip[3]);
    let g = GUARD_BAND * w;
    let far_out = !(x.abs() <= g && y.abs() <= g);
    u8::from(z < -w) | (u8::from(z > w) << 1) | (u8::from(far_out) << 2)
}

/// A vertex with everything the later stages interpolate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClipVertex {
    pub clip: [f64; 4],
    /// Orthographic depth key (z_eye), affine along an edge.
    pub key: f64,
    pub pos: [f32; 3],
    pub normal: [f32; 3],
    pub front: [f32; 3],
    pub back: [f32; 3],
}

/// Scratch polygons, reused.
#[derive(Clone, Debug, Default)]
pub struct Clipper {
    /// Scratch polygons the clipper alternates between.
    pub a: Vec<ClipVertex>,
    pub b: Vec<ClipVertex>,
}

// ---- Setup and binning -----------------------------------------------------------

/// A snapped window coordinate (integer-valued f64, 1/256 pixel) as an integer, clamped to
/// +-2^52 (setup drops anything that far; the guard band keeps real geometry within 2^47).
#[inline]
pub fn to_fixed(v: f64) -> i64 {
    const LIM: f64 = 4_503_599_627_370_496.0; // 2^52
    v.clamp(-LIM, LIM) as i64
}

/// Triangles whose bounding box is at most this many 1/256-pixel units on a side (32768
/// pixels) use 32-bit edge steps: inside a 64-pixel tile an edge crossing it then stays
/// below 2^31. Larger ones (rare) take the exact 128-bit path.
pub const SMALL_EXTENT: i64 = 1 << 23;

/// What setup's classification (`setup::classify`) knows of a triangle it keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Class {
    /// Counter-clockwise on screen.
    pub front: bool,
    /// The inclusive pixel box [x0, y0, x1, y1], in the window.
    pub bounds: [i32; 4],
    /// Within [`SMALL_EXTENT`] on both axes: 32-bit edge steps.
    pub small: bool,
}

/// Edge data for the rare triangles beyond [`SMALL_EXTENT`].
#[derive(Clone, Copy, Debug, Default)]
pub struct BigEdges {
    pub ga: [i64; 3],
    pub gb: [i64; 3],
    /// t - E(centre of pixel 0,0)
    pub base: [i128; 3],
}

/// One rasterizable triangle.
#[derive(Clone, Copy, Debug, Default)]
pub struct TriSetup {
    pub ga: [i32; 3],
    pub gb: [i32; 3],
    /// t - E(centre of pixel 0,0), per edge.
    pub base: [i64; 3],
    /// Inclusive pixel bounds, clamped to the window.
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
    /// Index into the chunk's [`BigEdges`], or u32::MAX for the 32-bit path.
    pub big: u32,
    /// Global submission index of the source triangle.
    pub id: u32,
    /// Material to light with (back material for a two-sided back face).
    pub material: u32,
    /// Back-facing and lit with -N (two-sided).
    pub flip: bool,
    /// Reference point of the attribute planes: the top-left corner of pixel (x0, y0).
    pub rx: f32,
    pub ry: f32,
    /// Depth key plane (d/dx, d/dy per pixel, value at the top-left corner of pixel
    /// (x0, y0)), in f64 ([`crate::scene::camera::key_plane`]); larger is nearer.
    pub depth: [f64; 3],
}

/// The attribute planes a triangle keeps (`plane_stride` per triangle), by shading mode:
/// - flat: [centroid, face normal] at setup, replaced by [colour, -] once lit;
/// - Gouraud: q, r, g, b (perspective: q = 1/w and colour / w; else q = 1 and colour);
/// - Phong: q, normal (3), position (3), face normal (constant).
pub const fn plane_stride(shading: Shading) -> usize {
    match shading {
        Shading::Flat => 2,
        Shading::Gouraud => 4,
        Shading::Phong => 8,
    }
}

/// Source triangles per chunk: with clipping's fans (at most 3 pieces each) a chunk's
/// setups stay below 2^16, so an id is (chunk << 16 | index).
pub const CHUNK_TRIANGLES: usize = 1 << 14;

/// One chunk's setups, planes and tile lists, reused across frames.
#[derive(Clone, Debug, Default)]
pub struct SetupChunk {
    pub tris: Vec<TriSetup>,
    pub planes: Vec<[f32; 3]>,
    pub big: Vec<BigEdges>,
    pub bins: Vec<Vec<u32>>,
    /// (tile, setup index) for every tile that a setup's pixel box holds whole: the
    /// candidates for the tile's occluder (see `render`).
    pub large: Vec<(u32, u32)>,
    /// (tile, setup index) for every tile where a setup's box is large enough for the
    /// coarse depth test ([`uses_coarse`]).
    pub coarse: Vec<(u32, u32)>,
    pub clipper: Clipper,
}

// ---- Raster: tiles and the visibility buffer --------------------------------------

/// Tile edge in pixels (a power of two). 64: a tile's depth and id buffers (32 KiB at one
/// sample) stay in L1/L2 while each triangle of its bin is drawn, and bins stay short.
pub const TILE_SHIFT: u32 = 6;
pub const TILE: usize = 1 << TILE_SHIFT;

/// Entries from one sample plane of a tile's visibility buffer to the next: a tile plus
/// two cache lines, so that the planes' same pixels fall in different L1 sets (planes
/// 16 KiB apart all met in one set, which the one-pass drawing of every plane thrashed).
pub const PLANE: usize = TILE * TILE + 32;

/// A tile's place in the window.
#[derive(Clone, Copy, Debug)]
pub struct TileRect {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

/// Blocks (8x8 pixels) per tile side.
pub const BLOCKS: usize = TILE / 8;

/// Per-sample visibility of one tile, sample-major: index `(s * TILE + y) * TILE + x`.
#[derive(Clone, Debug, Default)]
pub struct Visibility {
    pub depth: Vec<f32>,
    /// Encoded setup index ([`encode`]) or [`NONE`].
    pub ids: Vec<u32>,
    /// Tile rows [lo, hi) drawn into since the last clear.
    pub rows: (u32, u32),
    /// The coarse depth bound: with `coarse`, per sample plane and 8x8 block of the tile
    /// (index `s * 64 + (y / 8) * 8 + x / 8`), a key no stored key of the block is below
    /// (-inf until one triangle has covered the whole block). Stored keys only grow, so a
    /// floor stays true as more is drawn; a triangle covering the block raises it to the
    /// least key that triangle has there. A triangle whose keys over a block are all at or
    /// below the floor cannot win a sample there (the depth test is strict).
    pub coarse: bool,
    pub floor: Vec<f32>,
    /// Per sample plane, the blocks whose floor is above -inf.
    pub floored: Vec<u64>,
    /// The tile's last triangle (encoded id) that uses the coarse test; the ones before it
    /// raise floors for it (0: none do).
    pub raise_before: u32,
}

impl Visibility {
    /// Makes every sample empty again. Only the rows the last tile drew into are reset
    /// (the buffer stays clean outside them), so a tile that a few small triangles touch
    /// costs little. Inlined, so that its fills are vectorized at the caller's SIMD level
    /// (the tile job's; out of line they ran on SSE2 in a baseline build).
    #[inline(always)]
    pub fn clear(&mut self, samples: usize) {
        let n = PLANE * samples;
        if self.depth.len() != n {
            self.depth.clear();
            self.depth.resize(n, f32::NEG_INFINITY);
            self.ids.clear();
            self.ids.resize(n, NONE);
        } else if self.rows.0 < self.rows.1 {
            let (lo, hi) = (self.rows.0 as usize * TILE, self.rows.1 as usize * TILE);
            for s in 0..samples {
                let plane = s * PLANE;
                self.depth[plane + lo..plane + hi].fill(f32::NEG_INFINITY);
                self.ids[plane + lo..plane + hi].fill(NONE);
            }
        }
        self.rows = (TILE as u32, 0);
        // Every sample is empty again.
        self.floor.clear();
        self.floor
            .resize(BLOCKS * BLOCKS * samples, f32::NEG_INFINITY);
        self.floored.clear();
        self.floored.resize(samples, 0);
    }

    /// The tile rows that may hold fragments: [lo, hi).
    pub fn dirty_rows(&self) -> (usize, usize) {
        (self.rows.0 as usize, self.rows.1 as usize)
    }
}

/// A triangle uses the coarse depth bound where its box in a tile has at least this many
/// pixels (and 16 on each side): below, the tests per block would cost more than the
/// groups they can skip.
const COARSE_MIN_PIXELS: i32 = 2048;

/// Whether a triangle whose box in a tile is `w` x `h` pixels uses the coarse depth test.
#[inline(always)]
pub fn uses_coarse(w: i32, h: i32) -> bool {
    w >= 16 && h >= 16 && w * h >= COARSE_MIN_PIXELS
}

/// No triangle: the id of an empty sample.
pub const NONE: u32 = u32::MAX;

/// Encodes (chunk, index within chunk) into one id.
#[inline]
pub fn encode(chunk: usize, index: u32) -> u32 {
    ((chunk as u32) << 16) | index
}

/// The (chunk, index within chunk) of an id.
#[inline]
pub fn decode(id: u32) -> (usize, usize) {
    ((id >> 16) as usize, (id & 0xffff) as usize)
}

// ---- Sample pattern --------------------------------------------------------------

/// A frame's sample offsets from the pixel centre, the scene format's one table
/// ([`crate::scene::sample_offsets`]) in the units the stages use: 1/256 pixel (the unit
/// of snapped positions, for the raster) and pixels (for shading). Fixed arrays, so a
/// frame allocates nothing.
#[derive(Clone, Copy, Debug)]
pub struct SampleOffsets {
    count: usize,
    subpixel: [(i32, i32); 16],
    pixels: [(f32, f32); 16],
}

impl SampleOffsets {
    /// The pattern of `samples` per pixel (1, 4, 8 or 16; anything else: the centre).
    pub fn new(samples: u32) -> SampleOffsets {
        let table = crate::scene::sample_offsets(samples).unwrap_or(&[(0, 0)]);
        let mut o = SampleOffsets {
            count: table.len(),
            subpixel: [(0, 0); 16],
            pixels: [(0.0, 0.0); 16],
        };
        for (k, &(x, y)) in table.iter().enumerate() {
            o.subpixel[k] = (x * 16, y * 16);
            o.pixels[k] = (x as f32 / 16.0, y as f32 / 16.0);
        }
        o
    }

    /// The offsets in 1/256 pixel, one per sample.
    pub fn subpixel(&self) -> &[(i32, i32)] {
        &self.subpixel[..self.count]
    }

    /// Sample `s`'s offset in pixels.
    pub fn pixel(&self, s: usize) -> (f32, f32) {
        self.pixels[s]
    }
}

/// One tile row's scratch, reused across frames.
#[derive(Clone, Debug, Default)]
pub struct TileScratch {
    pub vis: Visibility,
    /// The debug coverage counts of a tile (as `Visibility`'s planes), when counting.
    pub counts: Vec<u32>,
}

// ---- AOVs: per pixel beside the colour ---------------------------------------------

/// The AOV buffers of a frame's region, or of one row of tiles' slice of it: per pixel,
/// row-major over the region's width, each only where the caller asked for it
/// ([`crate::Dest::depth`] and the rest).
#[derive(Default)]
pub struct AovRows<'a> {
    /// Eye-space depth, one value a pixel.
    pub depth: Option<&'a mut [f32]>,
    /// World-space unit shading normal, three values a pixel.
    pub normals: Option<&'a mut [f32]>,
    /// The mesh's index in the scene, one a pixel.
    pub mesh_ids: Option<&'a mut [u32]>,
    /// The triangle's index in its mesh, one a pixel.
    pub triangle_ids: Option<&'a mut [u32]>,
}

impl AovRows<'_> {
    /// Whether any AOV is asked for.
    pub fn any(&self) -> bool {
        self.depth.is_some()
            || self.normals.is_some()
            || self.mesh_ids.is_some()
            || self.triangle_ids.is_some()
    }
}
