//! `cubist study`'s JSON keeps each swept value's type, cold samples are all computed,
//! `write_meshes = false` writes no mesh, a study's previews never overwrite the base config's,
//! and `--from-batch` fits each stage's time against input faces.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;
mod scans;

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

#[test]
fn meshes_and_previews_go_under_the_study_never_over_the_base() {
    let dir = tempfile::tempdir().unwrap();
    cubist_io::write_mesh(&dir.path().join("scan.ply"), &cubist_mesh::shapes::pebble(2), &Default::default())
        .unwrap();
    fs::write(
        dir.path().join("job.toml"),
        "[input]\npath = \"scan.ply\"\n[output]\npath = \"base.ply\"\n[report]\npreview = \"base.png\"\n[stylize]\nmax_iterations = 10\n",
    )
    .unwrap();
    let study = dir.path().join("study.toml");
    fs::write(
        &study,
        "base = \"job.toml\"\nout = \"results\"\n[sweep]\ndecimate.target_faces = [100, 150]\n",
    )
    .unwrap();
    let out = cubist().arg("study").arg(&study).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    for i in 0..2 {
        assert!(dir.path().join(format!("results/meshes/combination-{i}.ply")).exists());
        assert!(dir.path().join(format!("results/previews/combination-{i}.png")).exists());
    }
    assert!(!dir.path().join("base.png").exists() && !dir.path().join("base.ply").exists());
    let svg = fs::read_to_string(dir.path().join("results/study-decimate.target_faces.svg")).unwrap();
    assert!(svg.contains("polygon") && svg.contains("decimate (cold)"), "min-max bands and a legend");
}

/// Faces of a scan in the synthetic timings.
fn synthetic_wall(stage: &str, faces: f64) -> f64 {
    match stage {
        "decimate" => 0.5 + 2.0e-6 * faces,
        _ => 0.01 + 1.0e-7 * faces,
    }
}

#[test]
fn a_collection_study_fits_the_cost_per_million_faces() {
    let dir = tempfile::tempdir().unwrap();
    let names = scans::write_scans(dir.path(), 4, false);
    let config = scans::write_config(dir.path(), "");
    let report = dir.path().join("report.json");
    let out = cubist().arg("batch").arg(&config).arg("--report").arg(&report).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    // Known times: decimate takes 0.5 s + 2 s per million faces, every other stage 0.01 s +
    // 0.1 s per million; a cache hit is not a sample and must not move the fit.
    let mut json: Value = serde_json::from_slice(&fs::read(&report).unwrap()).unwrap();
    for scan in json["scans"].as_array_mut().unwrap() {
        let faces = scan["faces"].as_f64().unwrap();
        for st in scan["stages"].as_array_mut().unwrap() {
            let stage = st["stage"].as_str().unwrap().to_owned();
            st["wall_s"] = synthetic_wall(&stage, faces).into();
        }
    }
    let first = &mut json["scans"][0]["stages"][3];
    first["cache"] = "hit".into();
    first["wall_s"] = 100.0.into();
    fs::write(&report, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = cubist()
        .arg("study")
        .arg("--from-batch")
        .arg(&report)
        .arg("--out")
        .arg(dir.path().join("fit"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let fit: Value =
        serde_json::from_slice(&fs::read(dir.path().join("fit/collection.json")).unwrap()).unwrap();
    let of =
        |stage: &str| fit["fits"].as_array().unwrap().iter().find(|f| f["stage"] == stage).unwrap().clone();
    let d = of("decimate");
    assert_eq!(d["samples"], names.len());
    assert!((d["per_million_faces_s"].as_f64().unwrap() - 2.0).abs() < 1e-6, "{d}");
    assert!((d["intercept_s"].as_f64().unwrap() - 0.5).abs() < 1e-6, "{d}");
    let s = of("stylize");
    assert_eq!(s["samples"], names.len() - 1, "the hit is left out");
    assert!((s["per_million_faces_s"].as_f64().unwrap() - 0.1).abs() < 1e-6, "{s}");
    let csv = fs::read_to_string(dir.path().join("fit/collection.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + fit["samples"].as_array().unwrap().len());
    let svg = fs::read_to_string(dir.path().join("fit/collection.svg")).unwrap();
    assert!(svg.contains("decimate: 2.000 s per M faces +0.500 s"), "{svg}");
    assert!(svg.contains("input faces (millions)"));

    // Not a batch report: an error naming the file.
    fs::write(dir.path().join("bogus.json"), "{}").unwrap();
    let out = cubist().args(["study", "--from-batch"]).arg(dir.path().join("bogus.json")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("bogus.json"), "{}", stderr(&out));
}
