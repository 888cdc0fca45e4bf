//! Benchmarks: render a scene's frames with the fast renderer after a warm-up frame and
//! report median and minimum frame times, throughput, and the time of each stage, as a
//! table or as one JSON object per line.

use std::path::Path;
use std::time::{Duration, Instant};

use machband::Result;
use machband::scene::{Scene, Shading};
use machband::{Dest, PixelLayout, Prepared, Renderer, Rgba8Image, StageTimes};

/// One scene in one shading mode.
#[derive(Clone, Debug)]
pub struct BenchRow {
    pub scene: String,
    pub mode: Shading,
    pub triangles: usize,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub threads: usize,
    /// The SIMD level the frames ran at (`SimdLevel::describe`).
    pub simd: String,
    pub frames: usize,
    pub median_ms: f64,
    pub min_ms: f64,
    /// Median of each stage over the frames.
    pub vertex_ms: f64,
    pub setup_bin_ms: f64,
    pub raster_shade_ms: f64,
    pub resolve_ms: f64,
}

impl BenchRow {
    pub fn mtris_per_s(&self) -> f64 {
        self.triangles as f64 / (self.median_ms * 1e3)
    }
    pub fn mpix_per_s(&self) -> f64 {
        f64::from(self.width) * f64::from(self.height) / (self.median_ms * 1e3)
    }

    pub fn mode_name(&self) -> &'static str {
        self.mode.name()
    }

    /// One JSON object (one line).
    pub fn json(&self) -> String {
        format!(
            "{{\"scene\":{},\"mode\":\"{}\",\"triangles\":{},\"width\":{},\"height\":{},\"samples\":{},\"threads\":{},\"simd\":{},\"frames\":{},\"median_ms\":{:.4},\"min_ms\":{:.4},\"mtris_per_s\":{:.3},\"mpix_per_s\":{:.3},\"vertex_ms\":{:.4},\"setup_bin_ms\":{:.4},\"raster_shade_ms\":{:.4},\"resolve_ms\":{:.4}}}",
            json_string(&self.scene),
            self.mode_name(),
            self.triangles,
            self.width,
            self.height,
            self.samples,
            self.threads,
            json_string(&self.simd),
            self.frames,
            self.median_ms,
            self.min_ms,
            self.mtris_per_s(),
            self.mpix_per_s(),
            self.vertex_ms,
            self.setup_bin_ms,
            self.raster_shade_ms,
            self.resolve_ms,
        )
    }

    pub const TABLE_HEADER: &'static str = "scene            mode      triangles   pixels      median ms   min ms   Mtri/s   Mpix/s | vertex  setup+bin  raster+shade  resolve (ms)";

    /// One row of the text table.
    pub fn table_row(&self) -> String {
        format!(
            "{:<16} {:<8} {:>10} {:>10} {:>10.3} {:>9.3} {:>8.1} {:>8.1} | {:>6.3} {:>10.3} {:>13.3} {:>8.3}",
            self.scene,
            self.mode_name(),
            self.triangles,
            u64::from(self.width) * u64::from(self.height),
            self.median_ms,
            self.min_ms,
            self.mtris_per_s(),
            self.mpix_per_s(),
            self.vertex_ms,
            self.setup_bin_ms,
            self.raster_shade_ms,
            self.resolve_ms,
        )
    }
}

fn json_string(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// The median (mean of the middle two for an even count; 0 for none).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Frames of one scene, timed: per frame the wall time and the renderer's stage times
/// (ms), after one warm-up frame; and the last frame's RGBA8 pixels.
pub struct Timed {
    pub total_ms: Vec<f64>,
    /// vertex, setup+bin, raster+shade, resolve, per frame.
    pub stages_ms: [Vec<f64>; 4],
    pub pixels: Vec<[u8; 4]>,
}

/// Renders `frames` (at least 1) RGBA8 frames of `scene` after a warm-up frame.
pub fn time_frames(renderer: &mut Renderer, scene: &Scene, frames: usize) -> Result<Timed> {
    let prepared = Prepared::new(scene.clone())?;
    let mut image = Rgba8Image::default();
    renderer.render(&prepared, Dest::image(&mut image))?;
    let frames = frames.max(1);
    let mut total_ms = Vec::with_capacity(frames);
    let mut stages_ms: [Vec<f64>; 4] = Default::default();
    for _ in 0..frames {
        let t = Instant::now();
        renderer.render(&prepared, Dest::image(&mut image))?;
        total_ms.push(ms(t.elapsed()));
        let StageTimes {
            vertex,
            setup_bin,
            raster_shade,
            resolve,
        } = renderer.times;
        for (s, d) in stages_ms
            .iter_mut()
            .zip([vertex, setup_bin, raster_shade, resolve])
        {
            s.push(ms(d));
        }
    }
    Ok(Timed {
        total_ms,
        stages_ms,
        pixels: image.pixels,
    })
}

/// Benchmarks `scene` (named `name`) in `mode`: one warm-up frame, then `frames` frames.
pub fn bench_scene(
    renderer: &mut Renderer,
    name: &str,
    scene: &Scene,
    mode: Shading,
    frames: usize,
) -> Result<BenchRow> {
    let mut scene = scene.clone();
    scene.render.shading = mode;
    let Timed {
        mut total_ms,
        stages_ms,
        ..
    } = time_frames(renderer, &scene, frames)?;
    let min_ms = total_ms.iter().copied().fold(f64::INFINITY, f64::min);
    let [mut a, mut b, mut c, mut d] = stages_ms;
    Ok(BenchRow {
        scene: name.to_string(),
        mode,
        triangles: scene.triangle_count(),
        width: scene.output.width,
        height: scene.output.height,
        samples: scene.output.samples,
        threads: renderer.threads(),
        simd: renderer.simd_level().describe().to_string(),
        frames: total_ms.len(),
        median_ms: median(&mut total_ms),
        min_ms,
        vertex_ms: median(&mut a),
        setup_bin_ms: median(&mut b),
        raster_shade_ms: median(&mut c),
        resolve_ms: median(&mut d),
    })
}

/// The name a scene file goes by in a table: its file stem.
pub fn scene_name(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// A scene in one mode under every variant, timed in one run.
#[derive(Clone, Debug)]
pub struct AblationRow {
    pub scene: String,
    pub mode: Shading,
    /// The plan's kernel.
    pub kernel: String,
    /// Median frame time per variant.
    pub median_ms: Vec<f64>,
    /// Whether each variant's image equals the plan's, byte for byte.
    pub identical: Vec<bool>,
}

impl AblationRow {
    pub fn header(variants: &[machband::internals::Variant]) -> String {
        let mut s = format!("{:<18} {:<8} {:<38}", "scene", "mode", "plan kernel");
        for v in variants {
            s += &format!(" {:>16}", format!("{} ms", v.name));
        }
        for v in &variants[1..] {
            s += &format!(" {:>22}", format!("{} / plan", v.name));
        }
        s
    }

    pub fn table_row(&self) -> String {
        let mut s = format!(
            "{:<18} {:<8} {:<38}",
            self.scene,
            self.mode.name(),
            self.kernel
        );
        for m in &self.median_ms {
            s += &format!(" {m:>16.3}");
        }
        for (m, same) in self.median_ms[1..].iter().zip(&self.identical[1..]) {
            let r = format!(
                "{:.2}x{}",
                m / self.median_ms[0],
                if *same { " same" } else { " DIFFERS" }
            );
            s += &format!(" {r:>22}");
        }
        s
    }
}

/// Times `scene` in `mode` under each variant, frames interleaved (frame 1 of every
/// variant, then frame 2, ...) so that the machine's drift hits them alike, after one
/// warm-up frame each; compares every image with the first variant's.
pub fn ablate(
    renderer: &mut Renderer,
    name: &str,
    scene: &Scene,
    mode: Shading,
    frames: usize,
    variants: &[machband::internals::Variant],
) -> Result<AblationRow> {
    let mut scene = scene.clone();
    scene.render.shading = mode;
    let (w, h, enc) = (
        scene.output.width,
        scene.output.height,
        scene.output.encoding,
    );
    let mut prepared = Prepared::new(scene)?;
    let base = prepared.plan().clone();
    let n = w as usize * h as usize;
    machband::internals::memory::check(
        machband::internals::memory::bytes_of::<[u8; 4]>(n) * variants.len() as u128,
        "the frames",
    )?;
    let mut images = Vec::with_capacity(variants.len());
    for _ in variants {
        images.push(machband::internals::memory::zeroed::<[u8; 4]>(
            n, "a frame",
        )?);
    }
    let mut times: Vec<Vec<f64>> = vec![Vec::with_capacity(frames); variants.len()];
    for round in 0..=frames.max(1) {
        for (k, v) in variants.iter().enumerate() {
            *prepared.plan_mut() = base.clone();
            (v.apply)(prepared.plan_mut());
            let t = Instant::now();
            let bytes = images[k].as_flattened_mut();
            renderer.render(
                &prepared,
                Dest::rgba8(bytes, PixelLayout::packed(w, h, 4), enc),
            )?;
            if round > 0 {
                times[k].push(ms(t.elapsed()));
            }
        }
    }
    Ok(AblationRow {
        scene: name.to_string(),
        mode,
        kernel: machband::internals::features::name(base.features),
        median_ms: times.iter_mut().map(|t| median(t)).collect(),
        identical: images.iter().map(|px| *px == images[0]).collect(),
    })
}
