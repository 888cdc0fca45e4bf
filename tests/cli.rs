//! The `machband` binary from outside: exit codes, the one-line error on stderr, argument
//! checks, and the image it writes (size, format, and no write when the scene fails).
//! Each test works in its own folder under the system temp dir.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A small scene (one coarse sphere, 24 x 16 pixels) that renders in milliseconds.
const TINY_SCENE: &str = r#"
format = 1

[output]
width = 24
height = 16

[[light]]
position = [0.0, 0.0, 1.0, 0.0]

[[mesh]]
sphere = { radius = 1.0, segments = 8, rings = 4 }
"#;

/// A fresh, empty folder for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("machband-cli-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test's temp folder");
    dir
}

/// Runs `machband` with `args` in `dir`.
fn machband<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_machband"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run the machband binary")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts a failed run: exit code `code` (2: bad input, 1: anything else, such as a file
/// that cannot be read), exactly one line on stderr in the CLI's error form, containing
/// every string of `needles`. Returns that line.
fn assert_one_line_error(out: &Output, code: i32, needles: &[&str]) -> String {
    let err = stderr(out);
    assert_eq!(
        out.status.code(),
        Some(code),
        "expected exit code {code}, got {:?}; stderr:\n{err}",
        out.status
    );
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "expected one stderr line, got {}:\n{err}",
        lines.len()
    );
    let line = lines[0];
    assert!(
        line.starts_with("machband: error: "),
        "stderr line lacks the `machband: error: ` prefix: {line}"
    );
    for needle in needles {
        assert!(
            line.contains(needle),
            "stderr line lacks {needle:?}: {line}"
        );
    }
    line.to_owned()
}

#[test]
fn missing_scene_file_fails_with_one_line_naming_it() {
    let dir = scratch("missing");
    let out = machband(&dir, &["render", "no-such-scene.toml", "-o", "out.png"]);
    assert_one_line_error(&out, 1, &["no-such-scene.toml"]);
    assert!(!dir.join("out.png").exists(), "an image was written anyway");
}

#[test]
fn bad_size_and_samples_are_clear_errors() {
    let dir = scratch("bad-args");
    let cases: &[(&[&str], &[&str])] = &[
        (&["render", "--width", "0"], &["--width", "1..=32768"]),
        (&["render", "--width", "32769"], &["--width", "1..=32768"]),
        (&["render", "--height", "0"], &["--height", "1..=32768"]),
        (&["render", "--width", "wide"], &["--width", "wide"]),
        (
            &["render", "--samples", "3"],
            &["--samples", "1, 4, 8 or 16"],
        ),
        (&["render", "--shading", "toon"], &["--shading", "toon"]),
        (&["render", "--renderer", "magic"], &["--renderer", "magic"]),
    ];
    for (args, needles) in cases {
        let out = machband(&dir, args);
        let line = assert_one_line_error(&out, 2, needles);
        println!("{args:?} -> {line}");
    }
    assert!(!dir.join("out.png").exists(), "an image was written anyway");
}

#[test]
fn unknown_image_extension_fails_before_rendering() {
    let dir = scratch("extension");
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).expect("write the scene");
    let out = machband(&dir, &["render", "tiny.toml", "-o", "out.jpg"]);
    assert_one_line_error(&out, 2, &["out.jpg", ".png or .exr"]);
    assert!(!dir.join("out.jpg").exists(), "an image was written anyway");
}

#[test]
fn renders_a_tiny_scene_to_an_image_of_the_right_size() {
    let dir = scratch("tiny");
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).expect("write the scene");

    // The scene's own size.
    let out = machband(&dir, &["render", "tiny.toml", "-o", "out.png"]);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
    let summary = stdout(&out);
    assert_eq!(
        summary.lines().count(),
        1,
        "expected one stdout line:\n{summary}"
    );
    assert!(
        summary.contains("24x16"),
        "summary lacks the resolution: {summary}"
    );
    assert!(
        summary.contains("fast renderer"),
        "summary lacks the (default, fast) renderer: {summary}"
    );
    let png = std::fs::read(dir.join("out.png")).expect("read out.png");
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n"),
        "out.png is not a PNG"
    );
    let size = image::image_dimensions(dir.join("out.png")).expect("decode out.png");
    assert_eq!(size, (24, 16), "out.png has the wrong size");

    // Every override, and EXR by extension.
    let out = machband(
        &dir,
        &[
            "render",
            "tiny.toml",
            "-o",
            "small.exr",
            "--width",
            "20",
            "--height",
            "10",
            "--samples",
            "4",
            "--shading",
            "flat",
            "--renderer",
            "reference",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
    let summary = stdout(&out);
    assert!(
        summary.contains("20x10"),
        "summary lacks the overridden size: {summary}"
    );
    assert!(
        summary.contains("4 samples"),
        "summary lacks the samples: {summary}"
    );
    let exr = std::fs::read(dir.join("small.exr")).expect("read small.exr");
    assert!(
        exr.starts_with(&[0x76, 0x2f, 0x31, 0x01]),
        "small.exr is not an EXR"
    );
    let size = image::image_dimensions(dir.join("small.exr")).expect("decode small.exr");
    assert_eq!(size, (20, 10), "small.exr has the wrong size");
}

#[test]
fn a_failing_scene_leaves_an_existing_output_untouched() {
    let dir = scratch("untouched");
    let before = b"not an image, and it must stay so".to_vec();
    std::fs::write(dir.join("out.png"), &before).expect("write the old output");
    // A misspelt key: the format says it is an error naming the key.
    let bad = TINY_SCENE.replace("width = 24", "widht = 24");
    std::fs::write(dir.join("bad.toml"), bad).expect("write the scene");

    let out = machband(&dir, &["render", "bad.toml", "-o", "out.png"]);
    assert_one_line_error(&out, 2, &["bad.toml", "widht"]);
    let after = std::fs::read(dir.join("out.png")).expect("read the old output");
    assert_eq!(after, before, "out.png changed although the scene failed");
}

#[test]
fn help_succeeds_and_lists_the_options() {
    let dir = scratch("help");
    let out = machband(&dir, &["render", "--help"]);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
    let help = stdout(&out);
    for option in [
        "--output",
        "--renderer",
        "--width",
        "--height",
        "--shading",
        "--samples",
    ] {
        assert!(help.contains(option), "help lacks {option}:\n{help}");
    }
}

#[test]
fn bench_prints_one_json_object_per_scene_and_mode() {
    let dir = scratch("bench");
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).expect("write the scene");
    let out = machband(&dir, &["bench", "tiny.toml", "--frames", "2", "--json"]);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "one line per mode expected:\n{text}");
    for (line, mode) in lines.iter().zip(["flat", "gouraud", "phong"]) {
        for key in [
            "\"scene\":\"tiny\"",
            "\"triangles\":48",
            "\"width\":24",
            "\"height\":16",
            "\"frames\":2",
            "\"median_ms\":",
            "\"min_ms\":",
            "\"simd\":\"",
        ] {
            assert!(line.contains(key), "{key} missing from {line}");
        }
        assert!(line.contains(&format!("\"mode\":\"{mode}\"")), "{line}");
        assert!(line.starts_with('{') && line.ends_with('}'), "{line}");
    }
    let out = machband(
        &dir,
        &["bench", "tiny.toml", "--frames", "1", "--shading", "phong"],
    );
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
    let text = stdout(&out);
    assert_eq!(
        text.lines().filter(|l| l.starts_with("tiny")).count(),
        1,
        "--shading limits the modes:\n{text}"
    );
    // The JSON names the SIMD level the table's header names.
    let level = text
        .lines()
        .next()
        .and_then(|h| h.split(", SIMD ").nth(1))
        .unwrap_or_else(|| panic!("no SIMD level in the header:\n{text}"));
    for line in &lines {
        assert!(
            line.contains(&format!("\"simd\":\"{level}\"")),
            "{level}: {line}"
        );
    }
}

/// `--progress always` prints progress lines on stderr (into a pipe: whole lines of the
/// form a farm manager parses, `Progress: N% (...)`, N growing by each line from 0 to 100;
/// the render's lines first, with the counted unit, its last at 90%, then the write's;
/// an EXR in bands one stage from 0 to 100%), for both renderers;
/// `never` and the default `auto` (stderr not a terminal here) print nothing; the image is
/// the same either way.
#[test]
fn progress_lines_on_stderr_with_always_and_none_otherwise() {
    let dir = scratch("progress");
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).expect("write the scene");
    for renderer in ["fast", "reference"] {
        let base = [
            "render",
            "tiny.toml",
            "--width",
            "96",
            "--height",
            "200",
            "--renderer",
            renderer,
        ];
        let run = |extra: &[&str], png: &str| {
            let mut args: Vec<&str> = base.to_vec();
            args.extend_from_slice(&["-o", png]);
            args.extend_from_slice(extra);
            let out = machband(&dir, &args);
            assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
            (
                stderr(&out),
                std::fs::read(dir.join(png)).expect("the image"),
            )
        };
        let unit = if renderer == "fast" {
            "of 4 tile rows"
        } else {
            "triangles"
        };
        for file in ["always.png", "always.exr"] {
            let (err, _) = run(&["--progress", "always"], file);
            let lines: Vec<&str> = err.lines().collect();
            let percent: Vec<i64> = lines
                .iter()
                .filter_map(|l| {
                    l.strip_prefix("Progress: ")?
                        .split('%')
                        .next()?
                        .parse()
                        .ok()
                })
                .collect();
            assert!(
                percent.len() == lines.len()
                    && percent.first() == Some(&0)
                    && percent.last() == Some(&100)
                    && percent.windows(2).all(|w| w[0] < w[1]),
                "{renderer} {file}: percentages {percent:?}:\n{err}"
            );
            let render = lines.iter().take_while(|l| l.contains("(render ")).count();
            assert!(
                render >= 2
                    && lines[..render].iter().all(|l| l.contains(unit))
                    && lines[render - 1].starts_with("Progress: 90% (render 100%, ")
                    && lines[render..].iter().all(|l| l.contains("(write ")),
                "{renderer} {file}: the render's lines, then the write's:\n{err}"
            );
            if file.ends_with(".exr") {
                assert!(
                    lines.len() - render >= 2,
                    "{renderer}: EXR write progress:\n{err}"
                );
            }
        }
        if renderer == "fast" {
            // Bands rendered as the file is written: one stage, 0% to 100%.
            let (err, _) = run(&["--progress", "always", "--band-rows", "16"], "bands.exr");
            let percent: Vec<i64> = err
                .lines()
                .filter_map(|l| {
                    l.strip_prefix("Progress: ")?
                        .strip_suffix(")")?
                        .split_once("% (render and write ")?
                        .0
                        .parse()
                        .ok()
                })
                .collect();
            assert!(
                percent.len() == err.lines().count()
                    && percent.len() >= 3
                    && percent.first() < Some(&50)
                    && percent.last() == Some(&100)
                    && percent.windows(2).all(|w| w[0] < w[1]),
                "bands: percentages {percent:?}:\n{err}"
            );
        }
        let (_, with) = run(&["--progress", "always"], "always.png");
        for mode in [&["--progress", "never"][..], &[][..]] {
            let (err, without) = run(mode, "quiet.png");
            assert!(err.is_empty(), "{renderer} {mode:?}: stderr:\n{err}");
            assert!(with == without, "{renderer}: progress changed the image");
        }
    }
}
