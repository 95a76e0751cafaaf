//! Shared helpers for the end-to-end tests (included with `mod common;`).
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The command line under test.
pub fn cubist() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cubist-e2e-cli"))
}

/// Runs `cubist ARGS` and returns its output.
pub fn run(args: &[&str]) -> Output {
    cubist().args(args).output().expect("the test binary runs")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `../shared/meshes/NAME` relative to the workspace root, or `None` (with a note) when the
/// shared folder is absent, as in a user's fresh clone.
pub fn shared_mesh(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/meshes").join(name);
    if p.exists() {
        Some(p)
    } else {
        cubist_mesh::shared_meshes::absent(&p);
        None
    }
}

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}
