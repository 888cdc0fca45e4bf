//! Error against run time: the `machband report` sweep. Takes scene files and a [`Sweep`]
//! (shading modes x tessellations x samples per pixel); renders every configuration with
//! the fast renderer (median of N timed frames after a warm-up frame) and once with the
//! reference renderer (its time, one frame), measures each image against a ground truth
//! (the reference renderer, Phong, 16 samples, the finest tessellation of the sweep,
//! cached per scene under `DIR/cache/`), and gives `report.csv`, `report.md`,
//! `report.png` (error against time, log-log, one chart per scene, with the Pareto front)
//! and `sheet.png` (flat | Gouraud | Phong | truth | their error heat maps, per scene).
//!
//! **Metrics** ([`compare_rgba8`]) are computed on the 8-bit display values that a PNG of
//! the scene would hold (the scene's encoding applied), as values in [0, 1], over the RGB
//! channels of every pixel: RMSE, the largest absolute difference, PSNR = 20 log10(1 /
//! RMSE) in dB (infinite for identical images), and the number of pixels with some channel
//! off by more than 2/255. The CSV holds them in [0, 1]; the Markdown table and the chart
//! show RMSE and max abs in 8-bit levels (x 255) for readability.
//!
//! **Tessellation** t rewrites each procedural mesh of the scene before it is built:
//! sphere `segments = t`, `rings = t/2`; torus `segments = t`, `sides = t/2`; plane
//! `subdivisions = [t, t]`; teapot `subdivisions = t/8` (at least 1). OBJ meshes and cubes
//! keep their own: a scene with no procedural mesh is swept over modes and samples only.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::prelude::*;
use plotters::style::FontStyle;

use machband::Renderer;
use machband::internals::mesh::{self, MeshSource};
use machband::internals::parse::parse_desc;
use machband::output::{Image, write_atomically};
use machband::scene::{Encoding, Scene, Shading};
use machband::{Error, Result};

/// The font of the charts (DejaVu Sans, `src/cli/fonts/`, its license beside it).
const FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Levels of 255 per unit of display value.
const LEVELS: f64 = 255.0;

/// The error of one image against another, on 8-bit display values in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Root mean square difference over every RGB channel of every pixel.
    pub rmse: f64,
    /// The largest absolute difference of one channel.
    pub max_abs: f64,
    /// 20 log10(1 / rmse), dB; `f64::INFINITY` for identical images.
    pub psnr: f64,
    /// Pixels with some RGB channel off by more than 2/255.
    pub off_by_more_than_2: u64,
    pub pixels: u64,
}

impl Metrics {
    /// PSNR as text: one decimal, or `inf`.
    pub fn psnr_text(&self) -> String {
        psnr_text(self.psnr)
    }
}

/// A PSNR in dB as text: one decimal, or `inf` for identical images.
pub fn psnr_text(psnr: f64) -> String {
    if psnr.is_infinite() {
        String::from("inf")
    } else {
        format!("{psnr:.1}")
    }
}

/// Compares two RGBA8 images (row-major bytes, alpha ignored) of the same size.
pub fn compare_rgba8(a: &[u8], b: &[u8]) -> Result<Metrics> {
    if a.len() != b.len() || !a.len().is_multiple_of(4) {
        return Err(Error::Invalid(format!(
            "cannot compare images of {} and {} bytes: both must be the same number of RGBA8 pixels",
            a.len(),
            b.len()
        )));
    }
    let mut sum_sq: u64 = 0;
    let mut max: u8 = 0;
    let mut off = 0u64;
    for (p, q) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let mut worst = 0u8;
        for c in 0..3 {
            let d = p[c].abs_diff(q[c]);
            sum_sq += u64::from(d) * u64::from(d);
            worst = worst.max(d);
        }
        max = max.max(worst);
        if worst > 2 {
            off += 1;
        }
    }
    let pixels = (a.len() / 4) as u64;
    let channels = (pixels * 3).max(1) as f64;
    // In levels first, so that a uniform one-level shift gives exactly 1/255.
    let rmse_levels = (sum_sq as f64 / channels).sqrt();
    let psnr = if sum_sq == 0 {
        f64::INFINITY
    } else {
        20.0 * (LEVELS / rmse_levels).log10()
    };
    Ok(Metrics {
        rmse: rmse_levels / LEVELS,
        max_abs: f64::from(max) / LEVELS,
        psnr,
        off_by_more_than_2: off,
        pixels,
    })
}

/// What `machband report` sweeps.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub modes: Vec<Shading>,
    /// Tessellation levels t (see the module notes); the last (largest) is the truth's.
    pub tessellations: Vec<u32>,
    pub samples: Vec<u32>,
    /// Render size override (width, height); `None`: the scene's own.
    pub size: Option<(u32, u32)>,
    /// Timed frames of the fast renderer per configuration (after one warm-up frame).
    pub frames: usize,
    /// Fast renderer threads (0: one per core).
    pub threads: usize,
    /// The tessellation of the contact sheet (at 1 sample per pixel).
    pub sheet_tessellation: u32,
    /// Ignore a cached ground truth and render it again.
    pub fresh: bool,
}

impl Sweep {
    /// The default sweep: 3 modes x t = 8..512 (powers of 2) x 1, 4, 16 samples, the
    /// scenes' own size (320x240 for `assets/scenes/report/`), 20 frames.
    pub fn standard() -> Sweep {
        Sweep {
            modes: vec![Shading::Flat, Shading::Gouraud, Shading::Phong],
            tessellations: vec![8, 16, 32, 64, 128, 256, 512],
            samples: vec![1, 4, 16],
            size: None,
            frames: 20,
            threads: 0,
            sheet_tessellation: 16,
            fresh: false,
        }
    }

    /// A small sweep for tests and CI: 64x48, t = 8 and 16, 1 sample, 2 frames.
    pub fn quick() -> Sweep {
        Sweep {
            modes: vec![Shading::Flat, Shading::Gouraud, Shading::Phong],
            tessellations: vec![8, 16],
            samples: vec![1],
            size: Some((64, 48)),
            frames: 2,
            threads: 0,
            sheet_tessellation: 8,
            fresh: false,
        }
    }

    fn check(&self) -> Result<()> {
        let bad = |what: &str| Err(Error::Invalid(format!("report sweep: {what}")));
        if self.modes.is_empty() || self.tessellations.is_empty() || self.samples.is_empty() {
            return bad("needs at least one shading mode, tessellation and sample count");
        }
        if let Some(&t) = self
            .tessellations
            .iter()
            .find(|&&t| !(3..=4096).contains(&t))
        {
            return bad(&format!("tessellation {t} is out of range 3..=4096"));
        }
        if let Some(&s) = self.samples.iter().find(|&&s| ![1, 4, 8, 16].contains(&s)) {
            return bad(&format!("samples {s}: expected 1, 4, 8 or 16"));
        }
        if let Some((w, h)) = self.size
            && !((1..=32768).contains(&w) && (1..=32768).contains(&h))
        {
            return bad(&format!("size {w}x{h}: each side must be 1..=32768"));
        }
        Ok(())
    }

    fn finest(&self) -> u32 {
        self.tessellations.iter().copied().max().unwrap_or(8)
    }
}

/// One configuration of one scene.
#[derive(Clone, Debug)]
pub struct Row {
    pub scene: String,
    pub mode: Shading,
    /// `None` for a scene without procedural meshes.
    pub tessellation: Option<u32>,
    pub samples: u32,
    pub triangles: usize,
    pub width: u32,
    pub height: u32,
    pub frames: usize,
    /// Median ms per frame of the fast renderer.
    pub fast_ms: f64,
    /// One frame of the reference renderer, ms.
    pub reference_ms: f64,
    /// The fast renderer's image against the truth.
    pub fast: Metrics,
    /// The reference renderer's image against the truth.
    pub reference: Metrics,
    /// On the fast renderer's Pareto front of its scene (no other configuration is both
    /// faster and closer).
    pub pareto: bool,
}

impl Row {
    fn tess_text(&self) -> String {
        self.tessellation
            .map_or_else(|| String::from("-"), |t| t.to_string())
    }
}

/// The CSV header of `report.csv`.
pub const CSV_HEADER: &str = "scene,shading,tessellation,samples,triangles,width,height,frames,fast_ms,reference_ms,rmse,max_abs,psnr_db,pixels_off_gt_2,reference_rmse,reference_psnr_db,pareto";

/// What a run wrote.
#[derive(Debug)]
pub struct Outcome {
    pub rows: Vec<Row>,
    pub csv: PathBuf,
    pub markdown: PathBuf,
    pub chart: PathBuf,
    pub sheet: PathBuf,
    pub seconds: f64,
}

/// A scene file's text, kept so that it can be rebuilt at any tessellation.
struct Source {
    name: String,
    path: PathBuf,
    dir: PathBuf,
    text: String,
    procedural: bool,
}

impl Source {
    fn load(path: &Path) -> Result<Source> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let desc = parse_desc(&text, path, &dir)?;
        let procedural = desc.meshes.iter().any(|m| {
            matches!(
                m.source,
                MeshSource::Sphere { .. }
                    | MeshSource::Torus { .. }
                    | MeshSource::Plane { .. }
                    | MeshSource::Teapot { .. }
            )
        });
        Ok(Source {
            name: crate::bench::scene_name(path),
            path: path.to_path_buf(),
            dir,
            text,
            procedural,
        })
    }

    /// The scene with its procedural meshes at tessellation `t` (as they are for `None`).
    fn build(&self, t: Option<u32>, size: Option<(u32, u32)>) -> Result<Scene> {
        let desc = parse_desc(&self.text, &self.path, &self.dir)?;
        let mut scene = desc.scene;
        for mut m in desc.meshes {
            if let Some(t) = t {
                retessellate(&mut m.source, t);
            }
            scene.meshes.push(mesh::build(&m)?);
        }
        if let Some((w, h)) = size {
            scene.output.width = w;
            scene.output.height = h;
        }
        Ok(scene)
    }
}

/// Sets a procedural source to tessellation `t` (see the module notes).
fn retessellate(source: &mut MeshSource, t: u32) {
    match source {
        MeshSource::Sphere {
            segments, rings, ..
        } => {
            *segments = t;
            *rings = (t / 2).max(2);
        }
        MeshSource::Torus {
            segments, sides, ..
        } => {
            *segments = t;
            *sides = (t / 2).max(3);
        }
        MeshSource::Plane { subdivisions, .. } => *subdivisions = [t, t],
        MeshSource::Teapot { subdivisions } => *subdivisions = (t / 8).max(1),
        MeshSource::Obj(_) | MeshSource::Gltf(_) | MeshSource::Cube { .. } => {}
    }
}

/// The images of one scene that the contact sheet shows (RGBA8).
struct SheetRow {
    name: String,
    width: u32,
    height: u32,
    caption: String,
    truth: Vec<u8>,
    /// Flat, Gouraud, Phong at the sheet's tessellation and 1 sample (those swept).
    modes: Vec<(Shading, Vec<u8>)>,
}

/// Runs the sweep over `scenes` and writes the four outputs into `out` (created if
/// needed). `progress` gets one line per scene and tessellation.
pub fn run(
    scenes: &[PathBuf],
    out: &Path,
    sweep: &Sweep,
    progress: &mut dyn FnMut(&str),
) -> Result<Outcome> {
    sweep.check()?;
    if scenes.is_empty() {
        return Err(Error::Invalid(String::from("report: no scene files given")));
    }
    let started = Instant::now();
    let io = |file: &Path| {
        let file = file.to_path_buf();
        move |source| Error::Io { file, source }
    };
    // Every scene parses before anything is written.
    let sources = scenes
        .iter()
        .map(|p| Source::load(p))
        .collect::<Result<Vec<_>>>()?;
    let cache = out.join("cache");
    std::fs::create_dir_all(&cache).map_err(io(&cache))?;
    let mut renderer = Renderer::new(sweep.threads)?;
    let mut rows = Vec::new();
    let mut sheet = Vec::new();
    for src in &sources {
        let truth = ground_truth(src, sweep, &cache, progress)?;
        let levels: Vec<Option<u32>> = if src.procedural {
            sweep.tessellations.iter().map(|&t| Some(t)).collect()
        } else {
            vec![None]
        };
        let sheet_t = src.procedural.then_some(sweep.sheet_tessellation);
        let mut sheet_row = SheetRow {
            name: src.name.clone(),
            width: 0,
            height: 0,
            caption: String::new(),
            truth: truth.clone(),
            modes: Vec::new(),
        };
        let first = rows.len();
        for &t in &levels {
            let t_start = Instant::now();
            let mut scene = src.build(t, sweep.size)?;
            let (w, h) = (scene.output.width, scene.output.height);
            let enc = scene.output.encoding;
            if truth.len() != w as usize * h as usize * 4 {
                return Err(Error::Invalid(format!(
                    "{}: the ground truth is not {w}x{h}",
                    src.path.display()
                )));
            }
            for &mode in &sweep.modes {
                for &samples in &sweep.samples {
                    scene.render.shading = mode;
                    scene.output.samples = samples;
                    let (fast_ms, fast_img) = time_fast(&mut renderer, &scene, sweep.frames)?;
                    let t0 = Instant::now();
                    let reference = machband::reference::render(&scene)?;
                    let reference_ms = t0.elapsed().as_secs_f64() * 1e3;
                    let ref_img = reference.image.to_rgba8(enc);
                    let row = Row {
                        scene: src.name.clone(),
                        mode,
                        tessellation: t,
                        samples,
                        triangles: scene.triangle_count(),
                        width: w,
                        height: h,
                        frames: sweep.frames.max(1),
                        fast_ms,
                        reference_ms,
                        fast: compare_rgba8(&fast_img, &truth)?,
                        reference: compare_rgba8(&ref_img, &truth)?,
                        pareto: false,
                    };
                    if samples == 1 && t == sheet_t {
                        sheet_row.width = w;
                        sheet_row.height = h;
                        sheet_row.caption = match t {
                            Some(t) => {
                                format!("tessellation {t}, {} triangles, 1 sample", row.triangles)
                            }
                            None => format!("{} triangles, 1 sample", row.triangles),
                        };
                        sheet_row.modes.push((mode, fast_img));
                    }
                    rows.push(row);
                }
            }
            progress(&format!(
                "{}: {} {} triangles: {} configurations in {:.1} s",
                src.name,
                t.map_or_else(
                    || String::from("own tessellation,"),
                    |t| format!("t = {t},")
                ),
                scene.triangle_count(),
                sweep.modes.len() * sweep.samples.len(),
                t_start.elapsed().as_secs_f64()
            ));
        }
        mark_pareto(&mut rows[first..]);
        if sheet_row.width == 0 {
            // The sheet's tessellation or 1 sample is not in the sweep: no sheet row.
            progress(&format!(
                "{}: no contact sheet row (needs 1 sample at tessellation {})",
                src.name, sweep.sheet_tessellation
            ));
        } else {
            sheet.push(sheet_row);
        }
    }

    std::fs::create_dir_all(out).map_err(io(out))?;
    let csv = out.join("report.csv");
    let markdown = out.join("report.md");
    let chart = out.join("report.png");
    let sheet_path = out.join("sheet.png");
    write_text(&csv, &csv_text(&rows))?;
    write_text(&markdown, &markdown_text(&rows, sweep, renderer.threads()))?;
    draw_chart(&rows, &chart)?;
    draw_sheet(&sheet, &sheet_path)?;
    Ok(Outcome {
        rows,
        csv,
        markdown,
        chart,
        sheet: sheet_path,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The truth image (RGBA8) of a scene: from the cache, or rendered and cached.
fn ground_truth(
    src: &Source,
    sweep: &Sweep,
    cache: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<u8>> {
    let t = src.procedural.then(|| sweep.finest());
    let mut scene = src.build(t, sweep.size)?;
    scene.render.shading = Shading::Phong;
    scene.output.samples = 16;
    let key = format!(
        "{}\n{}x{}\n{t:?}\n{}",
        src.text,
        scene.output.width,
        scene.output.height,
        env!("CARGO_PKG_VERSION")
    );
    let file = cache.join(format!("{}-{:016x}.exr", src.name, fnv1a(key.as_bytes())));
    if !sweep.fresh
        && file.exists()
        && let Ok(img) = machband::output::read_exr(&file)
        && img.width == scene.output.width
        && img.height == scene.output.height
    {
        progress(&format!(
            "{}: ground truth from {}",
            src.name,
            file.display()
        ));
        return Ok(img.to_rgba8(scene.output.encoding));
    }
    let t0 = Instant::now();
    let frame = machband::reference::render(&scene)?;
    machband::output::write_image(&frame.image, &file, Encoding::Direct)?;
    progress(&format!(
        "{}: ground truth (reference, phong, 16 samples, {} triangles) in {:.1} s, cached as {}",
        src.name,
        scene.triangle_count(),
        t0.elapsed().as_secs_f64(),
        file.display()
    ));
    Ok(frame.image.to_rgba8(scene.output.encoding))
}

/// FNV-1a, 64 bits: a cache key that does not change between builds.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Median ms per frame of the fast renderer over `frames` RGBA8 frames after a warm-up
/// frame, and the last frame's bytes.
fn time_fast(renderer: &mut Renderer, scene: &Scene, frames: usize) -> Result<(f64, Vec<u8>)> {
    let mut t = crate::bench::time_frames(renderer, scene, frames)?;
    Ok((
        crate::bench::median(&mut t.total_ms),
        t.pixels.into_flattened(),
    ))
}

/// Marks the rows (one scene) on the fast renderer's Pareto front: sorted by time, each
/// row whose RMSE is below every faster row's.
fn mark_pareto(rows: &mut [Row]) {
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| {
        rows[a]
            .fast_ms
            .total_cmp(&rows[b].fast_ms)
            .then(rows[a].fast.rmse.total_cmp(&rows[b].fast.rmse))
    });
    let mut best = f64::INFINITY;
    for i in order {
        if rows[i].fast.rmse < best {
            best = rows[i].fast.rmse;
            rows[i].pareto = true;
        }
    }
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |w| {
        std::io::Write::write_all(w, text.as_bytes()).map_err(|source| Error::Io {
            file: path.to_path_buf(),
            source,
        })
    })
}

/// `report.csv`: [`CSV_HEADER`], then one line per row.
pub fn csv_text(rows: &[Row]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{:.4},{:.3},{:.6},{:.6},{},{},{:.6},{},{}",
            r.scene,
            r.mode.name(),
            r.tess_text(),
            r.samples,
            r.triangles,
            r.width,
            r.height,
            r.frames,
            r.fast_ms,
            r.reference_ms,
            r.fast.rmse,
            r.fast.max_abs,
            r.fast.psnr_text(),
            r.fast.off_by_more_than_2,
            r.reference.rmse,
            r.reference.psnr_text(),
            r.pareto,
        );
    }
    s
}

/// `report.md`: the settings, then per scene the table, the Pareto front and, at 1 sample,
/// the coarsest tessellation per mode within 1 and 2 levels RMSE.
pub fn markdown_text(rows: &[Row], sweep: &Sweep, threads: usize) -> String {
    let mut s = String::from("# machband report: error against run time\n\n");
    let _ = writeln!(
        s,
        "Ground truth: the reference renderer, Phong, 16 samples per pixel, tessellation {}. \
         Error: 8-bit display values (the scene's encoding) against the truth, RGB; RMSE and \
         max abs in levels of 1/255; `>2`: pixels with a channel off by more than 2 levels. \
         Fast renderer: median of {} frames after a warm-up frame, {threads} threads; \
         reference renderer: one frame, one thread. `*`: on the Pareto front (no configuration \
         is both faster and closer).\n",
        sweep.finest(),
        sweep.frames.max(1)
    );
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.scene.as_str()) {
            names.push(&r.scene);
        }
    }
    for name in names {
        let rs: Vec<&Row> = rows.iter().filter(|r| r.scene == name).collect();
        let Some(first) = rs.first() else { continue };
        let _ = writeln!(s, "## {name} ({}x{})\n", first.width, first.height);
        s.push_str("| shading | tess | spp | triangles | fast ms | ref ms | RMSE | max abs | PSNR dB | >2 | ref RMSE | |\n");
        s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
        for r in &rs {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.3} | {:.1} | {:.2} | {:.0} | {} | {} | {:.2} | {} |",
                r.mode.name(),
                r.tess_text(),
                r.samples,
                r.triangles,
                r.fast_ms,
                r.reference_ms,
                r.fast.rmse * LEVELS,
                r.fast.max_abs * LEVELS,
                r.fast.psnr_text(),
                r.fast.off_by_more_than_2,
                r.reference.rmse * LEVELS,
                if r.pareto { "*" } else { "" },
            );
        }
        s.push('\n');
        let mut front: Vec<&&Row> = rs.iter().filter(|r| r.pareto).collect();
        front.sort_by(|a, b| a.fast_ms.total_cmp(&b.fast_ms));
        s.push_str("Pareto front (fast renderer, cheapest first): ");
        let parts: Vec<String> = front
            .iter()
            .map(|r| {
                format!(
                    "{} t{} x{} ({:.3} ms, RMSE {:.2})",
                    r.mode.name(),
                    r.tess_text(),
                    r.samples,
                    r.fast_ms,
                    r.fast.rmse * LEVELS
                )
            })
            .collect();
        s.push_str(&parts.join(" -> "));
        s.push_str("\n\n");
        if first.tessellation.is_some() {
            s.push_str(
                "At 1 sample per pixel, the coarsest tessellation within an RMSE of the truth:\n\n",
            );
            s.push_str("| shading | RMSE <= 1 level | RMSE <= 2 levels | RMSE <= 4 levels |\n|---|---|---|---|\n");
            for mode in &sweep.modes {
                let mut line = format!("| {} |", mode.name());
                for limit in [1.0, 2.0, 4.0] {
                    let hit = rs
                        .iter()
                        .filter(|r| r.mode == *mode && r.samples == 1)
                        .filter(|r| r.fast.rmse * LEVELS <= limit)
                        .min_by_key(|r| r.tessellation);
                    let cell = match hit {
                        Some(r) => format!(
                            " t = {} ({} tris, {:.3} ms) |",
                            r.tess_text(),
                            r.triangles,
                            r.fast_ms
                        ),
                        None => String::from(" not reached |"),
                    };
                    line.push_str(&cell);
                }
                s.push_str(&line);
                s.push('\n');
            }
            s.push('\n');
        }
    }
    s
}

fn register_font() -> Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| {
        Error::Invalid(String::from(
            "the chart font (DejaVuSans.ttf) is not a valid font",
        ))
    })
}

fn draw_err(file: &Path) -> impl Fn(String) -> Error + '_ {
    move |e| Error::Encode {
        file: file.to_path_buf(),
        message: format!("cannot draw: {e}"),
    }
}

fn mode_colour(m: Shading) -> RGBColor {
    match m {
        Shading::Flat => RGBColor(230, 120, 20),
        Shading::Gouraud => RGBColor(30, 100, 220),
        Shading::Phong => RGBColor(20, 150, 60),
    }
}

/// The smallest RMSE the log axis shows (levels); an exact match is drawn there.
const RMSE_FLOOR: f64 = 0.01;

/// `report.png`: one log-log chart per scene, two per row.
fn draw_chart(rows: &[Row], file: &Path) -> Result<()> {
    register_font()?;
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.scene.as_str()) {
            names.push(&r.scene);
        }
    }
    let cols = names.len().clamp(1, 2);
    let grid_rows = names.len().div_ceil(cols).max(1);
    let (pw, ph) = (1100u32, 700u32);
    let (w, h) = (pw * cols as u32, ph * grid_rows as u32);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    let err = draw_err(file);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let panels = root.split_evenly((grid_rows, cols));
        for (panel, name) in panels.iter().zip(&names) {
            let rs: Vec<&Row> = rows.iter().filter(|r| r.scene == *name).collect();
            draw_panel(panel, name, &rs).map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_rgb_png(&buf, w, h, file)
}

/// Draws one marker at chart coordinate `$p`: circle (1 sample), triangle (4), square
/// (8, 16).
macro_rules! draw_marker {
    ($chart:expr, $p:expr, $samples:expr, $style:expr) => {
        match $samples {
            1 => $chart.draw_series(std::iter::once(Circle::new($p, 5, $style)))?,
            4 => $chart.draw_series(std::iter::once(TriangleMarker::new($p, 7, $style)))?,
            _ => $chart.draw_series(std::iter::once(
                EmptyElement::at($p) + Rectangle::new([(-5, -5), (5, 5)], $style),
            ))?,
        }
    };
}

type Panel<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn draw_panel(
    panel: &Panel,
    name: &str,
    rs: &[&Row],
) -> std::result::Result<
    (),
    DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>,
> {
    let y = |m: &Metrics| (m.rmse * LEVELS).max(RMSE_FLOOR);
    let xs = rs.iter().flat_map(|r| [r.fast_ms, r.reference_ms]);
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let ys = rs.iter().flat_map(|r| [y(&r.fast), y(&r.reference)]);
    let (mut y0, mut y1) = ys.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if !(x0.is_finite() && x0 > 0.0) {
        x0 = 0.01;
    }
    if !(y0.is_finite() && y0 > 0.0) {
        y0 = RMSE_FLOOR;
    }
    x1 = x1.max(x0 * 10.0);
    y1 = y1.max(y0 * 10.0);
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 1.5, y1 * 1.8);
    let (w, h) = rs.first().map_or((0, 0), |r| (r.width, r.height));
    let (plot, legend) = panel.split_horizontally(panel.dim_in_pixel().0.saturating_sub(210));
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            format!("{name} ({w}x{h}): error against time; labels: tessellation"),
            ("sans-serif", 24),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(70)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("time per frame, ms (log)")
        .y_desc("RMSE against the truth, 8-bit levels (log; 0.01: exact)")
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()?;

    // The Pareto front of the fast renderer, as a staircase-free polyline.
    let mut front: Vec<&&Row> = rs.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| a.fast_ms.total_cmp(&b.fast_ms));
    chart.draw_series(LineSeries::new(
        front.iter().map(|r| (r.fast_ms, y(&r.fast))),
        BLACK.stroke_width(2),
    ))?;

    for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let c = mode_colour(mode);
        let mine: Vec<&&Row> = rs.iter().filter(|r| r.mode == mode).collect();
        if mine.is_empty() {
            continue;
        }
        // Reference renderer: hollow markers.
        for r in &mine {
            let p = (r.reference_ms, y(&r.reference));
            draw_marker!(chart, p, r.samples, c.stroke_width(1));
        }
        for r in &mine {
            let p = (r.fast_ms, y(&r.fast));
            draw_marker!(chart, p, r.samples, c.filled());
            if let Some(t) = r.tessellation {
                let style = ("sans-serif", 12).into_font().color(&c.mix(0.9));
                chart.draw_series(std::iter::once(
                    EmptyElement::at(p) + Text::new(t.to_string(), (5, -14), style),
                ))?;
            }
        }
    }
    draw_legend(legend, rs)?;
    Ok(())
}

/// The legend strip right of a chart: the modes' colours, the samples' markers, filled
/// and hollow, the Pareto front.
fn draw_legend(
    area: Panel,
    rs: &[&Row],
) -> std::result::Result<
    (),
    DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>,
> {
    let grey = RGBColor(90, 90, 90);
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    let small = ("sans-serif", 13).into_font().color(&grey);
    let (x, mut y) = (14, 60);
    let step = 24;
    area.draw(&Text::new("colour: shading", (x - 6, y - 26), font.clone()))?;
    for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        if rs.iter().any(|r| r.mode == mode) {
            area.draw(&Circle::new((x, y), 6, mode_colour(mode).filled()))?;
            area.draw(&Text::new(mode.name(), (x + 16, y - 8), font.clone()))?;
            y += step;
        }
    }
    y += 36;
    area.draw(&Text::new("marker: samples", (x - 6, y - 26), font.clone()))?;
    for spp in [1u32, 4, 8, 16] {
        if !rs.iter().any(|r| r.samples == spp) {
            continue;
        }
        let style = grey.filled();
        match spp {
            1 => area.draw(&Circle::new((x, y), 5, style))?,
            4 => area.draw(&TriangleMarker::new((x, y), 7, style))?,
            _ => area.draw(&Rectangle::new([(x - 5, y - 5), (x + 5, y + 5)], style))?,
        }
        let label = format!("{spp} sample{}", if spp == 1 { "" } else { "s" });
        area.draw(&Text::new(label, (x + 16, y - 8), font.clone()))?;
        y += step;
    }
    y += 20;
    area.draw(&Circle::new((x, y), 5, grey.filled()))?;
    area.draw(&Text::new("fast renderer", (x + 16, y - 8), font.clone()))?;
    y += step;
    area.draw(&Circle::new((x, y), 5, grey.stroke_width(1)))?;
    area.draw(&Text::new(
        "reference renderer",
        (x + 16, y - 8),
        font.clone(),
    ))?;
    y += step;
    area.draw(&PathElement::new(
        vec![(x - 8, y), (x + 8, y)],
        BLACK.stroke_width(2),
    ))?;
    area.draw(&Text::new(
        "Pareto front (fast)",
        (x + 16, y - 8),
        font.clone(),
    ))?;
    y += step + 16;
    for line in [
        "number: tessellation",
        "(sphere segments, plane",
        "subdivisions; teapot: t/8)",
        "RMSE 0 is drawn at 0.01",
    ] {
        area.draw(&Text::new(line, (x - 6, y), small.clone()))?;
        y += 18;
    }
    Ok(())
}

/// An axis tick as short text: 0.01, 0.5, 2, 30.
fn tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn write_rgb_png(rgb: &[u8], w: u32, h: u32, file: &Path) -> Result<()> {
    let rgba: Vec<u8> = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let img = Image::from_rgba8(w, h, &rgba)?;
    machband::output::write_image(&img, file, Encoding::Direct)
}

/// The heat map's full scale, levels: the colour runs over sqrt(error / HEAT_MAX).
const HEAT_MAX: f64 = 64.0;

/// Error (levels) to a heat colour: black, purple, red, orange, yellow, white.
fn heat(levels: u8) -> [u8; 3] {
    const STOPS: [[f64; 3]; 6] = [
        [0.0, 0.0, 0.0],
        [90.0, 20.0, 130.0],
        [200.0, 30.0, 60.0],
        [245.0, 120.0, 20.0],
        [250.0, 220.0, 40.0],
        [255.0, 255.0, 255.0],
    ];
    let t = (f64::from(levels) / HEAT_MAX).min(1.0).sqrt() * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f).round() as u8)
}

/// `sheet.png`: per scene a row of flat | Gouraud | Phong | truth | the three error maps.
fn draw_sheet(rows: &[SheetRow], file: &Path) -> Result<()> {
    register_font()?;
    let err = draw_err(file);
    let (tw, th) = rows
        .iter()
        .fold((1, 1), |(a, b), r| (a.max(r.width), b.max(r.height)));
    let modes: Vec<Shading> = rows
        .first()
        .map(|r| r.modes.iter().map(|(m, _)| *m).collect())
        .unwrap_or_default();
    let cells = 1 + 2 * modes.len() as u32;
    let (gap, head, title, foot) = (6u32, 22u32, 40u32, 46u32);
    let w = (cells * (tw + gap) + gap).max(640);
    let h = title + rows.len() as u32 * (th + head + 24) + foot;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    let mut put = |x0: u32, y0: u32, img_w: u32, img_h: u32, px: &dyn Fn(usize) -> [u8; 3]| {
        for y in 0..img_h {
            for x in 0..img_w {
                let o = ((y0 + y) as usize * w as usize + (x0 + x) as usize) * 3;
                let p = px(y as usize * img_w as usize + x as usize);
                buf[o..o + 3].copy_from_slice(&p);
            }
        }
    };
    let mut labels: Vec<(String, i32, i32, u32)> = Vec::new();
    for (ri, row) in rows.iter().enumerate() {
        let y0 = title + ri as u32 * (th + head + 24);
        labels.push((
            format!("{}: {}", row.name, row.caption),
            gap as i32,
            y0 as i32 + 2,
            17,
        ));
        let img_y = y0 + head + 2;
        let mut col = 0u32;
        let mut cell = |name: String, labels: &mut Vec<(String, i32, i32, u32)>| {
            let x = gap + col * (tw + gap);
            col += 1;
            labels.push((name, x as i32 + 2, (img_y + row.height + 3) as i32, 14));
            x
        };
        let rgb = |bytes: &[u8], i: usize| [bytes[4 * i], bytes[4 * i + 1], bytes[4 * i + 2]];
        for (mode, img) in &row.modes {
            let x = cell(mode.name().to_string(), &mut labels);
            put(x, img_y, row.width, row.height, &|i| rgb(img, i));
        }
        let x = cell(
            String::from("truth (reference, phong, 16 spp)"),
            &mut labels,
        );
        put(x, img_y, row.width, row.height, &|i| rgb(&row.truth, i));
        for (mode, img) in &row.modes {
            let m = compare_rgba8(img, &row.truth)?;
            let x = cell(
                format!("{} error, RMSE {:.2}", mode.name(), m.rmse * LEVELS),
                &mut labels,
            );
            let truth = &row.truth;
            put(x, img_y, row.width, row.height, &|i| {
                let d = (0..3)
                    .map(|c| img[4 * i + c].abs_diff(truth[4 * i + c]))
                    .max()
                    .unwrap_or(0);
                heat(d)
            });
        }
    }
    // The heat scale bar.
    let bar_y = h - foot + 8;
    let bar_w = 256u32.min(w - 2 * gap);
    for x in 0..bar_w {
        let levels = (f64::from(x) / f64::from(bar_w) * HEAT_MAX).round() as u8;
        let o_x = gap + 150 + x;
        for y in 0..14 {
            let o = ((bar_y + y) as usize * w as usize + o_x as usize) * 3;
            buf[o..o + 3].copy_from_slice(&heat(levels));
        }
    }
    labels.push((
        String::from("error heat map:"),
        gap as i32,
        bar_y as i32 - 1,
        14,
    ));
    for (v, text) in [(0.0, "0"), (4.0, "4"), (16.0, "16"), (64.0, "64 levels")] {
        let x = gap + 150 + (f64::from(bar_w) * (v / HEAT_MAX)) as u32;
        labels.push((text.to_string(), x as i32, bar_y as i32 + 16, 12));
    }
    labels.push((
        String::from("(largest channel error, square-root scale; 64 levels and more are white)"),
        (gap + 170 + bar_w) as i32,
        bar_y as i32 - 1,
        13,
    ));
    labels.push((
        String::from(
            "Contact sheet: the fast renderer at 1 sample in each shading mode, the ground truth, and each mode's error against it",
        ),
        gap as i32,
        10,
        17,
    ));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        for (text, x, y, size) in &labels {
            root.draw(&Text::new(
                text.as_str(),
                (*x, *y),
                ("sans-serif", *size).into_font().color(&BLACK),
            ))
            .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_rgb_png(&buf, w, h, file)
}

#[cfg(test)]
mod tests {
    //! The metrics on images with known answers: identical, a uniform one-level shift, one
    //! pixel off.
    use super::*;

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
}
