//! One module per subcommand: its clap `Args` and its `run`.

pub mod batch;
pub mod cache;
pub mod convert;
pub mod decimate;
pub mod info;
pub mod render;
pub mod run;
pub mod study;
pub mod stylize;
pub mod upsample;

/// Cleans `mesh` (read from `path`) before a stage that needs a clean mesh, saying on standard
/// error what changed and that `what_follows` is numbered as the cleaned mesh.
pub(crate) fn clean_for_stage(
    mesh: &cubist_mesh::TriMesh,
    path: &std::path::Path,
    what_follows: &str,
    ctx: &crate::progress::Context,
) -> cubist_mesh::TriMesh {
    let cleaned = cubist_mesh::clean(mesh, &cubist_mesh::CleanParams::default());
    if !cleaned.report.is_noop() && !ctx.quiet {
        let r = &cleaned.report;
        eprintln!(
            "cleaned {}: {} degenerate faces, {} duplicate faces, {} unreferenced vertices removed \
             ({what_follows} is numbered as the cleaned mesh)",
            path.display(),
            r.degenerate_faces,
            r.duplicate_faces,
            r.unreferenced_vertices
        );
    }
    cleaned.mesh
}

/// Reads a mesh that a command needs faces of, to `action` them.
pub(crate) fn read_surface(
    path: &std::path::Path,
    action: &'static str,
) -> anyhow::Result<cubist_mesh::TriMesh> {
    let mesh = cubist_io::read_mesh(path)?;
    cubist_io::require_faces(&mesh, path, action)?;
    Ok(mesh)
}

/// Fails when `--strict` was given and the run produced warnings (already printed).
pub(crate) fn fail_if_strict(strict: bool, warnings: &[String]) -> anyhow::Result<()> {
    if strict && !warnings.is_empty() {
        anyhow::bail!(
            "--strict: the result is suspect ({} warning{}), so nothing was written",
            warnings.len(),
            if warnings.len() == 1 { "" } else { "s" }
        );
    }
    Ok(())
}

/// Writes a JSON report atomically (the `--report FILE` of every subcommand).
pub(crate) fn write_report<T: serde::Serialize>(path: &std::path::Path, report: &T) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let text = serde_json::to_vec_pretty(report)?;
    cubist_io::write_atomically(path, |w| std::io::Write::write_all(w, &text))
        .with_context(|| format!("writing the report {}", path.display()))
}
