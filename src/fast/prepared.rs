//! The prepared scene: a scene in the fast path's layout, built once, whose camera, lights,
//! materials and mesh positions may change between frames.

use std::sync::Arc;

use crate::lighting::Lighting;
use crate::scene::{Camera, Light, Material, Mesh, Scene, validate};
use crate::{Error, Result};

use super::data::{CHUNK_TRIANGLES, Clusters, Geometry};
use super::kernel::{self, MaterialF32};
use super::plan::{Culling, Plan};
use super::shadow::Shadows;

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
pub struct Prepared {
    /// The scene this was prepared from: its output, switches and mesh topology hold.
    scene: Arc<Scene>,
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
    /// What the frames run (kernel, interpolation steps, culling); see [`super::plan`].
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

impl Prepared {
    /// The scene this was prepared from, as it was (the frames use [`Prepared::camera`],
    /// [`Prepared::lights`], [`Prepared::materials`] and the meshes as last set).
    pub fn scene(&self) -> &Scene {
        &self.scene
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
            .relight(&self.scene, &self.lights, &self.lighting, &self.materials);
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
        let base = &*self.scene;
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

    /// Prepares `scene` (a [`Scene`], moved in, or an [`Arc`] of one, shared) for the fast
    /// renderer: checks it ([`Scene::validate`] and the renderer's triangle limit), then
    /// builds its geometry, clusters, lighting, plan and shadow BVH. The prepared scene
    /// keeps the scene ([`Prepared::scene`]): it borrows nothing, so it may live in a
    /// handle, a viewer's state or another thread.
    pub fn new(scene: impl Into<Arc<Scene>>) -> Result<Prepared> {
        let scene: Arc<Scene> = scene.into();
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
        let lighting = Lighting::new(&scene);
        let ambient = scene.ambient + kernel::folded_ambient(&lighting);
        let materials: Vec<MaterialF32> = scene
            .materials
            .iter()
            .map(|m| MaterialF32::new(m, ambient))
            .collect();
        let geometry = Geometry::new(&scene);
        let clusters = Clusters::new(&geometry, scene.render.cull);
        let mut plan = Plan::new(&scene, &lighting, &materials);
        plan.describe_culling(
            clusters.list.len(),
            scene.triangle_count(),
            scene.render.cull,
        );
        let shadows =
            (scene.render.shadows && !scene.lights.is_empty()).then(|| Shadows::new(&geometry));
        Ok(Prepared {
            camera: scene.camera,
            lights: scene.lights.clone(),
            coefficients: scene.materials.clone(),
            scene,
            clusters,
            plan,
            geometry,
            lighting,
            materials,
            shadows,
        })
    }
}
