//! [`Recorder`]: the collapse history as the loop writes it, 40 bytes per record instead of the
//! finished record's 88.
//!
//! A [`Collapse`] holds the kept vertex's position before the collapse and the removed one's,
//! 48 bytes that are the input's position of the vertex or the `kept_after` of the last earlier
//! record that kept it. The loop records only the step (`kept`, `removed`, `kept_after`, the
//! error) and the faces it deletes and renames; [`Recorder::finish`] replays the steps forward
//! over the input's positions to fill in the rest, after the decimator's state is freed. The
//! records held during the loop, the largest part of the decimation's peak memory after the
//! vertex records, then take 21 MB instead of 46 MB on a million faces (`docs/decimation.md`).

use cubist_mesh::math::Vec3;
use cubist_mesh::{Collapse, History, RemovedFace};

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

/// The steps, and the history that holds their deleted and renamed faces.
pub(crate) struct Recorder {
    pub(crate) steps: Vec<Step>,
    history: History,
}

impl Recorder {
    /// An empty record over a full mesh of the given size, with room for `planned` collapses.
    pub(crate) fn new(n_vertices: usize, n_faces: usize, planned: usize) -> Self {
        let mut history = History::new(n_vertices, n_faces);
        // Each collapse of an interior edge deletes two faces and renames the corners of the
        // removed vertex's other faces, four at the average valence of six. The records'
        // own storage is taken by `finish`, at its exact size.
        history.reserve(0, 2 * planned, 4 * planned);
        Self { steps: Vec::with_capacity(planned), history }
    }

    /// Number of collapses recorded.
    pub(crate) fn len(&self) -> usize {
        self.steps.len()
    }

    /// Records one collapse.
    pub(crate) fn push(&mut self, step: Step, removed_faces: &[RemovedFace], renamed_corners: &[u32]) {
        self.steps.push(step);
        self.history.push_changes(removed_faces, renamed_corners);
    }

    /// The history: each step with the positions its vertices had before it, replayed from
    /// `input` (the full mesh's positions).
    pub(crate) fn finish(self, input: &[Vec3]) -> History {
        let Self { steps, mut history } = self;
        // The step that last kept each vertex so far; a vertex never kept is where the input
        // has it.
        let mut last = vec![u32::MAX; input.len()];
        let position = |last: &[u32], v: u32| match last[v as usize] {
            u32::MAX => input[v as usize],
            i => steps[i as usize].kept_after,
        };
        let records = steps.iter().enumerate().map(|(i, s)| {
            let c = Collapse {
                kept: s.kept,
                removed: s.removed,
                kept_before: position(&last, s.kept),
                removed_position: position(&last, s.removed),
                kept_after: s.kept_after,
                error: s.error,
            };
            last[s.kept as usize] = i as u32;
            c
        });
        history.push_records(records);
        history
    }
}
