//! The on-disk cache: one file per stage output, `DIR/STAGE/KEY.entry`, each a fixed header
//! followed by the payload.
//!
//! ```text
//! offset size
//!   0     8   magic "CUBCACHE"
//!   8     4   CACHE_FORMAT_VERSION (u32 LE): the container layout
//!  12     4   the stage's format version (u32 LE)
//!  16    16   the stage name, NUL-padded
//!  32    32   the key (must match the file name and the key asked for)
//!  64     8   payload length in bytes (u64 LE; must match the file's size)
//!  72    32   blake3 hash of the payload
//! 104     -   payload
//! ```
//!
//! Every field is checked on read; any mismatch (truncation, a flipped byte, a foreign or
//! older file) makes the entry [`Lookup::Corrupt`]: the caller warns, recomputes and
//! overwrites it, so a damaged cache costs time, never a wrong result.
//!
//! Entries are written to a temporary file in the same directory and renamed into place, so a
//! reader (another run sharing the directory) sees either no entry or a complete one, and a run
//! killed half-way leaves at most a `.cubist-HOST-PID-*.tmp` file, which the next run (and
//! [`Cache::gc`]) removes once that process is gone. Two runs writing
//! the same key write the same bytes (outputs are deterministic), so the last rename winning is
//! harmless.
//!
//! # Garbage collection
//! A hit refreshes the entry's modification time, so mtime is "last used". [`Cache::gc`]
//! removes leftover temporary files older than an hour, entries unused for longer than
//! `max_age`, then the least recently used entries until the total is within `max_bytes`.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use crate::{Key, Stage};

/// A kind of cache entry: a stage's output, or the small input summary used by validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    /// Directory and header name (at most 16 bytes).
    pub name: &'static str,
    /// Payload format version.
    pub version: u32,
}

/// The input summary (vertex and face counts) that lets a warm run validate
/// `decimate.target_faces` without parsing the input.
pub const INFO_SLOT: Slot = Slot { name: "info", version: 1 };

impl Stage {
    /// The stage's cache slot.
    pub fn slot(self) -> Slot {
        Slot { name: self.name(), version: self.format_version() }
    }
}

fn known_slots() -> impl Iterator<Item = Slot> {
    Stage::ALL
        .into_iter()
        .filter(|s| s.is_cached())
        .map(Stage::slot)
        .chain([INFO_SLOT, crate::stamp::OUTPUT_SLOT])
}

/// The container layout version (the header above).
pub const CACHE_FORMAT_VERSION: u32 = 1;
/// The first eight bytes of every entry.
pub const CACHE_MAGIC: [u8; 8] = *b"CUBCACHE";
/// Header size in bytes.
pub const HEADER_BYTES: usize = 104;
const ENTRY_EXT: &str = "entry";
/// The temporary names of builds before entries were written by `cubist_io::write_atomically`.
const OLD_TMP_PREFIX: &str = ".tmp-";
/// Temporary files younger than this may belong to a running writer; gc leaves them alone.
const TMP_GRACE: Duration = Duration::from_secs(3600);

/// A cache directory.
#[derive(Debug, Clone)]
pub struct Cache {
    dir: PathBuf,
}

/// The outcome of [`Cache::read`].
#[derive(Debug)]
pub enum Lookup {
    /// A valid entry: its payload.
    Hit(Payload),
    /// No entry for the key.
    Miss,
    /// An entry exists but fails a check; the reason.
    Corrupt(String),
}

/// A valid entry's payload: the entry as read, dereferencing to the bytes after its header.
/// (Dropping the header from the `Vec` instead would move the whole payload, 74 MB for a
/// million-face scan's decimation.)
#[derive(Debug)]
pub struct Payload(Vec<u8>);

impl std::ops::Deref for Payload {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        &self.0[HEADER_BYTES..]
    }
}

/// One entry as listed by [`Cache::list`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct EntryInfo {
    /// The file.
    pub path: PathBuf,
    /// Stage directory name.
    pub stage: String,
    /// Key (from the file name).
    pub key: String,
    /// File size in bytes.
    pub bytes: u64,
    /// Seconds since last use (mtime).
    pub age_s: f64,
    /// `None` when the header checks out, otherwise what is wrong (the payload checksum is
    /// only verified with `verify`).
    pub problem: Option<String>,
}

/// What [`Cache::gc`] keeps.
#[derive(Debug, Clone, Copy)]
pub struct GcPolicy {
    /// Remove entries unused for longer than this.
    pub max_age: Option<Duration>,
    /// Then remove least recently used entries until the total is at most this.
    pub max_bytes: Option<u64>,
}

/// What [`Cache::gc`] or [`Cache::clear`] removed.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Removed {
    /// Entries removed.
    pub entries: usize,
    /// Temporary or unreadable files removed.
    pub other_files: usize,
    /// Bytes freed.
    pub bytes: u64,
    /// Entries kept.
    pub kept: usize,
    /// Bytes kept.
    pub kept_bytes: u64,
}

fn io_err<'a>(path: &'a Path, action: &'static str) -> impl FnOnce(std::io::Error) -> crate::Error + 'a {
    move |source| crate::Error::Io { path: path.to_path_buf(), action, source }
}

impl Cache {
    /// A cache in `dir` (created on first write).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where `stage`'s entry for `key` lives.
    pub fn entry_path(&self, slot: Slot, key: &Key) -> PathBuf {
        self.dir.join(slot.name).join(format!("{}.{ENTRY_EXT}", key.hex()))
    }

    /// Reads and checks an entry. A hit refreshes its modification time (best effort).
    pub fn read(&self, slot: Slot, key: &Key) -> Lookup {
        let path = self.entry_path(slot, key);
        let bytes = match read_entry(&path, slot, key) {
            Ok(b) => b,
            Err(EntryError::Missing) => return Lookup::Miss,
            Err(EntryError::Bad(reason)) => return Lookup::Corrupt(reason),
        };
        match check(&bytes, Some((slot, key)), true) {
            Ok(()) => {
                if let Ok(f) = fs::File::options().write(true).open(&path) {
                    // Only gc's ordering depends on this; failure (read-only cache) is fine.
                    let _ = f.set_modified(SystemTime::now());
                }
                Lookup::Hit(Payload(bytes))
            }
            Err(reason) => Lookup::Corrupt(reason),
        }
    }

    /// Writes an entry atomically (temporary file + rename, see [`cubist_io::write_atomically`],
    /// whose temporaries name their host and process so a later run can tell a dead writer's).
    ///
    /// # Errors
    /// [`crate::Error::Io`] when the directory or file cannot be made.
    pub fn write(&self, slot: Slot, key: &Key, payload: &[u8]) -> Result<(), crate::Error> {
        let path = self.entry_path(slot, key);
        let dir = self.dir.join(slot.name);
        fs::create_dir_all(&dir).map_err(io_err(&dir, "create the cache directory"))?;
        let header = header(slot, key, payload);
        cubist_io::write_atomically(&path, |w| {
            w.write_all(&header)?;
            w.write_all(payload)
        })?;
        Ok(())
    }

    /// Removes the temporary files that killed writers left in the slot directories (see
    /// [`cubist_io::remove_stale_temporaries`]); returns how many. Best effort: a directory
    /// that cannot be listed is skipped.
    pub fn remove_stale_temporaries(&self) -> usize {
        known_slots().filter_map(|s| cubist_io::remove_stale_temporaries(&self.dir.join(s.name)).ok()).sum()
    }

    /// Removes one entry (after a corrupt read), ignoring a missing file.
    pub fn remove(&self, slot: Slot, key: &Key) {
        let _ = fs::remove_file(self.entry_path(slot, key));
    }

    /// Every file in the cache, sorted by stage then key. With `verify`, payload checksums are
    /// checked too (reads every byte).
    ///
    /// # Errors
    /// [`crate::Error::Io`] when the directory exists but cannot be listed.
    pub fn list(&self, verify: bool) -> Result<Vec<EntryInfo>, crate::Error> {
        let mut out = Vec::new();
        let now = SystemTime::now();
        let stage_dirs = match fs::read_dir(&self.dir) {
            Ok(rd) => rd,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
            Err(e) => return Err(io_err(&self.dir, "list")(e)),
        };
        for sd in stage_dirs.flatten() {
            let stage = sd.file_name().to_string_lossy().into_owned();
            // Only real slot directories: a symlinked one may lead anywhere, and `clear` must
            // never delete files outside the cache.
            if !sd.file_type().is_ok_and(|t| t.is_dir()) || !known_slots().any(|s| s.name == stage) {
                continue;
            }
            let Ok(files) = fs::read_dir(sd.path()) else { continue };
            for f in files.flatten() {
                let path = f.path();
                let Ok(meta) = f.metadata() else { continue };
                if !meta.is_file() {
                    continue;
                }
                let name = f.file_name().to_string_lossy().into_owned();
                let age_s = meta
                    .modified()
                    .ok()
                    .and_then(|m| now.duration_since(m).ok())
                    .map_or(0.0, |d| d.as_secs_f64());
                let key = name.strip_suffix(&format!(".{ENTRY_EXT}")).unwrap_or(&name).to_owned();
                let problem = if is_temporary(&name) {
                    Some("temporary file of an unfinished write".to_owned())
                } else {
                    let expect = known_slots().find(|s| s.name == stage).zip(Key::from_hex(&key));
                    match expect {
                        None => Some("not a cache entry name".to_owned()),
                        Some((sl, k)) => {
                            let bytes = if verify {
                                fs::read(&path)
                            } else {
                                read_prefix(&path, HEADER_BYTES).map(|mut b| {
                                    // Without verification the payload length check compares
                                    // against the file size.
                                    b.resize(HEADER_BYTES, 0);
                                    b
                                })
                            };
                            match bytes {
                                Err(e) => Some(format!("cannot read: {e}")),
                                Ok(b) if verify => check(&b, Some((sl, &k)), true).err(),
                                Ok(b) => check_header(&b, Some((sl, &k)), meta.len()).err(),
                            }
                        }
                    }
                };
                out.push(EntryInfo { path, stage: stage.clone(), key, bytes: meta.len(), age_s, problem });
            }
        }
        out.sort_by(|a, b| (slot_order(&a.stage), &a.key).cmp(&(slot_order(&b.stage), &b.key)));
        Ok(out)
    }

    /// Removes every entry and temporary file (only files the cache made; other files and the
    /// directory itself are left).
    ///
    /// # Errors
    /// As [`Cache::list`].
    pub fn clear(&self) -> Result<Removed, crate::Error> {
        let mut r = Removed::default();
        for e in self.list(false)? {
            if e.problem.as_deref() == Some("not a cache entry name") {
                r.kept += 1;
                r.kept_bytes += e.bytes;
                continue;
            }
            if fs::remove_file(&e.path).is_ok() {
                if e.problem.is_some() {
                    r.other_files += 1
                } else {
                    r.entries += 1
                }
                r.bytes += e.bytes;
            }
        }
        for s in known_slots() {
            // Empty slot directories only; `remove_dir` refuses non-empty ones.
            let _ = fs::remove_dir(self.dir.join(s.name));
        }
        Ok(r)
    }

    /// Garbage collection (see the module doc).
    ///
    /// # Errors
    /// As [`Cache::list`].
    pub fn gc(&self, policy: &GcPolicy) -> Result<Removed, crate::Error> {
        let mut r = Removed::default();
        let mut live = Vec::new();
        r.other_files += self.remove_stale_temporaries();
        for e in self.list(false)? {
            // A temporary older than the grace period is stale whoever wrote it (an old-style
            // name, or a writer on another machine long gone).
            let stale_tmp = e.problem.as_deref() == Some("temporary file of an unfinished write")
                && e.age_s > TMP_GRACE.as_secs_f64();
            let broken = e.problem.is_some()
                && !e.path.file_name().is_some_and(|n| is_temporary(&n.to_string_lossy()))
                && e.problem.as_deref() != Some("not a cache entry name");
            if stale_tmp || broken {
                if fs::remove_file(&e.path).is_ok() {
                    r.other_files += 1;
                    r.bytes += e.bytes;
                }
            } else if e.problem.is_none() {
                if policy.max_age.is_some_and(|m| e.age_s > m.as_secs_f64()) {
                    if fs::remove_file(&e.path).is_ok() {
                        r.entries += 1;
                        r.bytes += e.bytes;
                    }
                } else {
                    live.push(e);
                }
            }
        }
        if let Some(budget) = policy.max_bytes {
            // Most recently used first; keep while within budget. Ties broken by path so the
            // choice is deterministic.
            live.sort_by(|a, b| a.age_s.total_cmp(&b.age_s).then_with(|| a.path.cmp(&b.path)));
            let mut total = 0u64;
            let mut kept = Vec::new();
            for e in live {
                if total + e.bytes <= budget {
                    total += e.bytes;
                    kept.push(e);
                } else if fs::remove_file(&e.path).is_ok() {
                    r.entries += 1;
                    r.bytes += e.bytes;
                }
            }
            live = kept;
        }
        r.kept = live.len();
        r.kept_bytes = live.iter().map(|e| e.bytes).sum();
        Ok(r)
    }
}

/// A temporary file of an unfinished write: `cubist_io::write_atomically`'s, or the `.tmp-`
/// names of earlier builds.
enum EntryError {
    Missing,
    Bad(String),
}

/// An entry's bytes, its header checked against the file's size before the payload is read,
/// so an entry whose size disagrees with its header (truncated, extended, or not an entry at
/// all) is refused without reading it into memory.
fn read_entry(path: &Path, slot: Slot, key: &Key) -> Result<Vec<u8>, EntryError> {
    use std::io::Read;
    let bad = |e: std::io::Error| EntryError::Bad(format!("cannot read: {e}"));
    let mut file = match fs::File::open(path) {
        Ok(f) => f,
        // Under a cache directory that cannot exist (a file in its path) nothing is cached.
        Err(e) if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory) => {
            return Err(EntryError::Missing);
        }
        Err(e) => return Err(bad(e)),
    };
    let len = file.metadata().map_err(bad)?.len();
    let mut header = vec![0u8; HEADER_BYTES.min(len as usize)];
    file.read_exact(&mut header).map_err(bad)?;
    check_header(&header, Some((slot, key)), len).map_err(EntryError::Bad)?;
    let mut bytes = Vec::with_capacity(len as usize);
    bytes.extend_from_slice(&header);
    file.take(len - HEADER_BYTES as u64).read_to_end(&mut bytes).map_err(bad)?;
    Ok(bytes)
}

fn is_temporary(name: &str) -> bool {
    (name.starts_with(".cubist-") && name.ends_with(".tmp")) || name.starts_with(OLD_TMP_PREFIX)
}

/// Sort position of a slot directory name (unknown names last).
fn slot_order(name: &str) -> usize {
    known_slots().position(|s| s.name == name).unwrap_or(usize::MAX)
}

fn read_prefix(path: &Path, n: usize) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut buf = Vec::with_capacity(n);
    fs::File::open(path)?.take(n as u64).read_to_end(&mut buf)?;
    Ok(buf)
}

fn slot_name_bytes(slot: Slot) -> [u8; 16] {
    let mut b = [0u8; 16];
    let n = slot.name.as_bytes();
    let n = &n[..n.len().min(16)];
    b[..n.len()].copy_from_slice(n);
    b
}

fn header(slot: Slot, key: &Key, payload: &[u8]) -> Vec<u8> {
    let mut h = Vec::with_capacity(HEADER_BYTES);
    h.extend_from_slice(&CACHE_MAGIC);
    h.extend_from_slice(&CACHE_FORMAT_VERSION.to_le_bytes());
    h.extend_from_slice(&slot.version.to_le_bytes());
    h.extend_from_slice(&slot_name_bytes(slot));
    h.extend_from_slice(&key.0);
    h.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    h.extend_from_slice(crate::key::digest(payload).as_bytes());
    debug_assert_eq!(h.len(), HEADER_BYTES);
    h
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

/// Checks the header against the expected stage and key and the payload length against
/// `file_len`.
fn check_header(b: &[u8], expect: Option<(Slot, &Key)>, file_len: u64) -> Result<(), String> {
    if b.len() < HEADER_BYTES {
        return Err(format!("truncated header ({} of {HEADER_BYTES} bytes)", b.len()));
    }
    if b[..8] != CACHE_MAGIC {
        return Err("bad magic (not a cubist cache entry)".into());
    }
    let version = u32_at(b, 8);
    if version != CACHE_FORMAT_VERSION {
        return Err(format!("cache format version {version}, this build reads {CACHE_FORMAT_VERSION}"));
    }
    if let Some((slot, key)) = expect {
        let sv = u32_at(b, 12);
        if sv != slot.version {
            return Err(format!("{} format version {sv}, this build reads {}", slot.name, slot.version));
        }
        if b[16..32] != slot_name_bytes(slot) {
            return Err("entry is for another stage".into());
        }
        if b[32..64] != key.0 {
            return Err("key in the header does not match".into());
        }
    }
    let mut l = [0u8; 8];
    l.copy_from_slice(&b[64..72]);
    let len = u64::from_le_bytes(l);
    let have = file_len.saturating_sub(HEADER_BYTES as u64);
    if len != have {
        return Err(format!("payload length {have} bytes, header says {len} (truncated or extended)"));
    }
    Ok(())
}

fn check(b: &[u8], expect: Option<(Slot, &Key)>, checksum: bool) -> Result<(), String> {
    check_header(b, expect, b.len() as u64)?;
    if checksum && crate::key::digest(&b[HEADER_BYTES..]).as_bytes()[..] != b[72..104] {
        return Err("payload checksum mismatch (corrupted)".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_truncation_and_bit_flips_are_detected() {
        let dir = tempfile::tempdir().unwrap();
        let cache = Cache::new(dir.path());
        let key = Key([7; 32]);
        let payload: Vec<u8> = (0..1000u32).map(|i| (i * 31 % 251) as u8).collect();
        assert!(matches!(cache.read(Stage::Clean.slot(), &key), Lookup::Miss));
        cache.write(Stage::Clean.slot(), &key, &payload).unwrap();
        match cache.read(Stage::Clean.slot(), &key) {
            Lookup::Hit(p) => assert_eq!(*p, payload[..]),
            other => panic!("{other:?}"),
        }
        let path = cache.entry_path(Stage::Clean.slot(), &key);
        let good = fs::read(&path).unwrap();
        // Every single flipped byte, header or payload, is caught.
        for i in (0..good.len()).step_by(7) {
            let mut bad = good.clone();
            bad[i] ^= 0x10;
            fs::write(&path, &bad).unwrap();
            assert!(matches!(cache.read(Stage::Clean.slot(), &key), Lookup::Corrupt(_)), "byte {i}");
        }
        for n in [0, 50, HEADER_BYTES, good.len() - 1] {
            fs::write(&path, &good[..n]).unwrap();
            assert!(matches!(cache.read(Stage::Clean.slot(), &key), Lookup::Corrupt(_)), "length {n}");
        }
        // The same bytes under another key or stage are refused.
        fs::write(&path, &good).unwrap();
        let other = cache.entry_path(Stage::Load.slot(), &key);
        fs::create_dir_all(other.parent().unwrap()).unwrap();
        fs::copy(&path, &other).unwrap();
        assert!(matches!(cache.read(Stage::Load.slot(), &key), Lookup::Corrupt(_)));
    }

    #[test]
    fn list_clear_and_gc() {
        let dir = tempfile::tempdir().unwrap();
        let cache = Cache::new(dir.path());
        for i in 0..4u8 {
            cache.write(Stage::Decimate.slot(), &Key([i; 32]), &[i; 100]).unwrap();
        }
        fs::write(dir.path().join("decimate").join(".tmp-abc"), b"half").unwrap();
        let l = cache.list(true).unwrap();
        assert_eq!(l.len(), 5);
        assert_eq!(l.iter().filter(|e| e.problem.is_none()).count(), 4);
        // A fresh temporary file survives gc (a writer may be running); the budget keeps 2.
        let r =
            cache.gc(&GcPolicy { max_age: None, max_bytes: Some(2 * (HEADER_BYTES as u64 + 100)) }).unwrap();
        assert_eq!((r.entries, r.kept, r.other_files), (2, 2, 0));
        let r = cache.gc(&GcPolicy { max_age: Some(Duration::ZERO), max_bytes: None }).unwrap();
        assert_eq!((r.entries, r.kept), (2, 0));
        let r = cache.clear().unwrap();
        assert_eq!(r.other_files, 1);
        assert!(cache.list(false).unwrap().is_empty());
    }
}
