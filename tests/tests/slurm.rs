//! `cubist batch` as a Slurm array job on a real (single-node) cluster: the emitted script
//! submitted with `sbatch --wait`, its outputs byte-identical to a local batch, its shards'
//! reports joined into one listing every scan once; a task cancelled before it ran, and one
//! cancelled in the middle of a large output's write, that a resubmission completes.
//!
//! Skipped with a note when `sbatch` is absent or no controller answers, unless CUBIST_SLURM=1
//! (as `scripts/slurm_ci.sh` sets after starting the daemons): then a missing Slurm fails.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;
mod scans;

use std::fs;
use std::path::Path;
use std::process::Command;

use common::{cubist, stderr, stdout};
use serde_json::Value;

const REQUIRED_VAR: &str = "CUBIST_SLURM";

/// Whether a Slurm controller answers; otherwise a note (or a panic when required).
fn slurm_up() -> bool {
    let required = std::env::var_os(REQUIRED_VAR).is_some_and(|v| v == "1");
    let answer = Command::new("sinfo").args(["-h", "-o", "%a"]).output();
    let up = matches!(&answer, Ok(o) if o.status.success());
    if !up {
        let why = match answer {
            Err(_) => "sinfo is not installed".to_owned(),
            Ok(o) => format!("sinfo failed: {}", String::from_utf8_lossy(&o.stderr).trim()),
        };
        assert!(!required, "{REQUIRED_VAR}=1 but Slurm is not usable: {why}");
        eprintln!("note: no Slurm cluster ({why}); skipping (scripts/slurm_ci.sh starts one)");
    }
    up
}

/// Two folders with the same scans and config: one for a local batch, one for Slurm.
fn twin_jobs() -> (tempfile::TempDir, tempfile::TempDir, Vec<String>) {
    let local = tempfile::tempdir().unwrap();
    let cluster = tempfile::tempdir().unwrap();
    let names = scans::write_scans(local.path(), 8, true);
    assert_eq!(scans::write_scans(cluster.path(), 8, true), names);
    scans::write_config(local.path(), "");
    scans::write_config(cluster.path(), "");
    (local, cluster, names)
}

/// Runs the local batch of `local` (with `local_args`), and writes the Slurm script of
/// `cluster`'s batch (`--array 4` and `emit_args`); returns the cluster's config and script.
fn local_batch_and_script(
    local: &Path,
    cluster: &Path,
    local_args: &[&str],
    emit_args: &[&str],
) -> (std::path::PathBuf, std::path::PathBuf) {
    let out = cubist().arg("batch").arg(local.join("batch.toml")).args(local_args).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let config = cluster.join("batch.toml");
    let script = cluster.join("batch.sbatch");
    let out = cubist()
        .arg("batch")
        .arg(&config)
        .args(["--emit-slurm", script.to_str().unwrap(), "--array", "4"])
        .args(emit_args)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    (config, script)
}

fn sbatch_wait(script: &Path, extra: &[&str]) {
    let out = Command::new("sbatch").arg("--wait").args(extra).arg(script).output().unwrap();
    assert!(out.status.success(), "sbatch failed:\n{}\n{}", stdout(&out), stderr(&out));
}

fn summarize(config: &Path) -> (std::process::Output, Value) {
    let merged = config.with_file_name("merged.json");
    let out =
        cubist().arg("batch").arg(config).arg("--summarize").arg("--report").arg(&merged).output().unwrap();
    let json = serde_json::from_slice(&fs::read(&merged).unwrap()).unwrap();
    (out, json)
}

#[test]
fn array_job_matches_a_local_batch() {
    if !slurm_up() {
        return;
    }
    let (local, cluster, names) = twin_jobs();
    assert!(names.len() >= 8);
    let (config, script) =
        local_batch_and_script(local.path(), cluster.path(), &["--jobs", "2"], &["--time", "10:00"]);
    let text = fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=1-4") && text.contains("#SBATCH --mem="), "{text}");
    sbatch_wait(&script, &[]);

    for i in 1..=4 {
        assert!(cluster.path().join(format!("out/slurm/shard-{i}-of-4.json")).exists(), "shard {i}'s report");
    }
    let (out, merged) = summarize(&config);
    assert!(out.status.success(), "{}", stderr(&out));
    let listed: Vec<&str> =
        merged["scans"].as_array().unwrap().iter().map(|s| s["scan"].as_str().unwrap()).collect();
    assert_eq!(listed, names.iter().map(String::as_str).collect::<Vec<_>>(), "every scan once");
    assert!(merged["scans"].as_array().unwrap().iter().all(|s| s["status"] == "done"));
    let shards: std::collections::BTreeSet<u64> =
        merged["scans"].as_array().unwrap().iter().map(|s| s["shard"].as_u64().unwrap()).collect();
    assert_eq!(shards.len(), 4, "eight scans over four tasks use every task");
    for n in &names {
        let a = fs::read(scans::output_of(local.path(), n)).unwrap();
        let b = fs::read(scans::output_of(cluster.path(), n)).unwrap();
        assert!(a == b, "{n}: the Slurm output differs from the local one");
    }
}

#[test]
fn a_cancelled_task_is_completed_by_resubmitting() {
    if !slurm_up() {
        return;
    }
    let (local, cluster, names) = twin_jobs();
    let (config, script) = local_batch_and_script(local.path(), cluster.path(), &[], &[]);

    // Submit held, cancel task 2 before it runs anything, release the rest.
    let out = Command::new("sbatch").args(["--parsable", "--hold"]).arg(&script).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let job = stdout(&out).trim().split(';').next().unwrap().to_owned();
    let ok = |c: &mut Command| assert!(c.status().unwrap().success());
    ok(Command::new("scancel").arg(format!("{job}_2")));
    ok(Command::new("scontrol").args(["release", &job]));
    // Wait for the job to leave the queue.
    for _ in 0..600 {
        let q = Command::new("squeue").args(["-h", "-j", &job]).output().unwrap();
        if stdout(&q).trim().is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let (out, merged) = summarize(&config);
    assert!(!out.status.success(), "a cancelled shard must leave the batch incomplete");
    let missing: Vec<&str> = merged["scans"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["status"] == "missing")
        .map(|s| s["scan"].as_str().unwrap())
        .collect();
    assert!(!missing.is_empty(), "{merged}");
    assert!(stderr(&out).contains("missing"), "{}", stderr(&out));

    // Resubmitting only task 2 finishes the batch: the script names its shard itself.
    sbatch_wait(&script, &["--array=2"]);
    let (out, merged) = summarize(&config);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(merged["scans"].as_array().unwrap().iter().all(|s| s["status"] == "done"));
    for n in &names {
        assert!(
            fs::read(scans::output_of(local.path(), n)).unwrap()
                == fs::read(scans::output_of(cluster.path(), n)).unwrap(),
            "{n}"
        );
    }
}

/// A Slurm variable of a running process, read from its environment.
fn slurm_var(pid: u32, name: &str) -> String {
    let env = fs::read(format!("/proc/{pid}/environ")).unwrap();
    let prefix = format!("{name}=");
    env.split(|b| *b == 0)
        .find_map(|kv| String::from_utf8_lossy(kv).strip_prefix(&prefix).map(str::to_owned))
        .unwrap_or_else(|| panic!("process {pid} has no {name}"))
}

fn queue_empty(job: &str) -> bool {
    let q = Command::new("squeue").args(["-h", "-j", job]).output().unwrap();
    stdout(&q).trim().is_empty()
}

#[test]
fn a_task_cancelled_mid_write_is_completed_by_resubmitting() {
    if !slurm_up() {
        return;
    }
    let (local, cluster, mut names) = twin_jobs();
    for d in [local.path(), cluster.path()] {
        scans::write_big_scan(d);
        scans::write_config(d, scans::ASCII_OUTPUT);
    }
    names.push("scans/big.ply".to_owned());
    names.sort();
    let (config, script) = local_batch_and_script(local.path(), cluster.path(), &[], &[]);
    let out = Command::new("sbatch").arg("--parsable").arg(&script).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let job = stdout(&out).trim().split(';').next().unwrap().to_owned();

    // Freeze the big scan's writer mid-write, then cancel its task the way a user would.
    let caught =
        scans::freeze_mid_write(&cluster.path().join("out"), std::time::Duration::from_secs(900), || {
            queue_empty(&job)
        })
        .expect("the array ended before the big output was being written");
    let task = slurm_var(caught.pid, "SLURM_ARRAY_TASK_ID");
    assert_eq!(slurm_var(caught.pid, "SLURM_ARRAY_JOB_ID"), job);
    let status = Command::new("scancel").arg(format!("{job}_{task}")).status().unwrap();
    assert!(status.success());
    for _ in 0..3000 {
        if queue_empty(&job) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    assert!(queue_empty(&job), "the job is still queued ten minutes after the cancel");
    scans::wait_gone(caught.pid);

    // The write never finished: no output under its final name. (Its temporary may already be
    // gone: a task that started after the cancel removes a dead writer's temporaries.)
    assert!(
        !scans::output_of(cluster.path(), "scans/big.ply").exists(),
        "an output under its final name although its write was cancelled"
    );
    scans::assert_only_whole_files(cluster.path(), local.path());
    let (out, merged) = summarize(&config);
    assert!(!out.status.success(), "a cancelled shard must leave the batch incomplete");
    let big = merged["scans"].as_array().unwrap().iter().find(|s| s["scan"] == "scans/big.ply").unwrap();
    assert_eq!(big["status"], "missing", "{big}");

    // Resubmitting the cancelled task alone completes the batch with the local batch's bytes.
    sbatch_wait(&script, &[&format!("--array={task}")]);
    let (out, merged) = summarize(&config);
    assert!(out.status.success(), "{}", stderr(&out));
    // The task's scans that finished before the cancel are up to date in its second report.
    let ok = |s: &Value| s["status"] == "done" || s["status"] == "up_to_date";
    assert!(merged["scans"].as_array().unwrap().iter().all(ok), "{merged}");
    for n in &names {
        let (a, b) = (scans::output_of(local.path(), n), scans::output_of(cluster.path(), n));
        assert!(fs::read(a).unwrap() == fs::read(b).unwrap(), "{n}: differs from the local batch");
    }
    scans::assert_only_whole_files(cluster.path(), local.path());
    let left = scans::temporaries_under(cluster.path());
    assert!(left.is_empty(), "temporaries left: {left:?}");
}
