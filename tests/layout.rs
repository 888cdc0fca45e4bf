//! The layout of `src/` as the architecture states it, checked on the source text:
//! - no import loop between the library's modules;
//! - each stage of the fast renderer refers only to the stages before it in frame order,
//!   to the shared modules beside them (`lanes`, `simd`, `data`, `shadow`, `kernel`,
//!   `light`, `frame`) and to the crate's shared modules, never to the driver
//!   ([`DRIVER`]: `fast/mod.rs`, the prepared scene, the renderer and the frame driver
//!   beside it, and `fast/avx2/mod.rs`, which compiles the tile stages again) or a later
//!   stage;
//! - the library never refers to the command line (`src/cli/`), nor the fast and the
//!   reference renderer to each other.
//!
//! A reference is any `crate::a::b` or `super::a` path outside comments and test modules,
//! resolved to the longest module it names.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The fast renderer's stages in frame order (shared modules first, then the stages).
const FAST_ORDER: [&str; 19] = [
    "lanes",
    "simd",
    "data",
    "shadow",
    "kernel",
    "light",
    "frame",
    "plan",
    "cull",
    "vertex",
    "clip",
    "setup",
    "binner",
    "chunk",
    "raster",
    "shade",
    "framebuffer",
    "aov",
    "tile",
];

/// The driver's modules: the fast renderer's root and the files that drive the stages (the
/// prepared scene, the public renderer, the frame driver) or compile them again. No stage
/// may refer to one of them.
const DRIVER: [&str; 6] = [
    "fast",
    "fast::prepared",
    "fast::renderer",
    "fast::driver",
    "fast::dest",
    "fast::avx2",
];

/// Module path (e.g. `fast::raster`, `crate` for lib.rs) -> its source, comments and
/// `#[cfg(test)] mod tests` blocks removed.
fn modules() -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("read src/") {
            let path = entry.expect("dir entry").path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path
                .strip_prefix(&root)
                .expect("under src/")
                .with_extension("");
            let mut parts: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(
                parts.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                parts.pop();
            }
            let name = if parts.is_empty() {
                "crate".to_string()
            } else {
                parts.join("::")
            };
            let text = std::fs::read_to_string(&path).expect("read a source file");
            out.insert(name, strip(&text));
        }
    }
    out
}

/// The text without `//` comments and without the `#[cfg(test)] mod tests` block.
fn strip(text: &str) -> String {
    let code = text.split("#[cfg(test)]\nmod tests").next().unwrap_or("");
    code.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules `name` refers to through `crate::` and `super::` paths.
fn references(name: &str, text: &str, all: &BTreeMap<String, String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let bytes = text.as_bytes();
    for start in 0..bytes.len() {
        let rest = &text[start..];
        let anchored =
            start == 0 || !(bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_');
        if !anchored || !(rest.starts_with("crate::") || rest.starts_with("super::")) {
            continue;
        }
        let path: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == ':')
            .collect();
        let mut segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
        let mut base: Vec<&str> = if name == "crate" {
            vec![]
        } else {
            name.split("::").collect()
        };
        if segs[0] == "crate" {
            base.clear();
            segs.remove(0);
        } else {
            // `super` from a file module: its parent. (A file `a/mod.rs` is module `a`,
            // whose `super` is `a`'s parent too.)
            while segs.first() == Some(&"super") {
                base.pop();
                segs.remove(0);
            }
        }
        for k in (1..=segs.len()).rev() {
            let cand: Vec<&str> = base
                .iter()
                .copied()
                .chain(segs[..k].iter().copied())
                .collect();
            let cand = cand.join("::");
            if all.contains_key(&cand) {
                if cand != name && !name.starts_with(&format!("{cand}::")) {
                    out.insert(cand);
                }
                break;
            }
        }
    }
    out
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let all = modules();
    all.iter()
        .map(|(name, text)| (name.clone(), references(name, text, &all)))
        .collect()
}

#[test]
fn the_library_has_no_import_loop() {
    let g = graph();
    // Depth-first search for a back edge; the path to it is the loop.
    fn visit(
        u: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(u.to_string(), 1);
        path.push(u.to_string());
        for v in g.get(u).into_iter().flatten() {
            match state.get(v.as_str()) {
                Some(1) => {
                    let at = path.iter().position(|p| p == v).unwrap_or(0);
                    let mut cycle = path[at..].to_vec();
                    cycle.push(v.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(v, g, state, path) {
                        return Some(c);
                    }
                }
            }
        }
        path.pop();
        state.insert(u.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in g.keys() {
        if !state.contains_key(m.as_str()) {
            let mut path = Vec::new();
            if let Some(cycle) = visit(m, &g, &mut state, &mut path) {
                panic!("import loop: {}", cycle.join(" -> "));
            }
        }
    }
}

#[test]
fn fast_stages_refer_only_to_earlier_stages() {
    let g = graph();
    let rank = |m: &str| {
        m.strip_prefix("fast::").and_then(|s| {
            FAST_ORDER
                .iter()
                .position(|&o| o == s.split("::").next().unwrap_or(""))
        })
    };
    let mut seen = 0;
    let mut bad = Vec::new();
    for (m, refs) in &g {
        let Some(r) = rank(m) else { continue };
        seen += 1;
        for d in refs {
            if DRIVER.contains(&d.as_str()) {
                bad.push(format!("{m} refers to the driver {d}"));
            } else if rank(d).is_some_and(|rd| rd >= r) {
                bad.push(format!("{m} refers to the later stage {d}"));
            }
        }
    }
    assert_eq!(
        seen,
        FAST_ORDER.len(),
        "every stage of FAST_ORDER has its file: {g:?}"
    );
    let all = modules();
    let missing: Vec<_> = DRIVER.iter().filter(|d| !all.contains_key(**d)).collect();
    assert!(
        missing.is_empty(),
        "the driver's files are gone: {missing:?}"
    );
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn library_and_renderers_keep_apart() {
    let g = graph();
    let mut bad = Vec::new();
    for (m, refs) in &g {
        if m.starts_with("cli") {
            continue;
        }
        for d in refs {
            let fast_ref = m.starts_with("fast") && d.starts_with("reference");
            let ref_fast = m.starts_with("reference") && d.starts_with("fast");
            if d.starts_with("cli") || fast_ref || ref_fast {
                bad.push(format!("{m} refers to {d}"));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
