//! Stepping through the levels of detail of a [`History`]: forward as collapses, backward as
//! vertex splits.

use super::{History, HistoryError};
use crate::TriMesh;

/// One level of detail of a progressive mesh, held in the full mesh's numbering: full-size
/// position and face buffers with alive flags. Stepping costs O(size of the record).
#[derive(Debug, Clone)]
pub struct Level<'h> {
    history: &'h History,
    step: usize,
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    vertex_alive: Vec<bool>,
    face_alive: Vec<bool>,
}

impl<'h> Level<'h> {
    /// The level before any collapse, from the full mesh.
    ///
    /// # Errors
    /// [`HistoryError::MeshMismatch`] when `full`'s counts differ from the history's.
    pub fn full(history: &'h History, full: &TriMesh) -> Result<Self, HistoryError> {
        check(history.n_full_vertices(), full.n_vertices(), "full vertex count")?;
        check(history.n_full_faces(), full.n_faces(), "full face count")?;
        Ok(Self {
            history,
            step: 0,
            positions: full.positions().to_vec(),
            faces: full.faces().to_vec(),
            vertex_alive: vec![true; full.n_vertices()],
            face_alive: vec![true; full.n_faces()],
        })
    }

    /// The level after every collapse, from the coarse mesh (vertices and faces in the order of
    /// [`History::coarse_vertices`] and [`History::coarse_faces`]).
    ///
    /// # Errors
    /// [`HistoryError::MeshMismatch`] when `coarse`'s counts differ from the history's.
    pub fn coarse(history: &'h History, coarse: &TriMesh) -> Result<Self, HistoryError> {
        let cv = history.coarse_vertices();
        let cf = history.coarse_faces();
        check(cv.len(), coarse.n_vertices(), "coarse vertex count")?;
        check(cf.len(), coarse.n_faces(), "coarse face count")?;
        let (nv, nf) = (history.n_full_vertices(), history.n_full_faces());
        let mut positions = vec![[0.0; 3]; nv];
        let mut vertex_alive = vec![false; nv];
        for (ci, &v) in cv.iter().enumerate() {
            positions[v as usize] = coarse.positions()[ci];
            vertex_alive[v as usize] = true;
        }
        let mut faces = vec![[0u32; 3]; nf];
        let mut face_alive = vec![false; nf];
        for (ci, &f) in cf.iter().enumerate() {
            faces[f as usize] = coarse.faces()[ci].map(|c| cv[c as usize]);
            face_alive[f as usize] = true;
        }
        Ok(Self { history, step: history.len(), positions, faces, vertex_alive, face_alive })
    }

    /// Number of collapses applied.
    pub fn step(&self) -> usize {
        self.step
    }

    /// Positions in full numbering (entries of removed vertices are stale).
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Faces in full numbering (entries of removed faces are stale).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Whether full vertex `v` exists at this level.
    pub fn is_vertex_alive(&self, v: usize) -> bool {
        self.vertex_alive[v]
    }

    /// Whether full face `f` exists at this level.
    pub fn is_face_alive(&self, f: usize) -> bool {
        self.face_alive[f]
    }

    /// Applies the next collapse; `false` when all are applied.
    pub fn collapse_next(&mut self) -> bool {
        let i = self.step;
        if i == self.history.len() {
            return false;
        }
        let c = *self.history.collapse(i);
        self.positions[c.kept as usize] = c.kept_after;
        self.vertex_alive[c.removed as usize] = false;
        for &corner in self.history.renamed_corners(i) {
            self.faces[corner as usize / 3][corner as usize % 3] = c.kept;
        }
        for r in self.history.removed_faces(i) {
            self.face_alive[r.face as usize] = false;
        }
        self.step += 1;
        true
    }

    /// Undoes the last applied collapse as a vertex split; returns its record index, or `None`
    /// at the full mesh.
    pub fn split_next(&mut self) -> Option<usize> {
        let i = self.step.checked_sub(1)?;
        let c = *self.history.collapse(i);
        self.positions[c.kept as usize] = c.kept_before;
        self.positions[c.removed as usize] = c.removed_position;
        self.vertex_alive[c.removed as usize] = true;
        for &corner in self.history.renamed_corners(i) {
            self.faces[corner as usize / 3][corner as usize % 3] = c.removed;
        }
        for r in self.history.removed_faces(i) {
            self.faces[r.face as usize] = r.corners;
            self.face_alive[r.face as usize] = true;
        }
        self.step = i;
        Some(i)
    }

    /// Collapses until `step` collapses are applied (no-op if already past).
    pub fn collapse_to(&mut self, step: usize) {
        while self.step < step.min(self.history.len()) {
            self.collapse_next();
        }
    }

    /// Splits until only `step` collapses remain applied.
    pub fn split_to(&mut self, step: usize) {
        while self.step > step {
            self.split_next();
        }
    }

    /// The level as a compact mesh: alive vertices and faces in increasing full index.
    pub fn to_mesh(&self) -> TriMesh {
        compact_level(&self.positions, &self.vertex_alive, &self.faces, &self.face_alive)
    }
}

/// A level of detail held in full numbering (full-size buffers with alive flags) as a compact
/// mesh: alive vertices and faces in increasing full index, which is the numbering
/// [`History::coarse_vertices`] and [`History::coarse_faces`] define. The decimator builds its
/// coarse mesh with this too, so both ends of the contract number it the same way.
///
/// Alive faces must name only alive vertices, which a validated history and the decimator
/// guarantee.
pub fn compact_level(
    positions: &[[f64; 3]],
    vertex_alive: &[bool],
    faces: &[[u32; 3]],
    face_alive: &[bool],
) -> TriMesh {
    let mut index = vec![u32::MAX; positions.len()];
    let mut kept = Vec::new();
    for (v, alive) in vertex_alive.iter().enumerate() {
        if *alive {
            index[v] = kept.len() as u32;
            kept.push(positions[v]);
        }
    }
    let faces: Vec<[u32; 3]> = faces
        .iter()
        .zip(face_alive)
        .filter(|(_, a)| **a)
        .map(|(f, _)| f.map(|c| index[c as usize]))
        .collect();
    // Should a dead vertex slip through, its index u32::MAX is rejected here rather than used.
    TriMesh::new(kept, faces)
        .unwrap_or_else(|e| unreachable!("a consistent level compacts to a valid mesh: {e}"))
}

fn check(expected: usize, got: usize, what: &'static str) -> Result<(), HistoryError> {
    if expected == got { Ok(()) } else { Err(HistoryError::MeshMismatch { what, expected, got }) }
}
