//! The report: its metrics on images with known answers (identical, a uniform one-level
//! shift, one pixel off), and `machband report --quick` end to end on the default report
//! scenes: the CSV parses with the expected rows, the images decode, the ground truth is
//! cached, and a missing scene is a one-line error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use machband::report::{CSV_HEADER, compare_rgba8, psnr_text};

/// `n` RGBA8 pixels of a varied pattern (no channel at 255, so it can be shifted up).
fn pattern(n: usize) -> Vec<u8> {
    (0..n)
        .flat_map(|i| {
            let i = i as u32;
            [
                (i * 7 % 250) as u8,
                (i * 13 % 250) as u8,
                (i * 29 % 250) as u8,
                255,
            ]
        })
        .collect()
}

#[test]
fn identical_images_have_zero_error_and_infinite_psnr() {
    let a = pattern(1000);
    let m = compare_rgba8(&a, &a).expect("same size");
    assert_eq!(m.rmse, 0.0, "{m:?}");
    assert_eq!(m.max_abs, 0.0, "{m:?}");
    assert_eq!(m.off_by_more_than_2, 0, "{m:?}");
    assert_eq!(m.pixels, 1000, "{m:?}");
    assert!(m.psnr.is_infinite() && m.psnr > 0.0, "{m:?}");
    assert_eq!(m.psnr_text(), "inf");
    assert_eq!(psnr_text(f64::INFINITY), "inf");
}

#[test]
fn a_one_level_shift_has_rmse_exactly_one_level() {
    let a = pattern(777);
    let b: Vec<u8> = a
        .chunks_exact(4)
        .flat_map(|p| [p[0] + 1, p[1] + 1, p[2] + 1, p[3]])
        .collect();
    let m = compare_rgba8(&a, &b).expect("same size");
    assert_eq!(m.rmse, 1.0 / 255.0, "{m:?}");
    assert_eq!(m.max_abs, 1.0 / 255.0, "{m:?}");
    assert_eq!(m.off_by_more_than_2, 0, "{m:?}");
    // 20 log10(255) = 48.13 dB.
    let want = 20.0 * 255f64.log10();
    assert!((m.psnr - want).abs() < 1e-9, "psnr {} want {want}", m.psnr);
    assert_eq!(m.psnr_text(), "48.1");
    // The shift is symmetric.
    assert_eq!(compare_rgba8(&b, &a).expect("same size"), m);
}

#[test]
fn one_pixel_off_by_three_counts_once_and_alpha_is_ignored() {
    let a = pattern(4);
    let mut b = a.clone();
    b[4 + 1] += 3; // pixel 1, green
    b[8 + 3] = 0; // pixel 2, alpha only
    let m = compare_rgba8(&a, &b).expect("same size");
    // 9 over 12 channels.
    let want = (9.0f64 / 12.0).sqrt() / 255.0;
    assert!((m.rmse - want).abs() < 1e-15, "rmse {} want {want}", m.rmse);
    assert_eq!(m.max_abs, 3.0 / 255.0, "{m:?}");
    assert_eq!(m.off_by_more_than_2, 1, "{m:?}");
    // Two levels is not "more than 2".
    let mut c = a.clone();
    c[0] += 2;
    let m2 = compare_rgba8(&a, &c).expect("same size");
    assert_eq!(m2.off_by_more_than_2, 0, "{m2:?}");
}

#[test]
fn images_of_different_sizes_are_an_error() {
    let e = compare_rgba8(&pattern(4), &pattern(5)).expect_err("sizes differ");
    let text = e.to_string();
    assert!(text.contains("16") && text.contains("20"), "{text}");
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("machband-report-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test's temp folder");
    dir
}

fn machband(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_machband"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run the machband binary")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// One parsed CSV row: the fields the test checks.
struct CsvRow {
    scene: String,
    shading: String,
    tessellation: String,
    samples: u32,
    fast_ms: f64,
    rmse: f64,
    psnr: String,
}

#[test]
fn quick_report_runs_end_to_end() {
    let dir = scratch("quick");
    let out = machband(&dir, &["report", "--quick", "--out", "rep"]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert!(
        out.status.success(),
        "status {:?}\nstdout:\n{stdout}\nstderr:\n{stderr}",
        out.status
    );
    let rep = dir.join("rep");
    let csv = std::fs::read_to_string(rep.join("report.csv")).expect("report.csv");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER), "csv:\n{csv}");
    let columns = CSV_HEADER.split(',').count();
    let mut rows = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), columns, "row {line:?}");
        let num = |i: usize| -> f64 {
            f[i].parse::<f64>()
                .unwrap_or_else(|e| panic!("column {i} of {line:?}: {e}"))
        };
        let rmse = num(10);
        assert!(
            (0.0..=1.0).contains(&rmse),
            "rmse out of [0, 1] in {line:?}"
        );
        assert!(num(8) > 0.0 && num(9) > 0.0, "times in {line:?}");
        assert!(f[12] == "inf" || num(12).is_finite(), "psnr in {line:?}");
        assert!(f[16] == "true" || f[16] == "false", "pareto in {line:?}");
        rows.push(CsvRow {
            scene: f[0].to_string(),
            shading: f[1].to_string(),
            tessellation: f[2].to_string(),
            samples: num(3) as u32,
            fast_ms: num(8),
            rmse,
            psnr: f[12].to_string(),
        });
    }
    // Quick sweep: 3 modes x tessellations 8, 16 x 1 sample for the three procedural
    // scenes, 3 modes for the bunny (its own tessellation).
    assert_eq!(rows.len(), 3 * 2 * 3 + 3, "csv:\n{csv}");
    for scene in ["plane-near-light", "specular-sphere", "teapot"] {
        for shading in ["flat", "gouraud", "phong"] {
            for t in ["8", "16"] {
                let n = rows
                    .iter()
                    .filter(|r| r.scene == scene && r.shading == shading && r.tessellation == t)
                    .count();
                assert_eq!(n, 1, "{scene} {shading} t={t}: {n} rows\n{csv}");
            }
        }
    }
    assert_eq!(
        rows.iter()
            .filter(|r| r.scene == "bunny" && r.tessellation == "-")
            .count(),
        3,
        "csv:\n{csv}"
    );
    assert!(rows.iter().all(|r| r.samples == 1), "csv:\n{csv}");
    // The metric sees what the sweep is about: on the specular sphere at t = 16, Phong is
    // closer to the truth than flat shading.
    let rmse = |shading: &str| {
        rows.iter()
            .find(|r| {
                r.scene == "specular-sphere" && r.shading == shading && r.tessellation == "16"
            })
            .map(|r| r.rmse)
            .expect("row")
    };
    assert!(
        rmse("phong") < rmse("flat"),
        "phong {} flat {}",
        rmse("phong"),
        rmse("flat")
    );
    // Every scene has at least one point on its Pareto front: its fastest row.
    for scene in ["bunny", "plane-near-light", "specular-sphere", "teapot"] {
        let fastest = rows
            .iter()
            .filter(|r| r.scene == scene)
            .min_by(|a, b| a.fast_ms.total_cmp(&b.fast_ms))
            .expect("rows");
        assert!(!fastest.psnr.is_empty());
        let line = csv
            .lines()
            .find(|l| {
                l.starts_with(&format!(
                    "{scene},{},{},",
                    fastest.shading, fastest.tessellation
                ))
            })
            .expect("line");
        assert!(
            line.ends_with(",true"),
            "fastest row of {scene} not on the front: {line}"
        );
    }

    let md = std::fs::read_to_string(rep.join("report.md")).expect("report.md");
    for scene in ["bunny", "plane-near-light", "specular-sphere", "teapot"] {
        assert!(
            md.contains(&format!("## {scene} (64x48)")),
            "report.md:\n{md}"
        );
    }
    let chart = machband::output::read_png(&rep.join("report.png")).expect("report.png");
    assert!(
        chart.width >= 1000 && chart.height >= 600,
        "{}x{}",
        chart.width,
        chart.height
    );
    let sheet = machband::output::read_png(&rep.join("sheet.png")).expect("sheet.png");
    // Seven 64-pixel tiles across, four scene rows.
    assert!(
        sheet.width >= 7 * 64 && sheet.height >= 4 * 48,
        "{}x{}",
        sheet.width,
        sheet.height
    );

    // A second run takes the ground truth from the cache and writes the same errors.
    let again = machband(&dir, &["report", "--quick", "--out", "rep"]);
    let stdout2 = text(&again.stdout);
    assert!(again.status.success(), "{stdout2}\n{}", text(&again.stderr));
    assert_eq!(
        stdout2.matches("ground truth from").count(),
        4,
        "stdout:\n{stdout2}"
    );
    let csv2 = std::fs::read_to_string(rep.join("report.csv")).expect("report.csv");
    let errors = |c: &str| -> Vec<String> {
        c.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                f[10..15].join(",")
            })
            .collect()
    };
    assert_eq!(errors(&csv), errors(&csv2), "errors changed between runs");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_scene_is_a_one_line_error() {
    let dir = scratch("missing");
    let out = machband(&dir, &["report", "--quick", "--out", "rep", "no-such.toml"]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr:\n{err}");
    assert_eq!(err.lines().count(), 1, "stderr:\n{err}");
    assert!(
        err.starts_with("machband: error: ") && err.contains("no-such.toml"),
        "stderr:\n{err}"
    );
    assert!(!dir.join("rep/report.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
