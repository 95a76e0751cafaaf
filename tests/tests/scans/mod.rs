//! A small collection of scans for the batch tests: procedural meshes of different sizes
//! (and, when present, a few shared meshes), with a batch config over them.
#![allow(clippy::unwrap_used)]
#![allow(dead_code)]

use std::fs;
use std::path::{Path, PathBuf};

/// Fast settings: decimate to 200 faces, few stylization iterations.
pub const SETTINGS: &str = "[decimate]\ntarget_faces = 200\n[stylize]\nlambda = 0.2\nmax_iterations = 30\n";

/// Writes `n` procedural scans (PLY and OBJ, 320 to 5,120 faces) under `dir/scans/`, plus the
/// shared `spot.obj` and `fandisk.obj` when `shared` and present; returns the scan names.
pub fn write_scans(dir: &Path, n: usize, shared: bool) -> Vec<String> {
    let mut names = Vec::new();
    for i in 0..n {
        let mesh = match i % 4 {
            0 => cubist_mesh::shapes::icosphere(2 + i % 3),
            1 => cubist_mesh::shapes::pebble(2 + i % 2),
            2 => cubist_mesh::shapes::torus(16 + 4 * i, 8, 1.0, 0.3),
            _ => cubist_mesh::shapes::cube(4 + i),
        };
        let ext = if i % 3 == 2 { "obj" } else { "ply" };
        let name = format!("scans/{}/s{i:02}.{ext}", if i % 2 == 0 { "even" } else { "odd" });
        let path = dir.join(&name);
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        cubist_io::write_mesh(&path, &mesh, &Default::default()).unwrap();
        names.push(name);
    }
    if shared {
        for m in ["spot.obj", "fandisk.obj"] {
            let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/meshes").join(m);
            if p.exists() {
                let name = format!("scans/shared/{m}");
                fs::create_dir_all(dir.join("scans/shared")).unwrap();
                fs::copy(&p, dir.join(&name)).unwrap();
                names.push(name);
            } else {
                cubist_mesh::shared_meshes::absent(&p);
            }
        }
    }
    names.sort();
    names
}

/// `dir/batch.toml`: every scan under `scans/` by glob, with [`SETTINGS`] and `extra`.
pub fn write_config(dir: &Path, extra: &str) -> PathBuf {
    let text = format!("[input]\nglob = \"scans/**/*.*\"\n{extra}{SETTINGS}");
    let p = dir.join("batch.toml");
    fs::write(&p, text).unwrap();
    p
}

/// The output of scan `name` with the default template.
pub fn output_of(dir: &Path, name: &str) -> PathBuf {
    let stem = Path::new(name).file_stem().unwrap().to_string_lossy().into_owned();
    dir.join("out").join(format!("{stem}-cubic.ply"))
}

/// Every file under `dir` (recursively), relative, sorted.
pub fn files_under(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    out
}

/// A scan large enough that its output write (ASCII) spans many flushes of the writer's
/// 1 MiB buffer, so a kill can be aimed at the middle of it: an icosphere of 327,680 faces,
/// about 20 MB as an ASCII PLY.
pub fn write_big_scan(dir: &Path) -> String {
    let name = "scans/big.ply".to_owned();
    fs::create_dir_all(dir.join("scans")).unwrap();
    cubist_io::write_mesh(&dir.join(&name), &cubist_mesh::shapes::icosphere(7), &Default::default()).unwrap();
    name
}

/// Config text that makes the outputs ASCII, so writing one is many small records.
pub const ASCII_OUTPUT: &str = "[output]\nencoding = \"ascii\"\n";

/// Size a temporary output reaches only once the writer has flushed its buffer at least once
/// and is still writing (the buffer is 1 MiB): the write is then certainly under way.
const MID_WRITE_BYTES: u64 = 1 << 20;

/// A temporary file of a write in progress, and the process writing it.
pub struct WriteInProgress {
    /// The temporary file.
    pub path: PathBuf,
    /// The writer's process id, from the temporary's name (`.cubist-HOST-PID-RANDOM.tmp`).
    pub pid: u32,
}

/// The writer's process id in a temporary's name, or `None` for another kind of file.
pub fn writer_pid(file_name: &str) -> Option<u32> {
    let inner = file_name.strip_prefix(".cubist-")?.strip_suffix(".tmp")?;
    let mut parts = inner.rsplitn(3, '-');
    let _random = parts.next()?;
    parts.next()?.parse().ok()
}

/// Polls `dir` until a temporary file there holds at least [`MID_WRITE_BYTES`], and freezes
/// its writer with SIGSTOP before returning, so the write is still in progress when the caller
/// kills it. `None` when `finished()` says the run ended first, or after `timeout`.
pub fn freeze_mid_write(
    dir: &Path,
    timeout: std::time::Duration,
    mut finished: impl FnMut() -> bool,
) -> Option<WriteInProgress> {
    let start = std::time::Instant::now();
    while start.elapsed() < timeout {
        for e in fs::read_dir(dir).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(pid) = writer_pid(&name) else { continue };
            if e.metadata().is_ok_and(|m| m.len() >= MID_WRITE_BYTES) {
                signal(&pid.to_string(), "STOP");
                let path = e.path();
                // Frozen before the rename: the temporary is still there.
                if path.exists() {
                    return Some(WriteInProgress { path, pid });
                }
                signal(&pid.to_string(), "CONT");
            }
        }
        if finished() {
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    None
}

/// Waits until process `pid` has ended (gone, or a zombie nobody reaps), at most a minute.
pub fn wait_gone(pid: u32) {
    for _ in 0..6000 {
        match fs::read_to_string(format!("/proc/{pid}/stat")) {
            Err(_) => return,
            Ok(stat) if stat.rsplit(')').next().is_some_and(|rest| rest.trim_start().starts_with('Z')) => {
                return;
            }
            Ok(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
        }
    }
    panic!("process {pid} outlived SIGKILL by a minute");
}

/// Sends `SIGNAL` to `target` (a pid, or `-PGID` for a process group) with kill(1).
pub fn signal(target: &str, signal: &str) {
    let status = std::process::Command::new("kill").arg(format!("-{signal}")).arg("--").arg(target).status();
    assert!(status.is_ok_and(|s| s.success()), "kill -{signal} {target} failed");
}

/// Size of a cache entry's header; its payload length is the u64 at [`ENTRY_LENGTH_AT`].
const ENTRY_HEADER_BYTES: u64 = 104;
const ENTRY_LENGTH_AT: usize = 64;

/// Asserts that nothing half-written is in place under `dir`: every mesh under `out/` is
/// byte-identical to the file of the same name under `reference` (outputs are deterministic),
/// and every cache entry is whole (its magic, and the payload length its header promises, which
/// a truncated write cannot match; entries hold the stage's timings, so they are not compared
/// byte for byte).
pub fn assert_only_whole_files(dir: &Path, reference: &Path) {
    for f in files_under(&dir.join("out")) {
        let file = Path::new(&f).file_name().unwrap().to_string_lossy().into_owned();
        if writer_pid(&file).is_some() || !f.ends_with(".ply") {
            continue;
        }
        let got = fs::read(dir.join("out").join(&f)).unwrap();
        let want = fs::read(reference.join("out").join(&f))
            .unwrap_or_else(|_| panic!("out/{f} is not in the uninterrupted run"));
        assert!(got == want, "out/{f}: a partial or different file under its final name");
    }
    for f in files_under(&dir.join(".cubist-cache")).into_iter().filter(|f| f.ends_with(".entry")) {
        let bytes = fs::read(dir.join(".cubist-cache").join(&f)).unwrap();
        assert!(bytes.len() as u64 >= ENTRY_HEADER_BYTES && bytes.starts_with(b"CUBCACHE"), "{f}: no header");
        let at = ENTRY_LENGTH_AT;
        let promised = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
        assert_eq!(promised + ENTRY_HEADER_BYTES, bytes.len() as u64, "{f}: a partial cache entry in place");
    }
}

/// The temporaries left anywhere under `dir`.
pub fn temporaries_under(dir: &Path) -> Vec<String> {
    files_under(dir)
        .into_iter()
        .filter(|f| writer_pid(Path::new(f).file_name().unwrap().to_str().unwrap()).is_some())
        .collect()
}
