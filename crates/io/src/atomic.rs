//! [`write_atomically`]: write to a temporary file beside the target, then rename it over.

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::Error;

/// Buffer of the writer handed to the closure. Mesh writers emit many small records; 1 MiB
/// keeps the system calls few without holding the whole file in memory.
const WRITE_BUFFER_BYTES: usize = 1 << 20;

/// Writes a file so that readers only ever see the old content or the complete new one.
///
/// `f` writes into a buffered temporary file created in the target's own directory (a rename
/// is only atomic within one file system). When `f` and the final flush succeed, the
/// temporary file is renamed over `path`; otherwise it is removed and `path` is untouched.
///
/// No `fsync`: the guarantee is against half-written files after an error or a crash of this
/// process, not against power loss; syncing would cost far more than writing a mesh.
///
/// On Unix the new file gets mode `0o666` minus the umask, like a file made by
/// [`std::fs::File::create`] (tempfile's own default, `0o600`, would leave outputs private).
///
/// Other crates reuse this for history files and caches.
///
/// # Errors
/// [`Error::Io`] naming `path` when the temporary file cannot be created (missing or read-only
/// directory), when `f` or the flush fails, or when the rename fails (the target is a
/// directory).
pub fn write_atomically(
    path: &Path,
    f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    let io_error =
        |action: &'static str, source: std::io::Error| Error::Io { path: path.to_path_buf(), action, source };
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".cubist-").suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(|e| io_error("create a temporary file beside", e))?;
    {
        let mut writer = BufWriter::with_capacity(WRITE_BUFFER_BYTES, tmp.as_file_mut());
        f(&mut writer).map_err(|e| io_error("write", e))?;
        writer.flush().map_err(|e| io_error("write", e))?;
    }
    // On failure `PersistError` hands the temporary file back; dropping it deletes it.
    tmp.persist(path).map_err(|e| io_error("replace", e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_atomically(&path, |w| w.write_all(b"one")).unwrap();
        write_atomically(&path, |w| w.write_all(b"two")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn failure_leaves_target_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        std::fs::write(&path, b"old").unwrap();
        let err = write_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("cannot write: disk on fire"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn missing_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/a.txt");
        let err = write_atomically(&path, |w| w.write_all(b"x")).unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err}");
    }

    #[test]
    fn target_directory_is_an_error_and_cleans_up() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("sub");
        std::fs::create_dir(&target).unwrap();
        assert!(write_atomically(&target, |w| w.write_all(b"x")).is_err());
        // Only the directory itself remains.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn file_is_not_private() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_atomically(&path, |w| w.write_all(b"x")).unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        // The same mode as a plain `File::create` under this process's umask.
        let reference = dir.path().join("b.txt");
        std::fs::File::create(&reference).unwrap();
        let expected = std::fs::metadata(&reference).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, expected, "mode {mode:o}, File::create gives {expected:o}");
    }
}
