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
mod aov;
mod binner;
mod chunk;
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
    pub(super) use super::framebuffer::Pixel;
    pub(super) use super::{chunk, tile, vertex};
    pub fn available() -> bool {
        false
    }
}

// The public face and the driver: the prepared scene, the destination of a frame, the
// renderer, and the frame's run of the stages.
mod dest;
mod driver;
mod prepared;
mod renderer;

pub use data::CullStats;
pub use dest::{Dest, PixelLayout};
pub use driver::{SimdLevel, StageTimes};
pub use framebuffer::Pixel;
pub use plan::Culling;
pub use prepared::Prepared;
pub use renderer::Renderer;

/// The door for the project's own tests and benches ([`crate::internals`]).
pub mod internals {
    pub use super::kernel::features;
    pub use super::plan::{Plan, Variant, ablation_variants};
}

#[cfg(test)]
mod tests {
    use super::data::CullStats;
    use super::{Dest, PixelLayout, Prepared, Renderer, SimdLevel, cull};
    use crate::scene::{Cull, Encoding, Scene, Shading};
    use glam::DVec3;

    /// Every triangle of a cluster that culling drops is one the binner drops anyway (no
    /// setup at all), checked on the real pipeline with culling off; returns the culling
    /// counts.
    fn culled_are_dropped(r: &mut Renderer, scene: &Scene) -> CullStats {
        let mut p = Prepared::new(scene.clone()).expect("prepare");
        p.plan.culling.clusters = false;
        let mut image = crate::Rgba8Image::default();
        r.render(&p, Dest::image(&mut image)).expect("frame");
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
                    let p = Prepared::new(s).expect("prepare");
                    let mut floats = vec![0f32; 64 * 48 * 4];
                    let layout = PixelLayout::packed(64, 48, 16);
                    r.render(&p, Dest::linear(&mut floats, layout))
                        .expect("floats");
                    for f in &floats {
                        fnv1a(&mut hash, &f.to_bits().to_le_bytes());
                    }
                    for enc in [Encoding::Direct, Encoding::Srgb] {
                        let mut bytes = vec![0u8; 64 * 48 * 4];
                        let layout = PixelLayout::packed(64, 48, 4);
                        r.render(&p, Dest::rgba8(&mut bytes, layout, enc))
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
