//! What the workspace's tests and benchmarks do when the shared test meshes
//! (`../shared/meshes`) are absent, as in a user's fresh clone.

use std::path::Path;

/// The environment variable that makes a missing shared mesh a failure: CI sets it, since the
/// folder is always there, so a test that needs the meshes cannot pass vacuously.
pub const REQUIRED_VAR: &str = "CUBIST_REQUIRE_SHARED_MESHES";

/// Reports that `path` (a shared mesh, or their folder) is absent: a note on standard error,
/// after which the caller skips; a panic when [`REQUIRED_VAR`] is set.
///
/// # Panics
/// When [`REQUIRED_VAR`] is set.
pub fn absent(path: &Path) {
    assert!(
        std::env::var_os(REQUIRED_VAR).is_none(),
        "{} is absent, and {REQUIRED_VAR} says the shared meshes are required",
        path.display()
    );
    eprintln!("note: {} is absent; skipping", path.display());
}
