//! End-to-end tests of `cubist run`, `cubist study` and `cubist cache` on small procedural
//! meshes written to a temporary directory.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use std::fs;
use std::path::PathBuf;
use std::process::Output;

use common::{cubist, stderr, stdout};
use serde_json::Value;

/// A job directory with `scan.ply` (the 1,280-face pebble) and `job.toml`.
struct Job {
    dir: tempfile::TempDir,
}

/// Small and fast: decimate to 300 faces; the coarse stylization converges in a few dozen
/// iterations.
const CONFIG: &str = "[input]\npath = \"scan.ply\"\n[output]\npath = \"out/scan-cubic.ply\"\n[decimate]\ntarget_faces = 300\n[stylize]\nlambda = 0.2\n";

impl Job {
    fn new() -> Self {
        Self::with_config(CONFIG)
    }

    fn with_config(config: &str) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cubist_mesh::shapes::pebble(3);
        cubist_io::write_mesh(&dir.path().join("scan.ply"), &mesh, &Default::default()).unwrap();
        fs::write(dir.path().join("job.toml"), config).unwrap();
        Self { dir }
    }

    fn path(&self, p: &str) -> PathBuf {
        self.dir.path().join(p)
    }

    fn config(&self) -> String {
        self.path("job.toml").display().to_string()
    }

    /// `cubist run job.toml ARGS --report report.json`; returns the output and the report.
    fn run(&self, args: &[&str]) -> (Output, Option<Value>) {
        let report = self.path("report.json");
        let _ = fs::remove_file(&report);
        let out =
            cubist().arg("run").arg(self.config()).args(args).arg("--report").arg(&report).output().unwrap();
        let json = fs::read(&report).ok().map(|b| serde_json::from_slice(&b).unwrap());
        (out, json)
    }

    fn run_ok(&self, args: &[&str]) -> Value {
        let (out, report) = self.run(args);
        assert!(out.status.success(), "cubist run failed:\n{}\n{}", stdout(&out), stderr(&out));
        report.expect("a report")
    }

    fn output_bytes(&self) -> Vec<u8> {
        fs::read(self.path("out/scan-cubic.ply")).unwrap()
    }

    fn entry(&self, stage: &str) -> PathBuf {
        let dir = self.path(".cubist-cache").join(stage);
        let mut files: Vec<_> = fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
        files.retain(|p| p.extension().is_some_and(|e| e == "entry"));
        assert_eq!(files.len(), 1, "{files:?}");
        files.pop().unwrap()
    }
}

/// The cache status of each stage, in order.
fn statuses(report: &Value) -> Vec<String> {
    report["stages"].as_array().unwrap().iter().map(|s| s["cache"].as_str().unwrap().to_owned()).collect()
}

fn st(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn cache_hits_and_misses_follow_the_parameters_and_the_input() {
    let job = Job::new();
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r), st(&["uncached", "miss", "miss", "miss", "miss", "skipped", "uncached"]));
    let stages = r["stages"].as_array().unwrap();
    assert_eq!(stages[0]["counts"]["faces_out"], 1280);
    assert!(stages[2]["counts"]["faces_out"].as_u64().unwrap() <= 300);
    assert_eq!(stages[6]["counts"]["faces_out"], 1280);
    assert!(stages[3]["counts"]["iterations"].as_u64().unwrap() >= 1);
    assert!(stages[3]["counts"]["energy"].as_f64().is_some());
    let first = job.output_bytes();

    // Identical: only the last cached stage is read, and the output is rewritten identically.
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r), st(&["uncached", "hit", "skipped", "skipped", "hit", "skipped", "uncached"]));
    assert_eq!(job.output_bytes(), first);

    // Only lambda changed: load, clean and decimate are reused.
    let r = job.run_ok(&["--set", "stylize.lambda=0.4"]);
    assert_eq!(statuses(&r), st(&["uncached", "hit", "hit", "miss", "miss", "skipped", "uncached"]));
    assert_ne!(job.output_bytes(), first);
    // Back to 0.2: everything is still cached.
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r)[4], "hit");
    assert_eq!(job.output_bytes(), first);

    // Decimation changed: clean is reused, everything after it recomputed.
    let r = job.run_ok(&["--set", "decimate.target_faces=200"]);
    assert_eq!(statuses(&r), st(&["uncached", "hit", "miss", "miss", "miss", "skipped", "uncached"]));

    // New input contents under the same name: everything is recomputed.
    let mut mesh = cubist_mesh::shapes::pebble(3);
    let p: Vec<[f64; 3]> = mesh.positions().iter().map(|p| [p[0] * 1.01, p[1], p[2]]).collect();
    mesh = mesh.with_positions(p).unwrap();
    cubist_io::write_mesh(&job.path("scan.ply"), &mesh, &Default::default()).unwrap();
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r), st(&["uncached", "miss", "miss", "miss", "miss", "skipped", "uncached"]));

    // --force recomputes with the cache full.
    let r = job.run_ok(&["--force"]);
    assert_eq!(
        statuses(&r),
        st(&["uncached", "forced", "forced", "forced", "forced", "skipped", "uncached"])
    );
}

/// The refinement is a stage of its own: off, it is skipped and costs nothing; on, it runs on
/// the upsampled mesh, changes the result, and a change of its parameters recomputes it alone.
#[test]
fn refine_is_its_own_cached_stage() {
    let job = Job::new();
    let plain = {
        job.run_ok(&[]);
        job.output_bytes()
    };
    // Its inputs: the upsampled positions and the cleaned input as the rest shape.
    let r = job.run_ok(&["--set", "refine.iterations=3"]);
    assert_eq!(statuses(&r), st(&["uncached", "hit", "skipped", "skipped", "hit", "miss", "uncached"]));
    let refine = &r["stages"][5];
    assert_eq!(refine["counts"]["faces_in"], 1280);
    assert_eq!(refine["counts"]["faces_out"], 1280);
    assert!((1..=3).contains(&refine["counts"]["iterations"].as_u64().unwrap()), "{refine}");
    let refined = job.output_bytes();
    assert_ne!(refined, plain);
    // Cached like the others, and a new tolerance recomputes only the refinement.
    let r = job.run_ok(&["--set", "refine.iterations=3"]);
    assert_eq!(statuses(&r), st(&["uncached", "hit", "skipped", "skipped", "skipped", "hit", "uncached"]));
    assert_eq!(job.output_bytes(), refined);
    let r = job.run_ok(&["--set", "refine.iterations=3", "--set", "refine.tolerance=1e-2"]);
    assert_eq!(statuses(&r)[4..], st(&["hit", "miss", "uncached"]));
    // Off again: the unrefined output, from the upsample stage's entry.
    job.run_ok(&[]);
    assert_eq!(job.output_bytes(), plain);
    let (out, _) = job.run(&["--set", "refine.tolerance=0"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("refine.tolerance"), "{}", stderr(&out));
}

#[test]
fn ctrl_c_stops_at_the_next_iteration_and_caches_nothing_of_that_stage() {
    use std::io::{BufRead, BufReader};
    let job = Job::new();
    job.run_ok(&["--until", "upsample"]);
    // A refinement far longer than the test: it only ends by the interrupt.
    let mut child = cubist()
        .arg("run")
        .arg(job.config())
        .args(["--set", "refine.iterations=100000", "--set", "refine.tolerance=1e-12"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = Vec::new();
    // The stage lines (stderr is not a terminal): the upsample stage's comes before the refine.
    for line in lines.by_ref() {
        let line = line.unwrap();
        let upsampled = line.trim_start().starts_with("upsample");
        seen.push(line);
        if upsampled {
            break;
        }
    }
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    seen.extend(lines.map(|l| l.unwrap()));
    let status = child.wait().unwrap();
    let text = seen.join("\n");
    assert_eq!(status.code(), Some(130), "{text}");
    assert!(text.contains("interrupted during the refine stage"), "{text}");
    assert!(!job.path("out/scan-cubic.ply").exists());
    let refine = job.path(".cubist-cache").join("refine");
    let entries = fs::read_dir(&refine).map(|d| d.count()).unwrap_or(0);
    assert_eq!(entries, 0, "{}", refine.display());
}

#[test]
fn from_and_until() {
    let job = Job::new();
    let (out, _) = job.run(&["--from", "stylize"]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("--from stylize needs the cached output of the decimate stage"), "{err}");

    let r = job.run_ok(&["--until", "decimate"]);
    assert_eq!(statuses(&r), st(&["uncached", "miss", "miss", "skipped", "skipped", "skipped", "skipped"]));
    assert!(!job.path("out/scan-cubic.ply").exists());

    let r = job.run_ok(&["--from", "stylize"]);
    assert_eq!(statuses(&r), st(&["uncached", "hit", "hit", "forced", "forced", "skipped", "uncached"]));
    let a = job.output_bytes();
    let r = job.run_ok(&["--from", "write"]);
    assert_eq!(statuses(&r)[4], "hit");
    assert_eq!(job.output_bytes(), a);

    let (out, _) = job.run(&["--from", "upsample", "--until", "decimate"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--from upsample comes after --until decimate"), "{}", stderr(&out));
    let (out, _) = job.run(&["--until", "polish"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("unknown stage 'polish'"), "{}", stderr(&out));
}

#[test]
fn corrupted_entries_are_detected_recomputed_and_never_wrong() {
    let job = Job::new();
    job.run_ok(&[]);
    let good = job.output_bytes();

    // Truncated final entry.
    let up = job.entry("upsample");
    let bytes = fs::read(&up).unwrap();
    fs::write(&up, &bytes[..bytes.len() / 2]).unwrap();
    let (out, r) = job.run(&[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("warning: cache entry") && err.contains("upsample stage is corrupt"), "{err}");
    let r = r.unwrap();
    assert_eq!(statuses(&r)[4], "recovered");
    assert_eq!(r["warnings"].as_array().unwrap().len(), 1);
    assert_eq!(job.output_bytes(), good);
    // Rewritten: the next run is a clean hit.
    assert_eq!(statuses(&job.run_ok(&[]))[4], "hit");

    // One flipped payload byte in the decimation, read by a lambda change.
    let dec = job.entry("decimate");
    let mut bytes = fs::read(&dec).unwrap();
    let i = bytes.len() - 100;
    bytes[i] ^= 0x01;
    fs::write(&dec, &bytes).unwrap();
    let (out, r) = job.run(&["--set", "stylize.lambda=0.3"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("checksum mismatch"), "{}", stderr(&out));
    assert_eq!(statuses(&r.unwrap())[2], "recovered");
    let recovered = job.output_bytes();
    // Same as a computation from scratch in a fresh cache.
    let fresh = Job::new();
    fresh.run_ok(&["--set", "stylize.lambda=0.3"]);
    assert_eq!(fresh.output_bytes(), recovered);

    // Under --from, a corrupt earlier stage is an error, not a silent recompute.
    let dec = job.entry("decimate");
    fs::write(&dec, b"CUBCACHE").unwrap();
    let (out, _) = job.run(&["--from", "stylize"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("a corrupted entry"), "{}", stderr(&out));
}

fn error_of(job: &Job, args: &[&str]) -> String {
    let (out, _) = job.run(args);
    assert!(!out.status.success(), "expected a failure: {}", stdout(&out));
    // Only the input may have been read (to check counts against it); no stage after it ran.
    for stage in ["clean", "decimate", "stylize", "upsample"] {
        assert!(!job.path(".cubist-cache").join(stage).exists(), "{stage} ran on an invalid config");
    }
    assert!(!job.path("out").exists());
    stderr(&out)
}

#[test]
fn bad_configs_are_reported_before_any_work_each_naming_the_field() {
    let job = Job::with_config("[input]\npath = \"scan.ply\"\n\n[stylize]\nlambda = 0.2\nlamda = 0.3\n");
    let err = error_of(&job, &[]);
    assert!(err.contains("job.toml:6:1: unknown field `lamda`"), "{err}");
    assert!(err.contains("[stylize]"), "{err}");

    let job = Job::with_config("[input]\npath = \"scan.ply\"\n[stylize]\nlambda = -0.1\n");
    let err = error_of(&job, &[]);
    assert!(err.contains("stylize.lambda: -0.1 is out of range"), "{err}");

    let job = Job::with_config("[input]\npath = \"nope.ply\"\n");
    let err = error_of(&job, &[]);
    assert!(err.contains("input.path: cannot read") && err.contains("nope.ply"), "{err}");

    // All at once.
    let job = Job::with_config(
        "[input]\npath = \"scan.ply\"\n[decimate]\ntarget_faces = 0\nmin_quality = 2.0\n[stylize]\nlambda = -1.0\nmax_iterations = 0\n[upsample]\nregularization = 7.0\n",
    );
    let err = error_of(&job, &[]);
    assert!(err.contains("(5 problems)"), "{err}");
    for field in [
        "decimate.target_faces:",
        "decimate.min_quality:",
        "stylize.lambda:",
        "stylize.max_iterations:",
        "upsample.regularization:",
    ] {
        assert!(err.contains(field), "{field} missing in {err}");
    }

    // Overrides are type-checked and named.
    let job = Job::new();
    let err = error_of(&job, &["--set", "stylize.lambda=abc", "--set", "stylize.lambda=-2"]);
    assert!(err.contains("--set stylize.lambda=abc: invalid type: string \"abc\", expected f64"), "{err}");
    assert!(err.contains("stylize.lambda: -2 is out of range"), "{err}");
    let err = error_of(&job, &["--set", "stylise.lambda=1"]);
    assert!(err.contains("--set stylise.lambda=1: unknown field `stylise`"), "{err}");
}

#[test]
fn a_failed_write_leaves_the_cache_consistent_and_temporary_files_are_harmless() {
    let job = Job::new();
    // The output path is a directory: refused before any work, leaving nothing behind.
    fs::create_dir_all(job.path("out/scan-cubic.ply")).unwrap();
    let (out, _) = job.run(&[]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("scan-cubic.ply: cannot write the output mesh: it is a directory"),
        "{}",
        stderr(&out)
    );
    let leftovers: Vec<_> = fs::read_dir(job.path("out")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
    assert!(!job.path(".cubist-cache/clean").exists(), "no stage ran after the input's count check");
    fs::remove_dir(job.path("out/scan-cubic.ply")).unwrap();
    job.run_ok(&[]);

    // Temporary files of writers that may still be alive (another host's, an earlier build's
    // unnamed ones), in the cache and beside the output: left alone and never read as valid.
    fs::write(job.path(".cubist-cache/upsample/.tmp-killed"), b"half an entr").unwrap();
    fs::write(job.path("out/.cubist-killed.tmp"), b"half a mesh").unwrap();
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r)[4], "hit");
    let a = job.output_bytes();
    let b = Job::new();
    b.run_ok(&[]);
    assert_eq!(b.output_bytes(), a);

    let ls = cubist().args(["cache", "ls", "--verify", "--config", &job.config()]).output().unwrap();
    assert!(ls.status.success(), "{}", stderr(&ls));
    let text = stdout(&ls);
    assert!(text.contains("temporary file of an unfinished write"), "{text}");
    assert_eq!(text.lines().filter(|l| l.ends_with(" ok")).count(), 5, "{text}");
}

/// A cache that cannot be written (here its directory would have to be inside a file; a full
/// or read-only filesystem fails the same way) costs one warning: the run completes and its
/// output is the cached run's, byte for byte.
#[test]
fn an_unwritable_cache_is_skipped_with_one_warning() {
    let job = Job::new();
    job.run_ok(&[]);
    let cached = job.output_bytes();
    fs::write(job.path("blocker"), b"").unwrap();
    let r = job.run_ok(&["--set", "cache.dir=\"blocker/cache\"", "--force"]);
    let warnings: Vec<&str> = r["warnings"].as_array().unwrap().iter().filter_map(|w| w.as_str()).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("caching is skipped for the rest of this run"), "{warnings:?}");
    assert_eq!(job.output_bytes(), cached);
}

/// An entry whose file is far larger than its header says is refused as corrupt (and
/// recomputed) without being read: a 64 GiB sparse file would not fit in memory.
#[test]
fn an_entry_longer_than_its_header_is_refused_unread() {
    let job = Job::new();
    job.run_ok(&[]);
    let entry = job.entry("upsample");
    fs::OpenOptions::new().write(true).open(&entry).unwrap().set_len(64 << 30).unwrap();
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r)[4], "recovered");
    assert!(r["warnings"].to_string().contains("header says"), "{}", r["warnings"]);
    assert!(fs::metadata(job.entry("upsample")).unwrap().len() < 1 << 30);
}

#[test]
fn outputs_are_byte_identical_across_thread_counts() {
    let one = Job::new();
    one.run_ok(&["--threads", "1"]);
    let two = Job::new();
    two.run_ok(&["--threads", "2"]);
    assert_eq!(one.output_bytes(), two.output_bytes());
    let env = Job::new();
    let out = cubist().arg("run").arg(env.config()).env("RAYON_NUM_THREADS", "2").output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("2 threads"), "{}", stderr(&out));
    assert_eq!(env.output_bytes(), one.output_bytes());
}

#[test]
fn the_table_shows_every_stage_and_quiet_prints_nothing() {
    let job = Job::new();
    let out = cubist().args(["run", &job.config()]).output().unwrap();
    assert!(out.status.success());
    assert!(out.stdout.is_empty(), "the table is human text, on standard error");
    let text = stderr(&out);
    for stage in ["load", "clean", "decimate", "stylize", "upsample", "write"] {
        assert!(text.lines().any(|l| l.starts_with(stage)), "{stage} missing:\n{text}");
    }
    assert!(text.contains("wrote "), "{text}");
    let out = cubist().args(["run", &job.config(), "--quiet"]).output().unwrap();
    assert!(out.status.success());
    assert!(out.stdout.is_empty() && out.stderr.is_empty());
}

#[test]
fn cache_commands() {
    let job = Job::new();
    job.run_ok(&[]);
    let dir = job.path(".cubist-cache").display().to_string();
    let ls = cubist().args(["cache", "ls", "--dir", &dir, "--json"]).output().unwrap();
    let entries: Value = serde_json::from_slice(&ls.stdout).unwrap();
    // Four stages (the load is not cached) and the input summary.
    assert_eq!(entries.as_array().unwrap().len(), 5);
    let gc = cubist().args(["cache", "gc", "--dir", &dir, "--max-size", "0"]).output().unwrap();
    assert!(gc.status.success(), "{}", stderr(&gc));
    assert!(stderr(&gc).contains("removed 5 entries"), "{}", stderr(&gc));
    job.run_ok(&[]);
    let gc = cubist().args(["cache", "gc", "--dir", &dir]).output().unwrap();
    assert!(stderr(&gc).contains("removed 0 entries"), "{}", stderr(&gc));
    let clear = cubist().args(["cache", "clear", "--config", &job.config()]).output().unwrap();
    assert!(stderr(&clear).contains("removed 5 entries"), "{}", stderr(&clear));
    let r = job.run_ok(&[]);
    assert_eq!(statuses(&r)[1], "miss");
}

#[test]
fn study_writes_csv_json_and_svg() {
    let job = Job::new();
    fs::write(
        job.path("study.toml"),
        "base = \"job.toml\"\nrepeat = 2\nout = \"results\"\n[sweep]\nstylize.lambda = [0.1, 0.3]\ndecimate.target_faces = [200, 300]\n",
    )
    .unwrap();
    let out = cubist().args(["study", &job.path("study.toml").display().to_string()]).output().unwrap();
    assert!(out.status.success(), "{}\n{}", stdout(&out), stderr(&out));
    let csv = fs::read_to_string(job.path("results/study.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("pass,repeat,combination,decimate.target_faces,stylize.lambda,stage,cache"),
        "{header}"
    );
    // 2 kinds x 2 repeats x 4 combinations x (7 stages + total).
    assert_eq!(csv.lines().count(), 1 + 2 * 2 * 4 * 8);
    // Every cold sample is computed, even where an earlier combination had the same stage.
    assert!(csv.lines().any(|l| l.starts_with("cold,0,1,200,0.3,decimate,miss")), "{csv}");
    assert!(csv.lines().any(|l| l.starts_with("cold,1,0,200,0.1,decimate,miss")), "{csv}");
    assert!(
        csv.lines()
            .filter(|l| l.starts_with("warm") && l.contains(",upsample,"))
            .all(|l| l.contains(",hit,"))
    );
    let json: Value = serde_json::from_slice(&fs::read(job.path("results/study.json")).unwrap()).unwrap();
    assert_eq!(json["summary"].as_array().unwrap().len(), 4 * 8);
    let svg = fs::read_to_string(job.path("results/study-decimate.target_faces.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("polyline") && svg.contains("decimate (cold)"), "{svg}");
    assert!(job.path("results/study-stylize.lambda.svg").exists(), "one plot per swept key");
    // The base config's own cache is untouched.
    assert!(!job.path(".cubist-cache").exists());
}

/// Width and height from a PNG's IHDR chunk (after the 8-byte signature and the chunk header).
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

#[test]
fn the_report_preview_shows_input_and_result_side_by_side() {
    let job = Job::with_config(&format!(
        "{CONFIG}[report]\npreview = \"out/preview.png\"\npreview_view = \"front\"\n"
    ));
    let report = job.run_ok(&[]);
    let preview = job.path("out/preview.png");
    assert_eq!(report["preview"].as_str().map(PathBuf::from), Some(preview.clone()));
    let first = fs::read(&preview).unwrap();
    let (w, h) = png_size(&first);
    assert_eq!(h, 800);
    assert!(w > 2 * 800 - 1, "two 800-pixel panels side by side, got {w}x{h}");

    // A warm rerun (every stage from the cache) still draws it, from the cached clean stage,
    // and draws it identically.
    fs::remove_file(&preview).unwrap();
    let report = job.run_ok(&[]);
    assert_eq!(
        statuses(&report),
        st(&["uncached", "hit", "skipped", "skipped", "hit", "skipped", "uncached"])
    );
    assert_eq!(fs::read(&preview).unwrap(), first);

    // --until stops before the write stage: no preview, none reported.
    fs::remove_file(&preview).unwrap();
    let report = job.run_ok(&["--until", "upsample"]);
    assert!(report["preview"].is_null());
    assert!(!preview.exists());

    let job = Job::with_config(&format!(
        "{CONFIG}[report]\npreview = \"out/preview.jpg\"\npreview_view = \"sideways\"\n"
    ));
    let err = error_of(&job, &[]);
    assert!(err.contains("report.preview_view: unknown view \"sideways\""), "{err}");
    assert!(err.contains("report.preview: out/preview.jpg is not a .png file"), "{err}");
}
