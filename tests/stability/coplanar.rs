//! Coplanar surfaces of different triangulations.

use super::*;

/// A plane through `origin` spanned by `u`, `v`: a 2-triangle quad over [-2, 2]^2 and an
/// `n` x `n` grid (2 n^2 triangles) over [-1.2, 1.2]^2 turned by 17 degrees within the
/// plane, every grid vertex computed in f64 from the plane's parametrisation (so on the
/// plane to the rounding of its coordinates). The grid lies strictly inside the quad.
fn coplanar_meshes(origin: DVec3, u: DVec3, v: DVec3, n: u32) -> (Mesh, Mesh) {
    let normal = u.cross(v).normalize();
    let at = |a: f64, b: f64| origin + u * a + v * b;
    let quad = Mesh {
        positions: vec![at(-2.0, -2.0), at(2.0, -2.0), at(2.0, 2.0), at(-2.0, 2.0)],
        normals: vec![normal; 4],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
        back_material: 0,
    };
    let (s, c) = 17f64.to_radians().sin_cos();
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let a = -1.2 + 2.4 * f64::from(i) / f64::from(n);
            let b = -1.2 + 2.4 * f64::from(j) / f64::from(n);
            positions.push(at(c * a - s * b, s * a + c * b));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let grid = Mesh {
        normals: vec![normal; positions.len()],
        positions,
        triangles,
        material: 0,
        back_material: 0,
    };
    (quad, grid)
}

/// What a coplanar case found: samples where both meshes cover, and how many of them the
/// later-submitted mesh took, per renderer (fast, reference).
#[derive(Debug, Default, Clone, Copy)]
struct Coplanar {
    shared: usize,
    stolen: (usize, usize),
    /// Samples whose owner differs between the renderers.
    coverage_differs: usize,
}

/// Renders the two meshes alone and together (in `first_quad` order) with both renderers
/// and counts, over the samples both cover, those not owned by the first-submitted mesh.
fn coplanar_case(scene: &Scene, quad: &Mesh, grid: &Mesh, first_quad: bool) -> Coplanar {
    let alone = |m: &Mesh| {
        let mut s = scene.clone();
        s.meshes = vec![m.clone()];
        machband::reference::render(&s).expect("reference").coverage
    };
    let (cq, cg) = (alone(quad), alone(grid));
    let mut s = scene.clone();
    s.meshes = if first_quad {
        vec![quad.clone(), grid.clone()]
    } else {
        vec![grid.clone(), quad.clone()]
    };
    let first_count = s.meshes[0].triangles.len() as u32;
    let fast = Renderer::new(2)
        .expect("pool")
        .render_frame(&s)
        .expect("fast");
    let reference = machband::reference::render(&s).expect("reference");
    let mut c = Coplanar::default();
    for i in 0..cq.len() {
        if cq[i] == machband::output::NO_TRIANGLE || cg[i] == machband::output::NO_TRIANGLE {
            continue;
        }
        c.shared += 1;
        if fast.coverage[i] >= first_count {
            c.stolen.0 += 1;
        }
        if reference.coverage[i] >= first_count {
            c.stolen.1 += 1;
        }
    }
    c.coverage_differs = fast
        .coverage
        .iter()
        .zip(&reference.coverage)
        .filter(|(a, b)| a != b)
        .count();
    c
}

/// Coplanar overlapping surfaces of different triangulations: one big quad and a fine
/// grid over the same plane, at random rotations in perspective (and orthographic), 1 and
/// 4 samples: wherever both cover a sample, the mesh submitted first owns it, in both
/// renderers and both orders.
#[test]
fn coplanar_different_triangulations_first_submitted_wins() {
    let mut rng = rng_for(40);
    let mut total = Coplanar::default();
    for k in 0..12 {
        let (w, h) = [(256, 256), (200, 150), (320, 240)][k % 3];
        let samples = if k % 4 == 3 { 4 } else { 1 };
        let mut scene = ortho_scene(w, h, samples, Vec::new());
        if k % 6 != 5 {
            scene.camera.projection = Projection::Perspective { fovy_deg: 50.0 };
        } else {
            scene.camera.projection = Projection::Orthographic { height: 6.0 };
        }
        // A random plane through a point near the origin, facing the camera by at least
        // about 25 degrees from edge-on.
        let (u, v) = loop {
            let r = |rng: &mut TestRng| {
                DVec3::new(rng.uni(-1.0..1.0), rng.uni(-1.0..1.0), rng.uni(-1.0..1.0))
            };
            let u = r(&mut rng).normalize();
            let v = u.cross(r(&mut rng)).normalize();
            if u.cross(v).z.abs() > 0.45 {
                break (u, v);
            }
        };
        let origin = DVec3::new(rng.uni(-0.3..0.3), rng.uni(-0.3..0.3), rng.uni(-1.0..1.0));
        let n = [8, 24, 60][k % 3];
        let (quad, grid) = coplanar_meshes(origin, u, v, n);
        for first_quad in [true, false] {
            let c = coplanar_case(&scene, &quad, &grid, first_quad);
            eprintln!(
                "coplanar {k}: {w}x{h}x{samples}, grid {n}x{n}, {}, first {}: {} shared samples, taken by the later mesh: fast {}, reference {}; owners differing between the renderers {}",
                if k % 6 == 5 { "ortho" } else { "perspective" },
                if first_quad { "quad" } else { "grid" },
                c.shared,
                c.stolen.0,
                c.stolen.1,
                c.coverage_differs
            );
            total.shared += c.shared;
            total.stolen.0 += c.stolen.0;
            total.stolen.1 += c.stolen.1;
            total.coverage_differs += c.coverage_differs;
        }
    }
    eprintln!("coplanar total: {total:?}");
    assert!(
        total.stolen == (0, 0) && total.coverage_differs == 0 && total.shared > 100_000,
        "coplanar surfaces: {total:?}"
    );
}

/// Regression (fixed: the depth key plane goes through the unsnapped positions and the
/// fast raster evaluates it in f64, `key_plane` in src/scene/camera.rs, src/fast/raster.rs): a
/// 2-triangle quad and a 32 x 32 grid over one tilted plane fought over their shared
/// samples in both renderers: quad first, the grid took 85% of them (1 sample: 3200 and
/// 3195 of 3747, fast and reference); grid first, the quad took 14%. Each triangle's depth
/// plane went through its snapped vertices (up to 1/512 pixel off: a tilt of its own,
/// tens of f32 ulps of 1/w). With the planes through the unsnapped positions but the old
/// f32 evaluation, the fast renderer still gave 11% of the shared samples of
/// `coplanar_different_triangulations_first_submitted_wins` to the later mesh.
#[test]
fn coplanar_meshes_fought_over_depth_planes_through_snapped_vertices() {
    let u = DVec3::new(1.0, 0.0, 0.4).normalize();
    let v = DVec3::new(0.1, 1.0, 0.5).normalize();
    let (quad, grid) = coplanar_meshes(DVec3::new(0.1, -0.05, 0.3), u, v, 32);
    for samples in [1, 4] {
        let mut scene = ortho_scene(160, 120, samples, Vec::new());
        scene.camera.projection = Projection::Perspective { fovy_deg: 50.0 };
        for first_quad in [true, false] {
            let c = coplanar_case(&scene, &quad, &grid, first_quad);
            eprintln!("{samples} samples, quad first {first_quad}: {c:?}");
            assert!(
                c.stolen == (0, 0) && c.coverage_differs == 0 && c.shared > 3000,
                "{samples} samples, quad first {first_quad}: {c:?}"
            );
        }
    }
}
