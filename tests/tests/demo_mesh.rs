//! The shipped demo mesh is exactly the procedural creature, so it can always be regenerated,
//! and the README's main job on it gives a result that is cubic along every axis.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

#[test]
fn data_creature_is_the_procedural_creature_bit_for_bit() {
    let path = common::root().join("data/creature.ply");
    let shipped = cubist_io::read_mesh(&path).expect("data/creature.ply reads");
    assert_eq!(
        shipped,
        cubist_mesh::shapes::creature(5),
        "regenerate with `cargo run -p cubist --example make_demo_mesh`"
    );
}

/// The demo must show cubic stylization, not a slab: each axis carries at least 3 % of the
/// output's area on faces whose normal is within 5 degrees of it (the input has about 1 %
/// on every axis).
#[test]
fn the_demo_job_is_cubic_along_all_three_axes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo-cubic.ply");
    let config = common::root().join("configs/demo.toml");
    let o = common::run(&[
        "run",
        config.to_str().unwrap(),
        "-q",
        "--set",
        &format!("output.path={:?}", out.to_str().unwrap()),
        "--set",
        &format!("cache.dir={:?}", dir.path().join("cache").to_str().unwrap()),
        "--set",
        &format!("report.preview={:?}", dir.path().join("preview.png").to_str().unwrap()),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let share = |p: &std::path::Path| {
        cubist_mesh::geometry::axis_aligned_area_share(&cubist_io::read_mesh(p).unwrap(), 5.0)
    };
    let (before, after) = (share(&common::root().join("data/creature.ply")), share(&out));
    for k in 0..3 {
        assert!(before[k] < 0.015, "axis {k}: the input already has {:.3} of its area on it", before[k]);
        assert!(after[k] >= 0.03, "axis {k}: only {:.4} of the output's area faces it ({after:?})", after[k]);
    }
}
