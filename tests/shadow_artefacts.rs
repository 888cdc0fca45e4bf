//! Shadow artefacts on tessellated curved surfaces, counted: the default scene
//! (`assets/scenes/default.toml`) with `shadows = true`, against the same render without
//! shadows.
//!
//! An artefact pixel is a *dip on an edge*: a pixel whose samples lie on two triangles
//! that share an edge (two vertex positions equal: one tessellated surface), and whose
//! luminance is below both of its neighbours along a row, or both along a column, by more
//! than [`DIP`] (linear units), in the render with shadows, where the render without
//! shadows has no dip there. Those are the dotted lines that self-shadowing draws along
//! a tessellation's edges (shadow rays from a pixel centre extrapolated past its
//! triangle's edge, under the neighbouring facet). Thin shadows that the geometry really
//! casts (where the spout enters the body, under the lid's rim) lie where different
//! surfaces meet, not on an edge within one, and are not counted; nor is the aliasing of
//! hard shadow edges on the flat ground.
//!
//! The fast renderer is checked on the whole default scene; the reference renderer on the
//! teapot alone at 240x135 (brute-force shadow rays over its triangles only, the point
//! and directional lights), so that it finishes in seconds.

use glam::DVec3;
use machband::{Frame, Image, Renderer, Scene, reference};

/// The smallest luminance dip (linear) that counts as an artefact.
const DIP: f32 = 0.01;
/// Artefact pixels allowed, per case: about a quarter of what the shadow rule without
/// the exception for the facets beside a shading point gave (fast 1280x720: 365, fast
/// 2560x1440: 622, reference close-up: 195; with it 79, 82 and 54). Not zero: where
/// two facets meet at a concave crease (the knob on the lid, the spout's lip) and the
/// light grazes, the neighbouring facet really stands between the point and the light.
const ALLOWED_FAST: usize = 100;
const ALLOWED_REFERENCE: usize = 60;

fn luminance(p: [f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

/// Pixels that dip below both neighbours along a row or a column by more than [`DIP`].
fn dips(image: &Image) -> Vec<bool> {
    let (w, h) = (image.width as usize, image.height as usize);
    let y = |x: usize, r: usize| luminance(image.pixels[r * w + x]);
    let mut out = vec![false; w * h];
    for r in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let c = y(x, r);
            let row = y(x - 1, r).min(y(x + 1, r)) - c > DIP;
            let col = y(x, r - 1).min(y(x, r + 1)) - c > DIP;
            out[r * w + x] = row || col;
        }
    }
    out
}

/// Per pixel, whether two of its samples lie on distinct triangles sharing an edge.
fn on_shared_edge(scene: &Scene, frame: &Frame) -> Vec<bool> {
    let triangles: Vec<[[u64; 3]; 3]> = scene
        .meshes
        .iter()
        .flat_map(|m| {
            m.triangles
                .iter()
                .map(|t| t.map(|i| m.positions[i as usize].to_array().map(f64::to_bits)))
        })
        .collect();
    let shares_edge = |a: u32, b: u32| {
        let (ta, tb) = (&triangles[a as usize], &triangles[b as usize]);
        ta.iter().filter(|p| tb.contains(p)).count() >= 2
    };
    let n = frame.samples as usize;
    frame
        .coverage
        .chunks_exact(n)
        .map(|px| {
            let ids: Vec<u32> = px
                .iter()
                .copied()
                .filter(|&id| (id as usize) < triangles.len())
                .collect();
            ids.iter()
                .any(|&a| ids.iter().any(|&b| a != b && shares_edge(a, b)))
        })
        .collect()
}

/// Dips of `shadowed` on shared edges where `plain` has none. With `MACHBAND_ARTEFACT_MAP=1`, writes the
/// shadowed render with its artefact pixels in red to `target/test-diffs/<name>.ppm`.
fn artefacts(name: &str, scene: &Scene, shadowed: &Frame, plain: &Image) -> usize {
    let edges = on_shared_edge(scene, shadowed);
    let shadowed = &shadowed.image;
    let found: Vec<bool> = dips(shadowed)
        .iter()
        .zip(dips(plain))
        .zip(edges)
        .map(|((s, p), e)| *s && !p && e)
        .collect();
    if std::env::var("MACHBAND_ARTEFACT_MAP").is_ok_and(|v| v == "1") {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-diffs");
        std::fs::create_dir_all(&dir).expect("test-diffs folder");
        let mut ppm = format!("P6 {} {} 255\n", shadowed.width, shadowed.height).into_bytes();
        for (p, &bad) in shadowed.pixels.iter().zip(&found) {
            let c = if bad {
                [255, 0, 0]
            } else {
                [0, 1, 2].map(|k| (p[k].clamp(0.0, 1.0) * 255.0).round() as u8)
            };
            ppm.extend_from_slice(&c);
        }
        std::fs::write(dir.join(format!("{name}.ppm")), ppm).expect("write the map");
    }
    found.iter().filter(|&&b| b).count()
}

fn default_scene(width: u32, height: u32) -> Scene {
    let mut s = Scene::default_scene().expect("the default scene");
    s.output.width = width;
    s.output.height = height;
    s
}

fn fast(scene: &Scene) -> Frame {
    Renderer::new(0)
        .and_then(|mut r| r.render_frame(scene))
        .expect("fast render")
}

fn fast_count(width: u32, height: u32) -> usize {
    let mut s = default_scene(width, height);
    s.render.shadows = false;
    let plain = fast(&s).image;
    s.render.shadows = true;
    let shadowed = fast(&s);
    artefacts(
        &format!("artefacts-fast-{width}x{height}"),
        &s,
        &shadowed,
        &plain,
    )
}

#[test]
fn fast_default_scene_with_shadows_has_no_dotted_edges() {
    let n = fast_count(1280, 720);
    assert!(
        n <= ALLOWED_FAST,
        "fast renderer, default scene 1280x720 with shadows: {n} artefact pixels (allowed {ALLOWED_FAST})"
    );
}

/// The resolution; slow in a debug build, so run on request:
/// `cargo test --release --test main -- shadow_artefacts:: --ignored`.
#[test]
#[ignore]
fn fast_default_scene_with_shadows_has_no_dotted_edges_at_2560x1440() {
    let n = fast_count(2560, 1440);
    assert!(
        n <= ALLOWED_FAST,
        "fast renderer, default scene 2560x1440 with shadows: {n} artefact pixels (allowed {ALLOWED_FAST})"
    );
}

#[test]
fn reference_teapot_close_up_with_shadows_has_no_dotted_edges() {
    let mut s = default_scene(240, 135);
    // The teapot alone (mesh 1), filling the view.
    s.meshes = vec![s.meshes[1].clone()];
    s.lights.truncate(2);
    s.camera.eye = DVec3::new(0.0, 1.6, 3.2);
    s.camera.target = DVec3::new(0.0, 0.8, -0.4);
    s.render.shadows = false;
    let plain = reference::render(&s).expect("reference render").image;
    s.render.shadows = true;
    let shadowed = reference::render(&s).expect("reference render");
    let n = artefacts("artefacts-reference", &s, &shadowed, &plain);
    assert!(
        n <= ALLOWED_REFERENCE,
        "reference renderer, teapot close-up 240x135 with shadows: {n} artefact pixels (allowed {ALLOWED_REFERENCE})"
    );
}
