//! [`Recorder`]: the collapse history as the loop writes it, about half the finished
//! history's size.
//!
//! A finished record ([`Collapse`], 88 bytes) holds the positions of its two vertices before the
//! collapse, and each face it deletes is stored with its corners ([`RemovedFace`], 16 bytes).
//! Both follow from the input and the earlier records: a position is the input's or the
//! `kept_after` of the last earlier record that kept the vertex, and a face's corners are the
//! input's with the earlier records' renamed corners applied. The loop therefore records only
//! each step (`kept`, `removed`, `kept_after`, the error: 40 bytes), the indices of the faces
//! it deletes and the corners it renames; [`Recorder::finish`] replays the steps forward over
//! the input to write the full history once the decimator's state is freed. On a million faces
//! that is 36 MB during the loop instead of 74 (`docs/decimation.md`, working set).

use cubist_mesh::math::Vec3;
use cubist_mesh::{Collapse, History, RemovedFace, TriMesh};

/// One collapse as the loop records it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Step {
    pub(crate) kept: u32,
    pub(crate) removed: u32,
    /// `kept`'s position after the collapse (input units); the polish may move it later.
    pub(crate) kept_after: Vec3,
    /// As [`Collapse::error`].
    pub(crate) error: f64,
}

/// The steps, with the faces each deletes and the corners each renames as CSR ranges.
pub(crate) struct Recorder {
    pub(crate) steps: Vec<Step>,
    /// Step `i` deletes faces `deleted[deleted_end[i - 1]..deleted_end[i]]` (from 0 for the
    /// first).
    deleted: Vec<u32>,
    deleted_end: Vec<u32>,
    /// Step `i` renames corners (`face * 3 + corner`) `renamed[renamed_end[i - 1]..renamed_end[i]]`.
    renamed: Vec<u32>,
    renamed_end: Vec<u32>,
}

impl Recorder {
    /// An empty record with room for `planned` collapses.
    pub(crate) fn new(planned: usize) -> Self {
        // Each collapse of an interior edge deletes two faces and renames the corners of the
        // removed vertex's other faces, four at the average valence of six.
        Self {
            steps: Vec::with_capacity(planned),
            deleted: Vec::with_capacity(2 * planned),
            deleted_end: Vec::with_capacity(planned),
            renamed: Vec::with_capacity(4 * planned),
            renamed_end: Vec::with_capacity(planned),
        }
    }

    /// Number of collapses recorded.
    pub(crate) fn len(&self) -> usize {
        self.steps.len()
    }

    /// Records one collapse: the step, the faces it deletes and the corners it renames.
    pub(crate) fn push(&mut self, step: Step, deleted: impl Iterator<Item = u32>, renamed: &[u32]) {
        self.steps.push(step);
        self.deleted.extend(deleted);
        self.deleted_end.push(self.deleted.len() as u32);
        self.renamed.extend_from_slice(renamed);
        self.renamed_end.push(self.renamed.len() as u32);
    }

    /// The history over `input`: each step with the positions its vertices had and the
    /// corners its deleted faces had just before it, replayed forward from the input.
    pub(crate) fn finish(self, input: &TriMesh) -> History {
        let Self { steps, deleted, deleted_end, renamed, renamed_end } = self;
        let mut history = History::new(input.n_vertices(), input.n_faces());
        history.reserve(steps.len(), deleted.len(), renamed.len());
        // The step that last kept each vertex so far (a vertex never kept is where the input
        // has it), and the faces with the renames so far.
        let mut last = vec![u32::MAX; input.n_vertices()];
        let mut faces = input.faces().to_vec();
        let position = |last: &[u32], v: u32| match last[v as usize] {
            u32::MAX => input.positions()[v as usize],
            i => steps[i as usize].kept_after,
        };
        let mut removed_faces = Vec::new();
        let (mut d0, mut r0) = (0, 0);
        for (i, s) in steps.iter().enumerate() {
            let (d1, r1) = (deleted_end[i] as usize, renamed_end[i] as usize);
            removed_faces.clear();
            removed_faces.extend(
                deleted[d0..d1].iter().map(|&face| RemovedFace { face, corners: faces[face as usize] }),
            );
            let record = Collapse {
                kept: s.kept,
                removed: s.removed,
                kept_before: position(&last, s.kept),
                removed_position: position(&last, s.removed),
                kept_after: s.kept_after,
                error: s.error,
            };
            history.push(record, &removed_faces, &renamed[r0..r1]);
            for &c in &renamed[r0..r1] {
                faces[c as usize / 3][c as usize % 3] = s.kept;
            }
            last[s.kept as usize] = i as u32;
            (d0, r0) = (d1, r1);
        }
        history
    }
}
