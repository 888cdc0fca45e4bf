//! The fast renderer: drives the stages (vertex -> clip/setup/bin -> raster -> shade ->
//! framebuffer) on its own thread pool and keeps every buffer between frames, so a
//! second frame of the same scene allocates nothing.

// Shared by the stages: SIMD lanes, the data passed between stages, the frame's inputs to
// them, the shadow rays, and the lighting kernel's data and its 8-lane evaluation (used by
// vertex, setup and shade).
mod data;
mod frame;
mod kernel;
mod lanes;
mod light;
mod shadow;
mod simd;

// The stages, in frame order.
mod binner;
mod clip;
mod cull;
mod framebuffer;
mod plan;
mod raster;
mod setup;
mod shade;
mod tile;
mod vertex;

// The tile stages again for the AVX2/FMA level, where the build lacks it; in other
// builds a stand-in that is never available.
#[cfg(all(
    target_arch = "x86_64",
    not(all(target_feature = "avx2", target_feature = "fma"))
))]
mod avx2;
#[cfg(not(all(
    target_arch = "x86_64",
    not(all(target_feature = "avx2", target_feature = "fma"))
)))]
mod avx2 {
    pub(super) use super::{binner, tile, vertex};
    pub fn available() -> bool {
        false
    }
}

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::lighting::Lighting;
use crate::output::{Frame, Image, NO_TRIANGLE, Rgba8Image};
use crate::progress::{Progress, ProgressFn};
use crate::region::Region;
use crate::scene::{Camera, Cull, Encoding, Light, Material, Mesh, Scene, Shading, validate};
use crate::{Error, Result, memory};
use data::{
    CHUNK_TRIANGLES, Clusters, Geometry, Needed, PLANE, SampleOffsets, SetupChunk, TILE,
    TILE_SHIFT, TileRect, TileScratch, VertexBuffers, encode,
};
use frame::{BinParams, SetupParams, ShadeParams, TileJob, VertexParams};
use framebuffer::swap_red_blue;
use kernel::{LightKernel, MaterialF32};
use plan::Plan;
use shadow::Shadows;

pub use data::CullStats;
pub use data::Target;
pub use framebuffer::Pixel;

/// The door for the project's own tests and benches ([`crate::internals`]).
pub mod internals {
    pub use super::kernel::features;
    pub use super::plan::{Plan, Variant, ablation_variants};
}

pub use plan::Culling;

/// A scene in the fast path's layout, built once and reused for every frame. Between
/// frames its camera, lights, materials and mesh positions and normals may change, one by
/// one through the setters or all at once from a scene of the same shape
/// ([`Prepared::update`], what an animation's frames are). Each change is checked as
/// [`Scene::validate`] checks it (on an error nothing changes) and recomputes only what
/// depends on it; the next frame is exactly (byte for byte) the frame of the scene so
/// changed, prepared afresh. What each recomputes:
///
/// | change | recomputed | allocates |
/// |---|---|---|
/// | [`Prepared::set_camera`] | the lighting's eye and view axis (a few numbers; each frame derives its view from the camera anyway) | nothing |
/// | [`Prepared::set_lights`] | the lighting's light samples (an area light's too), every material's f32 form (the lights' ambient is folded in) and the plan's kernel; with shadows, the shadow BVH when the first light comes or the last goes | nothing for as many lights as before |
/// | [`Prepared::set_material`] | every material's f32 form and the plan's kernel | nothing |
/// | [`Prepared::set_mesh`] | that mesh's vertices in the geometry arrays, the clusters and their bounds, the plan's culling line, and with shadows the shadow BVH | the clusters and the BVH |
/// | [`Prepared::update`] | each of the above for what differs from the frames' current values (the ambient as a light change) | as the setters |
///
/// What stays the scene's: the output (size, samples, encoding, background), the
/// `[render]` switches, the projection kind, and each mesh's vertex count, triangles and
/// materials.
pub struct Prepared<'a> {
    /// The scene this was prepared from: its output, switches and mesh topology hold.
    pub(crate) scene: &'a Scene,
    /// The camera the frames use: the scene's, or the last [`Prepared::set_camera`].
    pub(crate) camera: Camera,
    /// The lights the frames use, as given (the scene's, or the last change).
    lights: Vec<Light>,
    /// The materials the frames use, as given; `materials` is their f32 form.
    coefficients: Vec<Material>,
    pub(crate) geometry: Geometry,
    pub(crate) lighting: Lighting,
    pub(crate) materials: Vec<MaterialF32>,
    /// The shadow-ray BVH, when the scene asks for shadows and has lights.
    pub(crate) shadows: Option<Shadows>,
    /// The triangles' clusters with their bounds, for culling.
    pub(crate) clusters: Clusters,
    /// What the frames run (kernel, interpolation steps, culling); see [`plan`].
    pub(crate) plan: Plan,
}

/// An [`Error::InvalidScene`] at `key` for a change a prepared scene does not take.
fn keeps(key: impl Into<String>, what: &str) -> Error {
    Error::InvalidScene {
        key: key.into(),
        message: format!(
            "a prepared scene keeps {what}; prepare the changed scene again (Prepared::new)"
        ),
    }
}

impl<'a> Prepared<'a> {
    /// The scene this was prepared from, as it was (the frames use [`Prepared::camera`],
    /// [`Prepared::lights`], [`Prepared::materials`] and the meshes as last set).
    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// The camera the next frame uses.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The lights the next frame uses.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// The materials the next frame uses (indexed as `Scene::materials`).
    pub fn materials(&self) -> &[Material] {
        &self.coefficients
    }

    /// Moves the camera for the next frames: checked as [`Scene::validate`] checks a
    /// scene's camera (an [`Error::InvalidScene`] naming `camera.KEY`), then only what
    /// depends on it is recomputed (the eye and view axis of the lighting, a few
    /// numbers); geometry, clusters, the shadow BVH and the plan are kept. The projection
    /// kind (perspective or orthographic) is part of the plan and must stay the scene's;
    /// the frame is exactly the frame of the scene with this camera.
    pub fn set_camera(&mut self, camera: Camera) -> Result<()> {
        self.check_camera(&camera)?;
        self.lighting.set_camera(&camera);
        self.camera = camera;
        Ok(())
    }

    fn check_camera(&self, camera: &Camera) -> Result<()> {
        if camera.is_orthographic() != self.scene.camera.is_orthographic() {
            return Err(keeps(
                "camera",
                "its projection kind (perspective or orthographic)",
            ));
        }
        let o = &self.scene.output;
        crate::scene::validate::validate_camera(camera, o.width, o.height)
    }

    /// Takes `lights` for the next frames, in place of the scene's (positions, directions,
    /// colours, attenuation, spots, areas; as many as wanted): each checked as
    /// [`Scene::validate`] checks `light[i]`. The lighting, the materials' folded ambient
    /// and the plan's kernel are recomputed (a light gaining a specular colour or a spot
    /// gets the kernel that has those terms); with shadows asked, the shadow BVH is built
    /// when the first light comes and dropped with the last. The same number of lights
    /// (area samples included) as before allocates nothing. On an error nothing changes.
    pub fn set_lights(&mut self, lights: &[Light]) -> Result<()> {
        for (i, l) in lights.iter().enumerate() {
            validate::validate_light(&validate::Indexed("light", i), l)?;
        }
        self.lights.clear();
        self.lights.extend_from_slice(lights);
        self.lighting.set_lights(&self.lights);
        self.relight();
        Ok(())
    }

    /// Takes `material` for material `index` (an index of `Scene::materials`) for the next
    /// frames: checked as [`Scene::validate`] checks `material[index]` (an index past the
    /// list is an error too); the plan's kernel is recomputed. Allocates nothing. On an
    /// error nothing changes.
    pub fn set_material(&mut self, index: usize, material: Material) -> Result<()> {
        self.check_material(index, &material)?;
        self.coefficients[index] = material;
        self.relight();
        Ok(())
    }

    fn check_material(&self, index: usize, material: &Material) -> Result<()> {
        let n = self.coefficients.len();
        if index >= n {
            return Err(Error::InvalidScene {
                key: validate::Indexed("material", index).to_string(),
                message: format!(
                    "the scene has {n} materials; use an index below {n} (a prepared scene \
                     keeps its number of materials)"
                ),
            });
        }
        validate::validate_material(&validate::Indexed("material", index), material)
    }

    /// Takes `mesh`'s positions, normals and triangles for mesh `index` (of
    /// `Scene::meshes`) for the next frames: a mesh moved, turned or scaled (built again
    /// from its `[[mesh]]` with the new transform, or changed in code; a mirroring scale
    /// reverses the triangles' winding). It must have the scene's mesh's vertex count,
    /// triangle count and materials, and is checked as [`Scene::validate`] checks
    /// `mesh[index]`. The clusters' bounds and, with shadows, the shadow BVH are rebuilt
    /// (which allocates). On an error nothing changes.
    pub fn set_mesh(&mut self, index: usize, mesh: &Mesh) -> Result<()> {
        self.check_mesh(index, mesh)?;
        self.write_mesh(index, mesh);
        self.rebuild_bounds();
        Ok(())
    }

    fn check_mesh(&self, index: usize, mesh: &Mesh) -> Result<()> {
        if index < self.geometry.meshes.len() {
            let key = validate::Indexed("mesh", index);
            validate::validate_mesh(&key, mesh, self.coefficients.len())?;
        }
        self.check_shape(index, mesh)
    }

    /// That mesh `index` exists and `mesh` has its triangles, vertex count and materials.
    fn check_shape(&self, index: usize, mesh: &Mesh) -> Result<()> {
        let key = || validate::Indexed("mesh", index).to_string();
        let Some(range) = self.mesh_range(index) else {
            return Err(keeps(
                key(),
                &format!("its {} meshes", self.geometry.meshes.len()),
            ));
        };
        let r = &self.geometry.meshes[index];
        if mesh.positions.len() != range.len()
            || mesh.triangles.len() != r.end_triangle - r.first_triangle
            || (mesh.material, mesh.back_material) != (r.material, r.back_material)
        {
            return Err(keeps(
                key(),
                "each mesh's vertex count, triangle count and materials (positions, \
                 normals and the triangles' vertices change)",
            ));
        }
        Ok(())
    }

    /// The global vertex range of mesh `index`, if there is one.
    fn mesh_range(&self, index: usize) -> Option<std::ops::Range<usize>> {
        let m = &self.geometry.meshes;
        let end = m.get(index)?.end_vertex;
        Some(index.checked_sub(1).map_or(0, |i| m[i].end_vertex)..end)
    }

    /// Whether mesh `index`'s positions, normals or triangles (as the frames use them)
    /// differ from `mesh`'s (of the same shape).
    fn mesh_differs(&self, index: usize, mesh: &Mesh) -> bool {
        let (g, start) = (
            &self.geometry,
            self.mesh_range(index).map_or(0, |r| r.start),
        );
        let r = &g.meshes[index];
        let offset = |t: &[u32; 3]| t.map(|i| i + start as u32);
        mesh.triangles
            .iter()
            .zip(&g.triangles[r.first_triangle..r.end_triangle])
            .any(|(t, g)| offset(t) != *g)
            || mesh
                .positions
                .iter()
                .zip(&mesh.normals)
                .enumerate()
                .any(|(k, (p, n))| {
                    let v = start + k;
                    [p.x, p.y, p.z] != [g.px[v], g.py[v], g.pz[v]]
                        || [n.x as f32, n.y as f32, n.z as f32] != [g.nx[v], g.ny[v], g.nz[v]]
                })
    }

    /// Writes mesh `index`'s positions, normals and triangles (checked) into the
    /// geometry, as [`Geometry::new`] does.
    fn write_mesh(&mut self, index: usize, mesh: &Mesh) {
        let start = self.mesh_range(index).map_or(0, |r| r.start);
        let g = &mut self.geometry;
        g.write_vertices(start, mesh);
        let first = g.meshes[index].first_triangle;
        for (dst, t) in g.triangles[first..].iter_mut().zip(&mesh.triangles) {
            *dst = t.map(|i| i + start as u32);
        }
    }

    /// The clusters, their count in the plan and the shadow BVH, after meshes moved.
    fn rebuild_bounds(&mut self) {
        let cull = self.scene.render.cull;
        self.clusters = Clusters::new(&self.geometry, cull);
        let tris = self.geometry.triangles.len();
        self.plan
            .describe_culling(self.clusters.list.len(), tris, cull);
        if self.shadows.is_some() {
            self.shadows = Some(Shadows::new(&self.geometry));
        }
    }

    /// After lights or materials changed: the materials' f32 form (with the lights'
    /// folded ambient), the plan's kernel, and whether there are shadows to cast.
    fn relight(&mut self) {
        let ambient = self.lighting.ambient + kernel::folded_ambient(&self.lighting);
        for (f, m) in self.materials.iter_mut().zip(&self.coefficients) {
            *f = MaterialF32::new(m, ambient);
        }
        self.plan
            .relight(self.scene, &self.lights, &self.lighting, &self.materials);
        let wants = self.scene.render.shadows && !self.lights.is_empty();
        if wants != self.shadows.is_some() {
            self.shadows = wants.then(|| Shadows::new(&self.geometry));
        }
    }

    /// Takes every per-frame value of `scene` (an animation's frame, or the prepared
    /// scene changed in code) that differs from what the frames use now: its camera,
    /// ambient, lights, materials and meshes' positions, normals and triangles, each
    /// recomputing only what depends on it, as the setters above do. `scene` is checked
    /// first ([`Scene::validate`]) and must have the prepared scene's shape: the same
    /// output, `[render]` switches, projection kind, number of materials and meshes, and
    /// each mesh's vertex count, triangle count and materials (else an
    /// [`Error::InvalidScene`] naming what differs). On an error nothing changes. The next
    /// frame is then the frame of `scene` prepared afresh, byte for byte. Costs a pass
    /// over the scene's meshes (checks and comparison) besides what changed.
    pub fn update(&mut self, scene: &Scene) -> Result<()> {
        scene.validate()?;
        let base = self.scene;
        if scene.output != base.output {
            return Err(keeps(
                "output",
                "its [output] (size, samples, encoding, background)",
            ));
        }
        if scene.render != base.render {
            return Err(keeps("render", "its [render] switches"));
        }
        if scene.materials.len() != self.coefficients.len() {
            return Err(keeps(
                "material",
                &format!("its number of materials ({})", self.coefficients.len()),
            ));
        }
        if scene.meshes.len() != self.geometry.meshes.len() {
            return Err(keeps(
                "mesh",
                &format!("its number of meshes ({})", self.geometry.meshes.len()),
            ));
        }
        self.check_camera(&scene.camera)?;
        let mut moved = false;
        for (i, m) in scene.meshes.iter().enumerate() {
            self.check_shape(i, m)?;
            moved |= self.mesh_differs(i, m);
        }
        // Checked: from here nothing fails.
        self.lighting.set_camera(&scene.camera);
        self.camera = scene.camera;
        let relit = scene.ambient != self.lighting.ambient
            || scene.lights != self.lights
            || scene.materials != self.coefficients;
        if relit {
            self.lighting.ambient = scene.ambient;
            self.lights.clone_from(&scene.lights);
            self.lighting.set_lights(&self.lights);
            self.coefficients.clone_from(&scene.materials);
            self.relight();
        }
        if moved {
            for (i, m) in scene.meshes.iter().enumerate() {
                if self.mesh_differs(i, m) {
                    self.write_mesh(i, m);
                }
            }
            self.rebuild_bounds();
        }
        Ok(())
    }

    /// What the plan decided for this scene, one line per decision (`render --explain`).
    pub fn explain(&self) -> String {
        self.plan.explain()
    }

    /// The culls the frames run; both on by default. Turning one off changes no byte of
    /// the image, only the time (for measurement).
    pub fn set_culling(&mut self, culling: Culling) {
        self.plan.culling = culling;
    }

    /// The plan, for the project's tests and benches ([`crate::internals`]).
    #[doc(hidden)]
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The plan, to change, for ablation ([`crate::internals::ablation_variants`]).
    #[doc(hidden)]
    pub fn plan_mut(&mut self) -> &mut Plan {
        &mut self.plan
    }

    /// Prepares `scene` for the fast renderer: checks it ([`Scene::validate`] and the
    /// renderer's triangle limit), then builds its geometry, clusters, lighting, plan and
    /// shadow BVH.
    pub fn new(scene: &'a Scene) -> Result<Prepared<'a>> {
        scene.validate()?;
        let tris = scene.triangle_count();
        if tris.div_ceil(CHUNK_TRIANGLES) >= 0xffff {
            return Err(Error::Size {
                key: String::from("triangles"),
                message: format!(
                    "{tris} triangles; the fast renderer takes at most {} per scene, draw fewer",
                    (0xffff - 1) * CHUNK_TRIANGLES
                ),
            });
        }
        let lighting = Lighting::new(scene);
        let ambient = scene.ambient + kernel::folded_ambient(&lighting);
        let materials: Vec<MaterialF32> = scene
            .materials
            .iter()
            .map(|m| MaterialF32::new(m, ambient))
            .collect();
        let geometry = Geometry::new(scene);
        let clusters = Clusters::new(&geometry, scene.render.cull);
        let mut plan = Plan::new(scene, &lighting, &materials);
        plan.describe_culling(
            clusters.list.len(),
            scene.triangle_count(),
            scene.render.cull,
        );
        let shadows =
            (scene.render.shadows && !scene.lights.is_empty()).then(|| Shadows::new(&geometry));
        Ok(Prepared {
            scene,
            camera: scene.camera,
            lights: scene.lights.clone(),
            coefficients: scene.materials.clone(),
            clusters,
            plan,
            geometry,
            lighting,
            materials,
            shadows,
        })
    }
}

/// Wall time of each stage of the last frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// Cluster culling and the vertex stage.
    pub vertex: Duration,
    /// Clipping, setup and binning.
    pub setup_bin: Duration,
    /// Rasterization, shading and the resolve into the image.
    pub raster_shade: Duration,
    /// Part of `raster_shade` spent filling empty tiles with the background (summed over
    /// threads, divided by the thread count). A shaded group is resolved, encoded and
    /// stored by the shading loop itself, which is not counted here.
    pub resolve: Duration,
}

/// The SIMD code a [`Renderer`]'s tile stages (raster, shade and store: nearly all of a
/// frame's time) run. Every level gives the same bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdLevel {
    /// As the build's target features make it: two SSE2 halves per 8 lanes in a default
    /// x86-64 build, AVX2 in one for `-C target-cpu=x86-64-v3` or above.
    Build,
    /// 256-bit AVX2 lanes with FMA, chosen at run time: in an x86-64 build without those
    /// features, on a CPU that has them.
    Avx2Fma,
}

impl SimdLevel {
    /// The fastest level this build runs on this CPU (what a [`Renderer`] starts with).
    pub fn best() -> SimdLevel {
        if SimdLevel::Avx2Fma.available() {
            SimdLevel::Avx2Fma
        } else {
            SimdLevel::Build
        }
    }

    /// Whether this build can run the level on this CPU.
    pub fn available(self) -> bool {
        match self {
            SimdLevel::Build => true,
            SimdLevel::Avx2Fma => avx2::available(),
        }
    }

    /// The level in words, for reports: its lanes and where they were chosen.
    pub fn describe(self) -> &'static str {
        match self {
            SimdLevel::Avx2Fma => "avx2+fma (chosen at run time)",
            SimdLevel::Build if cfg!(all(target_feature = "avx2", target_feature = "fma")) => {
                "avx2+fma (build)"
            }
            SimdLevel::Build if cfg!(target_arch = "x86_64") => "sse2 (build)",
            SimdLevel::Build => "the build's (wide)",
        }
    }
}

/// The fast renderer with its threads and reusable buffers.
pub struct Renderer {
    pool: Pool,
    threads: usize,
    /// The SIMD level of the tile stages.
    simd: SimdLevel,
    buffers: FrameBuffers,
    /// Wall time of each stage of the last frame.
    pub times: StageTimes,
    /// What cluster culling dropped in the last frame (zero with it off).
    pub cull_stats: CullStats,
    /// Called as rows of tiles finish ([`crate::progress`]); `None`: no reports.
    progress: Option<Box<ProgressFn>>,
}

/// The threads a [`Renderer`] runs its frames on.
enum Pool {
    /// Its own pool, or one the caller shares with it.
    Pool(Arc<rayon::ThreadPool>),
    /// Whatever rayon pool the calling thread is in (rayon's global pool outside any).
    Current,
}

/// The per-frame buffers the stages fill, kept between frames: a repeated frame of a
/// prepared scene allocates nothing.
#[derive(Default)]
struct FrameBuffers {
    kernel: LightKernel,
    vb: VertexBuffers,
    chunks: Vec<SetupChunk>,
    rows: Vec<TileScratch>,
    /// Per cluster: may draw this frame (1) or culled (0).
    visible: Vec<u8>,
    /// Per tile, the candidates for its occluder (encoded setup ids):
    /// `occ_list[occ_first[tile] .. occ_first[tile + 1]]`.
    occ_first: Vec<u32>,
    occ_list: Vec<u32>,
    /// Per tile, its last triangle that uses the coarse depth test (0: none).
    coarse_last: Vec<u32>,
}

/// The order of the four bytes of a caller's 8-bit pixel ([`Renderer::render_bytes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ByteOrder {
    /// Red, green, blue, alpha (PNG, most image libraries).
    Rgba,
    /// Blue, green, red, alpha (what `softbuffer`, `minifb` and most window surfaces take
    /// as a little-endian `0xAARRGGBB` u32).
    Bgra,
}

/// The shape of a caller's pixel buffer: `height` rows of `width` pixels, each row
/// starting `stride` bytes after the one before (at least a row's bytes; a multiple of the
/// pixel's size). The buffer holds at least `(height - 1) * stride` bytes plus one row;
/// bytes between rows are left as they are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelLayout {
    /// Pixels per row: the scene's `output.width`.
    pub width: u32,
    /// Rows: the scene's `output.height`.
    pub height: u32,
    /// Bytes from the start of one row to the start of the next.
    pub stride: usize,
}

impl PixelLayout {
    /// Rows of exactly `width` pixels of `pixel_bytes` each, no padding.
    pub fn packed(width: u32, height: u32, pixel_bytes: usize) -> PixelLayout {
        PixelLayout {
            width,
            height,
            stride: width as usize * pixel_bytes,
        }
    }

    /// The layout's stride in pixels of `pixel_bytes`, after checking it against the
    /// pixels drawn (`region` of the scene's frame) and a buffer of `len` bytes.
    fn stride_pixels(
        &self,
        scene: &Scene,
        region: Region,
        pixel_bytes: usize,
        len: usize,
    ) -> Result<usize> {
        let (w, h) = (region.width(), region.height());
        if (self.width, self.height) != (w, h) {
            let o = &scene.output;
            let (what, want) = if (w, h) == (o.width, o.height) {
                (
                    "the scene renders",
                    "the scene's output.width x output.height",
                )
            } else {
                ("the region is", "the region's width x height")
            };
            return Err(Error::Buffer(format!(
                "the buffer is {}x{} pixels but {what} {w}x{h}; make the layout {want}",
                self.width, self.height
            )));
        }
        let row = w as usize * pixel_bytes;
        if self.stride < row || !self.stride.is_multiple_of(pixel_bytes) {
            return Err(Error::Buffer(format!(
                "a row stride of {} bytes for rows of {w} pixels of {pixel_bytes} bytes; use \
                 a stride of at least {row} bytes and a multiple of {pixel_bytes}",
                self.stride
            )));
        }
        let need = (h as usize - 1) * self.stride + row;
        if len < need {
            return Err(Error::Buffer(format!(
                "a buffer of {len} bytes for {h} rows {} bytes apart; it needs at least \
                 {need} bytes",
                self.stride
            )));
        }
        Ok(self.stride / pixel_bytes)
    }
}

/// Where a frame's pixels go: image rows `stride` pixels apart.
struct Dest<'a> {
    target: Target<'a>,
    stride: usize,
    order: ByteOrder,
}

/// The pixel buffers [`Renderer::render_new`] allocates for a frame.
trait Owned: memory::Zeroable + Send {
    fn target(pixels: &mut [Self], encoding: Encoding) -> Target<'_>;
}

impl Owned for [f32; 4] {
    fn target(pixels: &mut [Self], _: Encoding) -> Target<'_> {
        Target::Linear(pixels)
    }
}

impl Owned for [u8; 4] {
    fn target(pixels: &mut [Self], encoding: Encoding) -> Target<'_> {
        Target::Rgba8(pixels, encoding)
    }
}

impl Renderer {
    /// A renderer that runs its frames on `pool`, a rayon pool the caller owns and may
    /// share with other work and other renderers (no threads of its own).
    pub fn on_pool(pool: Arc<rayon::ThreadPool>) -> Renderer {
        Renderer::with_pool(pool.current_num_threads(), Pool::Pool(pool))
    }

    /// A renderer that runs its frames on whatever rayon pool calls it (rayon's global
    /// pool when called from outside any): for an application that already runs rayon.
    pub fn on_current_pool() -> Renderer {
        Renderer::with_pool(rayon::current_num_threads(), Pool::Current)
    }

    fn with_pool(threads: usize, pool: Pool) -> Renderer {
        Renderer {
            threads,
            pool,
            simd: SimdLevel::best(),
            buffers: FrameBuffers::default(),
            times: StageTimes::default(),
            cull_stats: CullStats::default(),
            progress: None,
        }
    }

    /// Runs `f` on the renderer's threads.
    fn install<R: Send>(pool: &Pool, f: impl FnOnce() -> R + Send) -> R {
        match pool {
            Pool::Pool(p) => p.install(f),
            Pool::Current => f(),
        }
    }

    /// A renderer on `threads` worker threads of its own (0: one per core).
    pub fn new(threads: usize) -> Result<Renderer> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("machband-{i}"))
            .build()
            .map_err(|e| Error::Threads {
                threads,
                message: e.to_string(),
            })?;
        // Start every worker now (threads start lazily), so that no frame pays for it
        // and frames after the first allocate nothing.
        pool.broadcast(|_| ());
        Ok(Renderer::on_pool(Arc::new(pool)))
    }

    /// Reports the progress of every later frame to `f` (once the geometry is binned, then
    /// per finished row of tiles, from the workers), which may cancel the frame; `None`
    /// stops the reports. See [`crate::progress`].
    pub fn set_progress(&mut self, f: Option<Box<ProgressFn>>) {
        self.progress = f;
    }

    /// The worker threads frames run on.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The SIMD level the tile stages run at ([`SimdLevel::best`] unless set).
    pub fn simd_level(&self) -> SimdLevel {
        self.simd
    }

    /// Runs later frames' tile stages at `level` where this build runs it on this CPU
    /// ([`SimdLevel::available`]), else at [`SimdLevel::Build`]; returns the level now in
    /// effect. The bytes are the same at every level: this is for measuring them.
    pub fn set_simd_level(&mut self, level: SimdLevel) -> SimdLevel {
        self.simd = if level.available() {
            level
        } else {
            SimdLevel::Build
        };
        self.simd
    }

    /// Per cluster of the last frame's scene (its clusters): 1 where it was
    /// drawn, 0 where culling dropped it (stale with cluster culling off).
    pub fn visible(&self) -> &[u8] {
        &self.buffers.visible
    }

    /// Renders a scene to a linear image with its coverage (convenience: prepares the scene
    /// each call; use [`Renderer::render_prepared`] for repeated frames).
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let (pixels, coverage) = self.render_new::<[f32; 4]>(scene, true)?;
        Ok(Frame {
            image: Image {
                width: scene.output.width,
                height: scene.output.height,
                pixels,
            },
            samples: scene.output.samples,
            coverage,
        })
    }

    /// Renders a scene to a linear image, without the per-sample coverage (what an
    /// offline render wants: at 16384 x 16384 x 16 samples the coverage alone would be
    /// 16 GiB).
    pub fn render_image(&mut self, scene: &Scene) -> Result<Image> {
        let (pixels, _) = self.render_new::<[f32; 4]>(scene, false)?;
        Ok(Image {
            width: scene.output.width,
            height: scene.output.height,
            pixels,
        })
    }

    /// Renders a scene straight into encoded RGBA8 (the scene's encoding), what a PNG
    /// needs: a quarter of the memory of [`Renderer::render_image`] and no conversion
    /// afterwards; the bytes are those of the linear image encoded by the format's rule
    /// (`tests/targets.rs`).
    pub fn render_rgba8(&mut self, scene: &Scene) -> Result<Rgba8Image> {
        let (pixels, _) = self.render_new::<[u8; 4]>(scene, false)?;
        Ok(Rgba8Image {
            width: scene.output.width,
            height: scene.output.height,
            pixels,
        })
    }

    /// The one path behind [`Renderer::render`], [`Renderer::render_image`] and
    /// [`Renderer::render_rgba8`]: prepare, check the memory, allocate the pixels (and the
    /// coverage, if asked), render.
    fn render_new<T: Owned>(
        &mut self,
        scene: &Scene,
        coverage: bool,
    ) -> Result<(Vec<T>, Vec<u32>)> {
        let prepared = Prepared::new(scene)?;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        let samples = if coverage {
            scene.output.samples as usize
        } else {
            0
        };
        memory::check(
            memory::bytes_of::<T>(w * h) + memory::bytes_of::<u32>(w * h * samples),
            if coverage {
                "the frame and its coverage"
            } else {
                "the frame"
            },
        )?;
        let mut pixels = memory::zeroed::<T>(w * h, "the frame")?;
        let mut ids = memory::alloc(w * h * samples, NO_TRIANGLE, "the coverage")?;
        let target = T::target(&mut pixels, scene.output.encoding);
        self.render_prepared(&prepared, target, coverage.then_some(&mut ids[..]))?;
        Ok((pixels, ids))
    }

    /// Renders one frame of a prepared scene into a caller's buffer of 8-bit pixels:
    /// `layout` rows (its width and height the scene's), bytes in `order`, encoded by
    /// `encoding` (the scene's `output.encoding`, or another). Only the pixels are written,
    /// not the bytes between rows. A buffer too small for the layout, or a stride below a
    /// row or not a multiple of 4, is an [`Error::Buffer`].
    pub fn render_bytes(
        &mut self,
        p: &Prepared,
        bytes: &mut [u8],
        layout: PixelLayout,
        order: ByteOrder,
        encoding: Encoding,
    ) -> Result<()> {
        let full = Region::full(p.scene.output.width, p.scene.output.height);
        self.render_bytes_region(p, full, bytes, layout, order, encoding)
    }

    /// Renders the pixels of `region` of a prepared scene's frame into a caller's buffer
    /// of 8-bit pixels, as [`Renderer::render_bytes`] does the whole frame: `layout` rows
    /// (its width and height the region's), the same bytes as those pixels of the whole
    /// frame (as [`Renderer::render_region`]). A region outside the frame or empty, or a
    /// buffer that does not fit the layout, is an error.
    pub fn render_bytes_region(
        &mut self,
        p: &Prepared,
        region: Region,
        bytes: &mut [u8],
        layout: PixelLayout,
        order: ByteOrder,
        encoding: Encoding,
    ) -> Result<()> {
        region.check(p.scene.output.width, p.scene.output.height)?;
        let stride = layout.stride_pixels(p.scene, region, 4, bytes.len())?;
        let (pixels, _) = bytes.as_chunks_mut::<4>();
        let target = Target::Rgba8(pixels, encoding);
        self.render_dest(
            p,
            region,
            Dest {
                target,
                stride,
                order,
            },
            None,
        )
    }

    /// Renders one frame of a prepared scene into a caller's buffer of linear RGBA f32
    /// (alpha 1), 16 bytes a pixel, `layout.stride` bytes (a multiple of 16) from row to
    /// row; errors as [`Renderer::render_bytes`].
    pub fn render_floats(
        &mut self,
        p: &Prepared,
        floats: &mut [f32],
        layout: PixelLayout,
    ) -> Result<()> {
        let full = Region::full(p.scene.output.width, p.scene.output.height);
        let stride = layout.stride_pixels(p.scene, full, 16, std::mem::size_of_val(floats))?;
        let (pixels, _) = floats.as_chunks_mut::<4>();
        let target = Target::Linear(pixels);
        let order = ByteOrder::Rgba;
        self.render_dest(
            p,
            full,
            Dest {
                target,
                stride,
                order,
            },
            None,
        )
    }

    /// Renders one frame of a prepared scene into `target` (width * height pixels) and,
    /// if asked, the per-sample coverage (width * height * samples source triangle ids).
    pub fn render_prepared(
        &mut self,
        p: &Prepared,
        target: Target,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let o = &p.scene.output;
        self.render_region(p, Region::full(o.width, o.height), target, coverage)
    }

    /// Renders the pixels of `region` of a prepared scene's frame into `target`
    /// (`region.width() * region.height()` pixels, row-major) and, if asked, their
    /// coverage (`samples` per pixel): the same bytes as those pixels of the whole frame
    /// ([`Renderer::render_prepared`]), whatever the region's edges, so regions rendered
    /// apart put together give the frame. The geometry stages run for the whole frame;
    /// only the tiles that meet the region are drawn. Allocates nothing after warm-up.
    pub fn render_region(
        &mut self,
        p: &Prepared,
        region: Region,
        target: Target,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let scene = p.scene;
        let (w, h) = (scene.output.width, scene.output.height);
        region.check(w, h)?;
        let samples = scene.output.samples as usize;
        let npx = region.pixels();
        let len = match &target {
            Target::Linear(px) => px.len(),
            Target::Rgba8(px, _) => px.len(),
        };
        if len != npx || coverage.as_ref().is_some_and(|c| c.len() != npx * samples) {
            return Err(Error::Buffer(format!(
                "target buffers do not match the region {region} ({}x{}) x {samples} samples",
                region.width(),
                region.height()
            )));
        }
        let stride = region.width() as usize;
        let order = ByteOrder::Rgba;
        self.render_dest(
            p,
            region,
            Dest {
                target,
                stride,
                order,
            },
            coverage,
        )
    }

    /// Renders `region` of a frame into `dest` (checked against the region by the caller).
    fn render_dest(
        &mut self,
        p: &Prepared,
        region: Region,
        dest: Dest,
        coverage: Option<&mut [u32]>,
    ) -> Result<()> {
        let Renderer {
            pool,
            threads,
            simd,
            buffers,
            times,
            cull_stats,
            progress,
        } = self;
        let clocks = Clocks {
            times,
            cull_stats,
            threads: *threads,
        };
        let simd = *simd;
        let progress = progress.as_deref();
        // One job into the pool per frame (rayon's injector allocates a block per 63).
        Renderer::install(pool, || {
            buffers.frame(p, region, dest, coverage, clocks, progress, simd)
        })
    }
}

/// What a frame reports besides its pixels.
struct Clocks<'a> {
    times: &'a mut StageTimes,
    cull_stats: &'a mut CullStats,
    /// The threads the frame runs on (for the resolve time per thread).
    threads: usize,
}

/// Runs a row of tiles' job ([`tile::run`]'s arguments) at SIMD level `$simd`.
macro_rules! run_row {
    ($simd:expr, $($arg:expr),* $(,)?) => {
        if $simd == SimdLevel::Avx2Fma {
            avx2::tile::run($($arg),*)
        } else {
            tile::run($($arg),*)
        }
    };
}

impl FrameBuffers {
    /// `region` of one frame of `p` into `dest` and `coverage`, on the current rayon pool,
    /// the tile stages at SIMD level `simd`.
    #[allow(clippy::too_many_arguments)]
    fn frame(
        &mut self,
        p: &Prepared,
        region: Region,
        dest: Dest,
        coverage: Option<&mut [u32]>,
        clocks: Clocks,
        progress: Option<&ProgressFn>,
        simd: SimdLevel,
    ) -> Result<()> {
        let frame_start = Instant::now();
        let scene = p.scene;
        let (w, h) = (scene.output.width, scene.output.height);
        let samples = scene.output.samples as usize;
        // The rows of tiles that meet the region.
        let first_row = region.y0 as usize / TILE;
        let region_rows = (region.y1 as usize - 1) / TILE + 1 - first_row;
        let interp = scene.render.shading;
        self.kernel.update(&p.lighting);
        let FrameBuffers {
            kernel,
            vb,
            chunks,
            rows,
            visible,
            occ_first,
            occ_list,
            coarse_last,
        } = self;
        let Clocks {
            times,
            cull_stats,
            threads,
        } = clocks;
        let kernel = &*kernel;
        let Dest {
            mut target,
            stride,
            order,
        } = dest;
        {
            let (tiles_x, tiles_y) = front(
                kernel,
                FrontBuffers {
                    vb,
                    chunks,
                    visible,
                    times,
                    stats: cull_stats,
                },
                p,
                interp,
                simd,
            );
            let report = |done: usize| report_rows(progress, done, region_rows, frame_start);
            report(0)?;
            let t2 = Instant::now();
            if p.plan.culling.coarse_depth {
                coarse_candidates(chunks, tiles_x * tiles_y, occ_first, occ_list, coarse_last);
            } else {
                occ_first.clear();
                coarse_last.clear();
            }
            // Raster, shade, resolve: one job per row of tiles.
            rows.resize_with(region_rows, TileScratch::default);
            let sparams = ShadeParams {
                chunks,
                interp,
                kernel,
                materials: &p.materials,
                shadows: p.shadows.as_ref(),
                clamp: scene.render.clamp,
                linear: p.plan.linear,
                offsets: SampleOffsets::new(samples as u32),
            };
            let bg = scene.output.background;
            let background = [bg.x as f32, bg.y as f32, bg.z as f32];
            let offsets = sparams.offsets.subpixel();
            let resolve_ns = AtomicU64::new(0);
            let ctx = TileJob {
                width: w as usize,
                px_stride: stride,
                height: h as usize,
                region,
                tiles_x,
                samples,
                offsets,
                shade: &sparams,
                features: p.plan.features,
                resolve_ns: &resolve_ns,
                coarse: p.plan.culling.coarse_depth,
                occ_first,
                occ_list,
                coarse_last,
            };
            // With a progress callback: rows after a cancel are skipped, and each finished
            // row reports (without one, a load of a flag per row).
            let (cancelled, rows_done) = (AtomicBool::new(false), AtomicUsize::new(0));
            let go_on = || !cancelled.load(Ordering::Relaxed);
            let row_done = || {
                if progress.is_some() {
                    let d = rows_done.fetch_add(1, Ordering::Relaxed) + 1;
                    if report(d).is_err() {
                        cancelled.store(true, Ordering::Relaxed);
                    }
                }
            };
            // The region's extent in the target: up to its last pixel.
            let extent = (region.height() as usize - 1) * stride + region.width() as usize;
            match &mut target {
                Target::Linear(px) => {
                    let bg = <[f32; 4]>::from_linear(background, Encoding::Direct);
                    let px = &mut px[..extent];
                    rows_parallel(
                        px,
                        rows,
                        coverage,
                        region,
                        stride,
                        samples,
                        |ty, s, out, cov| {
                            if go_on() {
                                run_row!(
                                    simd,
                                    &ctx,
                                    ty,
                                    s,
                                    out,
                                    cov,
                                    bg,
                                    Encoding::Direct,
                                    background
                                );
                                row_done();
                            }
                        },
                    )
                }
                Target::Rgba8(px, enc) => {
                    let enc = *enc;
                    let bg = <[u8; 4]>::from_linear(background, enc);
                    let px = &mut px[..extent];
                    rows_parallel(
                        px,
                        rows,
                        coverage,
                        region,
                        stride,
                        samples,
                        |ty, s, out, cov| {
                            if go_on() {
                                run_row!(simd, &ctx, ty, s, out, cov, bg, enc, background);
                                if order == ByteOrder::Bgra {
                                    let top = (ty * TILE).max(region.y0 as usize);
                                    let end = ((ty + 1) * TILE).min(region.y1 as usize);
                                    let rw = region.width() as usize;
                                    swap_red_blue(out, end - top, rw, stride);
                                }
                                row_done();
                            }
                        },
                    )
                }
            }
            times.raster_shade = t2.elapsed();
            times.resolve = Duration::from_nanos(resolve_ns.into_inner() / threads as u64);
            if cancelled.into_inner() {
                return Err(Error::Cancelled {
                    done: rows_done.into_inner(),
                    total: region_rows,
                    unit: "tile rows",
                });
            }
            Ok(())
        }
    }
}

impl Renderer {
    /// Debug output: how many triangles cover each sample (pixel-major, `samples` per
    /// pixel), after culling and before any depth test. A watertight mesh covers each
    /// sample of its interior exactly once.
    pub fn coverage_counts(&mut self, scene: &Scene) -> Result<Vec<u32>> {
        let p = Prepared::new(scene)?;
        self.coverage_counts_prepared(&p)
    }

    /// [`Renderer::coverage_counts`] of a prepared scene (with its culling).
    pub fn coverage_counts_prepared(&mut self, p: &Prepared) -> Result<Vec<u32>> {
        let scene = p.scene;
        let (w, h) = (scene.output.width as usize, scene.output.height as usize);
        let samples = scene.output.samples as usize;
        memory::check(
            memory::bytes_of::<u32>(w * h * samples),
            "the coverage counts",
        )?;
        let mut out = memory::zeroed::<u32>(w * h * samples, "the coverage counts")?;
        let Renderer {
            pool,
            buffers,
            times,
            cull_stats,
            simd,
            ..
        } = self;
        let simd = *simd;
        buffers.kernel.update(&p.lighting);
        let FrameBuffers {
            kernel,
            vb,
            chunks,
            visible,
            ..
        } = buffers;
        let (tiles_x, tiles_y) = Renderer::install(pool, || {
            front(
                kernel,
                FrontBuffers {
                    vb,
                    chunks,
                    visible,
                    times,
                    stats: cull_stats,
                },
                p,
                scene.render.shading,
                simd,
            )
        });
        let offsets = SampleOffsets::new(samples as u32);
        let mut sink = raster::CoverageCount::default();
        for ty in 0..tiles_y {
            for tx in 0..tiles_x {
                let tile = TileRect {
                    x: (tx * TILE) as i32,
                    y: (ty * TILE) as i32,
                    w: (w - tx * TILE).min(TILE) as i32,
                    h: (h - ty * TILE).min(TILE) as i32,
                };
                sink.counts.clear();
                sink.counts.resize(PLANE * samples, 0);
                for (c, chunk) in chunks.iter().enumerate() {
                    for &i in &chunk.bins[ty * tiles_x + tx] {
                        let t = &chunk.tris[i as usize];
                        raster::draw(
                            &tile,
                            t,
                            &chunk.big,
                            encode(c, i),
                            offsets.subpixel(),
                            &mut sink,
                        );
                    }
                }
                for y in 0..tile.h as usize {
                    for x in 0..tile.w as usize {
                        for s in 0..samples {
                            out[((tile.y as usize + y) * w + tile.x as usize + x) * samples + s] =
                                sink.counts[s * PLANE + y * TILE + x];
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The renderer's buffers that [`front`] fills.
struct FrontBuffers<'a> {
    vb: &'a mut VertexBuffers,
    chunks: &'a mut Vec<SetupChunk>,
    visible: &'a mut Vec<u8>,
    times: &'a mut StageTimes,
    stats: &'a mut CullStats,
}

/// The stages before the tiles (cluster culling, vertex, then clip, setup and binning), on
/// the calling pool thread; returns the tile grid. The culling time counts as vertex time.
fn front(
    kernel: &LightKernel,
    b: FrontBuffers,
    p: &Prepared,
    interp: Shading,
    simd: SimdLevel,
) -> (usize, usize) {
    let FrontBuffers {
        vb,
        chunks,
        visible,
        times,
        stats,
    } = b;
    let scene = p.scene;
    let (w, h) = (scene.output.width, scene.output.height);
    let samples = scene.output.samples as usize;
    let cam = &p.camera;
    let ortho = cam.is_orthographic();
    let tiles_x = (w as usize).div_ceil(TILE);
    let tiles_y = (h as usize).div_ceil(TILE);
    {
        // Cluster culling, then the vertex stage.
        let t0 = Instant::now();
        let needed = if p.plan.culling.clusters {
            let view = cull::View::new(cam, w, h, scene.render.cull);
            *stats = cull::classify(&p.clusters, &view, visible);
            Some(Needed {
                clusters: &p.clusters,
                visible,
            })
        } else {
            *stats = CullStats::default();
            None
        };
        let vparams = VertexParams {
            view_projection: cam.view_projection(w, h),
            view: cam.view(),
            width: w,
            height: h,
            orthographic: ortho,
            light: (interp == Shading::Gouraud).then_some(kernel),
            two_sided: scene.render.two_sided,
            clamp: scene.render.clamp,
            materials: &p.materials,
            shadows: p.shadows.as_ref(),
            features: p.plan.features,
        };
        if simd == SimdLevel::Avx2Fma {
            avx2::vertex::run(&p.geometry, &vparams, needed, vb);
        } else {
            vertex::run(&p.geometry, &vparams, needed, vb);
        }
        let t1 = Instant::now();
        // Clip, set up, bin.
        let bparams = BinParams {
            setup: SetupParams {
                width: w as i32,
                height: h as i32,
                cull_back: scene.render.cull == Cull::Back,
                cull_front: scene.render.cull == Cull::Front,
                two_sided: scene.render.two_sided,
                interp,
                msaa: samples > 1,
                perspective_correct: scene.render.perspective_correct && !ortho,
            },
            tile_shift: TILE_SHIFT,
            tiles_x: tiles_x as i32,
            tiles: tiles_x * tiles_y,
            orthographic: ortho,
            width: w,
            height: h,
            flat: (interp == Shading::Flat).then_some((kernel, scene.render.clamp)),
            materials: &p.materials,
            shadows: p.shadows.as_ref(),
            features: p.plan.features,
        };
        if simd == SimdLevel::Avx2Fma {
            avx2::binner::run(&p.geometry, vb, &bparams, needed, chunks);
        } else {
            binner::run(&p.geometry, vb, &bparams, needed, chunks);
        }
        let t2 = Instant::now();
        times.vertex = t1 - t0;
        times.setup_bin = t2 - t1;
    }
    (tiles_x, tiles_y)
}

/// Runs `f(tile_row, scratch, rows_of_pixels, rows_of_coverage)` for every row of tiles
/// that meets `region` in parallel, each on its own disjoint slices of the region's image
/// (no locks, no unsafe): the first row's slice holds the region's rows down to the next
/// tile row, each later one `TILE` rows (the last fewer).
#[allow(clippy::too_many_arguments)]
fn rows_parallel<T: Send>(
    px: &mut [T],
    scratch: &mut [TileScratch],
    coverage: Option<&mut [u32]>,
    region: Region,
    px_stride: usize,
    samples: usize,
    f: impl Fn(usize, &mut TileScratch, &mut [T], Option<&mut [u32]>) + Sync,
) {
    let (rw, y0) = (region.width() as usize, region.y0 as usize);
    let first_row = y0 / TILE;
    let first_rows = (TILE - y0 % TILE).min(region.height() as usize);
    let split = (first_rows * px_stride).min(px.len());
    let (head, tail) = px.split_at_mut(split);
    let rows = rayon::iter::once(head).chain(tail.par_chunks_mut(TILE * px_stride));
    match coverage {
        Some(cov) => {
            let (chead, ctail) = cov.split_at_mut(first_rows * rw * samples);
            let cov_rows =
                rayon::iter::once(chead).chain(ctail.par_chunks_mut(TILE * rw * samples));
            rows.zip(scratch.par_iter_mut())
                .zip(cov_rows)
                .enumerate()
                .for_each(|(k, ((p, s), c))| f(first_row + k, s, p, Some(c)))
        }
        None => rows
            .zip(scratch.par_iter_mut())
            .enumerate()
            .for_each(|(k, (p, s))| f(first_row + k, s, p, None)),
    }
}

/// The part of a tile inside the region being drawn (in the tile's pixel coordinates,
/// half-open) and where those pixels lie in the tile row's slice of the region's image.
/// Reports `done` of `total` rows of tiles to the progress callback, if any; its `Break`
/// becomes [`Error::Cancelled`].
fn report_rows(
    progress: Option<&ProgressFn>,
    done: usize,
    total: usize,
    start: Instant,
) -> Result<()> {
    let cancelled = Error::Cancelled {
        done,
        total,
        unit: "tile rows",
    };
    match progress.map(|f| {
        f(Progress {
            done,
            total,
            unit: "tile rows",
            elapsed: start.elapsed(),
        })
    }) {
        Some(std::ops::ControlFlow::Break(())) => Err(cancelled),
        _ => Ok(()),
    }
}

/// The coarse depth test's per-tile inputs: the occluder candidates by tile (into
/// `first`, `list`) and each tile's last triangle that uses the coarse test.
fn coarse_candidates(
    chunks: &[SetupChunk],
    tiles: usize,
    first: &mut Vec<u32>,
    list: &mut Vec<u32>,
    coarse_last: &mut Vec<u32>,
) {
    occluder_candidates(chunks, tiles, first, list);
    coarse_last.clear();
    coarse_last.resize(tiles, 0);
    for (c, chunk) in chunks.iter().enumerate() {
        for &(tile, i) in &chunk.coarse {
            let last = &mut coarse_last[tile as usize];
            *last = (*last).max(encode(c, i));
        }
    }
}

/// Gathers the chunks' occluder candidates by tile (a counting sort into reused buffers):
/// tile `t`'s are `list[first[t] .. first[t + 1]]`.
fn occluder_candidates(
    chunks: &[SetupChunk],
    tiles: usize,
    first: &mut Vec<u32>,
    list: &mut Vec<u32>,
) {
    first.clear();
    first.resize(tiles + 1, 0);
    for chunk in chunks {
        for &(tile, _) in &chunk.large {
            first[tile as usize + 1] += 1;
        }
    }
    for k in 0..tiles {
        first[k + 1] += first[k];
    }
    let total = first[tiles];
    list.clear();
    list.resize(total as usize, 0);
    // Backwards, with first[t + 1] (the end of tile t's range) as the cursor: it ends at
    // the start of the range, so shifting `first` down by one puts every start in place.
    for (c, chunk) in chunks.iter().enumerate().rev() {
        for &(tile, i) in chunk.large.iter().rev() {
            let slot = &mut first[tile as usize + 1];
            *slot -= 1;
            list[*slot as usize] = encode(c, i);
        }
    }
    first.copy_within(1.., 0);
    first[tiles] = total;
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Every triangle of a cluster that culling drops is one the binner drops anyway (no
    /// setup at all), checked on the real pipeline with culling off; returns the culling
    /// counts.
    fn culled_are_dropped(r: &mut Renderer, scene: &Scene) -> CullStats {
        let mut p = Prepared::new(scene).expect("prepare");
        p.plan.culling.clusters = false;
        let mut px = vec![[0u8; 4]; scene.output.width as usize * scene.output.height as usize];
        r.render_prepared(&p, Target::Rgba8(&mut px, Encoding::Direct), None)
            .expect("frame");
        let mut kept = vec![false; scene.triangle_count()];
        for chunk in &r.buffers.chunks {
            for t in &chunk.tris {
                kept[t.id as usize] = true;
            }
        }
        let view = cull::View::new(
            &scene.camera,
            scene.output.width,
            scene.output.height,
            scene.render.cull,
        );
        let mut vis = Vec::new();
        let stats = cull::classify(&p.clusters, &view, &mut vis);
        for (k, v) in p.clusters.list.iter().zip(&vis) {
            if *v != 0 {
                continue;
            }
            let why = if view.outside(k.center, k.half) {
                "outside the frustum"
            } else {
                "facing away"
            };
            for t in k.first_triangle..k.end_triangle {
                if why == "facing away" {
                    // Stronger than needed, and what the margin promises: no snapped
                    // triangle of the cluster has the kept orientation, whether or not it
                    // covers a sample.
                    let v =
                        p.geometry.triangles[t as usize].map(|i| &r.buffers.vb.verts[i as usize]);
                    let area = i128::from(v[1].ix - v[0].ix) * i128::from(v[2].iy - v[0].iy)
                        - i128::from(v[1].iy - v[0].iy) * i128::from(v[2].ix - v[0].ix);
                    let kept_side = match scene.render.cull {
                        Cull::Back => area < 0,
                        _ => area > 0,
                    };
                    assert!(
                        !kept_side,
                        "triangle {t} of a cluster culled as facing away snaps to the kept side (area {area}): camera {:?}, cull {:?}",
                        scene.camera, scene.render.cull
                    );
                }
                assert!(
                    !kept[t as usize],
                    "triangle {t} of a cluster culled as {why} ({k:?}) is set up: camera {:?}, cull {:?}, {}x{}",
                    scene.camera, scene.render.cull, scene.output.width, scene.output.height
                );
            }
        }
        stats
    }

    /// Random cameras (a fixed sequence) around dense meshes with sub-pixel triangles at
    /// their silhouettes, at small and large windows, every cull setting, both projections.
    #[test]
    fn culled_clusters_hold_only_triangles_the_binner_drops() {
        let text = r#"
format = 1
[output]
width = 96
height = 64
[render]
shading = "phong"
[[mesh]]
sphere = { radius = 1.0, segments = 256, rings = 128 }
[[mesh]]
torus = { major = 0.9, minor = 0.3, segments = 96, sides = 48 }
translate = [2.2, 0.3, -0.5]
scale = [-1.0, 1.0, 1.0]
[[mesh]]
teapot = { subdivisions = 6 }
translate = [-2.3, -0.6, 0.2]
scale = 0.5
"#;
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let base = Scene::from_str(text, &dir.join("t.toml"), dir).expect("scene");
        let mut r = Renderer::new(2).expect("pool");
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut total = CullStats::default();
        for i in 0..120 {
            let mut s = base.clone();
            let dist = [1.5, 3.0, 8.0, 30.0, 200.0][i % 5];
            let dir = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize_or(DVec3::Z);
            s.camera.eye = dir * dist;
            s.camera.target = DVec3::new(rnd() * 4.0 - 2.0, rnd() - 0.5, rnd() - 0.5);
            s.camera.near = [0.01, 0.5, 1.0][i % 3];
            s.camera.far = dist + 10.0;
            s.render.cull = [Cull::Back, Cull::Front, Cull::None][i % 3];
            if i % 7 == 3 {
                s.camera.projection = crate::scene::Projection::Orthographic { height: 4.0 };
                s.camera.near = -dist;
            }
            if i % 4 == 1 {
                s.output.width = 1000;
                s.output.height = 700;
            }
            let st = culled_are_dropped(&mut r, &s);
            total.clusters += st.clusters;
            total.outside += st.outside;
            total.facing += st.facing;
        }
        assert!(
            total.outside > 0 && total.facing > total.clusters / 20,
            "the cameras should cull by frustum and by facing: {total:?}"
        );
    }

    /// FNV-1a, 64 bits: a stable hash of the test's bytes (no dependency, same everywhere).
    fn fnv1a(hash: &mut u64, bytes: &[u8]) {
        for &b in bytes {
            *hash = (*hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The hash of every frame [`frames_hash`] renders, from the x86-64-v3 build of this
    /// repository. Every other build and SIMD level must give the same.
    const FRAMES_HASH: u64 = 0xbe7f_da48_3eb3_c948;

    /// Each scene of `assets/scenes/*.toml` at 64 x 48, in every shading mode, both
    /// specular models, 1 and 4 samples, as linear f32 (every bit of the colour) and as
    /// RGBA8 in both encodings, rendered at SIMD level `level`: the FNV-1a hash of all
    /// the bytes, and the number of frames.
    fn frames_hash(level: SimdLevel) -> (u64, usize) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
        let mut paths: Vec<_> = std::fs::read_dir(&dir)
            .expect("assets/scenes")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        assert!(paths.len() >= 10, "scenes: {paths:?}");
        let mut r = Renderer::new(1).expect("renderer");
        assert_eq!(r.set_simd_level(level), level, "{level:?} is not available");
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let mut frames = 0;
        for path in &paths {
            let base = Scene::load(path).expect("scene");
            for (k, shading) in Shading::ALL.into_iter().enumerate() {
                for samples in [1, 4] {
                    let mut s = base.clone();
                    s.output.width = 64;
                    s.output.height = 48;
                    s.output.samples = samples;
                    s.render.shading = shading;
                    if (k + samples as usize).is_multiple_of(2) {
                        s.render.specular = match s.render.specular {
                            crate::scene::SpecularModel::Blinn => {
                                crate::scene::SpecularModel::Phong
                            }
                            crate::scene::SpecularModel::Phong => {
                                crate::scene::SpecularModel::Blinn
                            }
                        };
                    }
                    let p = Prepared::new(&s).expect("prepare");
                    let mut floats = vec![0f32; 64 * 48 * 4];
                    r.render_floats(&p, &mut floats, PixelLayout::packed(64, 48, 16))
                        .expect("floats");
                    for f in &floats {
                        fnv1a(&mut hash, &f.to_bits().to_le_bytes());
                    }
                    for enc in [Encoding::Direct, Encoding::Srgb] {
                        let mut bytes = vec![0u8; 64 * 48 * 4];
                        let layout = PixelLayout::packed(64, 48, 4);
                        r.render_bytes(&p, &mut bytes, layout, ByteOrder::Rgba, enc)
                            .expect("bytes");
                        fnv1a(&mut hash, &bytes);
                    }
                    frames += 1;
                }
            }
        }
        (hash, frames)
    }

    /// The same bytes at every SIMD level: [`frames_hash`] at each level this build runs
    /// on this CPU, against one committed value. Run in the x86-64-v3 build (the
    /// repository's `.cargo/config.toml`: one level) and in the baseline x86-64 build of
    /// `.ci/run` (its SSE2 lanes, and the AVX2/FMA level chosen at run time): a result that
    /// depends on the lanes (e.g. a `mul_add` that fuses only with FMA) changes the hash at
    /// one of them. A change meant to alter the pictures updates `FRAMES_HASH` to the
    /// printed value.
    #[test]
    fn same_bytes_at_every_simd_level() {
        let levels = [SimdLevel::Build, SimdLevel::Avx2Fma];
        for level in levels.into_iter().filter(|l| l.available()) {
            let (hash, frames) = frames_hash(level);
            eprintln!("{}: {frames} frames, hash {hash:#018x}", level.describe());
            assert_eq!(
                hash, FRAMES_HASH,
                "at {level:?} the {frames} frames hash to {hash:#018x}, not \
                 {FRAMES_HASH:#018x}: a change that alters the pictures updates FRAMES_HASH; \
                 if only one build or level differs, a result depends on the SIMD level"
            );
        }
    }

    /// A level the build or the CPU lacks is refused, and the renderer keeps its own.
    #[test]
    fn an_unavailable_simd_level_falls_back_to_the_build() {
        let mut r = Renderer::new(1).expect("renderer");
        assert_eq!(r.simd_level(), SimdLevel::best());
        assert_eq!(r.set_simd_level(SimdLevel::Build), SimdLevel::Build);
        let avx2 = SimdLevel::Avx2Fma;
        let want = if avx2.available() {
            avx2
        } else {
            SimdLevel::Build
        };
        assert_eq!(r.set_simd_level(avx2), want);
        assert_eq!(r.simd_level(), want);
    }
}
