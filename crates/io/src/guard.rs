//! [`FilePlan`]: the files one command reads and writes, checked before any work starts, so
//! that no command ever writes over a file it reads or over another file it writes.
//!
//! Two paths name the same file when they resolve to the same place (through `..`, `.` and
//! symlinks) or, for files that exist, when they are the same inode (hard links). A write goes
//! through [`crate::write_atomically`], which renames over the target: a symlinked output would
//! leave its target alone, but refusing it anyway keeps the rule simple to state.

use std::path::{Component, Path, PathBuf};

use crate::Error;

/// The files one command reads and the files it writes, each with its role in messages
/// (`"input mesh"`, `"report"`).
///
/// ```
/// use cubist_io::FilePlan;
/// let dir = tempfile::tempdir()?;
/// let scan = dir.path().join("scan.ply");
/// std::fs::write(&scan, b"ply")?;
/// let plan = FilePlan::new().reads("input mesh", &scan).writes("report", dir.path().join("./scan.ply"));
/// let err = plan.check().unwrap_err().to_string();
/// assert!(err.contains("refusing to write the report over the input mesh"), "{err}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct FilePlan {
    reads: Vec<(String, PathBuf)>,
    writes: Vec<(String, PathBuf)>,
}

/// Where a path leads: its inode when the file exists, and its resolved absolute path.
struct Resolved {
    inode: Option<(u64, u64)>,
    path: PathBuf,
}

impl FilePlan {
    /// An empty plan.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file the command reads.
    #[must_use]
    pub fn reads(mut self, role: impl Into<String>, path: impl AsRef<Path>) -> Self {
        self.reads.push((role.into(), path.as_ref().to_path_buf()));
        self
    }

    /// Adds a file the command writes.
    #[must_use]
    pub fn writes(mut self, role: impl Into<String>, path: impl AsRef<Path>) -> Self {
        self.writes.push((role.into(), path.as_ref().to_path_buf()));
        self
    }

    /// Adds a file the command writes, if there is one.
    #[must_use]
    pub fn writes_opt(self, role: impl Into<String>, path: Option<impl AsRef<Path>>) -> Self {
        match path {
            Some(p) => self.writes(role, p),
            None => self,
        }
    }

    /// The files written, with their roles.
    pub fn outputs(&self) -> impl Iterator<Item = (&str, &Path)> {
        self.writes.iter().map(|(r, p)| (r.as_str(), p.as_path()))
    }

    /// Every conflict: an output that is one of the inputs, an output named twice, an output
    /// that is an existing directory. Empty when the plan is safe.
    pub fn conflicts(&self) -> Vec<Error> {
        let reads: Vec<Resolved> = self.reads.iter().map(|(_, p)| resolve(p)).collect();
        let writes: Vec<Resolved> = self.writes.iter().map(|(_, p)| resolve(p)).collect();
        let mut out = Vec::new();
        for (i, (role, path)) in self.writes.iter().enumerate() {
            if path.is_dir() {
                out.push(Error::Io {
                    path: path.clone(),
                    action: format_action(role),
                    source: std::io::Error::from(std::io::ErrorKind::IsADirectory),
                });
                continue;
            }
            let clash = reads
                .iter()
                .zip(&self.reads)
                .chain(writes[..i].iter().zip(&self.writes[..i]))
                .find(|(r, _)| same_file(r, &writes[i]));
            if let Some((_, (other_role, other))) = clash {
                out.push(Error::Clobber {
                    path: path.clone(),
                    role: role.clone(),
                    other_role: other_role.clone(),
                    other: other.clone(),
                });
            }
        }
        out
    }

    /// The first conflict, if any (see [`FilePlan::conflicts`]).
    ///
    /// # Errors
    /// [`Error::Clobber`] naming both files and their roles, or [`Error::Io`] for an output
    /// that is a directory.
    pub fn check(&self) -> Result<(), Error> {
        match self.conflicts().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// [`FilePlan::check`], then makes every output writable before the work starts: creates
    /// missing directories above each output, checks that a file can be created there, and
    /// removes temporary files that killed processes left in those directories (see
    /// [`crate::remove_stale_temporaries`]).
    ///
    /// # Errors
    /// The first conflict, or [`Error::Io`] naming the directory that cannot be made or written.
    pub fn prepare(&self) -> Result<(), Error> {
        self.check()?;
        let mut seen: Vec<PathBuf> = Vec::new();
        for (_, path) in &self.writes {
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if seen.contains(&dir) {
                continue;
            }
            std::fs::create_dir_all(&dir).map_err(|source| Error::Io {
                path: dir.clone(),
                action: "create the directory",
                source,
            })?;
            tempfile::Builder::new().prefix(".cubist-probe-").tempfile_in(&dir).map_err(|source| {
                Error::Io { path: dir.clone(), action: "write into the directory", source }
            })?;
            // Best effort: a directory we cannot list still takes the new files.
            let _ = crate::remove_stale_temporaries(&dir);
            seen.push(dir);
        }
        Ok(())
    }
}

/// `write the report`: the action of an [`Error::Io`] for an output that is a directory. The
/// action is `&'static str`, so the common roles are spelled out and the rest share a word.
fn format_action(role: &str) -> &'static str {
    match role {
        "output mesh" => "write the output mesh",
        "report" => "write the report",
        "history" => "write the history",
        "preview" => "write the preview",
        _ => "write",
    }
}

fn same_file(a: &Resolved, b: &Resolved) -> bool {
    matches!((a.inode, b.inode), (Some(x), Some(y)) if x == y) || a.path == b.path
}

fn resolve(path: &Path) -> Resolved {
    let inode = inode(path);
    if let Ok(p) = std::fs::canonicalize(path) {
        return Resolved { inode, path: p };
    }
    // A file that does not exist yet: resolve the part that exists (symlinks included), then
    // apply the rest lexically, dropping `.` and popping at `..`.
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    let mut exists = true;
    for c in absolute.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => {
                out.push(other);
                if exists {
                    match std::fs::canonicalize(&out) {
                        Ok(p) => out = p,
                        Err(_) => exists = false,
                    }
                }
            }
        }
    }
    Resolved { inode, path: out }
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_path: &Path) -> Option<(u64, u64)> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let scan = dir.path().join("scan.ply");
        std::fs::write(&scan, b"scan").unwrap();
        (dir, scan)
    }

    fn refused(plan: &FilePlan) -> String {
        plan.check().unwrap_err().to_string()
    }

    #[test]
    fn the_same_file_by_any_name_is_refused() {
        let (dir, scan) = setup();
        let d = dir.path();
        std::fs::create_dir(d.join("sub")).unwrap();
        for alias in [scan.clone(), d.join("./scan.ply"), d.join("sub/../scan.ply")] {
            let msg = refused(&FilePlan::new().reads("input mesh", &scan).writes("report", &alias));
            assert!(msg.contains("refusing to write the report over the input mesh"), "{msg}");
        }
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&scan, d.join("link.ply")).unwrap();
            std::fs::hard_link(&scan, d.join("hard.ply")).unwrap();
            for alias in ["link.ply", "hard.ply"] {
                let plan = FilePlan::new().reads("input mesh", &scan).writes("output mesh", d.join(alias));
                assert!(refused(&plan).contains("over the input mesh"), "{alias}");
            }
        }
        // Two outputs that do not exist yet, one through a directory that does not either.
        let plan = FilePlan::new()
            .writes("output mesh", d.join("new/out.ply"))
            .writes("history", d.join("new/x/../out.ply"));
        assert!(refused(&plan).contains("refusing to write the history over the output mesh"));
        let ok = FilePlan::new().reads("input mesh", &scan).writes("output mesh", d.join("out.ply"));
        assert!(ok.check().is_ok());
        assert_eq!(std::fs::read(&scan).unwrap(), b"scan");
    }

    #[test]
    fn a_directory_output_is_refused_and_prepare_makes_folders() {
        let (dir, _) = setup();
        let d = dir.path();
        let err = FilePlan::new().writes("report", d).check().unwrap_err().to_string();
        assert!(err.ends_with("cannot write the report: it is a directory"), "{err}");
        let deep = d.join("a/b/out.png");
        FilePlan::new().writes("preview", &deep).prepare().unwrap();
        assert!(d.join("a/b").is_dir());
        // Only the folder: the writability probe leaves nothing behind.
        assert_eq!(std::fs::read_dir(d.join("a/b")).unwrap().count(), 0);
        // A folder below a file cannot be made: the error names it before any work.
        let err = FilePlan::new().writes("report", d.join("scan.ply/r.json")).prepare().unwrap_err();
        assert!(err.to_string().contains("cannot create the directory"), "{err}");
    }
}
