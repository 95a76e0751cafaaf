//! Nothing a user owns is clobbered and nothing wrong passes silently: each test reproduces a
//! way a command used to destroy a file or accept garbage with exit status 0, and asserts the
//! exit status, the message (naming the file or key) and that the victim's bytes are unchanged.

// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;
mod scans;

use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

use common::{run, stderr, stdout};

/// A folder with a small scan (`scan.ply`, 1,280 faces) and a pipeline config on it.
struct Scene {
    dir: tempfile::TempDir,
}

impl Scene {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cubist_mesh::shapes::pebble(3);
        cubist_io::write_mesh(&dir.path().join("scan.ply"), &mesh, &Default::default()).unwrap();
        let s = Self { dir };
        s.write(
            "job.toml",
            "[input]\npath = \"scan.ply\"\n[output]\npath = \"out.ply\"\n[decimate]\ntarget_faces = 300\n",
        );
        s
    }

    fn p(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn s(&self, name: &str) -> String {
        self.p(name).display().to_string()
    }

    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.p(name), text).unwrap();
    }

    fn bytes(&self, name: &str) -> Vec<u8> {
        std::fs::read(self.p(name)).unwrap()
    }

    /// Runs `cubist ARGS` where `@name` stands for a file of the scene.
    fn run(&self, args: &[&str]) -> Output {
        let args: Vec<String> =
            args.iter().map(|a| a.strip_prefix('@').map_or_else(|| (*a).to_owned(), |n| self.s(n))).collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        run(&refs)
    }

    /// Names of the scene's files that are temporaries of unfinished writes, at any depth.
    fn temporaries(&self) -> Vec<PathBuf> {
        fn walk(d: &Path, out: &mut Vec<PathBuf>) {
            for e in std::fs::read_dir(d).unwrap().flatten() {
                let p = e.path();
                if e.file_type().unwrap().is_dir() {
                    walk(&p, out);
                } else if e.file_name().to_string_lossy().starts_with(".cubist-") {
                    out.push(p);
                }
            }
        }
        let mut out = Vec::new();
        walk(self.dir.path(), &mut out);
        out
    }
}

/// Asserts a failure with exit status 1 whose message contains every `needle`.
#[track_caller]
fn fails_with(o: &Output, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "expected exit 1, got {:?}: {e}", o.status);
    for n in needles {
        assert!(e.contains(n), "expected {n:?} in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn no_command_writes_over_a_file_it_reads_or_another_it_writes() {
    let s = Scene::new();
    let scan = s.bytes("scan.ply");
    let refused = [
        vec!["run", "@job.toml", "--report", "@scan.ply"],
        vec!["decimate", "@scan.ply", "@scan.ply", "--faces", "100"],
        vec!["decimate", "@scan.ply", "@x.ply", "--faces", "100", "--history", "@scan.ply"],
        vec!["decimate", "@scan.ply", "@x.ply", "--faces", "100", "--report", "@x.ply"],
        vec!["decimate", "@scan.ply", "@x.ply", "--faces", "100", "--report", "@scan.ply"],
        vec!["stylize", "@scan.ply", "@./scan.ply"],
        vec!["stylize", "@scan.ply", "@x.ply", "--report", "@scan.ply"],
        vec!["convert", "@scan.ply", "@sub/../scan.ply"],
    ];
    std::fs::create_dir(s.p("sub")).unwrap();
    for args in &refused {
        let o = s.run(args);
        fails_with(&o, &["refusing to write"]);
        assert_eq!(s.bytes("scan.ply"), scan, "{args:?} changed the scan");
        assert!(!s.p("x.ply").exists(), "{args:?} wrote an output before refusing");
    }
    // Through a symlink and a hard link, and `[report] path` in the config.
    std::os::unix::fs::symlink(s.p("scan.ply"), s.p("link.png")).unwrap();
    fails_with(&s.run(&["render", "@scan.ply", "@link.png"]), &["refusing to write the image over the mesh"]);
    std::fs::hard_link(s.p("scan.ply"), s.p("hard.ply")).unwrap();
    fails_with(&s.run(&["convert", "@scan.ply", "@hard.ply"]), &["over the input mesh"]);
    s.write("r.toml", "[input]\npath = \"scan.ply\"\n[report]\npath = \"scan.ply\"\n");
    fails_with(
        &s.run(&["run", "@r.toml"]),
        &["report.path", "refusing to write the report over the input mesh"],
    );
    s.write(
        "r.toml",
        "[input]\npath = \"scan.ply\"\n[output]\npath = \"o.ply\"\n[report]\npreview = \"o.ply\"\n",
    );
    fails_with(&s.run(&["run", "@r.toml"]), &["is not a .png file"]);
    assert_eq!(s.bytes("scan.ply"), scan);
    assert!(!s.p("out.ply").exists() && !s.p("o.ply").exists());
}

#[test]
fn render_writes_png_only_and_makes_missing_folders() {
    let s = Scene::new();
    fails_with(&s.run(&["render", "@scan.ply", "@x.jpg"]), &["x.jpg", "PNG images only"]);
    assert!(!s.p("x.jpg").exists());
    let o = s.run(&["render", "@scan.ply", "@a/b/x.png", "--size", "32x32"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(s.bytes("a/b/x.png").starts_with(b"\x89PNG"));
}

#[test]
fn a_bad_report_path_is_caught_before_the_work() {
    let s = Scene::new();
    // A folder below a file cannot be made: refused before the mesh is written.
    fails_with(&s.run(&["run", "@job.toml", "--report", "@scan.ply/r.json"]), &["scan.ply", "cannot create"]);
    assert!(!s.p("out.ply").exists(), "the output was written before the report failed");
    fails_with(
        &s.run(&["decimate", "@scan.ply", "@x.ply", "--faces", "100", "--report", "@scan.ply/r.json"]),
        &["cannot create"],
    );
    assert!(!s.p("x.ply").exists());
}

#[test]
fn cache_clear_never_follows_a_link_out_of_the_cache() {
    let s = Scene::new();
    let o = s.run(&["run", "@job.toml", "--until", "decimate"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A user's folder, linked into the cache as a stage folder, holding files named like entries.
    std::fs::create_dir(s.p("precious")).unwrap();
    let victim = format!("{}.entry", "ab".repeat(32));
    s.write(&format!("precious/{victim}"), "mine");
    s.write("precious/.tmp-old", "mine too");
    let cache = s.p(".cubist-cache");
    std::fs::remove_dir_all(cache.join("stylize")).ok();
    std::os::unix::fs::symlink(s.p("precious"), cache.join("stylize")).unwrap();
    let o = s.run(&["cache", "clear", "--dir", &cache.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(s.bytes(&format!("precious/{victim}")), b"mine");
    assert_eq!(s.bytes("precious/.tmp-old"), b"mine too");
    assert!(!cache.join("decimate").exists(), "the real entries are cleared");
    // A cache that does not exist is an error, not an empty listing.
    fails_with(&s.run(&["cache", "ls", "--dir", "@missing"]), &["missing: no cache there"]);
}

#[test]
fn a_mesh_without_faces_is_refused_by_every_command_that_needs_faces() {
    let s = Scene::new();
    s.write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for (args, action) in [
        (vec!["decimate", "@points.obj", "@x.ply", "--faces", "10"], "nothing to decimate"),
        (vec!["stylize", "@points.obj", "@x.ply"], "nothing to stylize"),
        (vec!["convert", "@points.obj", "@x.ply"], "--keep-points"),
        (vec!["render", "@points.obj", "@x.png"], "nothing to draw"),
    ] {
        fails_with(&s.run(&args), &["points.obj", "has no faces", action]);
        assert!(!s.p("x.ply").exists() && !s.p("x.png").exists(), "{args:?}");
    }
    let o = s.run(&["convert", "@points.obj", "@x.ply", "--keep-points"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = s.run(&["info", "@points.obj"]);
    assert!(o.status.success(), "info reports it: {}", stderr(&o));
    s.write("p.toml", "[input]\npath = \"points.obj\"\n[decimate]\ntarget_ratio = 0.5\n");
    fails_with(&s.run(&["run", "@p.toml"]), &["points.obj", "has no faces"]);
    assert!(!s.p(".cubist-cache").exists(), "nothing is cached for it");
}

#[test]
fn bytes_that_are_not_an_obj_are_refused() {
    let s = Scene::new();
    std::fs::copy(s.p("scan.ply"), s.p("renamed.obj")).unwrap();
    let mut garbage = vec![0u8; 4096];
    let mut x = 0x2545_f491_4f6c_dd1du64;
    for b in &mut garbage {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = x as u8;
    }
    std::fs::write(s.p("random.obj"), &garbage).unwrap();
    for name in ["renamed.obj", "random.obj"] {
        for args in [vec!["convert", &format!("@{name}"), "@x.ply"], vec!["info", &format!("@{name}")]] {
            fails_with(&s.run(&args), &[name, "line "]);
        }
        assert!(!s.p("x.ply").exists());
    }
}

/// Runs a command that must fail within a few seconds (no hang, no unbounded read).
#[track_caller]
fn fails_soon(s: &Scene, args: &[&str], needle: &str) {
    let args: Vec<String> =
        args.iter().map(|a| a.strip_prefix('@').map_or_else(|| (*a).to_owned(), |n| s.s(n))).collect();
    let mut child = common::cubist()
        .args(&args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(20) {
            child.kill().unwrap();
            panic!("{args:?} hangs");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    fails_with(&child.wait_with_output().unwrap(), &[needle]);
}

#[test]
fn fifos_and_devices_are_refused_by_every_command() {
    let s = Scene::new();
    let made = std::process::Command::new("mkfifo").arg(s.p("fifo.obj")).status();
    if !made.is_ok_and(|st| st.success()) {
        eprintln!("note: mkfifo is unavailable; skipping");
        return;
    }
    std::os::unix::fs::symlink("/dev/zero", s.p("zero.obj")).unwrap();
    for name in ["fifo.obj", "zero.obj"] {
        let at = format!("@{name}");
        fails_soon(&s, &["info", &at], "not a regular file");
        fails_soon(&s, &["convert", &at, "@x.ply"], "not a regular file");
        fails_soon(&s, &["decimate", &at, "@x.ply", "--faces", "10"], "not a regular file");
        fails_soon(&s, &["stylize", "@scan.ply", "@x.ply", "--labels", &at], "not a regular file");
        fails_soon(
            &s,
            &["upsample", "--history", &at, "--coarse-deformed", "@scan.ply", "@x.ply"],
            "not a regular file",
        );
        s.write("z.toml", &format!("[input]\npath = \"{name}\"\n"));
        fails_soon(&s, &["run", "@z.toml"], "not a file");
    }
    let fifo_config = s.p("fifo.toml");
    std::process::Command::new("mkfifo").arg(&fifo_config).status().unwrap();
    fails_soon(&s, &["run", "@fifo.toml"], "not a regular file");
}

#[test]
fn a_run_that_does_not_converge_warns_and_strict_fails() {
    let s = Scene::new();
    s.write("few.toml", "max_iterations = 2\n");
    let o = s.run(&["stylize", "@scan.ply", "@x.ply", "--config", "@few.toml", "--report", "@r.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: ") && stderr(&o).contains("did not converge"), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&s.bytes("r.json")).unwrap();
    assert!(r["warnings"][0].as_str().unwrap().contains("max_iterations = 2"), "{r}");
    let o = s.run(&["stylize", "@scan.ply", "@y.ply", "--config", "@few.toml", "--strict"]);
    fails_with(&o, &["did not converge", "--strict"]);
    assert!(!s.p("y.ply").exists(), "--strict writes nothing");

    // The pipeline: the warning is in the report, and a cache hit warns again.
    let o = s.run(&["run", "@job.toml", "--set", "stylize.max_iterations=2", "--report", "@run.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&s.bytes("run.json")).unwrap();
    assert!(
        r["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("did not converge")),
        "{r}"
    );
    let o = s.run(&["run", "@job.toml", "--set", "stylize.max_iterations=2", "--strict"]);
    fails_with(&o, &["stylize stage", "did not converge"]);

    // Values that cannot be meant are refused, above the useful range warned about.
    let o = s.run(&["stylize", "@scan.ply", "@x.ply", "--lambda", "-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("lambda must be finite and >= 0"), "{}", stderr(&o));
    let o = s.run(&["stylize", "@scan.ply", "@x.ply", "--lambda", "1e6", "--config", "@few.toml"]);
    assert!(stderr(&o).contains("lambda 1000000 is above 2"), "{}", stderr(&o));
}

#[test]
fn a_triangle_soup_is_diagnosed_and_the_pipeline_stops_before_stylizing_it() {
    let s = Scene::new();
    // STL stores every triangle with its own corners: a soup.
    let o = s.run(&["convert", "@scan.ply", "@soup.stl"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = s.run(&["decimate", "@soup.stl", "@x.ply", "--faces", "100"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("above its target of 100") && e.contains("triangle soup") && e.contains("weld"),
        "{e}"
    );
    fails_with(&s.run(&["decimate", "@soup.stl", "@y.ply", "--faces", "100", "--strict"]), &["--strict"]);

    s.write(
        "soup.toml",
        "[input]\npath = \"soup.stl\"\n[output]\npath = \"o.ply\"\n[decimate]\ntarget_faces = 100\n",
    );
    let o = s.run(&["run", "@soup.toml"]);
    fails_with(&o, &["triangle soup", "missed_target"]);
    assert!(!s.p("o.ply").exists());
    let o = s.run(&["run", "@soup.toml", "--set", "clean.weld=\"exact\""]);
    assert!(o.status.success(), "welded, it decimates: {}", stderr(&o));
    let o = s.run(&["run", "@soup.toml", "--set", "checks.missed_target=\"continue\"", "--until", "stylize"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: "), "{}", stderr(&o));
}

#[test]
fn targets_at_the_edges_have_one_documented_behaviour() {
    let s = Scene::new();
    fails_with(&s.run(&["decimate", "@scan.ply", "@x.ply", "--faces", "0"]), &["target_faces"]);
    fails_with(&s.run(&["run", "@job.toml", "--set", "decimate.target_faces=0"]), &["decimate.target_faces"]);
    // Below what a closed surface can reach: a tetrahedron, with a warning that says why.
    let o = s.run(&["decimate", "@scan.ply", "@x.ply", "--faces", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("above its target of 3") && stderr(&o).contains("fewer than 4 faces"),
        "{}",
        stderr(&o)
    );
    // At or above the input: the input is kept, with a note, in both commands.
    let o = s.run(&["decimate", "@scan.ply", "@y.ply", "--faces", "5000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("kept as it is"), "{}", stderr(&o));
    let o = s.run(&["run", "@job.toml", "--set", "decimate.target_faces=5000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("kept as they are"), "{}", stderr(&o));
}

#[test]
fn config_problems_are_all_reported_once_each() {
    let s = Scene::new();
    s.write(
        "bad.toml",
        "[input]\npath = \"scan.ply\"\n[decimate]\ntarget_facez = 3\n[stylize]\nlambda = \"x\"\n[upsample]\nrefine = 1\n",
    );
    let o = s.run(&["run", "@bad.toml"]);
    fails_with(&o, &["3 problems", "target_facez", "stylize.lambda", "refine"]);
    s.write("e.toml", "[input]\npath = \"scan.ply\"\n[cache]\ndir = \"\"\n");
    fails_with(&s.run(&["run", "@e.toml"]), &["cache.dir: is empty"]);
    s.write("f.toml", "[input]\npath = \"scan.ply\"\n[cache]\ndir = \"scan.ply\"\n");
    let o = s.run(&["run", "@f.toml"]);
    fails_with(&o, &["cache.dir", "is a file, not a directory"]);
    assert_eq!(stderr(&o).matches("scan.ply is a file").count(), 1, "{}", stderr(&o));
    // The operating system's cause once, not twice.
    std::fs::create_dir(s.p("dir.ply")).unwrap();
    for args in [vec!["info", "@dir.ply"], vec!["convert", "@scan.ply", "@dir.ply"]] {
        let o = s.run(&args);
        assert_eq!(stderr(&o).to_lowercase().matches("is a directory").count(), 1, "{}", stderr(&o));
    }
}

#[test]
fn human_text_goes_to_stderr_and_off_a_terminal_each_stage_prints_a_line() {
    let s = Scene::new();
    let o = s.run(&["run", "@job.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), "", "the table is human text");
    let e = stderr(&o);
    for stage in ["load", "clean", "decimate", "stylize", "upsample", "write"] {
        assert!(e.lines().any(|l| l.trim_start().starts_with(stage)), "no line for {stage}: {e}");
    }
    let o = s.run(&["--help"]);
    assert!(stdout(&o).contains("Exit status: 0 success, 1 failure"), "{}", stdout(&o));
    let o = s.run(&["decimate", "--help"]);
    assert!(stdout(&o).contains("2 usage error"), "{}", stdout(&o));
    let o = s.run(&["decimate", "--bogus"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_study_writes_each_combination_under_its_own_name() {
    let s = Scene::new();
    s.write(
        "base.toml",
        "[input]\npath = \"scan.ply\"\n[output]\npath = \"base.ply\"\n[decimate]\ntarget_faces = 300\n[report]\npreview = \"base.png\"\n",
    );
    s.write("base.png", "the base config's own preview");
    s.write(
        "study.toml",
        "base = \"base.toml\"\nrepeat = 1\nout = \"res\"\n[sweep]\n\"stylize.lambda\" = [0.1, 0.3]\n",
    );
    let o = s.run(&["study", "@study.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(s.bytes("base.png"), b"the base config's own preview");
    let a = s.bytes("res/previews/combination-0.png");
    let b = s.bytes("res/previews/combination-1.png");
    assert!(a.starts_with(b"\x89PNG") && a != b);
}

/// Starts `args`, waits until a temporary file of a write appears anywhere in the scene, lets
/// the write go on for `delay`, then kills the process with SIGKILL. Returns whether it was
/// killed while still running (rather than having finished first).
fn kill_mid_write(s: &Scene, args: &[&str], delay: Duration) -> bool {
    let args: Vec<String> =
        args.iter().map(|a| a.strip_prefix('@').map_or_else(|| (*a).to_owned(), |n| s.s(n))).collect();
    let mut child = common::cubist().args(&args).stderr(std::process::Stdio::null()).spawn().unwrap();
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(60) && child.try_wait().unwrap().is_none() {
        if !s.temporaries().is_empty() {
            std::thread::sleep(delay);
            break;
        }
    }
    let running = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    let _ = child.wait();
    running
}

#[test]
fn a_killed_write_leaves_nothing_a_rerun_does_not_remove() {
    let s = Scene::new();
    // A 330k-face mesh written as ascii OBJ: a write long enough to be killed in.
    cubist_io::write_mesh(&s.p("big.ply"), &cubist_mesh::shapes::pebble(7), &Default::default()).unwrap();
    let o = s.run(&["convert", "@big.ply", "@reference.obj"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let reference = s.bytes("reference.obj");
    // Frozen once its temporary holds a megabyte (flushed at least once, not yet renamed),
    // then killed: the kill lands inside the write, whatever the host's load.
    let mut child = common::cubist()
        .args(["convert", &s.s("big.ply"), &s.s("out.obj")])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let frozen = scans::freeze_mid_write(s.dir.path(), Duration::from_secs(120), || {
        child.try_wait().unwrap().is_some()
    })
    .expect("the write was seen in progress");
    assert_eq!(frozen.pid, child.id());
    let _ = child.kill();
    let _ = child.wait();
    assert!(frozen.path.exists(), "the killed writer's temporary stays behind");
    assert!(!s.p("out.obj").exists(), "a killed write never leaves a final name");
    let o = s.run(&["convert", "@big.ply", "@out.obj"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(s.bytes("out.obj"), reference);
    assert_eq!(s.temporaries(), Vec::<PathBuf>::new(), "the rerun removed the dead writers' temporaries");

    // The pipeline's cache entries: kill a cold run while it writes them, then rerun.
    s.write(
        "big.toml",
        "[input]\npath = \"big.ply\"\n[output]\npath = \"big-out.ply\"\n[decimate]\ntarget_faces = 2000\n",
    );
    let o = s.run(&[
        "run",
        "@big.toml",
        "--set",
        "cache.dir=\"ref-cache\"",
        "--set",
        "output.path=\"big-ref.ply\"",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = s.temporaries();
    assert!(before.is_empty(), "{before:?}");
    for delay_ms in [0, 20] {
        kill_mid_write(&s, &["run", "@big.toml"], Duration::from_millis(delay_ms));
    }
    let o = s.run(&["run", "@big.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(s.bytes("big-out.ply"), s.bytes("big-ref.ply"));
    assert_eq!(s.temporaries(), Vec::<PathBuf>::new());
}
