//! `cubist study`'s JSON keeps each swept value's type, cold samples are all computed, and
//! `write_meshes = false` writes no mesh.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use std::fs;

use common::{cubist, stderr};
use serde_json::Value;

#[test]
fn typed_values_cold_samples_and_no_meshes() {
    let dir = tempfile::tempdir().unwrap();
    cubist_io::write_mesh(&dir.path().join("scan.ply"), &cubist_mesh::shapes::pebble(3), &Default::default())
        .unwrap();
    fs::write(dir.path().join("job.toml"), "[input]\npath = \"scan.ply\"\n[stylize]\nmax_iterations = 20\n")
        .unwrap();
    let study = dir.path().join("study.toml");
    fs::write(
        &study,
        "base = \"job.toml\"\nout = \"results\"\nwrite_meshes = false\n[sweep]\ndecimate.target_faces = [200, 300]\nstylize.lambda = [0.1, 0.3]\nclean.weld = [\"off\"]\n",
    )
    .unwrap();
    let out = cubist().arg("study").arg(&study).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let json: Value =
        serde_json::from_slice(&fs::read(dir.path().join("results/study.json")).unwrap()).unwrap();
    // Sweeps ordered by stage: clean.weld, decimate.target_faces, stylize.lambda.
    let first = &json["rows"][0]["values"];
    assert_eq!(first, &serde_json::json!(["off", 200, 0.1]), "{first}");
    assert_eq!(json["summary"][0]["values"], serde_json::json!(["off", 200, 0.1]));
    for row in json["rows"].as_array().unwrap() {
        let (pass, stage, cache) =
            (row["pass"].as_str().unwrap(), row["stage"].as_str().unwrap(), row["cache"].as_str().unwrap());
        // The load is never cached (parsed again), the refinement is off, the write not run.
        match stage {
            "load" => assert_eq!(cache, "-", "{row}"),
            "refine" | "write" => assert_eq!(cache, "skipped", "{row}"),
            "total" => {}
            _ if pass == "cold" => assert_eq!(cache, "miss", "{row}"),
            _ => {}
        }
    }
    let meshes = fs::read_dir(dir.path().join("results/meshes")).map_or(0, |rd| rd.count());
    assert_eq!(meshes, 0, "no mesh written");
}
