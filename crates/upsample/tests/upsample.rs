//! The upsampler's contract: identity and affine deformations come back exactly,
//! rigid pieces stay rigid, and the output has the full mesh's faces and vertex order.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

mod common;

use common::{decimate, diagonal, max_diff};
use cubist_mesh::{History, TriMesh, shapes};
use cubist_upsample::{Error, Params, TransformUpdate, upsample};

/// Relative tolerance of the exactness tests: rounding through a few dozen levels of fits.
const EXACT_REL: f64 = 1e-9;

fn fixtures() -> Vec<(&'static str, TriMesh)> {
    vec![
        ("icosphere", shapes::icosphere(4)),
        ("torus", shapes::torus(48, 24, 1.0, 0.3)),
        ("cube", shapes::cube(12)),
        ("grid", shapes::grid(30, 20, 0.1)),
    ]
}

fn params_all() -> [Params; 2] {
    [Params::default(), Params { transform: TransformUpdate::Refit, ..Params::default() }]
}

fn run(h: &History, full: &TriMesh, map: impl Fn([f64; 3]) -> [f64; 3], params: &Params) -> Vec<[f64; 3]> {
    let coarse = h.coarse_mesh(full).unwrap();
    let deformed: Vec<[f64; 3]> = coarse.positions().iter().map(|&p| map(p)).collect();
    let out = upsample(h, &coarse, &deformed, params, &mut |_, _| {}).unwrap();
    assert_eq!(out.faces, full.faces(), "faces and their corner order are the full mesh's");
    assert_eq!(out.positions.len(), full.n_vertices());
    assert_eq!(out.report.n_splits, h.len());
    out.positions
}

#[test]
fn identity_reproduces_the_original_positions() {
    for (name, full) in fixtures() {
        let h = decimate(&full, full.n_faces() / 10);
        assert!(h.len() > full.n_vertices() / 3, "{name}: decimated enough ({} collapses)", h.len());
        for params in params_all() {
            let q = run(&h, &full, |p| p, &params);
            let err = max_diff(&q, full.positions());
            assert!(err <= EXACT_REL * diagonal(&full), "{name} {:?}: error {err}", params.transform);
        }
    }
}

#[test]
fn a_global_affine_map_is_reproduced() {
    let a = [[1.7, 0.4, -0.3], [0.2, 0.6, 0.5], [-0.5, 0.1, 1.2]];
    let b = [3.0, -1.0, 0.25];
    let map = move |p: [f64; 3]| [0, 1, 2].map(|r| a[r][0] * p[0] + a[r][1] * p[1] + a[r][2] * p[2] + b[r]);
    for (name, full) in fixtures() {
        let h = decimate(&full, full.n_faces() / 10);
        let expected: Vec<[f64; 3]> = full.positions().iter().map(|&p| map(p)).collect();
        let scale = expected.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for params in params_all() {
            let q = run(&h, &full, map, &params);
            let err = max_diff(&q, &expected);
            assert!(err <= EXACT_REL * scale, "{name} {:?}: error {err}", params.transform);
        }
    }
}

#[test]
fn a_rigid_piece_of_the_deformation_stays_rigid() {
    // Rotate the half x > 0 of the coarse sphere by 30 degrees about z and lift it; leave the
    // rest alone. Fine vertices well inside either half must follow its motion exactly.
    // "Well inside": each split's stencil reaches one ring into its level, so the blend across
    // the cut creeps inwards along chains of dependent splits and decays geometrically.
    // Measured here, max error by |x| bin of 0.1 from the cut:
    //   Kept:  6e-1 2e-1 6e-2 3e-2 6e-3 5e-4 5e-5 1e-6 2e-10 2e-15
    //   Refit: 8e-1 4e-1 3e-1 1e-1 6e-2 2e-2 4e-3 6e-4 1e-4  5e-6
    // Refit re-places the neighbours of every split, so the blend spreads much further.
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let rigid = move |p: [f64; 3]| [c * p[0] - s * p[1] + 0.2, s * p[0] + c * p[1], p[2] + 0.5];
    let full = shapes::icosphere(5);
    let h = decimate(&full, 2000);
    for params in params_all() {
        let q = run(&h, &full, |p| if p[0] > 0.0 { rigid(p) } else { p }, &params);
        let (exact_beyond, exact_tol, blend_at_half) = match params.transform {
            TransformUpdate::Kept => (0.85, EXACT_REL, 2e-3),
            TransformUpdate::Refit => (0.9, 2e-5, 5e-2),
        };
        let mut n_exact = 0;
        for (vi, &p) in full.positions().iter().enumerate() {
            let err = if p[0] > 0.0 { max_diff(&[q[vi]], &[rigid(p)]) } else { max_diff(&[q[vi]], &[p]) };
            if p[0].abs() > exact_beyond {
                assert!(err <= exact_tol, "{:?}: vertex {vi} at {p:?} off by {err}", params.transform);
                n_exact += 1;
            } else if p[0].abs() > 0.5 {
                assert!(err <= blend_at_half, "{:?}: vertex {vi} at {p:?} off by {err}", params.transform);
            }
        }
        assert!(n_exact > full.n_vertices() / 20, "{n_exact} vertices checked");
    }
}

#[test]
fn bad_inputs_are_reported() {
    let full = shapes::icosphere(3);
    let h = decimate(&full, 200);
    let coarse = h.coarse_mesh(&full).unwrap();
    let p = Params::default();
    let none = &mut |_: usize, _: usize| {};
    let short = &coarse.positions()[1..];
    assert!(matches!(upsample(&h, &coarse, short, &p, none), Err(Error::CountMismatch { .. })));
    let mut nan = coarse.positions().to_vec();
    nan[3][1] = f64::NAN;
    assert!(matches!(
        upsample(&h, &coarse, &nan, &p, none),
        Err(Error::NonFiniteDeformed { vertex: 3, axis: 1, .. })
    ));
    assert!(matches!(upsample(&h, &full, full.positions(), &p, none), Err(Error::CountMismatch { .. })));
    // The right counts but rotated face corners: the records no longer match the faces.
    let rotated: Vec<[u32; 3]> = coarse.faces().iter().map(|f| [f[1], f[2], f[0]]).collect();
    let wrong = TriMesh::new(coarse.positions().to_vec(), rotated).unwrap();
    let err = upsample(&h, &wrong, coarse.positions(), &p, none).unwrap_err();
    assert!(matches!(err, Error::Inconsistent { .. }), "{err}");
    let bad = Params { regularization: -1.0, ..Params::default() };
    assert!(matches!(upsample(&h, &coarse, coarse.positions(), &bad, none), Err(Error::InvalidParam { .. })));
}

#[test]
fn progress_reaches_the_total() {
    let full = shapes::icosphere(3);
    let h = decimate(&full, 100);
    let coarse = h.coarse_mesh(&full).unwrap();
    let mut last = (0, 0);
    upsample(&h, &coarse, coarse.positions(), &Params::default(), &mut |d, t| last = (d, t)).unwrap();
    assert_eq!(last, (h.len(), h.len()));
}

#[test]
fn the_output_is_the_same_bytes_at_any_thread_count() {
    // Long enough (about 9k splits) for the replay to run its two halves on two threads.
    let full = shapes::icosphere(5);
    let h = decimate(&full, 2000);
    let coarse = h.coarse_mesh(&full).unwrap();
    let bend = |p: [f64; 3]| [p[0] + 0.3 * p[1] * p[1], p[1] * (1.0 + 0.2 * p[2]), p[2] - 0.1 * p[0] * p[1]];
    let deformed: Vec<[f64; 3]> = coarse.positions().iter().map(|&p| bend(p)).collect();
    let in_pool = |threads: usize, params: &Params| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| upsample(&h, &coarse, &deformed, params, &mut |_, _| {}).unwrap())
    };
    for params in params_all() {
        let one = in_pool(1, &params);
        let two = in_pool(2, &params);
        let bits = |q: &[[f64; 3]]| q.iter().flatten().map(|x| x.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(&one.positions), bits(&two.positions), "{:?}", params.transform);
        assert_eq!(one.report, two.report);
        assert_eq!(two.faces, full.faces());
    }
    // An inconsistency found by the stencil thread comes back as the same error.
    let rotated: Vec<[u32; 3]> = coarse.faces().iter().map(|f| [f[1], f[2], f[0]]).collect();
    let wrong = TriMesh::new(coarse.positions().to_vec(), rotated).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let err = pool.install(|| upsample(&h, &wrong, &deformed, &Params::default(), &mut |_, _| {}));
        assert!(matches!(err, Err(Error::Inconsistent { .. })), "{threads} threads: {err:?}");
    }
}
