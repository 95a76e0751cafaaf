//! [`read_file`]: the one way this workspace reads a user's file into memory.
//!
//! A path a user names may be anything: a symlink to `/dev/zero` (endless bytes), a FIFO (a read
//! that waits forever for a writer), a socket, a directory, a file another program is still
//! writing. `std::fs::read` trusts it, grows its buffer until memory runs out, or blocks. Here
//! only a regular file is read, and never more bytes than its size said when it was opened.

use std::io::Read as _;
use std::path::Path;

use crate::Error;

/// `O_NONBLOCK` on the Linux targets that use the kernel's generic open flags. std names no
/// open flags, and the workspace takes no `libc` dependency for one constant; with it, a FIFO
/// swapped in after the type check opens at once instead of waiting for a writer, and the check
/// of the opened file then refuses it. Regular files ignore the flag. Elsewhere no flag is
/// added: the type check before opening still keeps FIFOs out, only not one swapped in between
/// the check and the open.
#[cfg(unix)]
const OPEN_NONBLOCKING: i32 = if cfg!(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "x86",
        target_arch = "aarch64",
        target_arch = "arm",
        target_arch = "riscv64",
        target_arch = "s390x",
        target_arch = "powerpc64",
        target_arch = "loongarch64"
    )
)) {
    0o4000
} else {
    0
};

/// Reads a whole regular file into memory, refusing anything else.
///
/// Use this for every file a user names (meshes, configs, history files, label maps) instead of
/// `std::fs::read`:
/// - Symlinks are followed, then the target must be a regular file: a directory, FIFO,
///   character or block device or socket is refused before it is opened, so a FIFO never
///   blocks the read and `/dev/zero` never fills memory. The opened file's type is checked
///   again, in case the path was replaced between the check and the open.
/// - At most the size the opened file reports is read, into a buffer reserved once for it (a
///   size no allocation can meet is an error, not an abort). A file that turns out longer than
///   that size was growing while it was read (a program is still writing it) and is refused:
///   its bytes would be a torn snapshot. A file that shrank gives what it still holds.
///
/// # Errors
/// [`Error::Io`] with action `read` naming `path`: the operating system's error (`no such file
/// or directory`, `permission denied`), `it is a directory`, `it is not a regular file (a
/// FIFO)` (or `a character device`, `a block device`, `a socket`), or `it grew while being
/// read`.
pub fn read_file(path: &Path) -> Result<Vec<u8>, Error> {
    let io_error = |source| Error::Io { path: path.to_path_buf(), action: "read", source };
    // The type first, from the path, without opening: opening a FIFO would block.
    let meta = std::fs::metadata(path).map_err(io_error)?;
    check_regular(&meta).map_err(io_error)?;
    let file = open(path).map_err(io_error)?;
    // The same check on what was opened, which is what will be read.
    let meta = file.metadata().map_err(io_error)?;
    check_regular(&meta).map_err(io_error)?;

    let len = meta.len();
    let capacity = usize::try_from(len).ok().and_then(|n| n.checked_add(1));
    let mut bytes = Vec::new();
    // One byte past the size: reading it shows the file grew, and the buffer never regrows.
    capacity.and_then(|n| bytes.try_reserve_exact(n).ok()).ok_or_else(|| {
        io_error(std::io::Error::new(
            std::io::ErrorKind::OutOfMemory,
            format!("its {len} bytes do not fit in memory"),
        ))
    })?;
    file.take(len.saturating_add(1)).read_to_end(&mut bytes).map_err(io_error)?;
    if bytes.len() as u64 > len {
        return Err(io_error(std::io::Error::other(
            "it grew while being read (is a program still writing it?)",
        )));
    }
    Ok(bytes)
}

/// Opens `path` for reading, without waiting on a FIFO where the platform allows (see
/// [`OPEN_NONBLOCKING`]).
fn open(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(OPEN_NONBLOCKING);
    }
    options.open(path)
}

/// `Ok` for a regular file; otherwise an error saying what the file is instead.
fn check_regular(meta: &std::fs::Metadata) -> std::io::Result<()> {
    let file_type = meta.file_type();
    if file_type.is_file() {
        return Ok(());
    }
    if file_type.is_dir() {
        return Err(std::io::Error::from(std::io::ErrorKind::IsADirectory));
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("it is not a regular file ({})", kind_of(&file_type)),
    ))
}

/// What a file that is neither regular nor a directory is, for messages.
fn kind_of(file_type: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO";
        }
        if file_type.is_char_device() {
            return "a character device";
        }
        if file_type.is_block_device() {
            return "a block device";
        }
        if file_type.is_socket() {
            return "a socket";
        }
    }
    "neither a file nor a directory"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_regular_file_and_through_a_symlink() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        std::fs::write(&path, b"hello").unwrap();
        assert_eq!(read_file(&path).unwrap(), b"hello");
        #[cfg(unix)]
        {
            let link = dir.path().join("link.txt");
            std::os::unix::fs::symlink(&path, &link).unwrap();
            assert_eq!(read_file(&link).unwrap(), b"hello");
        }
        let empty = dir.path().join("empty.txt");
        std::fs::write(&empty, b"").unwrap();
        assert_eq!(read_file(&empty).unwrap(), b"");
    }

    #[test]
    fn directory_and_missing_path() {
        let dir = tempfile::tempdir().unwrap();
        let err = read_file(dir.path()).unwrap_err().to_string();
        assert_eq!(err, format!("{}: cannot read: it is a directory", dir.path().display()));
        let missing = dir.path().join("nope");
        let err = read_file(&missing).unwrap_err().to_string();
        assert_eq!(err, format!("{}: cannot read: no such file or directory", missing.display()));
    }

    #[cfg(unix)]
    #[test]
    fn symlink_to_dev_zero_is_refused() {
        let zero = Path::new("/dev/zero");
        if !zero.exists() {
            println!("note: no /dev/zero; skipping");
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("zero.obj");
        std::os::unix::fs::symlink(zero, &link).unwrap();
        let err = read_file(&link).unwrap_err().to_string();
        assert_eq!(
            err,
            format!("{}: cannot read: it is not a regular file (a character device)", link.display())
        );
        let err = crate::read_mesh(&link).unwrap_err().to_string();
        assert_eq!(
            err,
            format!("{}: cannot read: it is not a regular file (a character device)", link.display())
        );
    }

    #[cfg(unix)]
    #[test]
    fn fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("scan.ply");
        match std::process::Command::new("mkfifo").arg(&fifo).status() {
            Ok(status) if status.success() => {}
            _ => {
                println!("note: mkfifo unavailable; skipping");
                return;
            }
        }
        // On a thread, so that a read that blocks fails the test instead of hanging it.
        let (tx, rx) = std::sync::mpsc::channel();
        let path = fifo.clone();
        std::thread::spawn(move || {
            let _ = tx.send(crate::read_mesh(&path).map_err(|e| e.to_string()));
        });
        let result = rx.recv_timeout(std::time::Duration::from_secs(10));
        if result.is_err() {
            // Release the blocked reader before failing.
            drop(std::fs::OpenOptions::new().write(true).open(&fifo));
        }
        let err = result.expect("reading a FIFO blocked").unwrap_err();
        assert_eq!(err, format!("{}: cannot read: it is not a regular file (a FIFO)", fifo.display()));
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_file_longer_than_its_size_is_refused() {
        // `/proc` files report size 0 and then deliver bytes: the same thing a file another
        // program is still appending to looks like.
        let path = Path::new("/proc/self/status");
        if !path.exists() {
            println!("note: no /proc; skipping");
            return;
        }
        let err = read_file(path).unwrap_err().to_string();
        assert_eq!(
            err,
            "/proc/self/status: cannot read: it grew while being read (is a program still writing it?)"
        );
    }

    #[cfg(unix)]
    #[test]
    fn socket_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.sock");
        let _listener = std::os::unix::net::UnixListener::bind(&path).unwrap();
        let err = read_file(&path).unwrap_err().to_string();
        assert_eq!(err, format!("{}: cannot read: it is not a regular file (a socket)", path.display()));
    }
}
