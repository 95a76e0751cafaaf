//! `cubist info` and `cubist convert`, driven as a process.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use common::{run, shared_mesh, stderr, stdout};

fn info_json(path: &str) -> serde_json::Value {
    let o = run(&["info", path, "--json"]);
    assert!(o.status.success(), "info failed: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).expect("info --json prints JSON")
}

#[test]
fn info_json_reports_the_stored_counts_of_the_shared_meshes() {
    // (file, vertices, faces) as in ../shared/meshes/README.md: counts before any cleaning.
    let expected = [
        ("spot.obj", 2930, 5856),
        ("cactus.obj", 5261, 10518),
        ("kleinBottle.obj", 2240, 8960),
        ("fandisk.obj", 6475, 12946),
        ("rocker-arm.obj", 10044, 20088),
        ("bumpy.obj", 19970, 39936),
        ("stanford-bunny.obj", 35947, 69451),
        ("igea.ply", 134345, 268686),
    ];
    for (name, v, f) in expected {
        let Some(p) = shared_mesh(name) else { return };
        let j = info_json(p.to_str().unwrap());
        assert_eq!(j["schema"], "cubist-info/1");
        assert_eq!(j["vertices"], v, "{name}");
        assert_eq!(j["faces"], f, "{name}");
    }
    let Some(bunny) = shared_mesh("stanford-bunny.obj") else { return };
    let j = info_json(bunny.to_str().unwrap());
    assert_eq!(j["unreferenced_vertices"], 1113);
    assert_eq!(j["boundary_loops"], 5, "the bunny's holes");
    let Some(rocker) = shared_mesh("rocker-arm.obj") else { return };
    assert_eq!(info_json(rocker.to_str().unwrap())["genus"], 1);
    let Some(klein) = shared_mesh("kleinBottle.obj") else { return };
    let j = info_json(klein.to_str().unwrap());
    assert_eq!(j["duplicate_faces"], 4480, "every face is stored twice");
    assert!(j["genus"].is_null());
}

#[test]
fn info_on_the_shipped_demo_mesh() {
    let demo = common::root().join("data/creature.ply");
    let j = info_json(demo.to_str().unwrap());
    assert_eq!(j["faces"], 20480);
    assert_eq!(j["genus"], 0);
    assert_eq!(j["non_manifold_edges"], 0);
}

#[test]
fn convert_round_trips_between_formats_and_cleans_on_request() {
    let Some(bunny) = shared_mesh("stanford-bunny.obj") else { return };
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("bunny.ply");
    let obj = dir.path().join("bunny.obj");
    let o = run(&["convert", bunny.to_str().unwrap(), ply.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["convert", ply.to_str().unwrap(), obj.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "--quiet prints nothing: {}", stderr(&o));
    let a = info_json(bunny.to_str().unwrap());
    let b = info_json(obj.to_str().unwrap());
    assert_eq!(a["vertices"], b["vertices"]);
    assert_eq!(a["bounding_box"], b["bounding_box"], "positions survive both formats exactly");

    let cleaned = dir.path().join("clean.ply");
    let o = run(&["convert", bunny.to_str().unwrap(), cleaned.to_str().unwrap(), "--clean"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1113 unreferenced vertices"), "{}", stderr(&o));
    let c = info_json(cleaned.to_str().unwrap());
    assert_eq!(c["vertices"], 35947 - 1113);
    assert_eq!(c["unreferenced_vertices"], 0);
}

#[test]
fn convert_welds_an_stl_soup_back_into_a_closed_surface() {
    let demo = common::root().join("data/creature.ply");
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("pebble.stl");
    let welded = dir.path().join("pebble.ply");
    assert!(run(&["convert", demo.to_str().unwrap(), stl.to_str().unwrap()]).status.success());
    let soup = info_json(stl.to_str().unwrap());
    assert_eq!(soup["vertices"], 3 * 20480, "STL stores every corner");
    let o = run(&["convert", stl.to_str().unwrap(), welded.to_str().unwrap(), "--weld", "1e-7"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w = info_json(welded.to_str().unwrap());
    assert_eq!(w["vertices"], 10242);
    assert_eq!(w["boundary_edges"], 0);
    assert_eq!(w["genus"], 0);
}

#[test]
fn bad_input_fails_with_a_message_naming_the_file_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.obj");
    let o = run(&["info", missing.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing.obj"), "{}", stderr(&o));

    let bad = dir.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n").unwrap();
    let o = run(&["info", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bad.obj") && e.contains("line 4"), "{e}");
    assert!(!e.contains("panicked"), "{e}");

    let out = dir.path().join("out.ply");
    let o = run(&["convert", bad.to_str().unwrap(), out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(!out.exists(), "nothing is written when the input is bad");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only bad.obj: no temporary file is left behind"
    );

    let o = run(&["convert", bad.to_str().unwrap(), dir.path().join("x.off").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown mesh format"), "{}", stderr(&o));

    let o = run(&["info", dir.path().to_str().unwrap()]);
    assert!(!o.status.success(), "a directory is not a mesh");
}
