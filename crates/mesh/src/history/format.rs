//! The binary history file: a fixed header, flat little-endian records, a checksum.
//!
//! ```text
//! magic      8 bytes  "CUBHIST\0"
//! version    u32      HISTORY_VERSION
//! n_full_vertices u32, n_full_faces u32
//! n_collapses u64, n_removed_faces u64, n_renamed_corners u64, n_coarse_positions u64
//! collapses  n_collapses x (kept u32, removed u32, kept_before 3xf64, removed_position 3xf64,
//!                           kept_after 3xf64, error f64, n_removed u32, n_renamed u32)
//! removed    n_removed_faces x (face u32, corners 3xu32)
//! renamed    n_renamed_corners x u32
//! coarse     n_coarse_positions x 3xf64   (0 or the coarse vertex count)
//! checksum   u32      CRC-32 of everything before it
//! ```
//! The header's counts fix the file's exact length, which is checked before anything is
//! allocated, so a corrupted count cannot request a huge buffer. After parsing, the history is
//! [`History::validate`]d, so a file that reads is safe to replay.

use std::io::{Read, Write};

use super::{Collapse, History, HistoryError, RemovedFace};

/// The file's first eight bytes.
pub const HISTORY_MAGIC: [u8; 8] = *b"CUBHIST\0";
/// The format version this build writes and reads. Bump on any layout change.
pub const HISTORY_VERSION: u32 = 1;

const HEADER_BYTES: usize = 8 + 4 + 4 + 4 + 8 * 4;
const COLLAPSE_BYTES: usize = 4 + 4 + 8 * 10 + 4 + 4;
const REMOVED_BYTES: usize = 16;

impl History {
    /// Writes the history in the binary format above.
    ///
    /// # Errors
    /// [`HistoryError::Io`] when the writer fails.
    pub fn write_to(&self, mut w: impl Write) -> Result<(), HistoryError> {
        let mut buf = Vec::with_capacity(
            HEADER_BYTES
                + self.collapses.len() * COLLAPSE_BYTES
                + self.removed_faces.len() * REMOVED_BYTES
                + self.renamed_corners.len() * 4
                + self.coarse_positions.len() * 24
                + 4,
        );
        buf.extend_from_slice(&HISTORY_MAGIC);
        buf.extend_from_slice(&HISTORY_VERSION.to_le_bytes());
        buf.extend_from_slice(&self.n_full_vertices.to_le_bytes());
        buf.extend_from_slice(&self.n_full_faces.to_le_bytes());
        let counts = [
            self.collapses.len(),
            self.removed_faces.len(),
            self.renamed_corners.len(),
            self.coarse_positions.len(),
        ];
        for n in counts {
            buf.extend_from_slice(&(n as u64).to_le_bytes());
        }
        for (i, c) in self.collapses.iter().enumerate() {
            buf.extend_from_slice(&c.kept.to_le_bytes());
            buf.extend_from_slice(&c.removed.to_le_bytes());
            for x in c.kept_before.iter().chain(&c.removed_position).chain(&c.kept_after) {
                buf.extend_from_slice(&x.to_le_bytes());
            }
            buf.extend_from_slice(&c.error.to_le_bytes());
            buf.extend_from_slice(&(self.removed_faces(i).len() as u32).to_le_bytes());
            buf.extend_from_slice(&(self.renamed_corners(i).len() as u32).to_le_bytes());
        }
        for r in &self.removed_faces {
            buf.extend_from_slice(&r.face.to_le_bytes());
            for c in r.corners {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        for c in &self.renamed_corners {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        for x in self.coarse_positions.iter().flatten() {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        let crc = crc32fast::hash(&buf);
        buf.extend_from_slice(&crc.to_le_bytes());
        w.write_all(&buf).map_err(|e| HistoryError::Io(e.to_string()))
    }

    /// Reads a history written by [`History::write_to`], checking the magic, version, length,
    /// checksum and every index.
    ///
    /// # Errors
    /// [`HistoryError::Format`] for a foreign, newer, truncated or corrupted file, and the
    /// [`History::validate`] errors for inconsistent records.
    pub fn read_from(mut r: impl Read) -> Result<Self, HistoryError> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes).map_err(|e| HistoryError::Io(e.to_string()))?;
        Self::from_bytes(&bytes)
    }

    /// Parses a history from its bytes (see [`History::read_from`]).
    ///
    /// # Errors
    /// As [`History::read_from`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, HistoryError> {
        let fmt = |s: String| HistoryError::Format(s);
        if bytes.len() < HEADER_BYTES {
            if bytes.len() >= 8 && bytes[..8] != HISTORY_MAGIC {
                return Err(fmt("not a cubist history file (bad magic)".into()));
            }
            return Err(fmt(format!("truncated header: {} bytes, need {HEADER_BYTES}", bytes.len())));
        }
        if bytes[..8] != HISTORY_MAGIC {
            return Err(fmt("not a cubist history file (bad magic)".into()));
        }
        let mut cur = Cursor { bytes, at: 8 };
        let version = cur.u32();
        if version != HISTORY_VERSION {
            return Err(fmt(format!(
                "format version {version} is not supported (this build reads version {HISTORY_VERSION}); \
                 re-run the decimation to regenerate it"
            )));
        }
        let n_full_vertices = cur.u32();
        let n_full_faces = cur.u32();
        let (nc, nr, nn, np) = (cur.u64(), cur.u64(), cur.u64(), cur.u64());
        let expected = (nc as u128) * COLLAPSE_BYTES as u128
            + (nr as u128) * REMOVED_BYTES as u128
            + (nn as u128) * 4
            + (np as u128) * 24
            + (HEADER_BYTES + 4) as u128;
        if expected != bytes.len() as u128 {
            return Err(fmt(format!(
                "length {} does not match the header's counts ({nc} collapses, {nr} removed faces, \
                 {nn} renamed corners need {expected} bytes): truncated or corrupted",
                bytes.len()
            )));
        }
        let body = bytes.len() - 4;
        let stored = u32::from_le_bytes([bytes[body], bytes[body + 1], bytes[body + 2], bytes[body + 3]]);
        if crc32fast::hash(&bytes[..body]) != stored {
            return Err(fmt("checksum mismatch: the file is corrupted".into()));
        }
        // The length check bounds every count by the file size, so these allocations are safe.
        let (nc, nr, nn, np) = (nc as usize, nr as usize, nn as usize, np as usize);
        let mut h = History {
            n_full_vertices,
            n_full_faces,
            collapses: Vec::with_capacity(nc),
            removed_offsets: Vec::with_capacity(nc + 1),
            removed_faces: Vec::with_capacity(nr),
            renamed_offsets: Vec::with_capacity(nc + 1),
            renamed_corners: Vec::with_capacity(nn),
            coarse_positions: Vec::with_capacity(np),
        };
        h.removed_offsets.push(0);
        h.renamed_offsets.push(0);
        let (mut sum_r, mut sum_n) = (0u64, 0u64);
        for _ in 0..nc {
            let kept = cur.u32();
            let removed = cur.u32();
            let mut v = [0.0; 10];
            for x in &mut v {
                *x = cur.f64();
            }
            let (r_count, n_count) = (cur.u32() as u64, cur.u32() as u64);
            sum_r += r_count;
            sum_n += n_count;
            if sum_r > nr as u64 || sum_n > nn as u64 {
                return Err(fmt("per-collapse counts exceed the header's totals".into()));
            }
            h.collapses.push(Collapse {
                kept,
                removed,
                kept_before: [v[0], v[1], v[2]],
                removed_position: [v[3], v[4], v[5]],
                kept_after: [v[6], v[7], v[8]],
                error: v[9],
            });
            h.removed_offsets.push(sum_r as u32);
            h.renamed_offsets.push(sum_n as u32);
        }
        if sum_r != nr as u64 || sum_n != nn as u64 {
            return Err(fmt("per-collapse counts do not add up to the header's totals".into()));
        }
        for _ in 0..nr {
            let face = cur.u32();
            let corners = [cur.u32(), cur.u32(), cur.u32()];
            h.removed_faces.push(RemovedFace { face, corners });
        }
        for _ in 0..nn {
            h.renamed_corners.push(cur.u32());
        }
        for _ in 0..np {
            h.coarse_positions.push([cur.f64(), cur.f64(), cur.f64()]);
        }
        h.validate()?;
        Ok(h)
    }
}

/// A little-endian reader over a buffer whose length was checked up front.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        out.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        out
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
}
