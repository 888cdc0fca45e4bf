//! The C API (`capi` feature) from C: builds the library as a static archive with that
//! feature, compiles `tests/capi/render.c` with the system's C compiler (`cc`, or `$CC`)
//! against `include/machband.h`, runs it, and checks that the pixels it rendered into its
//! own buffers (the default scene as padded RGBA8 and BGRA8 rows, a scene file as RGBA8)
//! are byte for byte those of the Rust API, and that its bad inputs (a missing file, a
//! bad scene, bad buffers, null pointers) came back as the right status with a message.
//! The program of `docs/c-api.md` is compiled and run too.
//!
//! The archive is the `machband_capi` example, which the `cargo test` that runs this test
//! builds beside it from the same compiled crates. Where it is missing or older than the
//! sources (a run of some test targets only), a nested `cargo rustc` builds the library as
//! a static archive into its own target folder under `CARGO_TARGET_TMPDIR` (the test's own
//! is locked by the `cargo test` that runs it), in the `capi-test` profile (opt-level 1: a
//! quicker build; the bytes are the same, which this test checks) and without the default
//! features; that build compiles the library's dependencies once more.
//!
//! The header is written by hand: a second test reads it and `src/capi.rs` as text and
//! checks that they declare the same functions with the same parameter and return types,
//! and the same constants with the same values.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use machband::{Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Runs `cmd`, panicking with its output when it fails; returns its stdout.
fn run(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The static library with the C API: the `machband_capi` example (a staticlib of
/// `machband::capi`), which this `cargo test` built beside this test binary with the same
/// profile and dependencies; where it is missing or older than a file of `src/` (a run
/// that built only some targets, `--test main`), a nested build of the library as a
/// static archive into `target_dir`, in the quicker `capi-test` profile.
fn static_library(target_dir: &Path) -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // <target>/<profile>/deps/main-<hash> -> <target>/<profile>/examples/
    let built = exe
        .parent()
        .and_then(Path::parent)
        .map(|profile| profile.join("examples/libmachband_capi.a"));
    if let Some(lib) = built.filter(|lib| fresh(lib)) {
        return lib;
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    run(
        Command::new(cargo).args([
            "rustc",
            "--locked",
            "--lib",
            "--profile",
            "capi-test",
            "--no-default-features",
            "--features",
            "capi",
            "--crate-type",
            "staticlib",
            "--manifest-path",
            &format!("{ROOT}/Cargo.toml"),
            "--target-dir",
            target_dir.to_str().expect("UTF-8 target folder"),
        ]),
        "building the static library",
    );
    target_dir.join("capi-test/libmachband.a")
}

/// Whether `lib` exists and is newer than every file of `src/`.
fn fresh(lib: &Path) -> bool {
    let Ok(built) = std::fs::metadata(lib).and_then(|m| m.modified()) else {
        return false;
    };
    let mut stack = vec![Path::new(ROOT).join("src")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("read src/").flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if entry
                .metadata()
                .and_then(|m| m.modified())
                .is_ok_and(|t| t > built)
            {
                return false;
            }
        }
    }
    true
}

/// Compiles the C file `source` against the header and `lib` into `exe`.
fn compile_c(source: &Path, lib: &Path, exe: &Path) {
    let cc = std::env::var_os("CC").unwrap_or_else(|| "cc".into());
    if Command::new(&cc).arg("--version").output().is_err() {
        panic!(
            "this test compiles C programs with the system's C compiler, and {cc:?} cannot \
             be started: install one (Debian: apt-get install gcc; .ci/run does) or name it \
             in $CC"
        );
    }
    let mut cmd = Command::new(cc);
    cmd.args(["-std=c11", "-Wall", "-Wextra", "-pedantic", "-Werror", "-I"])
        .arg(format!("{ROOT}/include"))
        .arg(source)
        .arg(lib)
        // What a Rust static library needs from the system on Linux (rustc's
        // --print native-static-libs).
        .args([
            "-lgcc_s",
            "-lutil",
            "-lrt",
            "-lpthread",
            "-lm",
            "-ldl",
            "-lc",
        ])
        .arg("-o")
        .arg(exe);
    run(&mut cmd, &format!("compiling {}", source.display()));
}

/// The Rust API's RGBA8 bytes of `scene` at `w` x `h`.
fn rust_bytes(mut scene: Scene, w: u32, h: u32) -> Vec<u8> {
    scene.output.width = w;
    scene.output.height = h;
    let image = Renderer::new(3)
        .expect("pool")
        .render_rgba8(&scene)
        .expect("renders");
    image.pixels.as_flattened().to_vec()
}

/// Panics with the count and the first of the bytes that differ.
fn assert_same(what: &str, want: &[u8], got: &[u8]) {
    assert_eq!(want.len(), got.len(), "{what}: {} bytes from C", got.len());
    let bad: Vec<usize> = (0..want.len()).filter(|&i| want[i] != got[i]).collect();
    if let Some(&i) = bad.first() {
        panic!(
            "{what}: {} of {} bytes differ from the Rust API's, first at byte {i} (pixel {}): C {} vs Rust {}",
            bad.len(),
            want.len(),
            i / 4,
            got[i],
            want[i]
        );
    }
}

#[cfg(target_os = "linux")]
#[test]
fn a_c_program_renders_the_rust_apis_bytes_and_gets_errors_as_statuses() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let lib = static_library(&tmp.join("capi-lib"));
    let dir = tmp.join(format!("capi-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let exe = dir.join("render");
    compile_c(&Path::new(ROOT).join("tests/capi/render.c"), &lib, &exe);
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "format = 1\n[output]\nwidth = \"wide\"\n").expect("bad scene");
    let file = Path::new(ROOT).join("tests/scenes/shadows.toml");
    let stdout = run(
        Command::new(&exe).arg(&dir).arg(&file).arg(&bad),
        "the C program",
    );

    // Each bad input came back as a status with a message that names the problem.
    for (line, needle) in [
        ("missing file: 3:", "/nonexistent/machband-capi.toml"),
        ("bad scene: 2:", "bad.toml:3:"),
        ("bad scene: 2:", "output.width"),
        ("null path: 1:", "null"),
        ("short stride: 6:", "stride"),
        ("short buffer: 6:", "needs at least"),
        ("wrong size: 6:", "199x120"),
        ("bad format: 1:", "MB_RGBA8"),
        ("null pixels: 1:", "pixels"),
        ("zero width: 4:", "output.width"),
    ] {
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with(line) && l.contains(needle)),
            "no line `{line} ...{needle}...` in the C program's output:\n{stdout}"
        );
    }

    let read = |name: &str| std::fs::read(dir.join(name)).expect("the C program's pixels");
    let default = rust_bytes(Scene::default_scene().expect("default scene"), 200, 120);
    assert_same("default scene, RGBA8", &default, &read("default_rgba.raw"));
    let mut bgra = read("default_bgra.raw");
    bgra.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
    assert_same("default scene, BGRA8", &default, &bgra);
    let scene = Scene::load(&file).expect("scene file");
    assert_same(
        "tests/scenes/shadows.toml, RGBA8",
        &rust_bytes(scene, 150, 70),
        &read("file_rgba.raw"),
    );

    // The program of docs/c-api.md compiles as it is and renders a scene file.
    let docs = std::fs::read_to_string(format!("{ROOT}/docs/c-api.md")).expect("docs");
    let program = docs
        .split("```c\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a ```c block in docs/c-api.md");
    std::fs::write(dir.join("app.c"), program).expect("app.c");
    compile_c(&dir.join("app.c"), &lib, &dir.join("app"));
    std::fs::copy(&file, dir.join("scene.toml")).expect("scene.toml");
    run(
        Command::new(dir.join("app")).current_dir(&dir),
        "the program of docs/c-api.md",
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The header's text without its comments.
fn header_code() -> String {
    let header = std::fs::read_to_string(format!("{ROOT}/include/machband.h")).expect("header");
    let mut code = String::new();
    let mut rest = header.as_str();
    while let Some(start) = rest.find("/*") {
        code.push_str(&rest[..start]);
        let end = rest[start..].find("*/").expect("a closed comment");
        rest = &rest[start + end + 2..];
    }
    code + rest
}

/// A C type of the header as the Rust type it must be in `src/capi.rs`.
fn rust_type(c: &str) -> String {
    let c = c.trim();
    let stars = c.matches('*').count();
    let base = c.trim_end_matches(['*', ' ']);
    let (konst, base) = match base.strip_prefix("const ") {
        Some(b) => (true, b.trim()),
        None => (false, base),
    };
    let base = match base {
        "void" => "()",
        "char" => "c_char",
        "uint8_t" => "u8",
        "uint32_t" => "u32",
        "int32_t" => "i32",
        "size_t" => "usize",
        "mb_scene" => "MbScene",
        "mb_renderer" => "MbRenderer",
        other => panic!("the header uses a type this test does not know: {other}"),
    };
    let mut t = base.to_string();
    for k in 0..stars {
        // `const` binds to the innermost pointee.
        let kind = if konst && k == 0 { "*const " } else { "*mut " };
        t = format!("{kind}{t}");
    }
    t
}

/// The functions the header declares as `name: (type, ...) -> type`, in Rust's types.
fn header_functions(code: &str) -> BTreeMap<String, String> {
    let code: String = code
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join(" ");
    code.split(';')
        // What follows `extern "C" {` or `}`; typedefs are not functions.
        .map(|d| d.rsplit(['{', '}']).next().unwrap_or_default().trim())
        .filter(|d| !d.is_empty() && !d.starts_with("typedef"))
        .map(|d| {
            let d = d.split_whitespace().collect::<Vec<_>>().join(" ");
            let open = d.find('(').expect("a prototype");
            let at = d[..open].rfind([' ', '*']).expect("a return type") + 1;
            let params = d[open + 1..].trim_end_matches(')');
            let types: Vec<String> = params
                .split(',')
                .filter(|p| p.trim() != "void")
                // Each parameter without its name (the word after its type's stars).
                .map(|p| rust_type(&p[..=p.rfind([' ', '*']).expect("a named parameter")]))
                .collect();
            let ret = rust_type(&d[..at]);
            (
                d[at..open].to_string(),
                format!("({}) -> {ret}", types.join(", ")),
            )
        })
        .collect()
}

/// The `extern "C"` functions of `src/capi.rs` as `name: (type, ...) -> type`.
fn rust_functions(src: &str) -> BTreeMap<String, String> {
    src.split("extern \"C\" fn ")
        .skip(1)
        .map(|f| {
            let sig = &f[..f.find('{').expect("a body")];
            let sig = sig.split_whitespace().collect::<Vec<_>>().join(" ");
            let open = sig.find('(').expect("parameters");
            let close = sig.rfind(')').expect("parameters");
            let types: Vec<&str> = sig[open + 1..close]
                .split(',')
                .filter(|p| !p.trim().is_empty())
                .map(|p| p.split_once(':').expect("name: type").1.trim())
                .collect();
            let ret = sig[close + 1..].trim().strip_prefix("-> ").unwrap_or("()");
            (
                sig[..open].to_string(),
                format!("({}) -> {}", types.join(", "), ret.trim()),
            )
        })
        .collect()
}

#[test]
fn the_header_declares_what_src_capi_rs_exports() {
    let code = header_code();
    let src = std::fs::read_to_string(format!("{ROOT}/src/capi.rs")).expect("src/capi.rs");

    let defines: BTreeMap<&str, u32> = code
        .lines()
        .filter_map(|l| l.trim().strip_prefix("#define MB_"))
        .map(|d| {
            let (name, value) = d.split_once(' ').expect("#define MB_NAME VALUE");
            let value = value.trim().trim_end_matches('u');
            (name, value.parse().expect("a number"))
        })
        .collect();
    let consts: BTreeMap<&str, u32> = src
        .lines()
        .filter_map(|l| l.strip_prefix("pub const MB_"))
        .map(|c| {
            let (name, rest) = c.split_once(':').expect("pub const MB_NAME: T = VALUE;");
            let value = rest.split_once('=').expect("= VALUE").1;
            (
                name,
                value
                    .trim()
                    .trim_end_matches(';')
                    .parse()
                    .expect("a number"),
            )
        })
        .collect();
    assert_eq!(
        defines, consts,
        "the header's #defines vs src/capi.rs's constants"
    );
    assert!(consts.len() >= 12, "only {} constants found", consts.len());

    let (c, rust) = (header_functions(&code), rust_functions(&src));
    assert_eq!(
        c, rust,
        "the header's functions vs src/capi.rs's extern \"C\" fns"
    );
    assert_eq!(rust.len(), 9, "{rust:#?}");
}
