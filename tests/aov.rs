//! AOVs (depth, normals, mesh and triangle ids) of the fast renderer (`Dest::depth` and
//! the rest) against the reference renderer's (`reference::render_with_aovs`), scene by
//! scene, by the one rule of `Dest::depth` (the triangle that owns most of a pixel's
//! samples, ties to the lowest first sample), beside the fast-vs-reference image tests.
//!
//! Per case, over the pixels where both renderers' coverage agrees at every sample:
//! - mesh and triangle ids equal exactly;
//! - depth within [`DEPTH_REL`] relative: both evaluate the triangle's own plane at the
//!   pixel centre in f64 (the fast one through the vertices' clip coordinates, the
//!   reference through its depth-key plane), and round once to f32 (2^-24); the bound
//!   leaves room for the planes' f64 cancellation on steep triangles;
//! - normals within [`NORMAL_RAD`]: the fast renderer interpolates the vertex normals
//!   exactly (barycentrics of the eye ray), the reference over the snapped positions
//!   (1/256 pixel): on a triangle a few pixels wide that moves the weights by ~1e-3, and
//!   more at a centre extrapolated outside a small triangle (an edge pixel with several
//!   samples; 0.013 rad at worst in the default scene, under 2e-3 at one sample).
//!
//! The pixels where coverage differs are counted and bounded ([`DIFFERING_MAX`]); the
//! background's values, the buffer checks, thread counts, regions and the colour bytes are
//! tested below.

use std::path::PathBuf;

use machband::output::Aovs;
use machband::scene::Shading;
use machband::{Dest, Error, Image, Prepared, Region, Renderer, Scene};

/// Relative depth difference allowed.
const DEPTH_REL: f64 = 1e-4;
/// Angle between the renderers' normals allowed (radians).
const NORMAL_RAD: f64 = 0.02;
/// Share of the pixels whose coverage may differ between the renderers.
const DIFFERING_MAX: f64 = 0.01;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The fast renderer's frame of `p` (or `region` of it) at `threads`: linear pixels,
/// coverage, and every AOV.
fn fast(p: &Prepared, threads: usize, region: Option<Region>) -> (Image, Vec<u32>, Aovs) {
    let o = &p.scene().output;
    let region = region.unwrap_or(Region::full(o.width, o.height));
    let n = region.pixels();
    let mut a = Aovs {
        width: region.width(),
        height: region.height(),
        depth: vec![-1.0; n],
        normals: vec![-1.0; 3 * n],
        mesh_ids: vec![7; n],
        triangle_ids: vec![7; n],
    };
    let mut cov = vec![0; n * o.samples as usize];
    let mut image = Image::default();
    let dest = Dest::linear_image(&mut image)
        .region(region)
        .coverage(&mut cov)
        .depth(&mut a.depth)
        .normals(&mut a.normals)
        .mesh_ids(&mut a.mesh_ids)
        .triangle_ids(&mut a.triangle_ids);
    let mut r = Renderer::new(threads).expect("pool");
    r.render(p, dest).expect("fast render");
    (image, cov, a)
}

fn load(path: &str, shading: Option<Shading>, samples: Option<u32>) -> Scene {
    let path = root().join(path);
    let mut scene = if path.extension().is_some_and(|e| e == "glb") {
        Scene::from_gltf(&path)
    } else {
        Scene::load(&path)
    }
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if let Some(s) = shading {
        scene.render.shading = s;
    }
    if let Some(s) = samples {
        scene.output.samples = s;
    }
    let (w, h) = (scene.output.width, scene.output.height);
    if w * h > 320 * 240 {
        // A test size of the scene's aspect.
        scene.output.width = 320;
        scene.output.height = (320 * h / w).max(1);
    }
    scene
}

/// The angle between two unit vectors.
fn angle(a: &[f32], b: &[f32]) -> f64 {
    let dot: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| f64::from(*x) * f64::from(*y))
        .sum();
    dot.clamp(-1.0, 1.0).acos()
}

/// Pixel `p`'s values are the background's.
fn is_background(a: &Aovs, p: usize) -> bool {
    a.depth[p] == f32::INFINITY
        && a.normals[3 * p..3 * p + 3] == [0.0; 3]
        && a.mesh_ids[p] == u32::MAX
        && a.triangle_ids[p] == u32::MAX
}

/// What differs between the renderers' AOVs over the pixels both cover alike.
#[derive(Debug, Default)]
struct Figures {
    compared: usize,
    differing_coverage: usize,
    id_mismatches: usize,
    worst_depth: f64,
    worst_normal: f64,
    first_bad: Option<(usize, usize)>,
}

fn compare(name: &str, scene: &Scene) {
    let s = scene.output.samples as usize;
    let (w, h) = (scene.output.width as usize, scene.output.height as usize);
    let (frame, r) =
        machband::reference::render_with_aovs(scene, &|_| std::ops::ControlFlow::Continue(()))
            .unwrap_or_else(|e| panic!("{name}: reference: {e}"));
    let p = Prepared::new(scene.clone()).expect("prepare");
    let (_, cov, f) = fast(&p, 2, None);
    let mut fig = Figures::default();
    for px in 0..w * h {
        let samples = px * s..(px + 1) * s;
        if cov[samples.clone()] != frame.coverage[samples] {
            fig.differing_coverage += 1;
            continue;
        }
        if cov[px * s..(px + 1) * s].iter().all(|&o| o == u32::MAX) {
            assert!(
                is_background(&f, px),
                "{name}: fast pixel {px} not background"
            );
            assert!(
                is_background(&r, px),
                "{name}: reference pixel {px} not background"
            );
            continue;
        }
        fig.compared += 1;
        let ids_agree =
            (f.mesh_ids[px], f.triangle_ids[px]) == (r.mesh_ids[px], r.triangle_ids[px]);
        fig.id_mismatches += usize::from(!ids_agree);
        if ids_agree && r.mesh_ids[px] == u32::MAX {
            // The background won the pixel's samples (with several samples).
            assert!(
                is_background(&f, px) && is_background(&r, px),
                "{name}: pixel {px}"
            );
            continue;
        }
        let dd =
            (f64::from(f.depth[px]) - f64::from(r.depth[px])).abs() / f64::from(r.depth[px]).abs();
        let dn = angle(
            &f.normals[3 * px..3 * px + 3],
            &r.normals[3 * px..3 * px + 3],
        );
        let close = dd <= DEPTH_REL && dn <= NORMAL_RAD;
        let bad = !ids_agree || !close;
        if bad && fig.first_bad.is_none() {
            fig.first_bad = Some((px % w, px / w));
        }
        fig.worst_depth = fig
            .worst_depth
            .max(if dd.is_nan() { f64::INFINITY } else { dd });
        fig.worst_normal = fig
            .worst_normal
            .max(if dn.is_nan() { f64::INFINITY } else { dn });
    }
    let fine = fig.id_mismatches == 0
        && fig.worst_depth <= DEPTH_REL
        && fig.worst_normal <= NORMAL_RAD
        && fig.differing_coverage as f64 <= DIFFERING_MAX * (w * h) as f64
        && fig.compared > 0;
    let at = fig.first_bad.map(|(x, y)| {
        let px = y * w + x;
        format!(
            " first at ({x}, {y}): fast {} {} {} {:?}, reference {} {} {} {:?}",
            f.mesh_ids[px],
            f.triangle_ids[px],
            f.depth[px],
            &f.normals[3 * px..3 * px + 3],
            r.mesh_ids[px],
            r.triangle_ids[px],
            r.depth[px],
            &r.normals[3 * px..3 * px + 3]
        )
    });
    assert!(
        fine,
        "{name}: {w}x{h}, {s} samples: {fig:?}{}",
        at.unwrap_or_default()
    );
}

macro_rules! cases {
    ($($name:ident: $path:expr, $shading:expr, $samples:expr;)*) => {$(
        #[test]
        fn $name() {
            compare(stringify!($name), &load($path, $shading, $samples));
        }
    )*};
}

use Shading::{Flat, Gouraud, Phong};

cases! {
    default_scene: "assets/scenes/default.toml", None, None;
    sphere_flat: "assets/scenes/bench/sphere.toml", Some(Flat), Some(1);
    sphere_gouraud: "assets/scenes/bench/sphere.toml", Some(Gouraud), Some(1);
    sphere_phong_4: "assets/scenes/bench/sphere.toml", Some(Phong), Some(4);
    bunny_gouraud_4: "assets/scenes/bench/bunny.toml", Some(Gouraud), Some(4);
    bunny_flat_4: "assets/scenes/bench/bunny.toml", Some(Flat), Some(4);
    two_sided: "assets/scenes/two-sided.toml", Some(Phong), Some(1);
    materials_grid: "assets/scenes/materials-grid.toml", None, Some(4);
    near_clipping: "tests/scenes/near-clipping.toml", None, None;
    orthographic: "tests/scenes/orthographic.toml", None, None;
    linear_interpolation: "tests/scenes/linear-interpolation.toml", None, None;
    cull_front_two_sided: "tests/scenes/cull-front.toml", Some(Gouraud), None;
    multisample_16: "tests/scenes/msaa16.toml", None, None;
    gltf_cube: "tests/data/gltf/cube_trs.glb", None, Some(4);
}

/// A square facing the camera at a known distance: its depth is that distance at every
/// pixel it covers, its normal the square's, its ids (mesh 1 of 2, triangles 0 and 1).
#[test]
fn depth_is_the_distance_along_the_view_axis() {
    for ortho in [false, true] {
        let mut scene = load("assets/scenes/default.toml", Some(Phong), Some(1));
        let square = |z: f64| {
            let p = [
                [-50.0, -50.0, z],
                [50.0, -50.0, z],
                [50.0, 50.0, z],
                [-50.0, 50.0, z],
            ];
            machband::scene::Mesh::from_triangles(
                p.iter()
                    .map(|&[x, y, z]| glam::DVec3::new(x, y, z))
                    .collect(),
                vec![[0, 1, 2], [0, 2, 3]],
                machband::scene::Normals::Face,
            )
            .expect("square")
        };
        scene.camera = machband::scene::Camera {
            eye: glam::DVec3::new(0.0, 0.0, 10.0),
            target: glam::DVec3::ZERO,
            up: glam::DVec3::Y,
            ..scene.camera
        };
        if ortho {
            scene.camera.projection = machband::scene::Projection::Orthographic { height: 4.0 };
        }
        // The first mesh behind the second: the second hides it everywhere.
        scene.meshes = vec![square(-3.0), square(-0.5)];
        let p = Prepared::new(scene).expect("prepare");
        let (_, _, a) = fast(&p, 1, None);
        for px in 0..a.depth.len() {
            assert!(
                (a.depth[px] - 10.5).abs() < 1e-5,
                "{ortho} {px}: {}",
                a.depth[px]
            );
            assert_eq!(a.normals[3 * px..3 * px + 3], [0.0, 0.0, 1.0]);
            assert_eq!(a.mesh_ids[px], 1);
            assert!(a.triangle_ids[px] < 2);
        }
    }
}

/// AOVs are the same bytes at 1 and 2 threads, a region's are those pixels of the
/// frame's, and asking for them changes no colour byte.
#[test]
fn same_bytes_at_threads_and_regions_and_colour_unchanged() {
    let scene = load("assets/scenes/bench/bunny.toml", Some(Phong), Some(4));
    let (w, h) = (scene.output.width, scene.output.height);
    let p = Prepared::new(scene).expect("prepare");
    let (image, cov, one) = fast(&p, 1, None);
    let (_, _, two) = fast(&p, 2, None);
    let bits = |a: &Aovs| {
        let f = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            f(&a.depth),
            f(&a.normals),
            a.mesh_ids.clone(),
            a.triangle_ids.clone(),
        )
    };
    assert_eq!(bits(&one), bits(&two), "1 and 2 threads");
    let mut plain = Image::default();
    let mut plain_cov = vec![0; cov.len()];
    Renderer::new(1)
        .expect("pool")
        .render(&p, Dest::linear_image(&mut plain).coverage(&mut plain_cov))
        .expect("plain");
    let px = |i: &Image| {
        i.pixels
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert!(
        px(&plain) == px(&image) && plain_cov == cov,
        "AOVs changed the colour"
    );
    for region in [
        Region::new(w / 5, h / 4, w - 3, h - 2, w, h).expect("region"),
        Region::new(61, 3, 70, 130, w, h).expect("region"),
    ] {
        let (_, _, part) = fast(&p, 2, Some(region));
        let rw = region.width() as usize;
        for y in 0..region.height() as usize {
            for x in 0..rw {
                let (i, f) = (
                    y * rw + x,
                    (y + region.y0 as usize) * w as usize + x + region.x0 as usize,
                );
                assert_eq!(
                    part.depth[i].to_bits(),
                    one.depth[f].to_bits(),
                    "{region} depth"
                );
                assert_eq!(
                    part.normals[3 * i..3 * i + 3],
                    one.normals[3 * f..3 * f + 3]
                );
                assert_eq!(part.mesh_ids[i], one.mesh_ids[f]);
                assert_eq!(part.triangle_ids[i], one.triangle_ids[f]);
            }
        }
    }
}

/// A buffer of the wrong length is an `Error::Buffer` naming it, before anything is drawn.
#[test]
fn a_wrong_length_is_a_buffer_error_naming_it() {
    let scene = load("assets/scenes/default.toml", None, Some(1));
    let n = (scene.output.width * scene.output.height) as usize;
    let p = Prepared::new(scene).expect("prepare");
    let mut r = Renderer::new(1).expect("pool");
    let (mut depth, mut normals) = (vec![0f32; n + 1], vec![0f32; 3 * n - 1]);
    let (mut mesh, mut tri) = (vec![0u32; n - 1], vec![0u32; 0]);
    for what in ["depth", "normals", "mesh ids", "triangle ids"] {
        let mut image = Image::default();
        let dest = Dest::linear_image(&mut image);
        let dest = match what {
            "depth" => dest.depth(&mut depth),
            "normals" => dest.normals(&mut normals),
            "mesh ids" => dest.mesh_ids(&mut mesh),
            _ => dest.triangle_ids(&mut tri),
        };
        match r.render(&p, dest) {
            Err(Error::Buffer(m)) => assert!(m.contains(&format!("a {what} buffer")), "{m}"),
            other => panic!("{what}: {:?}", other.map(|_| ())),
        }
        assert!(image.pixels.is_empty(), "{what}: drew before the check");
    }
    // The debug coverage counts write no pixels and take no AOV.
    let mut counts = vec![0u32; n];
    let mut depth = vec![0f32; n];
    match r.render(&p, Dest::coverage_counts(&mut counts).depth(&mut depth)) {
        Err(Error::Buffer(m)) => assert!(m.contains("coverage counts"), "{m}"),
        other => panic!("counts with depth: {:?}", other.map(|_| ())),
    }
}

/// `render --aov` writes the asked layers beside RGBA (fast and reference renderer), the
/// same values the library gives and the same RGBA as without `--aov`; read back by
/// `read_exr_aovs`.
#[test]
fn cli_writes_the_asked_layers_into_the_exr() {
    let dir = crate::common::scratch("cli_aov");
    let scene = root().join("tests/scenes/msaa4.toml");
    let scene = scene.to_str().expect("path");
    let size = ["--width", "96", "--height", "64"];
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["render", scene, "-o", out];
        args.extend_from_slice(&size);
        args.extend_from_slice(extra);
        crate::common::ok(&dir, &args);
        machband::output::read_exr(&dir.join(out)).expect("read")
    };
    let plain = run("plain.exr", &[]);
    let all = run("all.exr", &["--aov", "depth,normal,mesh,triangle"]);
    assert_eq!(plain.pixels, all.pixels, "--aov changed the colour");
    let a = machband::output::read_exr_aovs(&dir.join("all.exr")).expect("aovs");
    let mut s = Scene::load(&root().join("tests/scenes/msaa4.toml")).expect("scene");
    (s.output.width, s.output.height) = (96, 64);
    let (_, _, lib) = fast(&Prepared::new(s.clone()).expect("prepare"), 1, None);
    assert_eq!(a, lib, "the layers are the library's AOVs");
    run("some.exr", &["--aov", "mesh,depth"]);
    let some = machband::output::read_exr_aovs(&dir.join("some.exr")).expect("aovs");
    assert!(some.normals.is_empty() && some.triangle_ids.is_empty());
    assert_eq!(
        (some.depth, some.mesh_ids),
        (lib.depth, lib.mesh_ids.clone())
    );
    run("ref.exr", &["--aov", "mesh", "--renderer", "reference"]);
    let r = machband::output::read_exr_aovs(&dir.join("ref.exr")).expect("aovs");
    let agree = r
        .mesh_ids
        .iter()
        .zip(&lib.mesh_ids)
        .filter(|(a, b)| a == b)
        .count();
    assert!(
        agree * 100 >= 99 * lib.mesh_ids.len(),
        "reference mesh ids: {agree}"
    );
}

/// `--aov` with a PNG, bands, a region or an unknown name is a clear error naming the
/// flag, and writes no file.
#[test]
fn cli_refuses_aov_where_it_cannot_write_it() {
    let dir = crate::common::scratch("cli_aov_refused");
    for (args, needle) in [
        (&["-o", "out.png", "--aov", "depth"][..], "--aov"),
        (
            &["-o", "out.exr", "--aov", "depth", "--band-rows", "8"][..],
            "--band-rows",
        ),
        (
            &["-o", "out.exr", "--aov", "depth", "--region", "0,0,8,8"][..],
            "--region",
        ),
        (&["-o", "out.exr", "--aov", "colour"][..], "unknown AOV"),
    ] {
        let mut all = vec!["render", "--width", "32", "--height", "16"];
        all.extend_from_slice(args);
        crate::common::bad_input(&dir, &all, needle);
        assert!(!dir.join("out.png").exists() && !dir.join("out.exr").exists());
    }
}
