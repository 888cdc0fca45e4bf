//! Unit tests of the scalar lighting equation ([`Lighting`]): each takes a small [`Scene`]
//! built as a struct literal (no parser), shades one point, and compares with a value
//! worked out by hand from the Lighting section of `docs/scene-format.md`, not with the
//! code's own formula. Tolerance: 1e-12 absolute per channel unless a test says otherwise.

use std::f64::consts::FRAC_1_SQRT_2;

use glam::DVec3;

use super::*;
use crate::scene::{
    Area, Camera, Cull, Encoding, Light, Output, Projection, RenderOptions, Shading,
};

const TOL: f64 = 1e-12;

fn v3(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

/// A scene with no lights, global ambient 0, the camera at (0, 0, 5) looking at the
/// origin (infinite viewer V = +z), Blinn specular.
fn scene() -> Scene {
    Scene {
        output: Output {
            width: 64,
            height: 64,
            background: DVec3::ZERO,
            encoding: Encoding::Direct,
            samples: 1,
        },
        render: RenderOptions {
            shading: Shading::Phong,
            specular: SpecularModel::Blinn,
            local_viewer: false,
            two_sided: false,
            cull: Cull::Back,
            perspective_correct: true,
            shadows: false,
            clamp: true,
        },
        camera: Camera {
            eye: v3(0.0, 0.0, 5.0),
            target: DVec3::ZERO,
            up: v3(0.0, 1.0, 0.0),
            projection: Projection::Perspective { fovy_deg: 45.0 },
            near: 0.1,
            far: 100.0,
        },
        ambient: DVec3::ZERO,
        lights: Vec::new(),
        materials: vec![Material::default()],
        meshes: Vec::new(),
        warnings: Vec::new(),
    }
}

/// The format's default light, but with no colour at all: tests switch on what they need.
fn dark_light(position: LightPosition) -> Light {
    Light {
        position,
        ambient: DVec3::ZERO,
        diffuse: DVec3::ZERO,
        specular: DVec3::ZERO,
        attenuation: v3(1.0, 0.0, 0.0),
        spot_direction: v3(0.0, 0.0, -1.0),
        spot_exponent: 0.0,
        spot_cutoff_deg: 180.0,
        area: None,
    }
}

fn directional(towards: DVec3) -> Light {
    dark_light(LightPosition::Directional(towards.normalize()))
}

fn point(at: DVec3) -> Light {
    dark_light(LightPosition::Point(at))
}

/// A material that reflects nothing: tests switch on what they need.
fn black() -> Material {
    Material {
        name: String::from("black"),
        ambient: DVec3::ZERO,
        diffuse: DVec3::ZERO,
        specular: DVec3::ZERO,
        emission: DVec3::ZERO,
        shininess: DVec3::ZERO,
        specular_weight: SpecularWeight::Constant,
    }
}

#[track_caller]
fn assert_close(what: &str, got: DVec3, want: DVec3, tol: f64) {
    let err = (got - want).abs().max_element();
    assert!(
        err <= tol && !got.is_nan(),
        "{what}: got {got:?}, want {want:?}, max error {err:e} > tolerance {tol:e}"
    );
}

fn shade(s: &Scene, m: &Material, p: DVec3, n: DVec3) -> DVec3 {
    Lighting::new(s).shade(m, p, n)
}

#[test]
fn cos_deg_is_exact_at_0_and_90() {
    assert_eq!(cos_deg(0.0), 1.0);
    assert_eq!(cos_deg(90.0), 0.0);
    assert!(
        (cos_deg(60.0) - 0.5).abs() < 1e-15,
        "cos 60 = {}",
        cos_deg(60.0)
    );
}

#[test]
fn diffuse_at_60_degrees_is_half() {
    // N.L = cos 60 = 1/2: c = 1/2 * 0.8 * 1 = 0.4 (default material, no ambient).
    let mut s = scene();
    let mut l = directional(v3(3f64.sqrt() / 2.0, 0.0, 0.5));
    l.diffuse = DVec3::ONE;
    s.lights.push(l);
    let c = shade(&s, &Material::default(), DVec3::ZERO, DVec3::Z);
    assert_close("N.L = cos 60", c, DVec3::splat(0.4), TOL);
    // And at normal incidence the full 0.8.
    let mut s2 = scene();
    let mut l = directional(DVec3::Z);
    l.diffuse = DVec3::ONE;
    s2.lights.push(l);
    let c = shade(&s2, &Material::default(), DVec3::ZERO, DVec3::Z);
    assert_close("N.L = 1", c, DVec3::splat(0.8), TOL);
}

/// Specular only, N = +z, L = (1, 0, 1)/sqrt 2, V = +z (camera on +z), shininess 2.
/// Phong: R = 2(N.L)N - L = (-1, 0, 1)/sqrt 2, R.V = 1/sqrt 2, (R.V)^2 = 1/2.
/// Blinn: H = normalize(L + V) lies half-way, at 22.5 deg from N:
/// (N.H)^2 = cos^2 22.5 = (1 + cos 45)/2 = (2 + sqrt 2)/4.
#[test]
fn phong_and_blinn_by_hand() {
    let mut m = black();
    m.specular = DVec3::ONE;
    m.shininess = DVec3::splat(2.0);
    let mut s = scene();
    let mut l = directional(v3(1.0, 0.0, 1.0));
    l.specular = DVec3::ONE;
    s.lights.push(l);

    s.render.specular = SpecularModel::Phong;
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    assert_close("phong (R.V)^2", c, DVec3::splat(0.5), TOL);

    s.render.specular = SpecularModel::Blinn;
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    let want = (2.0 + 2f64.sqrt()) / 4.0;
    assert_close("blinn (N.H)^2", c, DVec3::splat(want), TOL);
    // cos 22.5 deg to more digits than f64 needs: 0.92387953251128675613
    let cos_22_5: f64 = 0.923_879_532_511_286_8;
    assert_close("blinn cos 22.5", c, DVec3::splat(cos_22_5 * cos_22_5), TOL);
}

/// A light behind the surface: N.L < 0 so f = 0 and max(N.L, 0) = 0. Shininess 0 would
/// make max(S, 0)^0 = 1 in both models (here N.H > 0 and R.V < 0), so only f removes it.
#[test]
fn light_behind_gives_no_diffuse_and_no_specular() {
    for model in [SpecularModel::Blinn, SpecularModel::Phong] {
        let mut m = black();
        m.diffuse = DVec3::ONE;
        m.specular = DVec3::ONE;
        m.shininess = DVec3::ZERO;
        m.emission = v3(0.125, 0.0, 0.0);
        let mut s = scene();
        s.render.specular = model;
        let mut l = directional(v3(1.0, 0.0, -1.0));
        l.diffuse = DVec3::ONE;
        l.specular = DVec3::ONE;
        s.lights.push(l);
        let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
        assert_close(
            &format!("{model:?}: light behind"),
            c,
            v3(0.125, 0.0, 0.0),
            0.0,
        );
        // Grazing (N.L = 0 exactly) is behind too as far as f is concerned.
        let mut s2 = s.clone();
        s2.lights[0] = {
            let mut l = directional(DVec3::X);
            l.diffuse = DVec3::ONE;
            l.specular = DVec3::ONE;
            l
        };
        let c = shade(&s2, &m, DVec3::ZERO, DVec3::Z);
        assert_close(&format!("{model:?}: grazing"), c, v3(0.125, 0.0, 0.0), 0.0);
    }
}

/// The seed material: diffuse (0.2, 0.4, 0.9), specular 1, shininess 25, ambient 0.2
/// (default), global ambient 0.2; a white directional light at +z, viewer at +z, and
/// N = (0, 0.6, 0.8). N.L = 0.8; Blinn H = +z so N.H = 0.8 and
/// 0.8^25 = 0.0037778931862957161709568 (exactly 2^75 / 10^25).
/// c = 0.2*0.2 + 0.8*(0.2, 0.4, 0.9) + 0.8^25 = (0.04 + 0.16, 0.04 + 0.32, 0.04 + 0.72) + s.
#[test]
fn seed_material_at_known_geometry() {
    let m = Material {
        name: String::from("seed"),
        ambient: DVec3::splat(0.2),
        diffuse: v3(0.2, 0.4, 0.9),
        specular: DVec3::ONE,
        emission: DVec3::ZERO,
        shininess: DVec3::splat(25.0),
        specular_weight: SpecularWeight::Constant,
    };
    let mut s = scene();
    s.ambient = DVec3::splat(0.2);
    let mut l = directional(DVec3::Z);
    l.diffuse = DVec3::ONE;
    l.specular = DVec3::ONE;
    s.lights.push(l);
    let n = v3(0.0, 0.6, 0.8);
    let sp = 0.003_777_893_186_295_716;
    let want = v3(0.2 + sp, 0.36 + sp, 0.76 + sp);
    assert_close("seed, blinn", shade(&s, &m, DVec3::ZERO, n), want, TOL);
    // Phong: R.V = 2(N.L)(N.V) - L.V = 2*0.64 - 1 = 0.28; 0.28^25 = 1.5286700631942576e-14,
    // below the tolerance, so the colour is the ambient + diffuse part alone.
    s.render.specular = SpecularModel::Phong;
    let want = v3(0.2, 0.36, 0.76);
    assert_close("seed, phong", shade(&s, &m, DVec3::ZERO, n), want, 1e-13);
}

/// Each term of the equation switched on and off in all 32 combinations. N = L = V = +z,
/// so N.L = 1 and S = 1. With every material factor 1/2 and the scene factors chosen as
/// powers of two, the terms are exactly 1/2 (emission), 1/4 (global ambient), 1/8 (light
/// ambient), 1/16 (diffuse), 1/32 (specular), and the sum is exact in f64.
#[test]
fn every_term_on_and_off() {
    let terms = [0.5, 0.25, 0.125, 0.0625, 0.03125];
    for mask in 0u32..32 {
        let on = |i: u32| mask & (1 << i) != 0;
        let pick = |i: u32, x: f64| if on(i) { x } else { 0.0 };
        let m = Material {
            name: String::from("halves"),
            ambient: DVec3::splat(0.5),
            diffuse: DVec3::splat(0.5),
            specular: DVec3::splat(0.5),
            emission: DVec3::splat(pick(0, 0.5)),
            shininess: DVec3::splat(7.0),
            specular_weight: SpecularWeight::Constant,
        };
        let mut s = scene();
        s.ambient = DVec3::splat(pick(1, 0.5));
        let mut l = directional(DVec3::Z);
        l.ambient = DVec3::splat(pick(2, 0.25));
        l.diffuse = DVec3::splat(pick(3, 0.125));
        l.specular = DVec3::splat(pick(4, 0.0625));
        s.lights.push(l);
        let want: f64 = (0..5).filter(|&i| on(i)).map(|i| terms[i as usize]).sum();
        for model in [SpecularModel::Blinn, SpecularModel::Phong] {
            s.render.specular = model;
            let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
            assert_close(
                &format!(
                    "terms mask {mask:05b} (specular, diffuse, light ambient, ambient, emission), {model:?}"
                ),
                c,
                DVec3::splat(want),
                0.0,
            );
        }
    }
}

/// A point light at (0, 0, 3), P at the origin: d = 3, kc = 1, kl = 0.5, kq = 0.25,
/// denominator 1 + 1.5 + 2.25 = 4.75. The light's ambient and diffuse are attenuated;
/// emission and the global ambient are not.
#[test]
fn attenuation_at_known_distance() {
    // Default material: ambient 0.2, diffuse 0.8.
    let m = Material {
        emission: v3(0.0, 0.0, 0.5),
        ..Material::default()
    };
    let mut s = scene();
    s.ambient = DVec3::splat(0.5); // 0.2 * 0.5 = 0.1 unattenuated
    let mut l = point(v3(0.0, 0.0, 3.0));
    l.attenuation = v3(1.0, 0.5, 0.25);
    l.ambient = v3(1.0, 0.0, 0.0); // 0.2 / 4.75
    l.diffuse = v3(0.0, 1.0, 0.0); // 0.8 / 4.75
    s.lights.push(l);
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    let want = v3(0.1 + 0.2 / 4.75, 0.1 + 0.8 / 4.75, 0.1 + 0.5);
    assert_close("1/(kc + kl d + kq d^2)", c, want, TOL);
    // Pure inverse square, kq = 1, at d = 4 (P moved to z = -1): 0.8 / 16.
    s.lights[0].attenuation = v3(0.0, 0.0, 1.0);
    let c = shade(&s, &m, v3(0.0, 0.0, -1.0), DVec3::Z);
    let want = v3(0.1 + 0.2 / 16.0, 0.1 + 0.8 / 16.0, 0.6);
    assert_close("1/d^2 at d = 4", c, want, TOL);
}

/// Where the attenuation denominator is 0, each channel of the light's term is +infinity
/// where its bracket is positive and 0 where it is 0, never NaN.
#[test]
fn infinite_attenuation_is_infinity_or_zero_never_nan() {
    // Bracket: red from diffuse, green from nothing (emission only), blue from ambient.
    let mut m = black();
    m.diffuse = v3(0.5, 0.0, 0.0);
    m.ambient = v3(0.0, 0.0, 0.5);
    m.emission = v3(0.0, 0.25, 0.0);
    let at = v3(1.0, 2.0, 3.0);
    let cases = [
        // (attenuation, P): all-zero attenuation with P at the light ...
        (DVec3::ZERO, at),
        // ... kc = 0 with P at the light (d = 0) ...
        (v3(0.0, 1.0, 1.0), at),
        // ... and all-zero attenuation anywhere.
        (DVec3::ZERO, v3(1.0, 2.0, 1.0)),
    ];
    for (k, p) in cases {
        let mut s = scene();
        let mut l = point(at);
        l.attenuation = k;
        l.diffuse = DVec3::ONE;
        l.ambient = DVec3::ONE;
        s.lights.push(l);
        let c = shade(&s, &m, p, DVec3::Z);
        assert!(
            c.x == f64::INFINITY && c.y == 0.25 && c.z == f64::INFINITY,
            "attenuation {k:?}, P {p:?}: got {c:?}, want (inf, 0.25, inf)"
        );
    }
    // Light behind the surface with no ambient: the whole bracket is 0, so is the term.
    let mut s = scene();
    let mut l = point(v3(0.0, 0.0, -1.0));
    l.attenuation = DVec3::ZERO;
    l.diffuse = DVec3::ONE;
    l.specular = DVec3::ONE;
    s.lights.push(l);
    let mut m2 = m.clone();
    m2.specular = DVec3::ONE;
    let c = shade(&s, &m2, DVec3::ZERO, DVec3::Z);
    assert_eq!(
        c,
        v3(0.0, 0.25, 0.0),
        "zero bracket times infinite att must be 0"
    );
}

/// P exactly at a point source: L = N. N = (1, 2, 2)/3, so N.L = 1 (full diffuse); Blinn
/// with V = +z: H = normalize(N + V) = (1, 2, 5)/sqrt 30, N.H = 15/(3 sqrt 30) = 5/sqrt 30.
#[test]
fn point_at_the_light_uses_l_equals_n() {
    let n = v3(1.0, 2.0, 2.0) / 3.0;
    let p = v3(0.5, -1.0, 2.0);
    let mut m = black();
    m.diffuse = v3(0.5, 0.0, 0.0);
    m.specular = v3(0.0, 1.0, 0.0);
    m.shininess = DVec3::ONE;
    let mut s = scene();
    let mut l = point(p);
    l.diffuse = DVec3::ONE;
    l.specular = DVec3::ONE;
    s.lights.push(l);
    let c = shade(&s, &m, p, n);
    let want = v3(0.5, 5.0 / 30f64.sqrt(), 0.0);
    assert_close("P at the light", c, want, TOL);
}

/// L + V = 0 (the light straight opposite the viewer) gives no specular term, in both
/// models, with N.L > 0. Shininess 0 would make any S count; Phong's R.V here is
/// 1 - 2(N.L)^2 = 1/2 > 0, so only the rule removes it.
#[test]
fn opposite_light_and_viewer_give_no_specular() {
    // N.L = 1/2 with L = -z: N = (sqrt 3 / 2, 0, -1/2).
    let n = v3(3f64.sqrt() / 2.0, 0.0, -0.5);
    for shininess in [0.0, 1.0] {
        for model in [SpecularModel::Blinn, SpecularModel::Phong] {
            for local_viewer in [false, true] {
                let mut m = black();
                m.diffuse = v3(1.0, 0.0, 0.0);
                m.specular = v3(0.0, 1.0, 1.0);
                m.shininess = DVec3::splat(shininess);
                let mut s = scene();
                s.render.specular = model;
                s.render.local_viewer = local_viewer;
                let mut l = if local_viewer {
                    point(v3(0.0, 0.0, -5.0)) // eye at +5z, P at the origin
                } else {
                    directional(-DVec3::Z)
                };
                l.diffuse = DVec3::ONE;
                l.specular = DVec3::ONE;
                s.lights.push(l);
                let c = shade(&s, &m, DVec3::ZERO, n);
                assert_close(
                    &format!("L + V = 0, {model:?}, shininess {shininess}, local {local_viewer}"),
                    c,
                    v3(0.5, 0.0, 0.0),
                    TOL,
                );
            }
        }
    }
}

/// A spot light at (0, 0, 2) with D = -z shining on the plane z = 0 (N = +z); P at
/// (2, 0, 0) sees L = (-1, 0, 1)/sqrt 2: -L.D = 1/sqrt 2, 45 degrees off the axis,
/// N.L = 1/sqrt 2. Diffuse only, default material (0.8), white light.
#[test]
fn spot_inside_outside_exponent() {
    let spot_scene = |cutoff: f64, exponent: f64| {
        let mut s = scene();
        let mut l = point(v3(0.0, 0.0, 2.0));
        l.diffuse = DVec3::ONE;
        l.ambient = DVec3::ONE; // the spot factor scales the light's ambient term too
        l.spot_direction = -DVec3::Z;
        l.spot_cutoff_deg = cutoff;
        l.spot_exponent = exponent;
        s.lights.push(l);
        s
    };
    let m = Material::default();
    let p = v3(2.0, 0.0, 0.0);
    let lit = 0.2 + 0.8 * FRAC_1_SQRT_2; // light ambient + diffuse before the spot factor
    // On the axis: -L.D = 1, spot = 1 whatever the exponent (and inside even at cutoff 0).
    for (cutoff, exponent) in [(0.0, 0.0), (0.0, 50.0), (30.0, 3.0)] {
        let c = shade(&spot_scene(cutoff, exponent), &m, DVec3::ZERO, DVec3::Z);
        assert_close(
            &format!("on the axis, cutoff {cutoff}, exponent {exponent}"),
            c,
            DVec3::splat(1.0),
            TOL,
        );
    }
    // 45 degrees: outside a 30 or 44 degree cone: nothing at all from this light.
    for cutoff in [30.0, 44.0] {
        let c = shade(&spot_scene(cutoff, 0.0), &m, p, DVec3::Z);
        assert_close(&format!("outside, cutoff {cutoff}"), c, DVec3::ZERO, 0.0);
    }
    // Inside a 60 degree cone: spot = (1/sqrt 2)^e: 1, 1/2, 1/32.
    for (exponent, spot) in [(0.0, 1.0), (2.0, 0.5), (10.0, 1.0 / 32.0)] {
        let c = shade(&spot_scene(60.0, exponent), &m, p, DVec3::Z);
        assert_close(
            &format!("inside 60, exponent {exponent}"),
            c,
            DVec3::splat(spot * lit),
            TOL,
        );
    }
    // Cutoff 180: no spot at all, even on the far side of D (light pointing away).
    let mut s = spot_scene(180.0, 100.0);
    s.lights[0].spot_direction = DVec3::Z;
    let c = shade(&s, &m, p, DVec3::Z);
    assert_close("cutoff 180", c, DVec3::splat(lit), TOL);
}

/// The cone boundary: with cutoff 90, a point with -L.D exactly 0 is inside (the angle is
/// 90 <= 90): with exponent 0 it gets 0^0 = 1, with exponent 1 it gets 0.
#[test]
fn spot_boundary_at_90_degrees_is_inside() {
    // Light at the origin, D = -z; P at (2, 0, 0): L = -x, -L.D = 0 exactly. N = -x.
    let boundary = |cutoff: f64, exponent: f64| {
        let mut s = scene();
        let mut l = point(DVec3::ZERO);
        l.diffuse = DVec3::ONE;
        l.spot_direction = -DVec3::Z;
        l.spot_cutoff_deg = cutoff;
        l.spot_exponent = exponent;
        s.lights.push(l);
        shade(&s, &Material::default(), v3(2.0, 0.0, 0.0), -DVec3::X)
    };
    assert_close(
        "cutoff 90, exponent 0",
        boundary(90.0, 0.0),
        DVec3::splat(0.8),
        TOL,
    );
    assert_close(
        "cutoff 90, exponent 1",
        boundary(90.0, 1.0),
        DVec3::ZERO,
        0.0,
    );
    assert_close(
        "cutoff 89.9, exponent 0",
        boundary(89.9, 0.0),
        DVec3::ZERO,
        0.0,
    );
    // Just behind the 90 degree plane: outside.
    let mut s = scene();
    let mut l = point(v3(0.0, 0.0, -1e-3));
    l.diffuse = DVec3::ONE;
    l.spot_direction = -DVec3::Z;
    l.spot_cutoff_deg = 90.0;
    s.lights.push(l);
    let c = shade(&s, &Material::default(), v3(2.0, 0.0, 0.0), -DVec3::X);
    assert_close("just behind the 90 plane", c, DVec3::ZERO, 0.0);
}

/// Schlick: W = F0 + (1 - F0)(1 - N.L)^5. At N.L = 1/2, (1/2)^5 = 1/32:
/// F0 = (0.04, 0.5, 1) gives W = (0.04 + 0.96/32, 0.5 + 0.5/32, 1) = (0.07, 0.515625, 1).
/// Shininess 0 makes max(S, 0)^n = 1, so the colour is W itself.
#[test]
fn schlick_weight_by_hand() {
    let mut m = black();
    m.specular = v3(0.04, 0.5, 1.0);
    m.specular_weight = SpecularWeight::Schlick;
    let mut s = scene();
    let mut l = directional(v3(3f64.sqrt() / 2.0, 0.0, 0.5));
    l.specular = DVec3::ONE;
    s.lights.push(l);
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    assert_close("schlick, N.L = 1/2", c, v3(0.07, 0.515625, 1.0), TOL);
    // At normal incidence Schlick's W is F0.
    s.lights[0] = {
        let mut l = directional(DVec3::Z);
        l.specular = DVec3::ONE;
        l
    };
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    assert_close("schlick, N.L = 1", c, v3(0.04, 0.5, 1.0), TOL);
    // "constant" at N.L = 1/2 is F0.
    m.specular_weight = SpecularWeight::Constant;
    s.lights[0] = {
        let mut l = directional(v3(3f64.sqrt() / 2.0, 0.0, 0.5));
        l.specular = DVec3::ONE;
        l
    };
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    assert_close("constant, N.L = 1/2", c, v3(0.04, 0.5, 1.0), TOL);
}

/// Per-channel shininess (1, 2, 3) with N.H = 0.8 (N = (0, 0.6, 0.8), L = V = +z):
/// (0.8, 0.64, 0.512).
#[test]
fn per_channel_shininess() {
    let mut m = black();
    m.specular = DVec3::ONE;
    m.shininess = v3(1.0, 2.0, 3.0);
    let mut s = scene();
    let mut l = directional(DVec3::Z);
    l.specular = DVec3::ONE;
    s.lights.push(l);
    let c = shade(&s, &m, DVec3::ZERO, v3(0.0, 0.6, 0.8));
    assert_close("shininess (1, 2, 3)", c, v3(0.8, 0.64, 0.512), TOL);
}

/// Shininess 0: 0^0 = 1, so the specular term is the constant W * l.specular wherever
/// N.L > 0, even where S <= 0, and 0 where N.L <= 0.
#[test]
fn shininess_zero_is_constant_where_lit() {
    let mut m = black();
    m.specular = v3(0.25, 0.5, 0.75);
    // Viewer along +x (camera at (5, 0, 0)); N = +z.
    let mut s = scene();
    s.camera.eye = v3(5.0, 0.0, 0.0);
    s.camera.up = DVec3::Z;
    let mut l = directional(v3(1.0, 0.0, 1.0));
    l.specular = DVec3::ONE;
    s.lights.push(l);
    // Phong: R = (-1, 0, 1)/sqrt 2, R.V = -1/sqrt 2 < 0; Blinn: N.H = cos 67.5 > 0.
    for model in [SpecularModel::Blinn, SpecularModel::Phong] {
        s.render.specular = model;
        let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
        assert_close(&format!("{model:?}, n = 0"), c, m.specular, TOL);
        // Grazing light, N.L tiny but positive: still the constant.
        let mut s2 = s.clone();
        s2.lights[0].position = LightPosition::Directional(v3(1.0, 0.0, 1e-6).normalize());
        let c = shade(&s2, &m, DVec3::ZERO, DVec3::Z);
        assert_close(&format!("{model:?}, n = 0, grazing"), c, m.specular, TOL);
    }
    // With n = 1, Phong's negative R.V gives 0.
    s.render.specular = SpecularModel::Phong;
    m.shininess = DVec3::ONE;
    let c = shade(&s, &m, DVec3::ZERO, DVec3::Z);
    assert_close("phong, n = 1, R.V < 0", c, DVec3::ZERO, 0.0);
}

/// Local viewer vs infinite viewer. Eye at (0, 0, 5) looking at the origin; P = (3, 0, 1),
/// N = L = +z. Infinite: V = +z. Local: V = normalize(eye - P) = (-3, 0, 4)/5.
/// Blinn, shininess 2: infinite N.H = 1; local H = (-0.6, 0, 1.8)/|..| = (-1, 0, 3)/sqrt 10,
/// (N.H)^2 = 9/10. Phong, shininess 1: R = +z, R.V = 1 (infinite) or 0.8 (local).
#[test]
fn local_viewer_vs_infinite_viewer() {
    let p = v3(3.0, 0.0, 1.0);
    let mut s = scene();
    let mut l = directional(DVec3::Z);
    l.specular = DVec3::ONE;
    s.lights.push(l);
    let cases = [
        (SpecularModel::Blinn, 2.0, false, 1.0),
        (SpecularModel::Blinn, 2.0, true, 0.9),
        (SpecularModel::Phong, 1.0, false, 1.0),
        (SpecularModel::Phong, 1.0, true, 0.8),
    ];
    for (model, n, local, want) in cases {
        let mut m = black();
        m.specular = DVec3::ONE;
        m.shininess = DVec3::splat(n);
        s.render.specular = model;
        s.render.local_viewer = local;
        let lighting = Lighting::new(&s);
        let v = lighting.view_dir(p);
        let want_v = if local { v3(-0.6, 0.0, 0.8) } else { DVec3::Z };
        assert_close(&format!("V, local {local}"), v, want_v, TOL);
        let c = lighting.shade(&m, p, DVec3::Z);
        assert_close(
            &format!("{model:?}, local viewer {local}"),
            c,
            DVec3::splat(want),
            TOL,
        );
    }
}

/// A distributed light at (0, 0, 4), u = (2, 0, 0), v = (0, 2, 0), 3 x 2 samples.
/// ((a + 0.5)/3 - 0.5) * 2 = -2/3, 0, 2/3 and ((b + 0.5)/2 - 0.5) * 2 = -1/2, 1/2, with
/// a fastest; each sample carries the colours / 6.
fn distributed_scene() -> Scene {
    let mut s = scene();
    let mut l = point(v3(0.0, 0.0, 4.0));
    l.ambient = v3(0.6, 0.0, 0.0);
    l.diffuse = v3(0.0, 1.2, 0.0);
    l.specular = v3(0.0, 0.0, 3.0);
    l.attenuation = v3(1.0, 0.25, 0.125);
    l.spot_direction = -DVec3::Z;
    l.spot_cutoff_deg = 80.0;
    l.spot_exponent = 3.0;
    l.area = Some(Area {
        u: v3(2.0, 0.0, 0.0),
        v: v3(0.0, 2.0, 0.0),
        samples: [3, 2],
        jitter: false,
    });
    s.lights.push(l);
    s
}

const DISTRIBUTED_POSITIONS: [(f64, f64); 6] = [
    (-2.0 / 3.0, -0.5),
    (0.0, -0.5),
    (2.0 / 3.0, -0.5),
    (-2.0 / 3.0, 0.5),
    (0.0, 0.5),
    (2.0 / 3.0, 0.5),
];

#[test]
fn distributed_light_samples() {
    let s = distributed_scene();
    let lighting = Lighting::new(&s);
    assert_eq!(lighting.samples.len(), 6, "3 x 2 samples");
    for (i, (sample, &(x, y))) in lighting
        .samples
        .iter()
        .zip(&DISTRIBUTED_POSITIONS)
        .enumerate()
    {
        let SampleKind::Point(p) = sample.kind else {
            panic!("sample {i} is not a point source: {:?}", sample.kind);
        };
        assert_close(&format!("sample {i} position"), p, v3(x, y, 4.0), 1e-15);
        assert_close(
            &format!("sample {i} ambient"),
            sample.ambient,
            v3(0.1, 0.0, 0.0),
            1e-15,
        );
        assert_close(
            &format!("sample {i} diffuse"),
            sample.diffuse,
            v3(0.0, 0.2, 0.0),
            1e-15,
        );
        assert_close(
            &format!("sample {i} specular"),
            sample.specular,
            v3(0.0, 0.0, 0.5),
            1e-15,
        );
        assert_eq!(
            sample.attenuation,
            v3(1.0, 0.25, 0.125),
            "sample {i} attenuation"
        );
        assert!(sample.spot.is_some(), "sample {i} keeps the spot");
        assert_eq!(sample.light, 0, "sample {i} light index");
    }
}

/// The distributed light shades exactly as its 6 point lights written out by hand.
#[test]
fn distributed_light_equals_explicit_point_lights() {
    let area = distributed_scene();
    let mut explicit = scene();
    for &(x, y) in &DISTRIBUTED_POSITIONS {
        let mut l = area.lights[0].clone();
        l.area = None;
        l.position = LightPosition::Point(v3(x, y, 4.0));
        l.ambient = v3(0.1, 0.0, 0.0);
        l.diffuse = v3(0.0, 0.2, 0.0);
        l.specular = v3(0.0, 0.0, 0.5);
        explicit.lights.push(l);
    }
    let m = Material {
        specular: DVec3::ONE,
        shininess: DVec3::splat(10.0),
        ..Material::default()
    };
    let (la, le) = (Lighting::new(&area), Lighting::new(&explicit));
    let points = [
        (DVec3::ZERO, DVec3::Z),
        (v3(1.5, -0.5, 0.0), DVec3::Z),
        (v3(-2.0, 1.0, 1.0), v3(1.0, 2.0, 2.0) / 3.0),
        (v3(0.3, 0.2, 3.0), v3(0.0, 0.6, 0.8)),
    ];
    for (p, n) in points {
        let (ca, ce) = (la.shade(&m, p, n), le.shade(&m, p, n));
        assert_close(&format!("distributed vs explicit at {p:?}"), ca, ce, TOL);
        assert!(ca.max_element() > 0.0, "the light reaches {p:?}: {ca:?}");
    }
}

/// The jitter hash as docs/scene-format.md writes it, step by step (an oracle that does
/// not go through `jitter_offset`).
fn documented_jitter(x: u32, y: u32, i: u32, a: u32, b: u32) -> (f64, f64) {
    let mix = |z: u64| {
        let mut z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let h1 = mix(u64::from(x) | (u64::from(y) << 32));
    let h2 = mix(h1 ^ u64::from(i));
    let h = mix(h2 ^ (u64::from(a) | (u64::from(b) << 32)));
    let ju = ((h >> 40) & 0xff_ffff) as f64 / 16_777_216.0;
    let jv = ((h >> 16) & 0xff_ffff) as f64 / 16_777_216.0;
    (ju, jv)
}

/// Jittered samples (the 3 x 2 light above): at the cells' centres without a pixel; per
/// pixel, each sample at the documented hash's place inside its own cell, different
/// pixels at different places, evenly over the cell (mean offset near 1/2).
#[test]
fn jittered_samples_stay_in_their_cells_at_the_documented_places() {
    let mut s = distributed_scene();
    if let Some(a) = s.lights[0].area.as_mut() {
        a.jitter = true;
    }
    let lighting = Lighting::new(&s);
    let mut sum = [0.0; 2];
    let mut distinct = std::collections::HashSet::new();
    let mut n = 0;
    for (k, sample) in lighting.samples.iter().enumerate() {
        let (a, b) = ((k % 3) as u32, (k / 3) as u32);
        let j = sample.jitter.expect("a jittered sample");
        assert_eq!(j.cell, [a, b], "sample {k}'s cell");
        let SampleKind::Point(centre) = sample.kind else {
            panic!("sample {k} is not a point source");
        };
        let (x, y) = DISTRIBUTED_POSITIONS[k];
        assert_close(
            &format!("sample {k} without a pixel"),
            centre,
            v3(x, y, 4.0),
            1e-15,
        );
        for px in 0..40u32 {
            for py in 0..40u32 {
                let p = j.point([px, py]);
                let (ju, jv) = documented_jitter(px, py, 0, a, b);
                // Cell a spans x in -1 + 2a/3 .. -1 + 2(a+1)/3; cell b, y in -1 + b .. b.
                let want = v3(
                    -1.0 + 2.0 * (f64::from(a) + ju) / 3.0,
                    -1.0 + (f64::from(b) + jv),
                    4.0,
                );
                assert_close(&format!("sample {k} at pixel ({px}, {py})"), p, want, 1e-15);
                assert!((0.0..1.0).contains(&ju) && (0.0..1.0).contains(&jv));
                sum[0] += ju;
                sum[1] += jv;
                n += 1;
                distinct.insert((p.x.to_bits(), p.y.to_bits()));
            }
        }
    }
    let mean = sum.map(|t| t / n as f64);
    assert!(
        mean.iter().all(|m| (m - 0.5).abs() < 0.01),
        "mean offset {mean:?} over {n} places"
    );
    assert!(
        distinct.len() > n * 99 / 100,
        "{} distinct of {n}",
        distinct.len()
    );
}

/// Jitter is per pixel: only Phong shading (flat and Gouraud keep the fixed grid), and
/// only a light that asks for it.
#[test]
fn only_phong_scenes_jitter() {
    let mut s = distributed_scene();
    let grid = Lighting::new(&s);
    if let Some(a) = s.lights[0].area.as_mut() {
        a.jitter = true;
    }
    for (shading, jitters) in [
        (Shading::Phong, true),
        (Shading::Gouraud, false),
        (Shading::Flat, false),
    ] {
        s.render.shading = shading;
        let l = Lighting::new(&s);
        assert!(
            l.samples.iter().all(|x| x.jitter.is_some() == jitters),
            "{shading:?}"
        );
        let kinds = |l: &Lighting| l.samples.iter().map(|x| x.kind).collect::<Vec<_>>();
        assert_eq!(kinds(&l), kinds(&grid), "{shading:?}: the grid's points");
    }
    assert!(grid.samples.iter().all(|x| x.jitter.is_none()));
}

/// shade_at a pixel: the jittered light shades exactly as point lights written out by hand
/// at its places for that pixel, and the occlusion callback sees those places.
#[test]
fn jittered_light_at_a_pixel_equals_explicit_point_lights_there() {
    let mut area = distributed_scene();
    if let Some(a) = area.lights[0].area.as_mut() {
        a.jitter = true;
    }
    let la = Lighting::new(&area);
    let m = Material {
        specular: DVec3::ONE,
        shininess: DVec3::splat(10.0),
        ..Material::default()
    };
    for pixel in [[0, 0], [17, 3], [4000, 2999]] {
        let mut explicit = scene();
        for sample in &la.samples {
            let mut l = area.lights[0].clone();
            l.area = None;
            let j = sample.jitter.expect("jittered");
            l.position = LightPosition::Point(j.point(pixel));
            l.ambient = v3(0.1, 0.0, 0.0);
            l.diffuse = v3(0.0, 0.2, 0.0);
            l.specular = v3(0.0, 0.0, 0.5);
            explicit.lights.push(l);
        }
        let le = Lighting::new(&explicit);
        for (p, n) in [
            (DVec3::ZERO, DVec3::Z),
            (v3(-2.0, 1.0, 1.0), v3(1.0, 2.0, 2.0) / 3.0),
        ] {
            let mut seen = Vec::new();
            let ca = la.shade_at(&m, p, n, Some(pixel), |s, _| {
                seen.push(s.kind);
                false
            });
            let ce = le.shade(&m, p, n);
            assert_close(&format!("pixel {pixel:?} at {p:?}"), ca, ce, TOL);
            let want: Vec<_> = le.samples.iter().map(|s| s.kind).collect();
            assert_eq!(seen, want, "the places occlusion is asked about");
        }
    }
}

/// shade_with: an occluded sample adds only its (attenuated, spot-scaled) ambient term.
#[test]
fn occlusion_leaves_only_the_ambient_term() {
    let mut m = black();
    m.ambient = DVec3::splat(0.5);
    m.diffuse = DVec3::splat(0.5);
    m.specular = DVec3::splat(0.5);
    m.emission = v3(0.0, 0.0, 0.0625);
    let mut s = scene();
    s.ambient = DVec3::splat(0.25); // 0.125
    // Light 0: point at (0, 0, 1), d = 1, kl = 1: att = 1/2.
    let mut l0 = point(DVec3::Z);
    l0.attenuation = v3(1.0, 1.0, 0.0);
    l0.ambient = DVec3::splat(0.5); // 0.5 * 0.5 / 2 = 0.125
    l0.diffuse = DVec3::ONE; // 0.5 / 2 = 0.25
    l0.specular = DVec3::ONE; // 0.5 / 2 = 0.25
    // Light 1: directional +z, ambient 0.25 -> 0.125, diffuse and specular 0.5 -> 0.25 each.
    let mut l1 = directional(DVec3::Z);
    l1.ambient = DVec3::splat(0.25);
    l1.diffuse = DVec3::splat(0.5);
    l1.specular = DVec3::splat(0.5);
    s.lights = vec![l0, l1];
    let lighting = Lighting::new(&s);
    let base = 0.125; // global ambient
    let e = v3(0.0, 0.0, 0.0625);
    let p = DVec3::ZERO;
    let cases: [(&str, [bool; 2], f64); 4] = [
        ("none occluded", [false, false], base + 0.625 + 0.625),
        ("light 0 occluded", [true, false], base + 0.125 + 0.625),
        ("light 1 occluded", [false, true], base + 0.625 + 0.125),
        ("both occluded", [true, true], base + 0.125 + 0.125),
    ];
    for (what, occ, want) in cases {
        let mut seen = Vec::new();
        let c = lighting.shade_with(&m, p, DVec3::Z, |sample, at| {
            seen.push((sample.light, at));
            occ[sample.light]
        });
        assert_close(what, c, DVec3::splat(want) + e, TOL);
        assert_eq!(seen, vec![(0, p), (1, p)], "{what}: occlusion queries");
    }
    // shade is shade_with nothing occluded.
    assert_close(
        "shade",
        lighting.shade(&m, p, DVec3::Z),
        DVec3::splat(base + 1.25) + e,
        TOL,
    );
}
