//! The symbolic half of the replay: the connectivity of every level, updated in place by each
//! split, and the stencil of every fit, in replay order.
//!
//! Which vertices a fit reads depends only on the history, never on positions, so this half can
//! run ahead of the numeric half (the placement in `upsample.rs`) on a thread of its own and hand
//! it [`Tasks`] in chunks. The numeric half performs the tasks in exactly the order they were
//! made, so the output is the same bytes whether the two halves run on one thread or two.
//!
//! Splitting the replay this way moves about half of its random memory traffic (face lists and
//! faces) off the thread that does the fits, and gives the fits their stencils in a stream, so
//! the positions they will read can be touched a few tasks ahead.

use std::ops::Range;

use cubist_mesh::History;

use crate::adjacency::FaceLists;
use crate::{Error, TransformUpdate};

/// [`Task::record`] of a refit (of the stencil's centre) rather than a split's fit.
pub(crate) const NO_RECORD: u32 = u32::MAX;

/// One fit for the numeric half: its stencil, centre first and in its chunk's [`StencilForm`],
/// is `Tasks::ids[previous end..end]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Task {
    /// The record whose split this fit places, or [`NO_RECORD`] for a refit of the centre
    /// ([`TransformUpdate::Refit`]).
    pub record: u32,
    /// End of this task's stencil in [`Tasks::ids`].
    pub end: u32,
}

/// How a chunk lists its stencils. Both give the same stencils in the end; they differ in which
/// half of the replay removes the repeats ([`unique_into`]), so that the replay can hand that
/// work to whichever half is ahead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum StencilForm {
    /// Each vertex once ([`Connectivity::stencil_into`]).
    #[default]
    Unique,
    /// With repeats ([`Connectivity::corners_into`]), for the numeric half to remove.
    Corners,
}

/// A chunk of fits in replay order, with their stencils stored flat.
#[derive(Debug, Default)]
pub(crate) struct Tasks {
    tasks: Vec<Task>,
    ids: Vec<u32>,
    form: StencilForm,
}

impl Tasks {
    /// Number of tasks in the chunk.
    pub(crate) fn len(&self) -> usize {
        self.tasks.len()
    }

    /// The form of the stencils of [`Tasks::get`].
    pub(crate) fn form(&self) -> StencilForm {
        self.form
    }

    /// Task `k`: its record and its stencil (centre first) in the chunk's [`Tasks::form`].
    #[inline]
    pub(crate) fn get(&self, k: usize) -> (u32, &[u32]) {
        let start = if k == 0 { 0 } else { self.tasks[k - 1].end as usize };
        let task = self.tasks[k];
        (task.record, &self.ids[start..task.end as usize])
    }

    fn clear(&mut self) {
        self.tasks.clear();
        self.ids.clear();
    }

    /// Closes the task whose stencil was just appended to `ids`.
    fn push(&mut self, record: u32) {
        self.tasks.push(Task { record, end: self.ids.len() as u32 });
    }
}

/// Replaces `out` with the vertices of `corners` (a centre, then face corners, as
/// [`Connectivity::corners_into`] lists them), each once, in order of first appearance: the
/// stencil, centre first.
#[inline]
pub(crate) fn unique_into(corners: &[u32], out: &mut Vec<u32>) {
    out.clear();
    if let Some((&centre, rest)) = corners.split_first() {
        out.push(centre);
        for &id in rest {
            push_new(out, 0, id);
        }
    }
}

/// Appends `id` to `out` unless `out[start..]` holds it. Duplicates are found by a scan of the
/// stencil itself: a one-ring holds a handful of vertices, and the scan saves a random access
/// to a full-size visit array per corner. The scan runs to the end and `id` is written, then
/// dropped when it was seen, so that neither the scan's length nor the write depends on where
/// (or whether) it was found: an early-exit scan mispredicts a branch on most corners, and
/// this is the inner loop of stencil building.
#[inline]
fn push_new(out: &mut Vec<u32>, start: usize, id: u32) {
    let seen = out[start..].iter().fold(false, |seen, &u| seen | (u == id));
    out.push(id);
    out.truncate(out.len() - usize::from(seen));
}

/// How many records ahead the replay touches what a split will read. A split's reads form
/// chains (a list head, then the list, then the faces listed), so the prefetch is staged: the
/// far stage touches what the record names directly (the lists of its vertices, renamed and
/// removed faces), the near stage the faces those lists hold, by then cached.
const PREFETCH_FAR: usize = 8;
/// See [`PREFETCH_FAR`].
const PREFETCH_NEAR: usize = 3;

/// One level of the progressive mesh in full numbering: faces, which vertices exist, and each
/// vertex's faces.
pub(crate) struct Connectivity<'h> {
    history: &'h History,
    transform: TransformUpdate,
    faces: Vec<[u32; 3]>,
    alive: Vec<bool>,
    lists: FaceLists,
    /// Visit stamps for collecting rings without a set: `mark[v] == epoch` means visited.
    mark: Vec<u32>,
    epoch: u32,
    /// Scratch: the vertices to refit after a split.
    ring: Vec<u32>,
    /// Records not yet undone: the next split is of record `remaining - 1`.
    remaining: usize,
}

impl<'h> Connectivity<'h> {
    /// The coarsest level, from the coarse faces `corners[ci]` (in full vertex numbering) of
    /// full face `coarse_faces[ci]`, and the coarse vertices.
    pub(crate) fn coarsest(
        history: &'h History,
        transform: TransformUpdate,
        coarse_vertices: &[u32],
        coarse_faces: &[u32],
        corners: &[[u32; 3]],
    ) -> Self {
        let (nv, nf) = (history.n_full_vertices(), history.n_full_faces());
        let mut alive = vec![false; nv];
        for &v in coarse_vertices {
            alive[v as usize] = true;
        }
        let mut lists = FaceLists::new(nv);
        let mut faces = vec![[0u32; 3]; nf];
        for (&f, &corner) in coarse_faces.iter().zip(corners) {
            faces[f as usize] = corner;
            for c in corner {
                // A coarse mesh has fewer corners than u32 indices (a face index is a u32).
                let pushed = lists.push(c as usize, f);
                debug_assert!(pushed, "the coarse corners fit the pool");
            }
        }
        Self {
            history,
            transform,
            faces,
            alive,
            lists,
            mark: vec![0; nv],
            epoch: 0,
            ring: Vec::with_capacity(64),
            remaining: history.len(),
        }
    }

    /// Bytes held (after the replay: at their peak).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.faces.len() * 12 + self.alive.len() * 5 + self.lists.heap_bytes()
    }

    /// The faces of the current level (after the last split, the full mesh's).
    pub(crate) fn into_faces(self) -> Vec<[u32; 3]> {
        self.faces
    }

    /// Appends `v` and its one-ring at the current level to `out`, `v` first, in the order the
    /// corners of `v`'s faces first name them: [`unique_into`] of [`Connectivity::corners_into`].
    #[inline]
    pub(crate) fn stencil_into(&self, v: usize, out: &mut Vec<u32>) {
        let start = out.len();
        out.push(v as u32);
        for &f in self.lists.faces_of(v) {
            for id in self.other_corners(f, v) {
                push_new(out, start, id);
            }
        }
    }

    /// Appends `v`, then the two corners other than `v` of each face of `v` at the current
    /// level, in list order and with repeats: the stencil before de-duplication, which
    /// [`unique_into`] turns into exactly what [`Connectivity::stencil_into`] gives.
    #[inline]
    pub(crate) fn corners_into(&self, v: usize, out: &mut Vec<u32>) {
        out.push(v as u32);
        for &f in self.lists.faces_of(v) {
            out.extend(self.other_corners(f, v));
        }
    }

    /// Appends the stencil of `v` to `out` in `out`'s form.
    #[inline]
    fn stencil_in_form(&self, v: usize, out: &mut Tasks) {
        match out.form {
            StencilForm::Unique => self.stencil_into(v, &mut out.ids),
            StencilForm::Corners => self.corners_into(v, &mut out.ids),
        }
    }

    /// The corners of face `f` other than `v`, in corner order. Every face listed for `v`
    /// holds `v`, so they are picked by selects rather than each tested against `v`: with
    /// `v` at corner 0, 1 or 2 they are `(b, c)`, `(a, c)` or `(a, b)`.
    #[inline]
    fn other_corners(&self, f: u32, v: usize) -> [u32; 2] {
        let [a, b, c] = self.faces[f as usize];
        let v = v as u32;
        [if a == v { b } else { a }, if c == v { b } else { c }]
    }

    /// Starts a breadth-first growth of `rings` (whatever it holds counts as visited).
    pub(crate) fn mark_visited(&mut self, rings: &[u32]) {
        self.next_epoch();
        for &u in rings {
            self.mark[u as usize] = self.epoch;
        }
    }

    /// Appends to `rings` the unvisited neighbours of the vertices `rings[layer]`, and returns
    /// the range of what was appended (the next layer).
    pub(crate) fn grow_ring(&mut self, rings: &mut Vec<u32>, layer: Range<usize>) -> Range<usize> {
        let before = rings.len();
        for j in layer {
            let u = rings[j] as usize;
            for &f in self.lists.faces_of(u) {
                for c in self.faces[f as usize] {
                    if self.mark[c as usize] != self.epoch {
                        self.mark[c as usize] = self.epoch;
                        rings.push(c);
                    }
                }
            }
        }
        before..rings.len()
    }

    /// Undoes up to `max_splits` more collapses, appending their fits to the cleared `out` with
    /// stencils in the given form. Returns whether records remain.
    ///
    /// # Errors
    /// [`Error::Inconsistent`] at the first record that contradicts the connectivity; the tasks
    /// before it are in `out`.
    pub(crate) fn fill(
        &mut self,
        out: &mut Tasks,
        max_splits: usize,
        form: StencilForm,
    ) -> Result<bool, Error> {
        out.clear();
        out.form = form;
        let stop = self.remaining.saturating_sub(max_splits);
        while self.remaining > stop {
            let i = self.remaining - 1;
            if i >= PREFETCH_FAR {
                self.prefetch_far(i - PREFETCH_FAR);
            }
            if i >= PREFETCH_NEAR {
                self.prefetch_near(i - PREFETCH_NEAR);
            }
            self.split(i, out)?;
            self.remaining = i;
        }
        Ok(self.remaining > 0)
    }

    /// Undoes collapse `i`: the split's fit reads `s`'s stencil at the coarser level; then the
    /// renamed corners go back to `t` and the removed faces come back.
    fn split(&mut self, i: usize, out: &mut Tasks) -> Result<(), Error> {
        let history = self.history;
        let c = history.collapse(i);
        let (s, t) = (c.kept as usize, c.removed as usize);
        let inconsistent = |what| Error::Inconsistent { collapse: i, what };
        if !self.alive[s] || self.alive[t] {
            return Err(inconsistent("kept vertex missing or removed vertex present"));
        }
        self.stencil_in_form(s, out);
        out.push(i as u32);

        for &corner in history.renamed_corners(i) {
            let (f, k) = (corner as usize / 3, corner as usize % 3);
            if self.faces[f][k] as usize != s || !self.lists.remove(s, f as u32) {
                return Err(inconsistent("a renamed corner does not hold the kept vertex"));
            }
            self.faces[f][k] = t as u32;
            if !self.lists.push(t, f as u32) {
                return Err(inconsistent("more face corners than u32 indices"));
            }
        }
        self.alive[t] = true;
        for r in history.removed_faces(i) {
            if !r.corners.contains(&c.kept) || !r.corners.contains(&c.removed) {
                return Err(inconsistent("a removed face does not contain the collapsed edge"));
            }
            self.faces[r.face as usize] = r.corners;
            for &v in &r.corners {
                if !self.alive[v as usize] {
                    return Err(inconsistent("a removed face names a vertex absent at this level"));
                }
                if !self.lists.push(v as usize, r.face) {
                    return Err(inconsistent("more face corners than u32 indices"));
                }
            }
        }
        if self.transform == TransformUpdate::Refit {
            self.refits(s, t, out);
        }
        Ok(())
    }

    /// [`TransformUpdate::Refit`]: every vertex of the new one-rings of `s` and `t`, in the order
    /// collected, refits its map on its own stencil (each seeing the refits before it).
    fn refits(&mut self, s: usize, t: usize, out: &mut Tasks) {
        self.ring.clear();
        self.ring.extend([s as u32, t as u32]);
        let mut ring = std::mem::take(&mut self.ring);
        self.mark_visited(&ring);
        let n = self.grow_ring(&mut ring, 0..2).end;
        for j in 2..n {
            self.stencil_in_form(ring[j] as usize, out);
            out.push(NO_RECORD);
        }
        self.ring = ring;
    }

    /// The far stage of the prefetch ([`PREFETCH_FAR`]): the lists of the vertices record `i`
    /// names and the faces it renames or brings back. Reads only; the values are discarded.
    #[inline]
    fn prefetch_far(&self, i: usize) {
        let c = self.history.collapse(i);
        let mut sink = self.lists.touch(c.kept as usize) + self.lists.touch(c.removed as usize);
        for &corner in self.history.renamed_corners(i) {
            sink = sink.wrapping_add(self.faces[corner as usize / 3][0]);
        }
        for r in self.history.removed_faces(i) {
            sink = sink.wrapping_add(self.faces[r.face as usize][0]);
            for v in r.corners {
                sink = sink.wrapping_add(self.lists.touch(v as usize));
            }
        }
        std::hint::black_box(sink);
    }

    /// The near stage of the prefetch ([`PREFETCH_NEAR`]): the faces around the kept vertex,
    /// which make its stencil.
    #[inline]
    fn prefetch_near(&self, i: usize) {
        let c = self.history.collapse(i);
        let mut sink = u32::from(self.alive[c.removed as usize]);
        for &f in self.lists.faces_of(c.kept as usize) {
            sink = sink.wrapping_add(self.faces[f as usize][0]);
        }
        std::hint::black_box(sink);
    }

    fn next_epoch(&mut self) {
        if self.epoch == u32::MAX {
            self.mark.fill(0);
            self.epoch = 0;
        }
        self.epoch += 1;
    }
}

#[cfg(test)]
mod tests {
    use cubist_mesh::{History, shapes};

    use super::*;

    #[test]
    fn both_stencil_forms_give_the_same_stencils() {
        for mesh in [shapes::icosphere(2), shapes::grid(5, 4, 1.0)] {
            let history = History::new(mesh.n_vertices(), mesh.n_faces());
            let vertices: Vec<u32> = (0..mesh.n_vertices() as u32).collect();
            let faces: Vec<u32> = (0..mesh.n_faces() as u32).collect();
            let conn =
                Connectivity::coarsest(&history, TransformUpdate::Kept, &vertices, &faces, mesh.faces());
            let (mut unique, mut corners, mut stencil) = (Vec::new(), Vec::new(), Vec::new());
            for v in 0..mesh.n_vertices() {
                unique.clear();
                corners.clear();
                conn.stencil_into(v, &mut unique);
                conn.corners_into(v, &mut corners);
                unique_into(&corners, &mut stencil);
                assert_eq!(stencil, unique, "vertex {v}");
                // Each vertex once, centre first, and exactly the centre's face corners.
                let mut plain: Vec<u32> = vec![v as u32];
                for f in mesh.faces().iter().filter(|f| f.contains(&(v as u32))) {
                    for &c in f {
                        if !plain.contains(&c) {
                            plain.push(c);
                        }
                    }
                }
                let (mut a, mut b) = (plain.clone(), unique.clone());
                a.sort_unstable();
                b.sort_unstable();
                assert_eq!(a, b, "vertex {v}");
                assert_eq!(unique[0], v as u32);
            }
        }
    }
}
