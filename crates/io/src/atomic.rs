//! [`write_atomically`]: write to a temporary file beside the target, then rename it over;
//! [`remove_stale_temporaries`]: delete the temporaries of writers that died before the rename.
//!
//! A temporary is named `.cubist-{host}-{pid}-{random}.tmp`, so a later run can tell whose it
//! is: the host name (from `/proc/sys/kernel/hostname`, reduced to `[A-Za-z0-9.-]` and at most
//! 64 characters, `unknown` when there is none) and the writer's process id. A process killed
//! with `kill -9` never reaches its own clean-up, and only such a name lets another process
//! prove that the writer is gone instead of guessing from the file's age alone.

use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::OnceLock;
use std::time::{Duration, SystemTime};

use crate::Error;

/// Buffer of the writer handed to the closure. Mesh writers emit many small records; 1 MiB
/// keeps the system calls few without holding the whole file in memory.
const WRITE_BUFFER_BYTES: usize = 1 << 20;

/// Start of every temporary file's name; the leading dot keeps it out of plain `ls` listings.
const TEMP_PREFIX: &str = ".cubist-";
/// End of every temporary file's name.
const TEMP_SUFFIX: &str = ".tmp";
/// Longest host name kept in a temporary's name: real host names are far shorter, and the cap
/// keeps the whole name well under the 255 bytes file systems allow.
const MAX_HOST_CHARS: usize = 64;
/// Host name used when the system reports none; never treated as this host, since two such
/// machines sharing a directory would take each other's process ids for their own.
const UNKNOWN_HOST: &str = "unknown";
/// Age past which a temporary whose writer cannot be checked (another host's, or one named
/// without host and process id) counts as abandoned. No mesh or cache takes a day to write,
/// and every flush of the write buffer refreshes the modification time of a live writer's file.
const STALE_AFTER: Duration = Duration::from_secs(24 * 60 * 60);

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
/// The temporary is named `.cubist-{host}-{pid}-{random}.tmp` (see the module doc), so that
/// [`remove_stale_temporaries`] can clean up after a writer that was killed mid-write.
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
    let prefix = format!("{TEMP_PREFIX}{}-{}-", this_host(), std::process::id());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(TEMP_SUFFIX);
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

/// Removes the temporary files of [`write_atomically`] in `dir` whose writer is gone, and
/// returns how many were removed.
///
/// Only regular files named `.cubist-*.tmp` directly in `dir` are candidates: the directory is
/// not walked recursively and symlinks are neither followed nor removed. A candidate is removed
/// when
/// - its name carries this host's name and a process id, the file belongs to this user, and no
///   such process runs (`/proc/{pid}` is absent, or a zombie's): its writer died before
///   renaming it; or
/// - it is another host's, or named without host and process id (older versions of this crate),
///   or the process cannot be checked here (no `/proc`, another user's file, which `/proc` may
///   hide the process of), and it was last modified more than 24 hours ago. A writer on another
///   machine sharing the directory over NFS may be alive and cannot be asked, so only age can
///   tell its temporaries are abandoned.
///
/// A temporary of a live process is never removed. A process id reused by an unrelated live
/// process keeps a dead writer's temporary until that process ends too; host names are trusted
/// to tell machines (and containers, which get their own) apart.
///
/// Callers (the pipeline, the CLI) run this before writing into a directory; a failure to
/// clean up should be logged, not stop the work.
///
/// # Errors
/// The error of listing `dir`. A temporary that vanishes before it is removed (its writer
/// renamed it, or another cleaner was first) is skipped; any other failure to inspect or remove
/// one is returned after every other candidate has been tried.
pub fn remove_stale_temporaries(dir: &Path) -> std::io::Result<usize> {
    let now = SystemTime::now();
    let mut removed = 0;
    let mut first_error: Option<std::io::Error> = None;
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let Some(owner) = name.to_str().and_then(temporary_owner) else { continue };
        let result = (|| -> std::io::Result<bool> {
            // `DirEntry` metadata does not follow symlinks.
            let meta = entry.metadata()?;
            if !meta.file_type().is_file() || !is_stale(&owner, &meta, now) {
                return Ok(false);
            }
            std::fs::remove_file(entry.path())?;
            Ok(true)
        })();
        match result {
            Ok(true) => removed += 1,
            Ok(false) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(removed),
    }
}

/// Who wrote a temporary, as its name says.
#[derive(Debug, PartialEq, Eq)]
enum Owner<'a> {
    /// `.cubist-{host}-{pid}-{random}.tmp`.
    Process {
        /// The writer's host name, as sanitised when the file was made.
        host: &'a str,
        /// The writer's process id on that host.
        pid: u32,
    },
    /// A name without host and process id (`.cubist-{random}.tmp`, older versions).
    Unknown,
}

/// The owner of a temporary named `name`, or `None` when it is not one of this crate's.
///
/// The name is split from the right: the random part is alphanumeric and the process id
/// digits, while a host name may itself contain `-`.
fn temporary_owner(name: &str) -> Option<Owner<'_>> {
    let core = name.strip_prefix(TEMP_PREFIX)?.strip_suffix(TEMP_SUFFIX)?;
    let mut parts = core.rsplitn(3, '-');
    let _random = parts.next()?;
    match (parts.next().and_then(|pid| pid.parse::<u32>().ok()), parts.next()) {
        (Some(pid), Some(host)) if !host.is_empty() => Some(Owner::Process { host, pid }),
        _ => Some(Owner::Unknown),
    }
}

/// Whether the temporary described by `owner` and `meta` is abandoned (see
/// [`remove_stale_temporaries`] for the rules).
fn is_stale(owner: &Owner<'_>, meta: &std::fs::Metadata, now: SystemTime) -> bool {
    if let Owner::Process { host, pid } = *owner
        && host == this_host()
        && host != UNKNOWN_HOST
        && owned_by_this_user(meta)
        && Path::new("/proc/self").exists()
    {
        return !process_runs(pid);
    }
    // A modification time in the future (clock skew between hosts) is not old.
    meta.modified()
        .ok()
        .and_then(|modified| now.duration_since(modified).ok())
        .is_some_and(|age| age > STALE_AFTER)
}

/// Whether process `pid` exists and has not ended: a zombie (state `Z`, an ended process
/// nobody has reaped yet, as under an init that does not reap the orphans of a killed batch)
/// writes nothing more, though its `/proc/{pid}` stays.
fn process_runs(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name, which is in parentheses and may hold spaces.
        Ok(stat) => stat.rfind(')').and_then(|i| stat[i + 1..].split_whitespace().next()) != Some("Z"),
        Err(_) => Path::new(&format!("/proc/{pid}")).exists(),
    }
}

/// Whether this process's user owns the file: `/proc` may hide other users' processes
/// (`hidepid`), so only for our own files does a missing `/proc/{pid}` prove the writer dead.
#[cfg(unix)]
fn owned_by_this_user(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    // `/proc/self` belongs to the process's effective user; std has no `geteuid` without libc.
    std::fs::metadata("/proc/self").is_ok_and(|me| me.uid() == meta.uid())
}

/// Without Unix ownership there is no `/proc` to check either.
#[cfg(not(unix))]
fn owned_by_this_user(_meta: &std::fs::Metadata) -> bool {
    false
}

/// This machine's host name for temporary names, read once (see the module doc).
fn this_host() -> &'static str {
    static HOST: OnceLock<String> = OnceLock::new();
    HOST.get_or_init(|| {
        std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|raw| sanitize_host(&raw))
            .unwrap_or_else(|_| UNKNOWN_HOST.to_owned())
    })
}

/// Keeps the characters a host name may have (`[A-Za-z0-9.-]`), at most [`MAX_HOST_CHARS`];
/// [`UNKNOWN_HOST`] when none are left. Anything else could clash with the name's separators or
/// the file system.
fn sanitize_host(raw: &str) -> String {
    let host: String = raw
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '.' || *c == '-')
        .take(MAX_HOST_CHARS)
        .collect();
    if host.is_empty() { UNKNOWN_HOST.to_owned() } else { host }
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

    #[test]
    fn temporary_names_say_host_and_process() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        let mut seen = Vec::new();
        write_atomically(&path, |w| {
            for entry in std::fs::read_dir(dir.path())? {
                seen.push(entry?.file_name().to_string_lossy().into_owned());
            }
            w.write_all(b"x")
        })
        .unwrap();
        assert_eq!(seen.len(), 1, "{seen:?}");
        let expected_start = format!(".cubist-{}-{}-", this_host(), std::process::id());
        assert!(seen[0].starts_with(&expected_start) && seen[0].ends_with(".tmp"), "{seen:?}");
        assert_eq!(
            temporary_owner(&seen[0]),
            Some(Owner::Process { host: this_host(), pid: std::process::id() })
        );
    }

    #[test]
    fn names_parse_from_the_right() {
        assert_eq!(
            temporary_owner(".cubist-node-1.lab-4242-Ab3dE9.tmp"),
            Some(Owner::Process { host: "node-1.lab", pid: 4242 })
        );
        assert_eq!(temporary_owner(".cubist-Ab3dE9.tmp"), Some(Owner::Unknown));
        assert_eq!(temporary_owner(".cubist-host-x1-Ab3dE9.tmp"), Some(Owner::Unknown));
        assert_eq!(temporary_owner(".cubist-probe-Ab3dE9"), None);
        assert_eq!(temporary_owner("a.tmp"), None);
        assert_eq!(sanitize_host("my host_name!\n"), "myhostname");
        assert_eq!(sanitize_host(" \n"), "unknown");
        assert_eq!(sanitize_host(&"h".repeat(300)).len(), MAX_HOST_CHARS);
    }

    /// Sets a file's modification time `hours` hours into the past.
    fn age(path: &Path, hours: u64) {
        let file = std::fs::File::options().write(true).open(path).unwrap();
        file.set_modified(SystemTime::now() - Duration::from_secs(hours * 3600)).unwrap();
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn stale_temporaries_of_dead_and_distant_writers_go_live_ones_stay() {
        let host = this_host();
        assert_ne!(host, UNKNOWN_HOST, "the pid rule needs this host's name");
        // A process that has certainly ended: spawned, waited for and reaped.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        child.wait().unwrap();
        let dead = child.id();
        let me = std::process::id();

        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let file = |name: &str| {
            let path = d.join(name);
            std::fs::write(&path, b"partial").unwrap();
            path
        };
        let live = file(&format!(".cubist-{host}-{me}-live01.tmp"));
        age(&live, 48);
        file(&format!(".cubist-{host}-{dead}-dead01.tmp"));
        // A process that has ended and is not reaped yet: a zombie until the wait below.
        let mut zombie = std::process::Command::new("true").spawn().unwrap();
        let stat = format!("/proc/{}/stat", zombie.id());
        while !std::fs::read_to_string(&stat).unwrap().contains(") Z ") {
            std::thread::sleep(Duration::from_millis(5));
        }
        file(&format!(".cubist-{host}-{}-zomb01.tmp", zombie.id()));
        let distant_fresh = file(&format!(".cubist-elsewhere.example-{dead}-far001.tmp"));
        let distant_old = file(&format!(".cubist-elsewhere.example-{dead}-far002.tmp"));
        age(&distant_old, 25);
        let legacy_fresh = file(".cubist-legacy1.tmp");
        let legacy_old = file(".cubist-legacy2.tmp");
        age(&legacy_old, 48);
        let unrelated = file("notes.tmp");
        age(&unrelated, 48);
        // A symlink named like a dead writer's temporary, pointing at a file outside: neither
        // the link nor its target may go.
        let outside = tempfile::tempdir().unwrap();
        let target = outside.path().join("precious.tmp");
        std::fs::write(&target, b"keep").unwrap();
        let link = d.join(format!(".cubist-{host}-{dead}-link01.tmp"));
        std::os::unix::fs::symlink(&target, &link).unwrap();
        // Directories are not walked and not removed.
        let sub = d.join(format!(".cubist-{host}-{dead}-dir001.tmp"));
        std::fs::create_dir(&sub).unwrap();
        let nested = sub.join(format!(".cubist-{host}-{dead}-nest01.tmp"));
        std::fs::write(&nested, b"x").unwrap();

        assert_eq!(remove_stale_temporaries(d).unwrap(), 4);
        zombie.wait().unwrap();
        let mut left: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut expected = vec![
            live.file_name().unwrap().to_string_lossy().into_owned(),
            distant_fresh.file_name().unwrap().to_string_lossy().into_owned(),
            legacy_fresh.file_name().unwrap().to_string_lossy().into_owned(),
            "notes.tmp".to_owned(),
            link.file_name().unwrap().to_string_lossy().into_owned(),
            sub.file_name().unwrap().to_string_lossy().into_owned(),
        ];
        expected.sort();
        assert_eq!(left, expected);
        assert!(nested.exists() && target.exists());
        // Nothing further is stale on a second pass.
        assert_eq!(remove_stale_temporaries(d).unwrap(), 0);
    }

    #[test]
    fn missing_directory_cannot_be_cleaned() {
        let dir = tempfile::tempdir().unwrap();
        assert!(remove_stale_temporaries(&dir.path().join("nope")).is_err());
    }
}
