//! Outputs beyond memory: a clear error or a render, never an abort.

use super::*;

/// Runs the `machband` binary under a virtual memory limit of `limit_mib` (so that an
/// allocation beyond it fails instead of being killed later) in `dir`.
fn machband_limited(dir: &Path, limit_mib: u64, args: &str) -> std::process::Output {
    let bin = env!("CARGO_BIN_EXE_machband");
    std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {}; exec '{bin}' {args}",
            limit_mib * 1024
        ))
        .current_dir(dir)
        // One malloc arena: a worker thread's first allocation would otherwise reserve
        // 64 MiB of address space at a moment that varies from run to run (a flaky limit).
        .env("MALLOC_ARENA_MAX", "1")
        .output()
        .expect("run machband")
}

/// Asserts a clean failure: exit code `code` (2 bad input, 1 memory; not a signal: an
/// abort is 134), one stderr line in the CLI's form containing `needle`, and no output
/// file left behind.
fn assert_clean_error(
    out: &std::process::Output,
    code: i32,
    needle: &str,
    file: &Path,
    what: &str,
) {
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{what}: {:?}: {}", out.status, err.trim());
    assert!(
        out.status.code() == Some(code)
            && err.lines().count() == 1
            && err.starts_with("machband: error: ")
            && err.contains(needle),
        "{what}: expected exit {code} and one error line containing '{needle}', got {:?}: {err}",
        out.status
    );
    assert!(!file.exists(), "{what}: {} was written", file.display());
}

const TINY: &str = "format = 1\n[output]\nwidth = 24\nheight = 16\n\
[[light]]\nposition = [0.0, 0.0, 1.0, 0.0]\n\
[[mesh]]\nsphere = { radius = 1.0, segments = 8, rings = 4 }\n";

/// A 32768 x 32768 and a 100000 x 100000 output through the CLI (under an 8 GiB address
/// space limit, so nothing here can take the machine's memory), both renderers, 1 and 16
/// samples: each a one-line error, never an abort. The fast renderer's cases write EXR
/// (its linear frame is 16 GiB; a PNG is rendered straight into 4 GiB of bytes and fits,
/// see `render_32768_rgba8`). The reference renderer's frame (32 GiB at 1 sample, 320 GiB
/// at 16) is refused before any allocation where it exceeds the memory available. In the
/// library, a hand-built 100000 x 100000 scene is an error naming output.width in both
/// renderers and the coverage counts.
#[test]
fn outputs_of_32768_and_100000_pixels_are_a_clear_error_never_an_abort() {
    let dir = scratch().join("huge");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("tiny.toml"), TINY).expect("scene");
    let need_reference = 32u64 << 30;
    let memory_short =
        machband::internals::memory::available().is_some_and(|a| a / 8 * 7 < need_reference);
    for (args, needle) in [
        ("--width 32768 --height 32768", "cannot render"),
        ("--width 32768 --height 32768 --samples 16", "cannot render"),
        (
            "--width 32768 --height 32768 --renderer reference",
            if memory_short {
                "needs 32768 MiB"
            } else {
                "reference renderer"
            },
        ),
        (
            "--width 32768 --height 32768 --samples 16 --renderer reference",
            "reference renderer",
        ),
        ("--width 100000 --height 100000", "100000"),
        (
            "--width 100000 --height 100000 --renderer reference",
            "100000",
        ),
    ] {
        let file = if args.contains("reference") {
            "out.png"
        } else {
            "out.exr"
        };
        let out = machband_limited(&dir, 8192, &format!("render tiny.toml {args} -o {file}"));
        let code = if args.contains("100000") { 2 } else { 1 };
        assert_clean_error(&out, code, needle, &dir.join(file), args);
    }
    let mut scene = parse(TINY).expect("tiny");
    scene.output.width = 100_000;
    scene.output.height = 100_000;
    let mut r = Renderer::new(1).expect("pool");
    let errors = [
        r.render_frame(&scene).err(),
        r.render_rgba8(&scene).err(),
        linear_image(&mut r, &scene).err(),
        coverage_counts(&mut r, &scene).err(),
        machband::reference::render(&scene).err(),
    ];
    for e in errors {
        let msg = e.map(|e| e.to_string()).unwrap_or_default();
        eprintln!("100000 x 100000 in the library: {msg}");
        assert!(msg.contains("output.width"), "100000 x 100000: '{msg}'");
    }
}

/// Regression (fixed in src/output.rs: the PNG conversion reserves fallibly and checks
/// the memory available): an image that rendered but whose file conversion did not fit
/// (RGBA8 bytes for PNG, a second and third f32 copy for EXR through the image crate)
/// aborted the process (SIGABRT, exit 134, no message); at 16384 x 16384 under a 4.6 GiB
/// limit, and here at 8192 x 8192 under 1200 MiB (the 1 GiB image fits, its PNG bytes did
/// not). Since then the CLI's fast renderer draws a PNG straight into its 256 MiB of bytes
/// and EXR is written from the image in place, so both are written (at the image's size);
/// the conversion itself (for the reference renderer's images and library callers) stays
/// fallible.
#[test]
fn writing_an_image_beyond_memory_aborted() {
    let dir = scratch().join("write-abort");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("tiny.toml"), TINY).expect("scene");
    let run = |file: &str| {
        machband_limited(
            &dir,
            1200,
            &format!("render tiny.toml --threads 1 --width 8192 --height 8192 -o {file}"),
        )
    };
    for file in ["out.png", "out.exr"] {
        let out = run(file);
        assert!(
            out.status.success(),
            "{file} under 1200 MiB: {:?}: {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        let size = image::image_dimensions(dir.join(file)).expect("read the image header");
        assert_eq!(size, (8192, 8192), "{file}");
    }
}

/// A 32768 x 32768 render into an RGBA8 target (4 GiB, about 10 s on 2 cores): a render,
/// finite and correct where checked (the background in the corners, the lit sphere in the
/// middle, the same as a 1024 x 1024 render's centre pixel).
#[test]
#[ignore = "4 GiB, run once for docs/stability.md"]
fn render_32768_rgba8() {
    let mut scene = parse(TINY).expect("tiny");
    let enc = scene.output.encoding;
    let mut r = Renderer::new(2).expect("pool");
    scene.output.width = 1024;
    scene.output.height = 1024;
    let small = linear_image(&mut r, &scene).expect("1024");
    let centre = <[u8; 4] as machband::Pixel>::from_linear(
        [
            small.pixel(512, 512)[0],
            small.pixel(512, 512)[1],
            small.pixel(512, 512)[2],
        ],
        enc,
    );
    scene.output.width = 32768;
    scene.output.height = 32768;
    let prepared = machband::Prepared::new(scene).expect("prepare");
    let mut px = machband::internals::memory::alloc(32768 * 32768, [0u8; 4], "the test frame")
        .expect("4 GiB");
    let t = std::time::Instant::now();
    let layout = machband::PixelLayout::packed(32768, 32768, 4);
    r.render(&prepared, Dest::rgba8(px.as_flattened_mut(), layout, enc))
        .expect("32768 x 32768 render");
    let at = |x: usize, y: usize| px[y * 32768 + x];
    eprintln!(
        "32768 x 32768 RGBA8 in {:.1} s: corner {:?}, centre {:?} (1024: {centre:?})",
        t.elapsed().as_secs_f64(),
        at(0, 0),
        at(16384, 16384)
    );
    assert!(at(0, 0) == [0, 0, 0, 255] && at(32767, 32767) == [0, 0, 0, 255]);
    let c = at(16384, 16384);
    assert!(
        (0..3).all(|k| c[k].abs_diff(centre[k]) <= 1) && c != [0, 0, 0, 255],
        "centre {c:?}, 1024 render {centre:?}"
    );
}

/// Regression (found by the `render_small` fuzz target; fixed in src/fast/kernel.rs): a
/// shading point exactly at a point light (d = 0; the format: L = N) with attenuation
/// [1, 0, 1] lit NaN in the fast renderer: the distance was d2 * rsqrt(d2) = 0 * inf. Here
/// a triangle's vertex sits at the light and projects to the window centre, where
/// Gouraud lights that vertex and Phong with 8 samples shades the centre pixel exactly
/// there. Every output value finite in both renderers, the same owners, the colour
/// within 2 levels of the reference except at that one Phong pixel: there the fast
/// renderer's point is exactly the light (L = N: ambient 0.04 + diffuse 0.8 + specular
/// 1, times the covered fraction), while the reference's f64 plane lands 1e-17 off it,
/// where L lies in the surface and only the ambient term lights it (the format's rule is
/// discontinuous at d = 0).
#[test]
fn shading_point_at_a_point_light_lit_nan() {
    write_obj(
        "at-light.obj",
        "v 0 0 0\nv 2 0 0\nv 0 2 0\nv 0 0 0\nv -2 0 0\nv 0 -2 0\nf 1 2 3\nf 4 5 6\n",
    );
    for shading in ["flat", "gouraud", "phong"] {
        for samples in [1, 8] {
            let text = format!(
                "format = 1\n[output]\nwidth = 15\nheight = 15\nsamples = {samples}\n[render]\nshading = \"{shading}\"\nclamp = false\n\
                 [camera]\neye = [0.0, 0.0, 5.0]\nnear = 0.1\n\
                 [[light]]\nposition = [0.0, 0.0, 0.0, 1.0]\nattenuation = [1.0, 0.0, 1.0]\nspot_cutoff_deg = 90.0\n\
                 [[material]]\nname = \"m\"\nspecular = [1.0, 1.0, 1.0]\nshininess = 1e4\n\
                 [[mesh]]\nobj = \"at-light.obj\"\nmaterial = \"m\"\nnormals = \"face\"\n"
            );
            let scene = parse(&text).unwrap_or_else(|e| panic!("{e}"));
            let label = format!("light at the point, {shading}, {samples} samples");
            let fast = Renderer::new(1)
                .expect("pool")
                .render_frame(&scene)
                .expect("fast");
            let reference = machband::reference::render(&scene).expect("reference");
            let owners_differ = fast
                .coverage
                .iter()
                .zip(&reference.coverage)
                .filter(|(a, b)| a != b)
                .count();
            let centre = 7 * 15 + 7;
            let mut max = 0f64;
            for (i, (a, b)) in fast
                .image
                .pixels
                .iter()
                .zip(&reference.image.pixels)
                .enumerate()
            {
                if shading == "phong" && samples == 8 && i == centre {
                    continue;
                }
                for c in 0..3 {
                    max = max.max((f64::from(a[c]) - f64::from(b[c])).abs() * 255.0);
                }
            }
            let s = samples as usize;
            let covered = fast.coverage[centre * s..(centre + 1) * s]
                .iter()
                .filter(|&&t| t != machband::output::NO_TRIANGLE)
                .count();
            let at_light = f64::from(fast.image.pixels[centre][0]);
            let expected = 1.84 * covered as f64 / samples as f64;
            eprintln!(
                "{label}: non-finite {:?}, owners differing {owners_differ}, max {max:.4} levels; centre pixel {at_light} ({covered} samples covered; L = N gives {expected})",
                (non_finite(&fast), non_finite(&reference))
            );
            assert!(
                non_finite(&fast) == 0
                    && non_finite(&reference) == 0
                    && owners_differ == 0
                    && max <= 2.0,
                "{label}: non-finite {:?}, owners differing {owners_differ}, max {max} levels",
                (non_finite(&fast), non_finite(&reference))
            );
            if shading == "phong" && samples == 8 {
                assert!(
                    covered > 0 && (at_light - expected).abs() <= 0.01 * expected,
                    "{label}: the pixel at the light is {at_light}, L = N gives {expected}"
                );
            }
        }
    }
}

/// Regression (found by the `render_small` fuzz target; fixed in src/fast/setup.rs,
/// src/scene/camera.rs `key_plane` and src/reference/mod.rs `draw_piece`): the planes of a
/// triangle were taken from its first vertex. Where that vertex lies far outside the
/// window (on the guard band, 5e8 pixels out, after clipping), the fast renderer's f32
/// planes from it had no digits left for the visible pixels (1/w came out 0, 0.5 or 1
/// instead of 0.3: Phong lit NaN, 0 * inf, with infinite attenuation; a vertex at 1e6:
/// Gouraud 1.3 levels off, mean 0.095), and in both renderers the f64 gradient itself
/// cancelled (products of 5e8-pixel differences and 1e7 values: relative error 6e-5; a
/// vertex at 1e12: the reference 7.5 levels off, the fast renderer 22). Now the planes'
/// origin is the vertex nearest the pixels drawn, and the fast renderer's f32 planes are
/// evaluated from the corner of the pixel box. The far vertex first in the triangle, at
/// 1e6, 1e12 and 1e30 to the side and along the view axis, Gouraud and Phong: finite, the
/// same owners, within 0.01 level of the reference.
#[test]
fn attribute_planes_from_a_first_vertex_far_outside_the_window_lost_their_digits() {
    for (k, v) in [
        "v 1e6 1e6 0",
        "v 1e12 1e12 0",
        "v 1e30 1e30 1e30",
        "v 0.5 0.5 -1e12",
    ]
    .iter()
    .enumerate()
    {
        for shading in ["gouraud", "phong"] {
            let file = format!("far-first{k}.obj");
            write_obj(&file, &format!("{v}\nv -1 -1 0\nv 1 -1 0\nf 1 2 3\n"));
            let text = format!(
                "{}[camera]\nfovy_deg = 60.0\nfar = 1e3\n{LIT}[[mesh]]\nobj = \"{file}\"\nmaterial = \"m\"\n",
                header(64, 64, shading)
            );
            let scene = parse(&text).expect("scene");
            assert_both(&format!("far first vertex {v}, {shading}"), &scene, 0, 0.01);
        }
    }
}
