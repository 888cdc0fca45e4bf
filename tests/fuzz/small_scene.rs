//! The `render_small` fuzz target's input: a small scene (16x16 pixels or less, a few
//! triangles) decoded from any bytes, rendered by the fast renderer and checked. Shared by
//! the fuzz target and by `tests/fuzz_regressions.rs`, which replays every committed crash
//! input through the same decoding.

use std::path::Path;

use machband::Renderer;

/// Reads the next byte-derived value (0 once the bytes run out).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }

    /// A coordinate in [-4, 4) with some extreme values.
    fn f(&mut self) -> f64 {
        let b = self.u8();
        match b {
            250 => 1e12,
            251 => -1e12,
            252 => 1e-7,
            253 => 1e30,
            254 => -1e30,
            255 => 0.0,
            _ => (f64::from(b) - 125.0) / 31.25 + f64::from(self.u8()) / 8000.0,
        }
    }
}

/// The scene text (naming `m.obj`) and the OBJ text the bytes decode to.
pub fn decode(data: &[u8]) -> (String, String) {
    let mut b = Bytes(data);
    let (w, h) = (1 + u32::from(b.u8() % 16), 1 + u32::from(b.u8() % 16));
    let shading = ["flat", "gouraud", "phong"][usize::from(b.u8() % 3)];
    let cull = ["back", "front", "none"][usize::from(b.u8() % 3)];
    let samples = [1, 4, 8, 16][usize::from(b.u8() % 4)];
    let flags = b.u8();
    let mut obj = String::new();
    let n = 3 + usize::from(b.u8() % 9);
    for _ in 0..n {
        obj += &format!("v {} {} {}\n", b.f(), b.f(), b.f());
    }
    for _ in 0..n {
        obj += &format!("vn {} {} {}\n", b.f(), b.f(), b.f());
    }
    for _ in 0..(1 + b.u8() % 6) {
        let i = [0, 1, 2].map(|_| 1 + usize::from(b.u8()) % n);
        obj += &format!("f {0}//{0} {1}//{1} {2}//{2}\n", i[0], i[1], i[2]);
    }
    let light = format!(
        "[[light]]\nposition = [{}, {}, {}, 1.0]\nattenuation = [{}, 0.0, {}]\nspot_cutoff_deg = {}\n",
        b.f(),
        b.f(),
        b.f(),
        f64::from(b.u8() % 2),
        f64::from(b.u8() % 2),
        [180.0, 0.0, 45.0, 90.0][usize::from(b.u8() % 4)],
    );
    let text = format!(
        "format = 1\n[output]\nwidth = {w}\nheight = {h}\nsamples = {samples}\n[render]\n\
         shading = \"{shading}\"\ncull = \"{cull}\"\ntwo_sided = {}\nclamp = {}\n\
         perspective_correct = {}\n[camera]\neye = [{}, {}, {}]\nnear = {}\n{light}\
         [[material]]\nname = \"m\"\nspecular = [1.0, 1.0, 1.0]\nshininess = {}\n\
         [[mesh]]\nobj = \"m.obj\"\nmaterial = \"m\"\nnormals = \"{}\"\n",
        flags & 1 != 0,
        flags & 2 != 0,
        flags & 4 != 0,
        b.f(),
        b.f(),
        5.0 + b.f(),
        [0.1, 1e-6, 1.0][usize::from(b.u8() % 3)],
        [0.0, 1e-3, 128.0, 1e4][usize::from(b.u8() % 4)],
        ["auto", "average", "face"][usize::from(b.u8() % 3)],
    );
    // Read last, so that inputs written before it existed decode as they did (a byte past
    // the end is 0: "direct", the format's default).
    let encoding = ["direct", "srgb"][usize::from(b.u8() % 2)];
    let text = text.replacen(
        "[output]\n",
        &format!("[output]\nencoding = \"{encoding}\"\n"),
        1,
    );
    (text, obj)
}

/// Decodes `data`, writes its OBJ into `dir` and renders the scene with `renderer`. A
/// scene the loader refuses is fine (`Ok`); a scene that loads must render, with no NaN in
/// the output and no infinity with clamping on, and its RGBA8 render must be the linear
/// image encoded by the rule. Panics are left to the caller's harness.
pub fn render_and_check(renderer: &mut Renderer, data: &[u8], dir: &Path) -> Result<(), String> {
    let (text, obj) = decode(data);
    if std::fs::write(dir.join("m.obj"), obj).is_err() {
        return Ok(());
    }
    let Ok(scene) = machband::Scene::from_str(&text, Path::new("fuzz.toml"), dir) else {
        return Ok(());
    };
    let frame = renderer
        .render_frame(&scene)
        .map_err(|e| format!("a parsed small scene did not render ({e}):\n{text}"))?;
    for px in &frame.image.pixels {
        for &c in px {
            if c.is_nan() {
                return Err(format!("NaN in the output of\n{text}"));
            }
            if scene.render.clamp && !c.is_finite() {
                return Err(format!(
                    "non-finite {c} with clamp on in the output of\n{text}"
                ));
            }
        }
    }
    // The RGBA8 target (what a PNG is rendered into) against the linear image encoded
    // by the format's rule: the same bytes.
    let bytes = renderer
        .render_rgba8(&scene)
        .map_err(|e| format!("render_rgba8 failed ({e}):\n{text}"))?;
    let want = frame.image.to_rgba8(scene.output.encoding);
    let got: Vec<u8> = bytes.pixels.iter().flatten().copied().collect();
    if let Some(i) = (0..want.len()).find(|&i| want[i] != got[i]) {
        return Err(format!(
            "RGBA8 target byte {i} is {}, the linear image encoded gives {} ({:?} encoding), in\n{text}",
            got[i], want[i], scene.output.encoding
        ));
    }
    Ok(())
}
