//! Coverage oracle.

use super::*;

/// One scene of `tris` random triangles (window coordinates) against the oracle.
fn oracle_case(
    r: &mut Renderer,
    w: u32,
    h: u32,
    samples: u32,
    tris: &[[(f64, f64); 3]],
) -> Result<(), TestCaseError> {
    let mut pts = Vec::new();
    let mut idx = Vec::new();
    for t in tris {
        let base = pts.len() as u32;
        pts.extend_from_slice(t);
        idx.push([base, base + 1, base + 2]);
    }
    let scene = ortho_scene(w, h, samples, vec![window_mesh(w, h, &pts, idx)]);
    let (bad, first) = counts_against_oracle(r, &scene);
    prop_assert!(
        bad == 0,
        "{bad} of {} samples differ from the oracle; {first}; triangles {tris:?}",
        w * h * samples
    );
    Ok(())
}

/// A coordinate: mostly inside the window, sometimes on the 1/256 grid (ties, edges
/// exactly through sample centres), sometimes far outside (big triangles).
fn coord(size: u32) -> impl Strategy<Value = f64> {
    let s = f64::from(size);
    prop_oneof![
        6 => -0.2 * s..1.2 * s,
        3 => (0..(size as i64 * 2 + 1)).prop_map(|k| k as f64 * 0.5),
        1 => -40000.0 * s..40000.0 * s,
    ]
}

fn triangle(w: u32, h: u32) -> impl Strategy<Value = [(f64, f64); 3]> {
    prop_oneof![
        // Anywhere.
        [
            (coord(w), coord(h)),
            (coord(w), coord(h)),
            (coord(w), coord(h))
        ],
        // Small: within a few pixels of a point (slivers, sub-pixel triangles).
        ((coord(w), coord(h)), prop::array::uniform6(-3.0..3.0f64)).prop_map(|((x, y), d)| {
            [
                (x, y),
                (x + d[0], y + d[1]),
                (x + d[2] * 0.1, y + d[3] * 0.1 + d[4]),
            ]
        }),
    ]
}

#[test]
fn coverage_matches_the_oracle_on_random_triangles() {
    let r = std::cell::RefCell::new(Renderer::new(2).expect("pool"));
    let mut runner = TestRunner::new(Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (
        prop_oneof![
            Just((1u32, 1u32)),
            Just((13, 7)),
            Just((64, 64)),
            Just((150, 70))
        ],
        prop_oneof![3 => Just(1u32), 1 => Just(4u32)],
    )
        .prop_flat_map(|((w, h), s)| {
            (
                Just((w, h, s)),
                prop::collection::vec(triangle(w, h), 1..24),
            )
        });
    runner
        .run(&strategy, |((w, h, s), tris)| {
            oracle_case(&mut r.borrow_mut(), w, h, s, &tris)
        })
        .unwrap_or_else(|e| panic!("{e}"));
}
