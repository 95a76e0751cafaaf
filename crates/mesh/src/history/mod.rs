//! The collapse history: a progressive mesh \[H96\] recorded by the decimation stage and replayed
//! backwards, as vertex splits, by the upsampling stage.
//!
//! The history is the contract between `cubist-decimate` (which writes it) and
//! `cubist-upsample` (which reads it); it lives here so neither crate depends on the other.
//!
//! # Numbering
//! Records use the **full** mesh's vertex and face indices throughout. The coarse mesh is what
//! survives: its vertices are the full vertices no collapse removed and its faces the full faces
//! no collapse removed, both in increasing full index (see [`History::coarse_vertices`]). A
//! deformed copy of the coarse mesh with the same vertex order can therefore be carried back onto
//! the full mesh's own vertex order and faces.
//!
//! # What one record holds
//! Collapsing edge `(kept, removed)` moves `kept` from `kept_before` to `kept_after`, deletes
//! `removed` (which was at `removed_position`), deletes the faces on the edge, and renames the
//! corner `removed` to `kept` in every other face around `removed`. The record stores all of
//! that, so undoing it is local and exact: no geometry is recomputed (unlike
//! fast-simplification's `return_collapses`, which keeps only the two vertex ids).

mod format;
mod replay;

pub use format::{HISTORY_MAGIC, HISTORY_VERSION};
pub use replay::{Level, compact_level};

use crate::TriMesh;

/// One edge collapse, in the full mesh's numbering.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collapse {
    /// The vertex that stays (and moves to `kept_after`).
    pub kept: u32,
    /// The vertex that disappears.
    pub removed: u32,
    /// `kept`'s position just before the collapse.
    pub kept_before: [f64; 3],
    /// `removed`'s position just before the collapse.
    pub removed_position: [f64; 3],
    /// `kept`'s position after the collapse.
    pub kept_after: [f64; 3],
    /// The quadric error of the collapse (in the units the decimator chose; cubist's decimator
    /// reports squared distance relative to the squared bounding-box diagonal).
    pub error: f64,
}

/// A face deleted by a collapse: its full index and its corners just before the collapse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RemovedFace {
    /// Full face index.
    pub face: u32,
    /// Corners (full vertex indices) at the time of the collapse.
    pub corners: [u32; 3],
}

/// What is wrong with a history.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HistoryError {
    /// A record refers to a vertex or face beyond the full mesh.
    #[error("collapse {collapse}: {what} {index} out of range (full mesh has {limit})")]
    OutOfRange {
        /// Record index.
        collapse: usize,
        /// "vertex", "face" or "corner".
        what: &'static str,
        /// The offending index.
        index: u64,
        /// The bound.
        limit: usize,
    },
    /// A record removes a vertex or face that an earlier record already removed, or uses one.
    #[error("collapse {collapse}: {what} {index} was already removed by an earlier collapse")]
    AlreadyRemoved {
        /// Record index.
        collapse: usize,
        /// "vertex" or "face".
        what: &'static str,
        /// The offending index.
        index: u32,
    },
    /// A record collapses a vertex onto itself, or holds a non-finite number.
    #[error("collapse {collapse}: {what}")]
    Invalid {
        /// Record index.
        collapse: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// The mesh given does not match the history's ends.
    #[error("mesh does not match the history: {what} (expected {expected}, got {got})")]
    MeshMismatch {
        /// Which count differs.
        what: &'static str,
        /// The history's count.
        expected: usize,
        /// The mesh's count.
        got: usize,
    },
    /// The binary file is malformed.
    #[error("history file: {0}")]
    Format(String),
    /// Reading or writing failed.
    #[error("history file: {0}")]
    Io(String),
}

/// An ordered list of collapses over a full mesh of known size, stored flat: the per-record
/// variable parts (removed faces, renamed corners) are CSR ranges into shared buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    n_full_vertices: u32,
    n_full_faces: u32,
    collapses: Vec<Collapse>,
    removed_offsets: Vec<u32>,
    removed_faces: Vec<RemovedFace>,
    renamed_offsets: Vec<u32>,
    /// Renamed corners as `face * 3 + corner` in full numbering.
    renamed_corners: Vec<u32>,
    /// Rest positions of the coarse mesh's vertices (coarse order), or empty when not
    /// recorded. With them the history alone (plus a deformed copy of the coarse mesh, which
    /// brings the coarse faces) is enough to upsample: vertices that no collapse touched have
    /// their rest positions nowhere else.
    coarse_positions: Vec<[f64; 3]>,
}

impl History {
    /// An empty history over a full mesh of the given size.
    pub fn new(n_full_vertices: usize, n_full_faces: usize) -> Self {
        Self {
            n_full_vertices: n_full_vertices as u32,
            n_full_faces: n_full_faces as u32,
            collapses: Vec::new(),
            removed_offsets: vec![0],
            removed_faces: Vec::new(),
            renamed_offsets: vec![0],
            renamed_corners: Vec::new(),
            coarse_positions: Vec::new(),
        }
    }

    /// Reserves room for `collapses` more records deleting `removed_faces` faces and renaming
    /// `renamed_corners` corners in all, so that a producer that knows its plan (the decimator
    /// does) fills the buffers without regrowing and copying them.
    pub fn reserve(&mut self, collapses: usize, removed_faces: usize, renamed_corners: usize) {
        self.collapses.reserve(collapses);
        self.removed_offsets.reserve(collapses);
        self.renamed_offsets.reserve(collapses);
        self.removed_faces.reserve(removed_faces);
        self.renamed_corners.reserve(renamed_corners);
    }

    /// Records the coarse mesh's rest positions (coarse order), completing the history so that
    /// upsampling needs nothing else from the decimation.
    ///
    /// # Errors
    /// [`HistoryError::MeshMismatch`] when the count is not the coarse vertex count.
    pub fn set_coarse_positions(&mut self, positions: &[[f64; 3]]) -> Result<(), HistoryError> {
        if positions.len() != self.n_coarse_vertices() {
            return Err(HistoryError::MeshMismatch {
                what: "coarse vertex count",
                expected: self.n_coarse_vertices(),
                got: positions.len(),
            });
        }
        self.coarse_positions = positions.to_vec();
        Ok(())
    }

    /// The coarse mesh's rest positions, when recorded ([`History::set_coarse_positions`]).
    pub fn coarse_positions(&self) -> Option<&[[f64; 3]]> {
        (!self.coarse_positions.is_empty() || self.n_coarse_vertices() == 0)
            .then_some(&self.coarse_positions[..])
    }

    /// Appends a collapse. `renamed_corners` are `face * 3 + corner` in full numbering: the
    /// corners that held `removed` and now hold `kept`. The decimator is trusted here; a
    /// history from a file is checked by [`History::validate`].
    pub fn push(&mut self, collapse: Collapse, removed_faces: &[RemovedFace], renamed_corners: &[u32]) {
        self.collapses.push(collapse);
        self.removed_faces.extend_from_slice(removed_faces);
        self.removed_offsets.push(self.removed_faces.len() as u32);
        self.renamed_corners.extend_from_slice(renamed_corners);
        self.renamed_offsets.push(self.renamed_corners.len() as u32);
    }

    /// Moves collapse `i`'s kept vertex to `position` after the collapse: for a decimator's
    /// final adjustment of the coarse positions. Only the last collapse that keeps a vertex
    /// may be changed this way (a later record keeping it again would hold the old position
    /// as its `kept_before`, which [`History::validate`] cannot see but a replay would).
    ///
    /// # Panics
    /// If `i` is out of range.
    pub fn set_kept_after(&mut self, i: usize, position: [f64; 3]) {
        self.collapses[i].kept_after = position;
    }

    /// Full mesh vertex count.
    pub fn n_full_vertices(&self) -> usize {
        self.n_full_vertices as usize
    }

    /// Full mesh face count.
    pub fn n_full_faces(&self) -> usize {
        self.n_full_faces as usize
    }

    /// Number of collapses.
    pub fn len(&self) -> usize {
        self.collapses.len()
    }

    /// Whether there are no collapses.
    pub fn is_empty(&self) -> bool {
        self.collapses.is_empty()
    }

    /// Collapse `i`.
    pub fn collapse(&self, i: usize) -> &Collapse {
        &self.collapses[i]
    }

    /// All collapses, in order.
    pub fn collapses(&self) -> &[Collapse] {
        &self.collapses
    }

    /// Faces removed by collapse `i`.
    pub fn removed_faces(&self, i: usize) -> &[RemovedFace] {
        &self.removed_faces[self.removed_offsets[i] as usize..self.removed_offsets[i + 1] as usize]
    }

    /// Corners (`face * 3 + corner`) renamed from `removed` to `kept` by collapse `i`.
    pub fn renamed_corners(&self, i: usize) -> &[u32] {
        &self.renamed_corners[self.renamed_offsets[i] as usize..self.renamed_offsets[i + 1] as usize]
    }

    /// Number of faces left after the first `n` collapses.
    pub fn faces_after(&self, n: usize) -> usize {
        self.n_full_faces as usize - self.removed_offsets[n] as usize
    }

    /// Faces of the coarse mesh (after every collapse).
    pub fn n_coarse_faces(&self) -> usize {
        self.faces_after(self.len())
    }

    /// Vertices of the coarse mesh.
    pub fn n_coarse_vertices(&self) -> usize {
        self.n_full_vertices as usize - self.len()
    }

    /// The full index of each coarse vertex, in increasing order. Never panics: on a history
    /// that does not [validate](History::validate), removed vertices out of range are ignored.
    pub fn coarse_vertices(&self) -> Vec<u32> {
        let mut removed = Bits::new(self.n_full_vertices as usize);
        for c in &self.collapses {
            removed.insert(c.removed as usize);
        }
        removed.complement()
    }

    /// The full index of each coarse face, in increasing order. Never panics: on a history
    /// that does not [validate](History::validate), removed faces out of range are ignored.
    pub fn coarse_faces(&self) -> Vec<u32> {
        let mut removed = Bits::new(self.n_full_faces as usize);
        for r in &self.removed_faces {
            removed.insert(r.face as usize);
        }
        removed.complement()
    }

    /// The largest collapse error.
    pub fn max_error(&self) -> f64 {
        self.collapses.iter().map(|c| c.error).fold(0.0, f64::max)
    }

    /// Checks that every index is in range, every vertex and face is removed at most once and
    /// never used after its removal, and every number is finite, so that replaying cannot
    /// fail or panic. Files are validated on reading.
    ///
    /// # Errors
    /// The first problem found, naming the record.
    pub fn validate(&self) -> Result<(), HistoryError> {
        let (nv, nf) = (self.n_full_vertices as usize, self.n_full_faces as usize);
        let n = self.collapses.len();
        if self.removed_offsets.len() != n + 1 || self.renamed_offsets.len() != n + 1 {
            return Err(HistoryError::Format("offset tables do not match the record count".into()));
        }
        for w in [&self.removed_offsets, &self.renamed_offsets] {
            if w.windows(2).any(|p| p[0] > p[1]) || w[0] != 0 {
                return Err(HistoryError::Format("offset table is not increasing".into()));
            }
        }
        if self.removed_offsets[n] as usize != self.removed_faces.len()
            || self.renamed_offsets[n] as usize != self.renamed_corners.len()
        {
            return Err(HistoryError::Format("offset table does not cover its buffer".into()));
        }
        if !self.coarse_positions.is_empty() {
            if self.coarse_positions.len() != nv.saturating_sub(n) {
                return Err(HistoryError::Format(
                    "coarse positions do not match the coarse vertex count".into(),
                ));
            }
            if !self.coarse_positions.iter().flatten().all(|x| x.is_finite()) {
                return Err(HistoryError::Format("non-finite coarse position".into()));
            }
        }
        if n > nv {
            return Err(HistoryError::Format(format!("{n} collapses for {nv} vertices")));
        }
        // Bit sets (200 kB for a million-face mesh) stay in cache while the records stream
        // past; arrays of bools, eight times larger, are pushed out by the stream.
        let mut vertex_gone = Bits::new(nv);
        let mut face_gone = Bits::new(nf);
        for (i, c) in self.collapses.iter().enumerate() {
            for (what, v) in [("vertex", c.kept), ("vertex", c.removed)] {
                if v as usize >= nv {
                    return Err(HistoryError::OutOfRange { collapse: i, what, index: v as u64, limit: nv });
                }
                if vertex_gone.get(v as usize) {
                    return Err(HistoryError::AlreadyRemoved { collapse: i, what, index: v });
                }
            }
            if c.kept == c.removed {
                return Err(HistoryError::Invalid { collapse: i, what: "collapses a vertex onto itself" });
            }
            // Every coordinate tested, without an early exit: a branch-free pass over nine numbers.
            let finite = [c.kept_before, c.removed_position, c.kept_after]
                .as_flattened()
                .iter()
                .fold(true, |all, x| all & x.is_finite());
            if !finite || c.error.is_nan() {
                return Err(HistoryError::Invalid { collapse: i, what: "non-finite position or error" });
            }
            vertex_gone.set(c.removed as usize);
            for r in self.removed_faces(i) {
                if r.face as usize >= nf {
                    return Err(HistoryError::OutOfRange {
                        collapse: i,
                        what: "face",
                        index: r.face as u64,
                        limit: nf,
                    });
                }
                if face_gone.get(r.face as usize) {
                    return Err(HistoryError::AlreadyRemoved { collapse: i, what: "face", index: r.face });
                }
                face_gone.set(r.face as usize);
                if let Some(&v) = r.corners.iter().find(|&&v| v as usize >= nv) {
                    return Err(HistoryError::OutOfRange {
                        collapse: i,
                        what: "vertex",
                        index: v as u64,
                        limit: nv,
                    });
                }
            }
            for &c3 in self.renamed_corners(i) {
                if c3 as usize >= nf * 3 {
                    return Err(HistoryError::OutOfRange {
                        collapse: i,
                        what: "corner",
                        index: c3 as u64,
                        limit: nf * 3,
                    });
                }
                if face_gone.get(c3 as usize / 3) {
                    return Err(HistoryError::AlreadyRemoved { collapse: i, what: "face", index: c3 / 3 });
                }
            }
        }
        Ok(())
    }

    /// The coarse mesh: replays every collapse forward from `full`.
    ///
    /// # Errors
    /// [`HistoryError::MeshMismatch`] when `full` is not the size the history was made for.
    pub fn coarse_mesh(&self, full: &TriMesh) -> Result<TriMesh, HistoryError> {
        let mut level = Level::full(self, full)?;
        level.collapse_to(self.len());
        Ok(level.to_mesh())
    }

    /// The full mesh: replays every collapse backwards (as vertex splits) from `coarse`.
    ///
    /// # Errors
    /// [`HistoryError::MeshMismatch`] when `coarse` does not have the coarse counts.
    pub fn full_mesh(&self, coarse: &TriMesh) -> Result<TriMesh, HistoryError> {
        let mut level = Level::coarse(self, coarse)?;
        level.split_to(0);
        Ok(level.to_mesh())
    }

    /// The intermediate level of detail with the fewest collapses whose face count is at most
    /// `n_faces` (the full mesh if it already has at most that many; the coarse mesh if no
    /// level gets that low), built from the full mesh.
    ///
    /// # Errors
    /// [`HistoryError::MeshMismatch`] when `full` is not the size the history was made for.
    pub fn mesh_at(&self, full: &TriMesh, n_faces: usize) -> Result<TriMesh, HistoryError> {
        let steps = (0..=self.len()).find(|&k| self.faces_after(k) <= n_faces).unwrap_or(self.len());
        let mut level = Level::full(self, full)?;
        level.collapse_to(steps);
        Ok(level.to_mesh())
    }
}

/// A set of indices below a bound, one bit each.
#[derive(Debug, Clone)]
struct Bits {
    words: Vec<u64>,
    /// The bound: every index in the set is below it.
    len: usize,
}

impl Bits {
    /// The empty set of indices below `len`.
    fn new(len: usize) -> Self {
        Self { words: vec![0; len.div_ceil(64)], len }
    }

    /// Whether `i` (below the bound) is in the set.
    #[inline]
    fn get(&self, i: usize) -> bool {
        self.words[i / 64] >> (i % 64) & 1 != 0
    }

    /// Adds `i` (below the bound) to the set.
    #[inline]
    fn set(&mut self, i: usize) {
        self.words[i / 64] |= 1 << (i % 64);
    }

    /// Adds `i` to the set if it is below the bound.
    #[inline]
    fn insert(&mut self, i: usize) {
        if i < self.len {
            self.set(i);
        }
    }

    /// The indices below the bound that are not in the set, in increasing order (the bounds
    /// used here are `u32` counts, so the indices fit).
    fn complement(&self) -> Vec<u32> {
        let set: usize = self.words.iter().map(|w| w.count_ones() as usize).sum();
        let mut out = Vec::with_capacity(self.len - set);
        for (wi, &w) in self.words.iter().enumerate() {
            let mut free = !w;
            if wi + 1 == self.words.len() && !self.len.is_multiple_of(64) {
                free &= (1 << (self.len % 64)) - 1;
            }
            while free != 0 {
                out.push((wi * 64) as u32 + free.trailing_zeros());
                free &= free - 1;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    /// A plain collapse of `removed` into `kept` at the midpoint, with no guards: enough to
    /// exercise recording and replay exactly.
    fn collapse(
        positions: &mut [[f64; 3]],
        faces: &mut [[u32; 3]],
        alive: &mut [bool],
        h: &mut History,
        kept: u32,
        removed: u32,
    ) {
        let (pk, pr) = (positions[kept as usize], positions[removed as usize]);
        let after = [0, 1, 2].map(|k| 0.5 * (pk[k] + pr[k]));
        let mut removed_faces = Vec::new();
        let mut renamed = Vec::new();
        for (fi, f) in faces.iter_mut().enumerate() {
            if !alive[fi] || !f.contains(&removed) {
                continue;
            }
            if f.contains(&kept) {
                removed_faces.push(RemovedFace { face: fi as u32, corners: *f });
                alive[fi] = false;
            } else {
                let k = f.iter().position(|&c| c == removed).unwrap();
                f[k] = kept;
                renamed.push((fi * 3 + k) as u32);
            }
        }
        positions[kept as usize] = after;
        let c =
            Collapse { kept, removed, kept_before: pk, removed_position: pr, kept_after: after, error: 0.5 };
        h.push(c, &removed_faces, &renamed);
    }

    fn sample() -> (TriMesh, History) {
        let full = shapes::grid(6, 5, 1.0);
        let mut h = History::new(full.n_vertices(), full.n_faces());
        let (mut p, mut f) = full.clone().into_parts();
        let mut alive = vec![true; f.len()];
        // Interior horizontal edges (x, y)-(x+1, y) on alternate rows.
        for (kept, removed) in [(8u32, 9u32), (22, 23), (10, 11), (24, 25), (8, 15)] {
            collapse(&mut p, &mut f, &mut alive, &mut h, kept, removed);
        }
        let coarse = h.coarse_mesh(&full).unwrap();
        assert!(h.coarse_positions().is_none());
        h.set_coarse_positions(coarse.positions()).unwrap();
        assert_eq!(h.coarse_positions(), Some(coarse.positions()));
        assert!(h.set_coarse_positions(&coarse.positions()[1..]).is_err());
        (full, h)
    }

    #[test]
    fn forward_and_backward_replays_reproduce_both_ends_exactly() {
        let (full, h) = sample();
        h.validate().unwrap();
        let coarse = h.coarse_mesh(&full).unwrap();
        assert_eq!(coarse.n_vertices(), full.n_vertices() - 5);
        assert_eq!(coarse.n_faces(), h.n_coarse_faces());
        assert_eq!(h.full_mesh(&coarse).unwrap(), full);
        // Every intermediate level, reached from the full end, steps back to the full mesh.
        for k in 0..=h.len() {
            let mut l = Level::full(&h, &full).unwrap();
            l.collapse_to(k);
            assert_eq!(l.to_mesh().n_faces(), h.faces_after(k));
            l.split_to(0);
            assert_eq!(l.to_mesh(), full);
        }
        let mid = h.mesh_at(&full, h.faces_after(2)).unwrap();
        assert_eq!(mid.n_faces(), h.faces_after(2));
        assert_eq!(h.mesh_at(&full, usize::MAX).unwrap(), full);
        assert!(h.full_mesh(&full).is_err(), "the full mesh is not the coarse one");
    }

    #[test]
    fn file_round_trip_is_exact_and_corruption_is_detected() {
        let (_, h) = sample();
        let mut bytes = Vec::new();
        h.write_to(&mut bytes).unwrap();
        assert_eq!(History::read_from(&bytes[..]).unwrap(), h);
        for cut in [0, 5, 20, bytes.len() / 2, bytes.len() - 1] {
            assert!(History::from_bytes(&bytes[..cut]).is_err(), "truncated at {cut}");
        }
        for at in [0, 9, 30, bytes.len() / 2, bytes.len() - 2] {
            let mut bad = bytes.clone();
            bad[at] ^= 0x40;
            assert!(History::from_bytes(&bad).is_err(), "flipped byte {at}");
        }
        let mut newer = bytes.clone();
        newer[8] = 99;
        let msg = History::from_bytes(&newer).unwrap_err().to_string();
        assert!(msg.contains("version 99"), "{msg}");
        // A huge claimed count fails on the length check, before any allocation.
        let mut huge = bytes.clone();
        huge[20..28].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(History::from_bytes(&huge).unwrap_err().to_string().contains("does not match"));
    }

    #[test]
    fn bit_set_complements_cover_partial_last_words() {
        for len in [0, 1, 63, 64, 65, 130] {
            let mut bits = Bits::new(len);
            let set: Vec<usize> = (0..len).filter(|i| i % 3 == 0).collect();
            for &i in &set {
                bits.insert(i);
            }
            bits.insert(len + 5);
            assert!(set.iter().all(|&i| bits.get(i)));
            let expected: Vec<u32> = (0..len as u32).filter(|i| i % 3 != 0).collect();
            assert_eq!(bits.complement(), expected, "{len}");
        }
    }

    #[test]
    fn validation_rejects_inconsistent_records() {
        let (_, h) = sample();
        let mut bad = h.clone();
        bad.collapses[3].removed = bad.collapses[0].removed;
        assert!(matches!(bad.validate(), Err(HistoryError::AlreadyRemoved { collapse: 3, .. })));
        let mut bad = h.clone();
        bad.collapses[1].kept = 10_000;
        assert!(matches!(bad.validate(), Err(HistoryError::OutOfRange { collapse: 1, .. })));
    }
}
