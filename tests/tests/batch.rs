//! End-to-end tests of `cubist batch` on one machine: every scan written as `cubist run`
//! writes it, reruns that skip what is up to date, shards, failures that stay contained, and
//! a batch killed in the middle of a write.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;
mod scans;

use std::fs;
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

use common::{cubist, stderr, stdout};
use serde_json::Value;

fn batch(config: &Path, args: &[&str]) -> Output {
    cubist().arg("batch").arg(config).args(args).output().unwrap()
}

fn batch_ok(config: &Path, args: &[&str]) -> Value {
    let report = config.with_file_name("report.json");
    let out = cubist().arg("batch").arg(config).args(args).arg("--report").arg(&report).output().unwrap();
    assert!(out.status.success(), "cubist batch failed:\n{}\n{}", stdout(&out), stderr(&out));
    serde_json::from_slice(&fs::read(&report).unwrap()).unwrap()
}

fn statuses(report: &Value) -> Vec<(String, String)> {
    report["scans"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["scan"].as_str().unwrap().to_owned(), s["status"].as_str().unwrap().to_owned()))
        .collect()
}

#[test]
fn batch_writes_what_run_writes_and_a_rerun_skips_it() {
    let dir = tempfile::tempdir().unwrap();
    let names = scans::write_scans(dir.path(), 8, false);
    let config = scans::write_config(dir.path(), "");
    let r = batch_ok(&config, &["--jobs", "2"]);
    let got = statuses(&r);
    assert_eq!(got.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(), names);
    assert!(got.iter().all(|(_, s)| s == "done"), "{got:?}");
    for s in r["scans"].as_array().unwrap() {
        let stages: Vec<&str> =
            s["stages"].as_array().unwrap().iter().map(|st| st["cache"].as_str().unwrap()).collect();
        assert_eq!(
            stages,
            ["uncached", "miss", "miss", "miss", "miss", "skipped", "uncached"],
            "{}",
            s["scan"]
        );
        assert!(s["peak_rss_bytes"].as_u64().unwrap() > 0);
        assert!(s["faces"].as_u64().unwrap() >= 320);
    }

    // The same bytes as `cubist run` on a single-input config with a cache of its own.
    for name in [&names[0], &names[5]] {
        let single = dir.path().join("single.toml");
        let text = format!(
            "[input]\npath = \"{name}\"\n[output]\npath = \"single/out.ply\"\n[cache]\ndir = \"single-cache\"\n{}",
            scans::SETTINGS
        );
        fs::write(&single, text).unwrap();
        let out = cubist().arg("run").arg(&single).output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        let a = fs::read(dir.path().join("single/out.ply")).unwrap();
        assert_eq!(a, fs::read(scans::output_of(dir.path(), name)).unwrap(), "{name}");
    }

    // Everything up to date: nothing runs.
    let r = batch_ok(&config, &[]);
    assert!(statuses(&r).iter().all(|(_, s)| s == "up_to_date"), "{:?}", statuses(&r));
    assert!(r["scans"].as_array().unwrap().iter().all(|s| s["stages"].as_array().unwrap().is_empty()));

    // A changed output is rewritten from the cache; a changed parameter recomputes from its stage.
    let victim = scans::output_of(dir.path(), &names[2]);
    let good = fs::read(&victim).unwrap();
    fs::write(&victim, b"scribbled over").unwrap();
    let r = batch_ok(&config, &[]);
    let s = &r["scans"][2];
    assert_eq!(s["status"], "done");
    let stages: Vec<&str> =
        s["stages"].as_array().unwrap().iter().map(|st| st["cache"].as_str().unwrap()).collect();
    assert_eq!(stages, ["uncached", "hit", "skipped", "skipped", "hit", "skipped", "uncached"]);
    assert_eq!(fs::read(&victim).unwrap(), good);
    assert_eq!(statuses(&r).iter().filter(|(_, s)| s == "up_to_date").count(), 7);
    let r = batch_ok(&config, &["--set", "stylize.lambda=0.3"]);
    for s in r["scans"].as_array().unwrap() {
        assert_eq!(s["stages"][2]["cache"], "hit");
        assert_eq!(s["stages"][3]["cache"], "miss");
    }

    // The CSV report: a header and one row per scan and stage.
    let csv = dir.path().join("report.csv");
    let out = batch(&config, &["--set", "stylize.lambda=0.3", "--report", csv.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("scan,status,shard,stage,cache,wall_s"), "{text}");
    assert_eq!(text.lines().count(), 1 + 8, "up to date: one row per scan\n{text}");
}

#[test]
fn shards_split_the_batch_and_slurm_variables_pick_one() {
    let dir = tempfile::tempdir().unwrap();
    let names = scans::write_scans(dir.path(), 8, false);
    let config = scans::write_config(dir.path(), "");
    let mut seen = Vec::new();
    let mut faces = Vec::new();
    for i in 1..=3 {
        let r = batch_ok(&config, &["--shard", &format!("{i}/3"), "--jobs", "2"]);
        assert_eq!(r["shard"]["index"], i);
        let scans = r["scans"].as_array().unwrap();
        faces.push(scans.iter().map(|s| s["faces"].as_u64().unwrap()).sum::<u64>());
        seen.extend(scans.iter().map(|s| s["scan"].as_str().unwrap().to_owned()));
    }
    seen.sort();
    assert_eq!(seen, names, "every scan in exactly one shard");
    // Greedy largest-first: no shard heavier than the lightest plus the largest scan.
    let largest = 5120;
    assert!(faces.iter().max().unwrap() - faces.iter().min().unwrap() <= largest, "{faces:?}");

    // Inside an array task with no --shard: the task's shard (ids 4..6 are shards 1..3).
    let report = dir.path().join("task.json");
    let out = cubist()
        .arg("batch")
        .arg(&config)
        .args(["--report", report.to_str().unwrap()])
        .env("SLURM_ARRAY_TASK_ID", "5")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_ARRAY_TASK_MIN", "4")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let r: Value = serde_json::from_slice(&fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["shard"]["index"], 2);
    assert_eq!(r["shard"]["count"], 3);

    for bad in ["0/0", "5/4", "x"] {
        let out = batch(&config, &["--shard", bad]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = stderr(&out);
        assert!(
            err.contains(bad)
                && (err.contains("at least 1")
                    || err.contains("does not exist")
                    || err.contains("expected I/N")),
            "{err}"
        );
    }
}

/// A PLY whose header promises many faces and whose data is missing: estimated large (so it
/// starts first), and fails to load.
const TRUNCATED_PLY: &str = "ply\nformat binary_little_endian 1.0\nelement vertex 30000\nproperty float x\nproperty float y\nproperty float z\nelement face 60000\nproperty list uchar int vertex_indices\nend_header\n";

#[test]
fn a_failing_scan_is_reported_and_the_others_complete() {
    let dir = tempfile::tempdir().unwrap();
    let names = scans::write_scans(dir.path(), 4, false);
    fs::write(dir.path().join("scans/broken.ply"), TRUNCATED_PLY).unwrap();
    let config = scans::write_config(dir.path(), "");
    let report = dir.path().join("r.json");
    let out = batch(&config, &["--keep-going", "--jobs", "2", "--report", report.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("1 of 5 scans did not complete: scans/broken.ply (failed)"), "{err}");
    let r: Value = serde_json::from_slice(&fs::read(&report).unwrap()).unwrap();
    for (name, status) in statuses(&r) {
        assert_eq!(status, if name == "scans/broken.ply" { "failed" } else { "done" }, "{name}");
    }
    let broken = r["scans"].as_array().unwrap().iter().find(|s| s["scan"] == "scans/broken.ply").unwrap();
    let message = broken["error"].as_str().unwrap();
    assert!(message.contains("broken.ply"), "{message}");
    for n in &names {
        assert!(scans::output_of(dir.path(), n).exists(), "{n}");
    }

    // Without --keep-going nothing starts after the failure (one job: the broken scan, the
    // largest estimate, runs first).
    let fresh = tempfile::tempdir().unwrap();
    scans::write_scans(fresh.path(), 4, false);
    fs::write(fresh.path().join("scans/broken.ply"), TRUNCATED_PLY).unwrap();
    let config = scans::write_config(fresh.path(), "");
    let report = fresh.path().join("r.json");
    let out = batch(&config, &["--jobs", "1", "--report", report.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let r: Value = serde_json::from_slice(&fs::read(&report).unwrap()).unwrap();
    let got = statuses(&r);
    assert_eq!(got.iter().filter(|(_, s)| s == "not_started").count(), 4, "{got:?}");
    assert!(!fresh.path().join("out").exists() || scans::files_under(&fresh.path().join("out")).is_empty());
}

#[test]
fn bad_batch_configs_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    scans::write_scans(dir.path(), 2, false);
    let cases: [(&str, &[&str]); 5] = [
        ("[input]\nglob = \"nothing/*.ply\"\n", &["input.glob", "matches no file"]),
        (
            "[input]\npaths = [\"scans/even/s00.ply\", \"scans/../scans/even/s00.ply\"]\n",
            &["input.paths[1]", "listed twice"],
        ),
        (
            "[input]\nglob = \"scans/**/*.ply\"\n[[input.scan]]\npath = \"scans/even/s00.ply\"\nstylize.lamda = 1\n",
            &["input.scan[0] (scans/even/s00.ply)", "stylize.lamda", "unknown field `lamda`"],
        ),
        (
            "[input]\nglob = \"scans/**/*.ply\"\n[output]\ndir = \"batch.toml\"\n",
            &["output.dir", "is a file"],
        ),
        (
            "[input]\nglob = \"scans/**/*.*\"\n[output]\nname = \"same.ply\"\n",
            &["output.name", "would both write"],
        ),
    ];
    for (text, expected) in cases {
        let config = dir.path().join("batch.toml");
        fs::write(&config, text).unwrap();
        let out = batch(&config, &[]);
        assert_eq!(out.status.code(), Some(1), "{text}");
        let err = stderr(&out);
        for e in expected {
            assert!(err.contains(e), "{text}: {e} not in\n{err}");
        }
        assert!(!dir.path().join("out").exists(), "{text}: nothing may run");
    }
    // `cubist run` on a batch config says what to use instead.
    let out = cubist().arg("run").arg(dir.path().join("batch.toml")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("cubist batch"), "{}", stderr(&out));
}

#[test]
fn a_corrupt_cache_entry_is_recomputed_not_trusted() {
    let dir = tempfile::tempdir().unwrap();
    let names = scans::write_scans(dir.path(), 2, false);
    let config = scans::write_config(dir.path(), "");
    batch_ok(&config, &[]);
    let good: Vec<Vec<u8>> =
        names.iter().map(|n| fs::read(scans::output_of(dir.path(), n)).unwrap()).collect();
    // Flip one byte in the middle of every upsample entry, and drop the outputs.
    for e in fs::read_dir(dir.path().join(".cubist-cache/upsample")).unwrap() {
        let p = e.unwrap().path();
        let mut bytes = fs::read(&p).unwrap();
        let mid = bytes.len() / 2;
        bytes[mid] ^= 0x40;
        fs::write(&p, bytes).unwrap();
    }
    fs::remove_dir_all(dir.path().join("out")).unwrap();
    let r = batch_ok(&config, &[]);
    for (i, s) in r["scans"].as_array().unwrap().iter().enumerate() {
        assert_eq!(s["stages"][4]["cache"], "recovered", "{}", s["scan"]);
        assert!(s["warnings"][0].as_str().unwrap().contains("corrupt"), "{}", s["warnings"]);
        assert_eq!(fs::read(scans::output_of(dir.path(), &names[i])).unwrap(), good[i]);
    }
}

// Signals, process groups and /proc: Unix only.
#[cfg(unix)]
#[test]
fn a_batch_killed_mid_write_resumes_to_the_same_bytes() {
    use std::os::unix::process::CommandExt as _;
    // Two folders with the same scans: one batch runs uninterrupted, the other is killed.
    let reference = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut names = Vec::new();
    for d in [reference.path(), dir.path()] {
        names = scans::write_scans(d, 3, false);
        names.push(scans::write_big_scan(d));
        names.sort();
        scans::write_config(d, scans::ASCII_OUTPUT);
    }
    batch_ok(&reference.path().join("batch.toml"), &[]);
    let config = dir.path().join("batch.toml");

    // Killed with an empty cache, so it computes and stores every stage before the big scan's
    // write. The batch runs niced in its own process group: this poller keeps the CPU, and
    // the SIGKILL reaches the batch and its workers at once, the frozen writer included.
    let mut child = Command::new("nice")
        .args(["-n", "19"])
        .arg(env!("CARGO_BIN_EXE_cubist-e2e-cli"))
        .arg("batch")
        .arg(&config)
        .arg("--quiet")
        .process_group(0)
        .spawn()
        .unwrap();
    let caught = scans::freeze_mid_write(&dir.path().join("out"), Duration::from_secs(900), || {
        child.try_wait().unwrap().is_some()
    });
    let Some(caught) = caught else {
        let _ = child.kill();
        child.wait().unwrap();
        panic!("the batch ended before its big output was being written");
    };
    scans::signal(&format!("-{}", child.id()), "KILL");
    child.wait().unwrap();
    scans::wait_gone(caught.pid);

    // Killed mid-write: the temporary is there, the final name is not, and every file under a
    // final name is whole.
    assert!(caught.path.exists(), "the killed write's temporary");
    assert!(!scans::output_of(dir.path(), "scans/big.ply").exists(), "a partial output under its final name");
    scans::assert_only_whole_files(dir.path(), reference.path());
    // A half-written cache entry of the dead writer (the way a kill during a cache write
    // leaves one): never read, and removed by the next run.
    let upsample = reference.path().join(".cubist-cache/upsample");
    let entry =
        fs::read_dir(&upsample).unwrap().flatten().max_by_key(|e| e.metadata().unwrap().len()).unwrap();
    let bytes = fs::read(entry.path()).unwrap();
    let temp_name = caught.path.file_name().unwrap().to_string_lossy().into_owned();
    let (writer, _random) = temp_name.rsplit_once('-').unwrap();
    let planted = dir.path().join(".cubist-cache/upsample").join(format!("{writer}-halfentry.tmp"));
    fs::write(&planted, &bytes[..bytes.len() / 2]).unwrap();

    // Rerun: everything completes, the same bytes as the uninterrupted batch, nothing
    // recovered from a damaged entry, no temporary left.
    let r = batch_ok(&config, &[]);
    for s in r["scans"].as_array().unwrap() {
        assert!(s["status"] == "done" || s["status"] == "up_to_date", "{}", s["scan"]);
        assert!(s["stages"].as_array().unwrap().iter().all(|st| st["cache"] != "recovered"), "{s}");
        let warnings = s["warnings"].as_array().unwrap();
        assert!(!warnings.iter().any(|w| w.as_str().unwrap().contains("corrupt")), "{warnings:?}");
    }
    for n in &names {
        let (a, b) = (scans::output_of(dir.path(), n), scans::output_of(reference.path(), n));
        assert!(fs::read(a).unwrap() == fs::read(b).unwrap(), "{n}: differs from the uninterrupted batch");
    }
    scans::assert_only_whole_files(dir.path(), reference.path());
    let entries = |d: &Path| -> Vec<String> {
        scans::files_under(&d.join(".cubist-cache"))
            .into_iter()
            .filter(|f| f.ends_with(".entry") && !f.starts_with("output/"))
            .collect()
    };
    assert_eq!(entries(dir.path()), entries(reference.path()), "the same cache entries");
    let left = scans::temporaries_under(dir.path());
    assert!(left.is_empty(), "temporaries left: {left:?}");
}
