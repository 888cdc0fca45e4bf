//! The `machband` command line. `machband render [SCENE.toml | MODEL.glb] [options]`
//! loads the scene (a glTF file with its camera and lights, or the built-in default
//! scene), applies the size, shading and sample overrides, renders it, writes the image
//! (PNG or EXR, by extension) and prints one summary line on stdout. `machband bench [SCENES...]` times the fast renderer frame by frame;
//! `machband report [SCENES...]` sweeps error against run time (`machband::report`);
//! `machband stitch -o OUT TILES...` puts the tiles of a frame rendered apart
//! (`render --tile I/N` or `--region`) together. Every error is one line on stderr
//! (`machband: error: <what>: <cause>: ...`) and an exit code a scheduler can act on:
//! 2 for bad input (scene, options, tiles: a retry cannot help), 1 for anything else (I/O,
//! memory: a retry may). Argument parsing and printing only: the work is in the library.

mod bench;
mod frames;
mod progress;
mod report;
mod tiles;

use std::error::Error as StdError;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::error::ErrorKind;
use clap::{Parser, Subcommand, ValueEnum};
use machband::ProgressFn;
use machband::output::{Aovs, Rgba8Image};
use machband::scene::Animated;
use machband::scene::Shading;
use machband::{Dest, Image, PixelLayout, Prepared, Progress, Region, Scene};

#[derive(Parser, Debug)]
#[command(
    name = "machband",
    version,
    about = "A CPU software rasterizer for lit triangle meshes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene file (or the built-in default scene) to a PNG or EXR image.
    Render(RenderArgs),
    /// Time the fast renderer on scenes (default: assets/scenes/bench/*.toml) in flat,
    /// Gouraud and Phong shading, after a warm-up frame.
    Bench(BenchArgs),
    /// Error against run time: sweep shading, tessellation and samples per pixel over
    /// scenes (default: assets/scenes/report/*.toml) and write report.csv, report.md,
    /// report.png and sheet.png.
    Report(ReportArgs),
    /// Put the tiles of one frame (`render --tile` or `--region` files) together into the
    /// image the whole-frame render writes, after checking that they cover the frame
    /// exactly once and come from the same render.
    Stitch(StitchArgs),
}

#[derive(clap::Args, Debug)]
struct StitchArgs {
    /// The whole image; .png from PNG tiles, .exr from EXR tiles.
    #[arg(short, long, value_name = "FILE", required = true)]
    output: PathBuf,
    /// The tile files, in any order.
    #[arg(required = true)]
    tiles: Vec<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct ReportArgs {
    /// Scene files; without any, every scene in assets/scenes/report/.
    scenes: Vec<PathBuf>,
    /// Folder for the outputs (created if needed); the ground truth is cached in DIR/cache.
    #[arg(long, value_name = "DIR", default_value = "report")]
    out: PathBuf,
    /// A small sweep for tests and CI: 64x48, tessellation 8 and 16, 1 sample, 2 frames.
    #[arg(long)]
    quick: bool,
    /// Timed frames of the fast renderer per configuration (after one warm-up frame).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    frames: Option<u32>,
    /// Worker threads of the fast renderer (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Render the ground truth again even when it is cached.
    #[arg(long)]
    fresh: bool,
}

#[derive(clap::Args, Debug)]
struct BenchArgs {
    /// Scene files; without any, every scene in assets/scenes/bench/.
    scenes: Vec<PathBuf>,
    /// Frames to time per scene and mode (after one warm-up frame).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    frames: u32,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Time only this shading mode.
    #[arg(long, value_enum)]
    shading: Option<ShadingArg>,
    /// Override the scenes' samples per pixel: 1, 4, 8 or 16.
    #[arg(long, value_name = "N", value_parser = parse_samples)]
    samples: Option<u32>,
    /// One JSON object per line per scene and mode instead of the table.
    #[arg(long)]
    json: bool,
    /// Print each scene's plan (what it needs and what is left out) before its rows.
    #[arg(long)]
    explain: bool,
    /// Ablation: time each scene with its plan, with the general kernel (every term, same
    /// image), without cluster culling and without the coarse depth test, in one run,
    /// frames interleaved; print the ratios and whether the images are identical.
    #[arg(long)]
    ablate: bool,
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    /// Scene file (format 1, docs/scene-format.md), or a glTF 2.0 file (.gltf, .glb) with
    /// its own camera and lights; without it, the built-in default scene.
    scene: Option<PathBuf>,
    /// Output image; the extension picks the format: .png or .exr.
    #[arg(short, long, value_name = "FILE", default_value = "out.png")]
    output: PathBuf,
    /// Which renderer draws the image.
    #[arg(long, value_enum, default_value_t)]
    renderer: Renderer,
    /// Override the scene's output width in pixels (1..=32768).
    #[arg(long, value_name = "W", value_parser = clap::value_parser!(u32).range(1..=32768))]
    width: Option<u32>,
    /// Override the scene's output height in pixels (1..=32768).
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u32).range(1..=32768))]
    height: Option<u32>,
    /// Override the scene's shading mode.
    #[arg(long, value_enum)]
    shading: Option<ShadingArg>,
    /// Override the scene's samples per pixel: 1, 4, 8 or 16.
    #[arg(long, value_name = "N", value_parser = parse_samples)]
    samples: Option<u32>,
    /// Worker threads of the fast renderer (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Print the fast renderer's plan for the scene (what it needs, what is left out and
    /// why), one line per decision, before rendering.
    #[arg(long)]
    explain: bool,
    /// Progress of the render on stderr: auto (on a terminal, for renders past half a
    /// second, one line rewritten in place), always (also into a file or pipe: a line at
    /// most once a second and the last), never.
    #[arg(long, value_enum, default_value_t)]
    progress: ProgressArg,
    /// Render only the pixels [X0, X1) x [Y0, Y1) of the frame (row 0 at the top) into a
    /// tile file that records where it belongs (see `machband stitch`).
    #[arg(long, value_name = "X0,Y0,X1,Y1", conflicts_with = "tile")]
    region: Option<Region>,
    /// Render tile I (from 0) of N of the frame (bands of rows from the top) into a tile
    /// file that records where it belongs (see `machband stitch`).
    #[arg(long, value_name = "I/N", value_parser = tiles::parse_tile)]
    tile: Option<(u32, u32)>,
    /// Render these frames of the scene's animation: 7, 1-100, 1-100x5 (every 5th),
    /// 1,3,10-20; each run of # in the output name is the zero-padded frame number.
    #[arg(long, value_name = "SPEC")]
    frames: Option<String>,
    /// Leave the frames whose output file exists (a restarted task resumes).
    #[arg(long)]
    skip_existing: bool,
    /// EXR with the fast renderer: render the image ROWS rows at a time as the file is
    /// written, one band in memory (the same bytes). Chosen automatically where the whole
    /// linear frame does not fit in the memory available.
    #[arg(long, value_name = "ROWS", value_parser = clap::value_parser!(u32).range(1..=32768))]
    band_rows: Option<u32>,
    /// Refuse a scene that loads with warnings (a real file's small defects that are
    /// otherwise repaired: a zero-length normal, an undefined material, a skipped glTF
    /// feature), naming each, and write nothing.
    #[arg(long)]
    strict: bool,
    /// Also write these AOVs as layers of the .exr output, comma separated, any of depth
    /// (channel Z), normal (N.X, N.Y, N.Z), mesh (mesh.id), triangle (triangle.id).
    #[arg(long, value_name = "LIST", value_parser = parse_aovs)]
    aov: Option<AovSet>,
}

/// The AOVs `--aov` asks for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct AovSet {
    depth: bool,
    normal: bool,
    mesh: bool,
    triangle: bool,
}

/// `--aov`'s list: names from depth, normal, mesh, triangle, comma separated.
fn parse_aovs(text: &str) -> Result<AovSet, String> {
    let mut set = AovSet::default();
    for name in text.split(',').map(str::trim) {
        let flag = match name {
            "depth" => &mut set.depth,
            "normal" => &mut set.normal,
            "mesh" => &mut set.mesh,
            "triangle" => &mut set.triangle,
            _ => {
                return Err(format!(
                    "unknown AOV {name:?}; use depth, normal, mesh, triangle (comma separated)"
                ));
            }
        };
        *flag = true;
    }
    Ok(set)
}

impl AovSet {
    /// `all` (every AOV of a frame) with only the asked ones kept.
    fn keep(self, mut all: Aovs) -> Aovs {
        if !self.depth {
            all.depth.clear();
        }
        if !self.normal {
            all.normals.clear();
        }
        if !self.mesh {
            all.mesh_ids.clear();
        }
        if !self.triangle {
            all.triangle_ids.clear();
        }
        all
    }

    /// The asked AOVs of `region` of `p`'s frame, with its linear image, by the fast
    /// renderer `r`.
    fn render_fast(
        self,
        r: &mut machband::Renderer,
        p: &Prepared,
        region: Region,
    ) -> machband::Result<Rendered> {
        let n = region.pixels();
        let len = |on: bool, per: usize| if on { n * per } else { 0 };
        let mut a = Aovs {
            width: region.width(),
            height: region.height(),
            depth: vec![0.0; len(self.depth, 1)],
            normals: vec![0.0; len(self.normal, 3)],
            mesh_ids: vec![0; len(self.mesh, 1)],
            triangle_ids: vec![0; len(self.triangle, 1)],
        };
        let mut image = Image::default();
        let mut dest = Dest::linear_image(&mut image).region(region);
        if self.depth {
            dest = dest.depth(&mut a.depth);
        }
        if self.normal {
            dest = dest.normals(&mut a.normals);
        }
        if self.mesh {
            dest = dest.mesh_ids(&mut a.mesh_ids);
        }
        if self.triangle {
            dest = dest.triangle_ids(&mut a.triangle_ids);
        }
        r.render(p, dest)?;
        Ok(Rendered::WithAovs(image, a))
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
enum ProgressArg {
    #[default]
    Auto,
    Always,
    Never,
}

/// A rendered image: linear (EXR, and the reference renderer), encoded RGBA8, or linear
/// with AOVs (`--aov`, an EXR).
enum Rendered {
    Linear(Image),
    Rgba8(Rgba8Image),
    WithAovs(Image, Aovs),
}

/// The renderers the CLI offers; a new one is a variant here and an arm in `render`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
enum Renderer {
    /// The tiled, 8-wide SIMD, multi-threaded renderer.
    #[default]
    Fast,
    /// The textbook scan-line renderer in f64 (the oracle).
    Reference,
}

impl Renderer {
    /// Renders `region` of `scene`'s frame; the fast renderer (`fast`, kept from frame to
    /// frame with the scene prepared once and updated to this frame) draws a PNG (`png`)
    /// straight into encoded bytes, and only the region; the reference renderer draws the
    /// whole frame and cuts the region out.
    fn render(
        self,
        fast: Option<(&mut machband::Renderer, &Prepared)>,
        scene: &Scene,
        (png, aovs): (bool, Option<AovSet>),
        region: Region,
        progress: Option<Box<ProgressFn>>,
    ) -> machband::Result<Rendered> {
        match (self, fast) {
            (Renderer::Fast, Some((r, p))) => {
                r.set_progress(progress);
                if let Some(set) = aovs {
                    set.render_fast(r, p, region)
                } else if png {
                    let mut image = Rgba8Image::default();
                    r.render(p, Dest::image(&mut image).region(region))?;
                    Ok(Rendered::Rgba8(image))
                } else {
                    let mut image = Image::default();
                    r.render(p, Dest::linear_image(&mut image).region(region))?;
                    Ok(Rendered::Linear(image))
                }
            }
            _ if aovs.is_some() => {
                let no_progress = |_: Progress| std::ops::ControlFlow::Continue(());
                let progress = progress.unwrap_or_else(|| Box::new(no_progress));
                let (frame, all) = machband::reference::render_with_aovs(scene, &*progress)?;
                let set = aovs.unwrap_or_default();
                Ok(Rendered::WithAovs(frame.image, set.keep(all)))
            }
            _ => {
                let frame = match progress {
                    Some(f) => machband::reference::render_with_progress(scene, &*f),
                    None => machband::reference::render(scene),
                }?;
                Ok(Rendered::Linear(crop(frame.image, region)))
            }
        }
    }

    fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default()
    }
}

/// The pixels of `region` of `image`.
fn crop(image: Image, region: Region) -> Image {
    if region.is_full(image.width, image.height) {
        return image;
    }
    let w = image.width as usize;
    let pixels = (region.y0 as usize..region.y1 as usize)
        .flat_map(|y| &image.pixels[y * w + region.x0 as usize..y * w + region.x1 as usize])
        .copied()
        .collect();
    Image {
        width: region.width(),
        height: region.height(),
        pixels,
    }
}

/// Why the command failed: the one line for stderr and the exit code (2: bad input, a
/// retry cannot help; 1: anything else, a retry may).
pub struct Failure {
    message: String,
    code: u8,
}

impl Failure {
    /// Bad input: a scene, option or tile that is wrong.
    fn input(message: String) -> Failure {
        Failure { message, code: 2 }
    }

    /// Any other failure (I/O, memory, a cancelled render).
    fn other(message: String) -> Failure {
        Failure { message, code: 1 }
    }

    /// A library error with its context, its code by its kind.
    fn of(context: &str, err: &machband::Error) -> Failure {
        use machband::Error as E;
        let message = error_line(context, err);
        match err {
            E::Scene { .. }
            | E::InvalidScene { .. }
            | E::Size { .. }
            | E::Mesh { .. }
            | E::Strict { .. }
            | E::Buffer(_)
            | E::Invalid(_) => Failure::input(message),
            // I/O, memory, threads, a cancelled render, and kinds added later: a retry
            // (elsewhere) may help.
            _ => Failure::other(message),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ShadingArg {
    Flat,
    Gouraud,
    Phong,
}

impl From<ShadingArg> for Shading {
    fn from(s: ShadingArg) -> Shading {
        match s {
            ShadingArg::Flat => Shading::Flat,
            ShadingArg::Gouraud => Shading::Gouraud,
            ShadingArg::Phong => Shading::Phong,
        }
    }
}

fn parse_samples(text: &str) -> Result<u32, String> {
    match text.parse::<u32>() {
        Ok(n @ (1 | 4 | 8 | 16)) => Ok(n),
        _ => Err(String::from("expected 1, 4, 8 or 16")),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version: clap's own text, success.
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            return fail(Failure::input(String::from(
                "no command given (try 'machband render' or 'machband --help')",
            )));
        }
        Err(e) => return fail(Failure::input(clap_message(&e.to_string()))),
    };
    let done = match cli.command {
        Command::Render(args) => render(&args).map(|()| None),
        Command::Bench(args) => bench(&args).map(|()| None),
        Command::Report(args) => report(&args).map(|()| None),
        Command::Stitch(args) => tiles::stitch(&args.output, &args.tiles).map(Some),
    };
    match done {
        Ok(summary) => {
            if let Some(line) = summary {
                let _ = writeln!(std::io::stdout(), "{line}");
            }
            ExitCode::SUCCESS
        }
        Err(failure) => fail(failure),
    }
}

/// Runs the report sweep, printing progress and then the files it wrote.
fn report(args: &ReportArgs) -> Result<(), Failure> {
    let scenes = if args.scenes.is_empty() {
        toml_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/report"))
            .map_err(Failure::other)?
    } else {
        args.scenes.clone()
    };
    let mut sweep = if args.quick {
        crate::report::Sweep::quick()
    } else {
        crate::report::Sweep::standard()
    };
    if let Some(n) = args.frames {
        sweep.frames = n as usize;
    }
    sweep.threads = args.threads;
    sweep.fresh = args.fresh;
    let mut out = std::io::stdout();
    let done = crate::report::run(&scenes, &args.out, &sweep, &mut |line| {
        let _ = writeln!(std::io::stdout(), "{line}");
    })
    .map_err(|e| Failure::of("report failed", &e))?;
    let _ = writeln!(
        out,
        "machband report: {} configurations in {:.1} s: {}, {}, {}, {}",
        done.rows.len(),
        done.seconds,
        done.csv.display(),
        done.markdown.display(),
        done.chart.display(),
        done.sheet.display()
    );
    Ok(())
}

/// The `.toml` files of a folder, sorted.
fn toml_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    found.sort();
    Ok(found)
}

/// Runs the benchmark and prints a row (or a JSON line) per scene and mode as it goes.
fn bench(args: &BenchArgs) -> Result<(), Failure> {
    let scenes = if args.scenes.is_empty() {
        toml_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench"))
            .map_err(Failure::other)?
    } else {
        args.scenes.clone()
    };
    let mut renderer =
        machband::Renderer::new(args.threads).map_err(|e| Failure::of("cannot start", &e))?;
    let modes = match args.shading {
        Some(m) => vec![m.into()],
        None => vec![Shading::Flat, Shading::Gouraud, Shading::Phong],
    };
    let mut out = std::io::stdout();
    let variants = machband::internals::ablation_variants();
    if !args.json {
        let _ = writeln!(
            out,
            "machband bench: {} threads, {} frames after 1 warm-up frame{}, RGBA8 output{}, SIMD {}",
            renderer.threads(),
            args.frames,
            if args.ablate {
                " per variant, variants interleaved"
            } else {
                ""
            },
            match args.samples {
                Some(n) => format!(", {n} samples per pixel"),
                None => String::new(),
            },
            renderer.simd_level().describe()
        );
        let header = if args.ablate {
            crate::bench::AblationRow::header(&variants)
        } else {
            crate::bench::BenchRow::TABLE_HEADER.to_string()
        };
        let _ = writeln!(out, "{header}");
    }
    for path in &scenes {
        let mut scene = Scene::load(path).map_err(|e| Failure::of("cannot load scene", &e))?;
        if let Some(n) = args.samples {
            scene.output.samples = n;
        }
        let name = crate::bench::scene_name(path);
        for &mode in &modes {
            if args.explain {
                let mut s = scene.clone();
                s.render.shading = mode;
                let p = machband::Prepared::new(s)
                    .map_err(|e| Failure::of(&format!("{name}: cannot prepare"), &e))?;
                let _ = write!(out, "plan for {name} ({}):\n{}", mode.name(), p.explain());
            }
            if args.ablate {
                let row = crate::bench::ablate(
                    &mut renderer,
                    &name,
                    &scene,
                    mode,
                    args.frames as usize,
                    &variants,
                )
                .map_err(|e| Failure::of(&format!("{name}: cannot render"), &e))?;
                let _ = writeln!(out, "{}", row.table_row());
                continue;
            }
            let row =
                crate::bench::bench_scene(&mut renderer, &name, &scene, mode, args.frames as usize)
                    .map_err(|e| Failure::of(&format!("{name}: cannot render"), &e))?;
            let line = if args.json {
                row.json()
            } else {
                row.table_row()
            };
            let _ = writeln!(out, "{line}");
        }
    }
    Ok(())
}

/// Loads the scene once, then renders and writes each frame asked for, printing a summary
/// line for each as it is written.
fn render(args: &RenderArgs) -> Result<(), Failure> {
    check_extension(&args.output).map_err(Failure::input)?;

    let start = Instant::now();
    let loaded = match &args.scene {
        Some(path) if Scene::is_gltf_path(path) => Scene::from_gltf(path).map(Animated::still),
        Some(path) => Animated::load(path),
        None => Animated::default_scene(),
    };
    let animated = loaded.map_err(|e| Failure::of("cannot load scene", &e))?;
    if args.strict {
        (animated.scene.deny_warnings()).map_err(|e| Failure::of("cannot load scene", &e))?;
    }
    for warning in &animated.scene.warnings {
        eprintln!("warning: {warning}");
    }
    let load_time = start.elapsed();
    let frames = match &args.frames {
        Some(spec) => {
            frames::parse_frames(spec, animated.animation.frames).map_err(Failure::input)?
        }
        None => vec![1],
    };
    if frames.len() > 1 && !frames::has_frame_number(&args.output) {
        return Err(Failure::input(format!(
            "{}: {} frames into one file name; put # where the frame number goes (out_####.png)",
            args.output.display(),
            frames.len()
        )));
    }
    // Every frame's size and region checked before the first render.
    let (w, h) = (
        args.width.unwrap_or(animated.scene.output.width),
        args.height.unwrap_or(animated.scene.output.height),
    );
    check_aov_flags(args)?;
    let region = match (args.region, args.tile) {
        (Some(r), _) => r.check(w, h).map(|()| r),
        (None, Some((i, n))) => Region::tile(i, n, w, h),
        (None, None) => Ok(Region::full(w, h)),
    }
    .map_err(|e| Failure::of("bad region", &e))?;

    let mut fast = match args.renderer {
        Renderer::Fast => Some(
            machband::Renderer::new(args.threads).map_err(|e| Failure::of("cannot start", &e))?,
        ),
        Renderer::Reference => None,
    };
    // The fast renderer prepares the scene once, before the first frame it renders, and
    // takes each frame's changes (camera, lights, materials, moved meshes) in place.
    let mut base = animated.scene.clone();
    apply_overrides(args, &mut base);
    let base = Arc::new(base);
    let mut prepared: Option<Prepared> = None;
    let tty = std::io::stderr().is_terminal();
    let run_progress = progress::RunProgress::new(tty, args.progress == ProgressArg::Always);
    let say = |line: String| {
        let _ = writeln!(std::io::stdout(), "{line}");
    };
    for (index, &number) in frames.iter().enumerate() {
        let output = frames::frame_path(&args.output, number);
        if args.skip_existing && output.exists() {
            say(format!("{}: exists, skipped", output.display()));
            continue;
        }
        let mut scene = animated
            .frame(number)
            .map_err(|e| Failure::of("cannot make the frame", &e))?;
        apply_overrides(args, &mut scene);
        let frame = progress::FrameOf {
            number: u64::from(number),
            index,
            count: frames.len(),
        };
        let printer = |stage| match args.progress {
            ProgressArg::Never => None,
            ProgressArg::Auto if !tty => None,
            _ => Some(run_progress.printer(stage, frame)),
        };
        // A tile file records where it belongs and which render (and frame) it is part of.
        let tile =
            (args.region.is_some() || args.tile.is_some()).then(|| machband::output::TileInfo {
                region,
                width: w,
                height: h,
                scene: tiles::render_id(
                    &scene,
                    &format!("{} renderer frame {number}", args.renderer.name()),
                ),
            });
        if args.explain && index == 0 {
            explain(args, &scene)?;
        }
        let start = Instant::now();
        let mut fast = match fast.as_mut() {
            Some(r) => Some((r, prepare(&mut prepared, &base, &scene)?)),
            None => None,
        };
        let bands = band_rows(args, &output, region)?;
        if let (Some(rows), Some((r, p))) = (bands, fast.as_mut()) {
            write_in_bands(
                r,
                p,
                &output,
                region,
                rows,
                tile.as_ref(),
                printer(progress::Stage::RenderAndWrite),
            )?;
            say(format!(
                "{}, fast renderer in bands of {rows} rows, load {}, render and write {}",
                frame_summary(&output, &scene, tile.as_ref()),
                seconds(load_time),
                seconds(start.elapsed()),
            ));
            continue;
        }
        let image = args
            .renderer
            .render(
                fast,
                &scene,
                (is_png(&output), args.aov),
                region,
                printer(progress::Stage::Render)
                    .map(|p| Box::new(move |r| p.report(r)) as Box<ProgressFn>),
            )
            .map_err(|e| Failure::of("cannot render", &e))?;
        let render_time = start.elapsed();
        write_frame(
            &image,
            &output,
            &scene,
            tile.as_ref(),
            printer(progress::Stage::Write),
        )?;
        say(format!(
            "{}, {} renderer, load {}, render {}",
            frame_summary(&output, &scene, tile.as_ref()),
            args.renderer.name(),
            seconds(load_time),
            seconds(render_time),
        ));
    }
    Ok(())
}

/// The rows per band of an EXR rendered in bands (`--band-rows`, or where the region's
/// linear frame does not fit in the memory available, bands of a sixteenth of it), or
/// `None` to render the region whole.
fn band_rows(args: &RenderArgs, output: &Path, region: Region) -> Result<Option<u32>, Failure> {
    use machband::internals::memory;
    let fits_bands = !is_png(output) && args.renderer == Renderer::Fast && args.aov.is_none();
    if let Some(rows) = args.band_rows {
        return if fits_bands {
            Ok(Some(rows))
        } else {
            Err(Failure::input(String::from(
                "--band-rows: only an EXR from the fast renderer is rendered in bands",
            )))
        };
    }
    let row_bytes = memory::bytes_of::<[f32; 4]>(region.width() as usize);
    if !fits_bands || memory::check(row_bytes * u128::from(region.height()), "the frame").is_ok() {
        return Ok(None);
    }
    let avail = u128::from(memory::available().unwrap_or(0));
    let rows = (avail / 16 / row_bytes.max(1)) as u32 / 64 * 64;
    Ok(Some(rows.max(64)))
}

/// The scene prepared for the fast renderer and updated to the frame `scene`: `base` (the
/// file's scene with the command line's overrides) prepared on the first call, then kept
/// in `prepared` and updated in place ([`Prepared::update`]).
fn prepare<'p>(
    prepared: &'p mut Option<Prepared>,
    base: &Arc<Scene>,
    scene: &Scene,
) -> Result<&'p Prepared, Failure> {
    let p = match prepared {
        Some(p) => p,
        None => prepared.insert(
            Prepared::new(Arc::clone(base)).map_err(|e| Failure::of("cannot prepare scene", &e))?,
        ),
    };
    p.update(scene)
        .map_err(|e| Failure::of("cannot make the frame", &e))?;
    Ok(p)
}

/// Renders `region` of the prepared frame `p` band by band into the EXR `output` as it
/// is written.
fn write_in_bands(
    r: &mut machband::Renderer,
    p: &Prepared,
    output: &Path,
    region: Region,
    rows: u32,
    tile: Option<&machband::output::TileInfo>,
    printer: Option<progress::ProgressPrinter>,
) -> Result<(), Failure> {
    r.set_progress(None);
    let write_start = Instant::now();
    let mut write_progress = |f: f64| {
        if let Some(pr) = &printer {
            let _ = pr.report(Progress {
                done: (f * 1000.0).round() as usize,
                total: 1000,
                unit: "",
                elapsed: write_start.elapsed(),
            });
        }
    };
    machband::output::write_exr_in_bands(
        output,
        (region.width(), region.height()),
        rows,
        tile,
        &mut write_progress,
        |band, px| {
            let band = Region {
                x0: region.x0,
                x1: region.x1,
                y0: region.y0 + band.y0,
                y1: region.y0 + band.y1,
            };
            let layout = PixelLayout::packed(band.width(), band.height(), 16);
            r.render(p, Dest::linear(px.as_flattened_mut(), layout).region(band))
        },
    )
    .map_err(|e| Failure::of("cannot render and write image", &e))
}

/// The command line's size, shading and sample overrides.
fn apply_overrides(args: &RenderArgs, scene: &mut Scene) {
    if let Some(w) = args.width {
        scene.output.width = w;
    }
    if let Some(h) = args.height {
        scene.output.height = h;
    }
    if let Some(s) = args.shading {
        scene.render.shading = s.into();
    }
    if let Some(n) = args.samples {
        scene.output.samples = n;
    }
}

/// `--explain`: the fast renderer's plan for the scene.
fn explain(args: &RenderArgs, scene: &Scene) -> Result<(), Failure> {
    let p = machband::Prepared::new(scene.clone())
        .map_err(|e| Failure::of("cannot prepare scene", &e))?;
    let _ = write!(
        std::io::stdout(),
        "plan ({} renderer{}):\n{}",
        args.renderer.name(),
        if args.renderer == Renderer::Fast {
            ""
        } else {
            ": the reference renderer evaluates every term; this is the fast renderer's plan"
        },
        p.explain()
    );
    Ok(())
}

/// Writes a rendered frame (with its tile record, if a tile), reporting the progress of
/// the write (an EXR: the fraction compressed).
fn write_frame(
    image: &Rendered,
    output: &Path,
    scene: &Scene,
    tile: Option<&machband::output::TileInfo>,
    printer: Option<progress::ProgressPrinter>,
) -> Result<(), Failure> {
    let write_start = Instant::now();
    let mut write_progress = |f: f64| {
        if let Some(p) = &printer {
            let _ = p.report(Progress {
                done: (f * 1000.0).round() as usize,
                total: 1000,
                unit: "",
                elapsed: write_start.elapsed(),
            });
        }
    };
    match image {
        Rendered::Linear(image) => machband::output::write_tile_with_progress(
            image,
            output,
            scene.output.encoding,
            tile,
            &mut write_progress,
        ),
        Rendered::Rgba8(image) => image
            .write_png_tile(output, tile)
            .map(|()| write_progress(1.0)),
        Rendered::WithAovs(image, aovs) => {
            machband::output::write_exr_with_aovs(image, aovs, output, tile, &mut write_progress)
        }
    }
    .map_err(|e| Failure::of("cannot write image", &e))
}

/// `--aov` goes only with an EXR output rendered whole: a PNG has no layers, and
/// `--band-rows`, `--region` and `--tile` files are written (and stitched) as RGBA only.
fn check_aov_flags(args: &RenderArgs) -> Result<(), Failure> {
    if args.aov.is_none() {
        return Ok(());
    }
    let refuse = |why: String| Err(Failure::input(format!("--aov: {why}")));
    if is_png(&args.output) {
        return refuse(format!(
            "{}: a PNG has no layers for AOVs; write an .exr",
            args.output.display()
        ));
    }
    if args.band_rows.is_some() {
        return refuse(String::from(
            "an EXR rendered in bands holds RGBA only; leave out --band-rows",
        ));
    }
    if args.region.is_some() || args.tile.is_some() {
        return refuse(String::from(
            "tile files (--region, --tile) and stitch carry RGBA only; render the frame whole",
        ));
    }
    Ok(())
}

/// Whether the output is a PNG (its extension, any case; checked by [`check_extension`]).
pub fn is_png(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// The output's extension must name an encoding, checked before the (long) render.
pub fn check_extension(path: &Path) -> Result<(), String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png" | "exr") => Ok(()),
        _ => Err(format!(
            "{}: cannot tell the image format: the extension must be .png or .exr",
            path.display()
        )),
    }
}

/// `context: error: cause: cause`, on one line. A cause whose text the line already ends
/// with (an error that prints its source itself) is not repeated.
fn error_line(context: &str, err: &dyn StdError) -> String {
    let mut line = format!("{context}: {err}");
    let mut cause = err.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !line.ends_with(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
        cause = c.source();
    }
    one_line(&line)
}

/// Joins the non-blank lines of `text` with spaces.
fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// clap's message on one line: its first paragraph and any `tip:`, without usage.
fn clap_message(text: &str) -> String {
    let mut paragraphs = text.split("\n\n").map(one_line).filter(|p| !p.is_empty());
    let first = paragraphs.next().unwrap_or_default();
    let mut line = first.trim_start_matches("error: ").to_owned();
    for tip in paragraphs.filter(|p| p.starts_with("tip: ")) {
        line.push_str(&format!(" ({tip})"));
    }
    line
}

fn fail(failure: Failure) -> ExitCode {
    let _ = writeln!(std::io::stderr(), "machband: error: {}", failure.message);
    ExitCode::from(failure.code)
}

fn seconds(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// The start of a written frame's line: file, size (and region), samples, triangles.
fn frame_summary(
    output: &Path,
    scene: &Scene,
    tile: Option<&machband::output::TileInfo>,
) -> String {
    let o = &scene.output;
    format!(
        "{}: {}x{}{}, {} sample{}, {} triangles",
        output.display(),
        o.width,
        o.height,
        tile.map_or(String::new(), |t| format!(" region {}", t.region)),
        o.samples,
        if o.samples == 1 { "" } else { "s" },
        scene.triangle_count(),
    )
}
