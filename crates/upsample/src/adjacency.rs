//! Vertex -> faces of the current level, updated in place by every split.
//!
//! Each vertex owns a fixed slice of one flat buffer, sized to the largest number of faces the
//! vertex has at any level of the replay. The sizes come from a dry run over the history that
//! only counts ([`FaceLists::for_replay`]), so the replay itself never allocates; removal swaps
//! with the last entry, so a list's order depends only on the inputs.

use cubist_mesh::History;

use crate::Error;

/// Per-vertex incident faces with fixed capacities.
#[derive(Debug, Clone)]
pub(crate) struct FaceLists {
    /// `start[v]..start[v + 1]` is vertex `v`'s slot range.
    start: Vec<u32>,
    /// Number of faces currently listed for `v`.
    len: Vec<u32>,
    faces: Vec<u32>,
}

impl FaceLists {
    /// Empty lists able to hold every level of `history`, starting from the coarse faces
    /// `coarse_faces` (in full numbering).
    ///
    /// # Errors
    /// [`Error::Inconsistent`] when a split would take more faces from a vertex than it has.
    pub(crate) fn for_replay(history: &History, coarse_faces: &[[u32; 3]]) -> Result<Self, Error> {
        let nv = history.n_full_vertices();
        let mut degree = vec![0u32; nv];
        for f in coarse_faces {
            for &c in f {
                degree[c as usize] += 1;
            }
        }
        let mut capacity = degree.clone();
        for i in (0..history.len()).rev() {
            let c = history.collapse(i);
            let (s, t) = (c.kept as usize, c.removed as usize);
            let n_renamed = history.renamed_corners(i).len() as u32;
            degree[s] = degree[s].checked_sub(n_renamed).ok_or(Error::Inconsistent {
                collapse: i,
                what: "more renamed corners than faces at kept",
            })?;
            degree[t] += n_renamed;
            for r in history.removed_faces(i) {
                for &v in &r.corners {
                    degree[v as usize] += 1;
                    capacity[v as usize] = capacity[v as usize].max(degree[v as usize]);
                }
            }
            capacity[t] = capacity[t].max(degree[t]);
        }
        let mut start = Vec::with_capacity(nv + 1);
        let mut total = 0u64;
        start.push(0);
        for &cap in &capacity {
            total += cap as u64;
            if total > u32::MAX as u64 {
                return Err(Error::CountMismatch {
                    what: "face corners over all levels (must fit u32)",
                    expected: u32::MAX as usize,
                    got: total as usize,
                });
            }
            start.push(total as u32);
        }
        Ok(Self { start, len: vec![0; nv], faces: vec![0; total as usize] })
    }

    /// The faces of `v` at the current level.
    #[inline]
    pub(crate) fn faces_of(&self, v: usize) -> &[u32] {
        let s = self.start[v] as usize;
        &self.faces[s..s + self.len[v] as usize]
    }

    /// Adds face `f` to `v`; `false` when `v`'s slot is full (a replay that departs from the
    /// dry run, which the caller reports as an inconsistent input).
    #[inline]
    pub(crate) fn push(&mut self, v: usize, f: u32) -> bool {
        let at = self.start[v] + self.len[v];
        if at >= self.start[v + 1] {
            return false;
        }
        self.faces[at as usize] = f;
        self.len[v] += 1;
        true
    }

    /// Removes one occurrence of face `f` from `v`; `false` when it is not listed.
    #[inline]
    pub(crate) fn remove(&mut self, v: usize, f: u32) -> bool {
        let s = self.start[v] as usize;
        let n = self.len[v] as usize;
        let list = &mut self.faces[s..s + n];
        match list.iter().position(|&x| x == f) {
            Some(k) => {
                list[k] = list[n - 1];
                self.len[v] -= 1;
                true
            }
            None => false,
        }
    }

    /// Bytes held.
    pub(crate) fn heap_bytes(&self) -> usize {
        (self.start.len() + self.len.len() + self.faces.len()) * 4
    }
}
