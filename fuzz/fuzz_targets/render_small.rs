//! Fuzz target: a small scene (16x16 or less, a few triangles) decoded from the bytes,
//! rendered by the fast renderer; takes any input, gives a crash when rendering panics or
//! an output value is NaN (or infinite with clamping on).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use machband::render::Renderer;

/// Reads the next byte-derived value.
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

fuzz_target!(|data: &[u8]| {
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
    let d = std::env::temp_dir().join(format!("machband-fuzz-render-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    if std::fs::write(d.join("m.obj"), obj).is_err() {
        return;
    }
    let Ok(scene) = machband::Scene::from_str(&text, Path::new("fuzz.toml"), &d) else {
        return;
    };
    // One renderer (and thread pool) for the whole run: a pool per input is slow, and
    // rayon ends a dropped pool's threads asynchronously, which LeakSanitizer reports as
    // leaked thread handles.
    static RENDERER: std::sync::OnceLock<std::sync::Mutex<Renderer>> = std::sync::OnceLock::new();
    let frame = RENDERER
        .get_or_init(|| std::sync::Mutex::new(Renderer::new(1).expect("pool")))
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .render(&scene)
        .expect("a parsed small scene renders");
    for px in &frame.image.pixels {
        for &c in px {
            assert!(!c.is_nan(), "NaN in the output of\n{text}");
            assert!(
                !scene.render.clamp || c.is_finite(),
                "non-finite {c} with clamp on in the output of\n{text}"
            );
        }
    }
});
