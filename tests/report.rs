//! The report, `machband report --quick` end to end (its metrics are unit-tested in
//! `src/cli/report.rs`) on the default report
//! scenes: the CSV parses with the expected rows, the images decode, the ground truth is
//! cached, and a missing scene is a one-line error.

use crate::common;

use common::{machband, scratch};

/// The CSV's header line, as the format of `report.csv` promises it.
const CSV_HEADER: &str = "scene,shading,tessellation,samples,triangles,width,height,frames,fast_ms,reference_ms,rmse,max_abs,psnr_db,pixels_off_gt_2,reference_rmse,reference_psnr_db,pareto";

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
