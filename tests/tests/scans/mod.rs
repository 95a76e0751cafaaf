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
